"""Watch a controller: one noise-free episode rendered frame by frame, and a deterministic GIF of it.

:func:`render_episode` runs the episode with :func:`zpolicy.rollout.evaluate` (``record_state=True``)
and draws every recorded state with ``mujoco.Renderer`` through the model's camera (the plants'
MJCF name theirs ``track``: it follows the cart, or the robot). :func:`write_gif` writes the frames
with Pillow; the same frames always give the same bytes. :func:`mp4_bytes` encodes them as H.264 MP4
with the ffmpeg binary of the optional extra ``video`` (``imageio-ffmpeg``). Only the caller chooses paths.

Rendering needs an OpenGL context. On a machine without a display, :func:`use_headless_gl`
(called before the first renderer) selects MuJoCo's EGL backend.
"""

from __future__ import annotations

import io
import math
import os
from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from ._files import atomic_write
from .controllers import SumController
from .plants.base import MujocoPlant
from .rollout import Episodes, evaluate

__all__ = ["use_headless_gl", "render_episode", "caption", "gif_bytes", "mp4_bytes", "write_gif", "GIF_MAX_FPS"]

# GIF delays are whole hundredths of a second, and viewers slow any delay below 2/100 s down to 1/10 s.
GIF_MAX_FPS = 50.0


def use_headless_gl() -> None:
    """Select MuJoCo's EGL backend when neither ``MUJOCO_GL`` nor ``DISPLAY`` is set.

    Notes
    -----
    ``mujoco`` picks its OpenGL backend once, when ``mujoco.rendering.classic.gl_context`` is
    imported, which ``import mujoco`` does; without ``MUJOCO_GL`` it picks GLFW, which needs a
    display. The plants import ``mujoco`` long before anything renders, so setting the variable
    is not enough: this function sets ``MUJOCO_GL=egl`` and imports that module again, so that
    the next ``mujoco.Renderer`` creates an EGL context, which needs no display (Mesa's software
    EGL does when there is no GPU; MuJoCo's OSMesa backend failed where this was written). A
    ``MUJOCO_GL`` or ``DISPLAY`` already set is left alone: the user chose. Calling it again
    does nothing.
    """
    if os.environ.get("MUJOCO_GL") or os.environ.get("DISPLAY"):
        return
    os.environ["MUJOCO_GL"] = "egl"
    import importlib

    from mujoco.rendering.classic import gl_context

    importlib.reload(gl_context)


def _frame_stride(control_period: float, fps: float | None) -> int:
    """Control steps per frame: 1 for ``fps=None``, else the whole number (1 / control_period) / fps."""
    if fps is None:
        return 1
    rate = 1.0 / control_period
    if isinstance(fps, bool) or not isinstance(fps, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a finite number > 0 or None, got {fps!r}")
    stride = round(rate / fps)
    if stride < 1 or not math.isclose(stride * fps, rate, rel_tol=1e-9):
        raise ValueError(f"fps must divide the control rate {rate:g} Hz (a frame every whole number of "
                         f"control steps, e.g. {rate:g}, {rate / 2:g} or {rate / 5:g}), got {fps!r}")
    return stride


def render_episode(plant: MujocoPlant, controller: SumController, theta: ArrayLike, start: ArrayLike,
                   horizon: int, *, width: int = 320, height: int = 240, fps: float | None = None,
                   camera: str | int = "track") -> tuple[np.ndarray, Episodes]:
    """One noise-free episode of ``controller`` with ``theta`` from ``start``, rendered.

    Parameters
    ----------
    plant : MujocoPlant
        Its ``model`` is drawn; its batches' state rows are qpos then qvel.
    controller : SumController
    theta : array_like, shape (n_params,)
    start : array_like, shape (n_start,)
        One start state in the plant's layout (cart-pole (x, angle), ball interception (d,)).
    horizon : int
        Control steps of the episode.
    width, height : int
        Pixels, at most the model's offscreen buffer (``<visual><global offwidth offheight>``).
    fps : float, optional
        Frames per second of simulated time; None: one frame per control step. It must divide
        the control rate 1 / ``plant.control_period``.
    camera : str, int or mujoco.MjvCamera
        A camera of the model (name or id); -1 is MuJoCo's free camera framing the whole model; or
        a free camera placed by the caller (``lookat``, ``distance``, ``azimuth``, ``elevation``).

    Returns
    -------
    frames : ndarray of uint8, shape (T, height, width, 3)
        RGB, row 0 at the top. Frame i shows the state after i * stride control steps
        (stride = 1 / (fps * control_period)), from the start to the episode's last state:
        T = n // stride + 1 with n = ``horizon``, or ``end_step + 1`` for an episode that
        ended before the horizon (after its end the recorded state means nothing).
    episode : Episodes
        The episode of one trial, with ``extra["states"]`` (1, horizon + 1, nq + nv).

    Raises
    ------
    ValueError
        For a theta, start, size, fps or camera the plant cannot take (checked before the episode
        runs, but for theta and start).
    """
    model = plant.model
    for name, value, limit in (("width", width, model.vis.global_.offwidth),
                               ("height", height, model.vis.global_.offheight)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= value <= limit:
            raise ValueError(f"{name} must be an int in [1, {limit}] (the model's offscreen buffer), got {value!r}")
    if isinstance(camera, str):
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            names = [model.camera(i).name for i in range(model.ncam)]
            raise ValueError(f"camera {camera!r} is not a camera of the model (it has {names or 'none'})")
    elif isinstance(camera, mujoco.MjvCamera):
        pass
    elif isinstance(camera, bool) or not isinstance(camera, (int, np.integer)) or not -1 <= camera < model.ncam:
        raise ValueError(f"camera must be a camera name, an id in [-1, {model.ncam - 1}] or a mujoco.MjvCamera, "
                         f"got {camera!r}")
    stride = _frame_stride(plant.control_period, fps)
    theta = np.asarray(theta, dtype=float)
    if theta.shape != (controller.n_params,):
        raise ValueError(f"theta must have shape ({controller.n_params},), got {theta.shape}")
    start = np.atleast_1d(np.asarray(start, dtype=float))
    if start.ndim != 1:
        raise ValueError(f"start must be one state row, got shape {start.shape}")

    episode = evaluate(plant, controller, theta[None], start[None], horizon, record_state=True)
    states = episode.extra["states"][0]
    if states.shape[1] != model.nq + model.nv:
        raise ValueError(f"the plant's state rows have {states.shape[1]} entries, its model nq + nv = "
                         f"{model.nq + model.nv}; render_episode needs rows qpos then qvel")
    last = int(episode.end_step[0]) + 1 if episode.end_step[0] < horizon else int(horizon)
    shown = states[: last + 1 : stride]

    use_headless_gl()
    data = mujoco.MjData(model)
    frames = np.empty((shown.shape[0], height, width, 3), dtype=np.uint8)
    renderer = mujoco.Renderer(model, height=height, width=width)
    try:
        for i, state in enumerate(shown):
            data.qpos[:] = state[: model.nq]
            data.qvel[:] = state[model.nq:]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera)
            frames[i] = renderer.render()
    finally:
        renderer.close()
    return frames, episode


def caption(frames: ArrayLike, texts: Sequence[str], size: int | None = None) -> np.ndarray:
    """``frames`` with ``texts[i]`` written into the top-left corner of frame i.

    Parameters
    ----------
    frames : array_like of uint8, shape (T, H, W, 3)
    texts : sequence of str, length T
        One text per frame; lines separated by ``"\\n"``.
    size : int, optional
        Font height in pixels; default ``max(10, H // 16)``.

    Returns
    -------
    ndarray of uint8, shape (T, H, W, 3)
        A copy: white text outlined in black (readable on any background), in Pillow's built-in
        font, so the same frames and texts always give the same pixels.

    Raises
    ------
    ValueError
        If ``frames`` is not (T, H, W, 3) uint8 or ``texts`` has not T entries.
    """
    from PIL import Image, ImageDraw, ImageFont

    frames = _check_frames(frames)
    if isinstance(texts, str) or len(texts) != frames.shape[0]:
        raise ValueError(f"texts must hold one string per frame ({frames.shape[0]}), got "
                         f"{'a string' if isinstance(texts, str) else len(texts)}")
    size = max(10, frames.shape[1] // 16) if size is None else int(size)
    font = ImageFont.load_default(size=size)
    out = np.empty_like(frames)
    margin = max(2, size // 3)
    for i, (frame, text) in enumerate(zip(frames, texts)):
        image = Image.fromarray(frame, "RGB")
        ImageDraw.Draw(image).text((margin, margin), str(text), font=font, fill=(255, 255, 255),
                                   stroke_width=max(1, size // 10), stroke_fill=(0, 0, 0), spacing=size // 4)
        out[i] = np.asarray(image)
    return out


def _check_frames(frames: ArrayLike) -> np.ndarray:
    frames = np.asarray(frames)
    if frames.dtype != np.uint8 or frames.ndim != 4 or frames.shape[-1] != 3 or frames.shape[0] < 1:
        raise ValueError(f"frames must be uint8 of shape (T >= 1, H, W, 3), got {frames.dtype} {frames.shape}")
    return frames


def _delays_cs(n_frames: int, fps: float) -> list[int]:
    """Per-frame GIF delays (1/100 s) whose running sum is frame i's time rounded: real time on average."""
    ends = [round((i + 1) * 100.0 / fps) for i in range(n_frames)]
    return [b - a for a, b in zip([0] + ends[:-1], ends)]


def gif_bytes(frames: ArrayLike, fps: float) -> bytes:
    """The GIF of ``frames`` (T, H, W, 3) uint8 at ``fps`` frames per second, looping.

    Notes
    -----
    Deterministic: one 256-colour palette for the whole clip, by median cut (no dithering) over
    at most 16 evenly spaced frames, every frame mapped to it; Pillow writes no timestamp or
    other metadata into a GIF. GIF delays are whole hundredths of a second, so frame i's delay
    is round((i+1) 100 / fps) - round(i 100 / fps): 2/100 s each at 50 fps, 3, 3, 4, ... at
    30 fps. Pillow stores a frame identical to the previous one by lengthening the previous
    delay, so the file may hold fewer frames than ``frames`` (the clip's timing is unchanged).

    Raises
    ------
    ValueError
        If ``frames`` is not (T, H, W, 3) uint8 or ``fps`` is not in (0, 50] (viewers play
        delays below 2/100 s at 1/10 s).
    """
    from PIL import Image

    frames = _check_frames(frames)
    if isinstance(fps, bool) or not isinstance(fps, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(fps) and 0 < fps <= GIF_MAX_FPS):
        raise ValueError(f"fps must be a number in (0, {GIF_MAX_FPS:g}] (a GIF delay is at least 2/100 s), got "
                         f"{fps!r}; render fewer frames per second (render_episode's fps)")
    delays = _delays_cs(frames.shape[0], float(fps))  # each >= 2 for fps <= 50
    sample = frames[np.unique(np.linspace(0, frames.shape[0] - 1, min(16, frames.shape[0])).round().astype(int))]
    mosaic = Image.fromarray(np.ascontiguousarray(sample.reshape(-1, frames.shape[2], 3)), "RGB")
    palette = mosaic.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    images = [Image.fromarray(f, "RGB").quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    buffer = io.BytesIO()
    images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:], loop=0, optimize=False,
                   duration=[10 * d for d in delays])
    return buffer.getvalue()


def mp4_bytes(frames: ArrayLike, fps: float, crf: int = 23) -> bytes:
    """The H.264 MP4 of ``frames`` (T, H, W, 3) uint8 at ``fps`` frames per second (extra ``video``).

    Encoded by the ffmpeg binary that ``imageio-ffmpeg`` ships (libx264, yuv420p, ``crf``, one
    encoder thread, bit-exact flags, no metadata), so the same frames and the same ffmpeg give the same
    bytes. H and W must be even (4:2:0 chroma).

    Raises
    ------
    ValueError
        If ``frames`` is not (T, H, W, 3) uint8 with even H and W, or ``fps`` or ``crf`` is out of range.
    ImportError
        If ``imageio-ffmpeg`` (extra ``video``) is not installed.
    """
    import tempfile

    import imageio_ffmpeg

    frames = _check_frames(frames)
    height, width = frames.shape[1:3]
    if height % 2 or width % 2:
        raise ValueError(f"frames must have an even height and width for H.264's 4:2:0 chroma, got {height} x {width}")
    if isinstance(fps, bool) or not isinstance(fps, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a finite number > 0, got {fps!r}")
    if isinstance(crf, bool) or not isinstance(crf, (int, np.integer)) or not 0 <= crf <= 51:
        raise ValueError(f"crf must be an int in [0, 51] (x264's quality scale, lower is better), got {crf!r}")
    with tempfile.TemporaryDirectory() as tmp:  # an MP4's index is written at the end: ffmpeg needs a file
        path = os.path.join(tmp, "clip.mp4")
        writer = imageio_ffmpeg.write_frames(
            path, (width, height), fps=float(fps), codec="libx264", pix_fmt_out="yuv420p", macro_block_size=2,
            quality=None, ffmpeg_log_level="error",
            output_params=["-crf", str(int(crf)), "-preset", "medium", "-threads", "1", "-x264-params",
                           "threads=1:lookahead-threads=1", "-map_metadata", "-1", "-fflags", "+bitexact",
                           "-flags:v", "+bitexact"])
        writer.send(None)  # start ffmpeg
        for frame in frames:
            writer.send(np.ascontiguousarray(frame))
        writer.close()
        with open(path, "rb") as f:
            return f.read()


def write_gif(path: str | os.PathLike[str], frames: ArrayLike, fps: float) -> Path:
    """Write :func:`gif_bytes` of ``frames`` to ``path`` (suffix ``.gif``) atomically; returns the path.

    For an MP4 beside it, :func:`mp4_bytes` (extra ``video``). The bytes go to a
    temporary file beside ``path`` that then replaces it, so a reader never sees a partial clip.
    The directory must exist.

    Raises
    ------
    ValueError
        If ``path`` does not end in ``.gif``, or as :func:`gif_bytes`.
    """
    path = Path(path)
    if path.suffix.lower() != ".gif":
        raise ValueError(f"path must end in .gif (for an MP4, write mp4_bytes' bytes), got {str(path)!r}")
    return atomic_write(path, gif_bytes(frames, fps))
