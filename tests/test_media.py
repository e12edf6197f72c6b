"""Stage media's clips (captions, every experiment's panels, a configured experiment's clip) and stage render's
figure of a configured experiment.

Oracles: a caption changes only the pixels of the frame's top-left corner and writes white text
there; the same frames and texts give the same pixels; the stage on a configured experiment
writes ``media/<name>.gif`` of two 320 x 240 panels, one frame per control step at Gymnasium's
25 Hz, whose panels show the same episode (imitation and the "learned" run are the same theta).
"""

from __future__ import annotations

import io
import subprocess

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from PIL import Image

from pipeline import experiments
from pipeline.stages import media
from pipeline.core.app import CONF, ROOT, load
from pipeline.core.config import ConfigError
from pipeline.core.io import json_bytes, npz_bytes
from zpolicy.render import caption

from conftest import PY, command_env


def test_a_caption_writes_white_text_into_the_top_left_corner_only():
    rng = np.random.default_rng(0)
    frames = (rng.random((3, 240, 320, 3)) * 100).astype(np.uint8)  # dark noise: no white anywhere
    texts = ["imitation\nreturn -60, t = 0.0 s", "imitation\nreturn -60, t = 0.1 s", "x"]
    out = caption(frames, texts)
    assert out.shape == frames.shape and out.dtype == np.uint8
    changed = np.any(out != frames, axis=-1)
    rows, cols = np.nonzero(changed[0])
    assert rows.max() < 60 and cols.max() < 240  # two lines of text, top left
    assert (out[0] == 255).all(axis=-1).sum() > 50  # white glyphs
    assert np.any(out[0] != out[1])  # the time differs
    assert np.array_equal(caption(frames, texts), out)  # deterministic
    assert np.array_equal(frames, (np.random.default_rng(0).random((3, 240, 320, 3)) * 100).astype(np.uint8))
    with pytest.raises(ValueError, match="one string per frame"):
        caption(frames, texts[:2])
    with pytest.raises(ValueError, match="one string per frame"):
        caption(frames, "abc")


def test_every_experiment_names_its_clips_as_media_outputs():
    assert experiments.experiment_class("cartpole").media_outputs() == (
        "media/cartpole_reg.gif", "media/cartpole_reg.mp4", "media/cartpole_unreg.gif", "media/cartpole_unreg.mp4")
    assert experiments.experiment_class("robot").media_outputs() == ("media/robot.gif", "media/robot.mp4")
    assert experiments.experiment_class("inverted_pendulum").media_outputs() == ("media/inverted_pendulum.gif",
                                                                                "media/inverted_pendulum.mp4")


def _decode_mp4(data: bytes, tmp_path) -> np.ndarray:
    """Every frame of an MP4, decoded by the same ffmpeg binary (imageio-ffmpeg)."""
    import imageio_ffmpeg

    path = tmp_path / "clip.mp4"
    path.write_bytes(data)
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    return np.stack([np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in reader])


def test_an_mp4_holds_every_frame_close_to_its_pixels_and_the_same_frames_give_the_same_bytes(tmp_path):
    from zpolicy.render import mp4_bytes

    frames = np.full((12, 120, 160, 3), 40, np.uint8)
    for i in range(12):
        frames[i, 40:80, 10 * i:10 * i + 30] = (250, 200, 20)  # a yellow box moving right
    data = mp4_bytes(frames, 10)
    assert data == mp4_bytes(frames, 10) and data[4:8] == b"ftyp"
    decoded = _decode_mp4(data, tmp_path)
    assert decoded.shape == frames.shape
    assert np.abs(decoded.astype(int) - frames).mean() < 3  # lossy, but the box is where it was
    assert decoded[-1, 60, 125, 0] > 200 and decoded[0, 60, 125, 0] < 80
    with pytest.raises(ValueError, match="even height and width"):
        mp4_bytes(frames[:, :119], 10)
    with pytest.raises(ValueError, match="fps must be a finite number > 0"):
        mp4_bytes(frames, 0)
    with pytest.raises(ValueError, match="crf must be an int"):
        mp4_bytes(frames, 10, crf=60)


@pytest.mark.slow
def test_a_clip_panel_must_name_a_learner_of_the_section():
    cls = experiments.experiment_class("cartpole")
    bad = type("Bad", (cls,), {"clips": {"clip": ("imitation", "best:nope")}})
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="config")
    with pytest.raises(ConfigError, match=r"cartpole: clip clip's panel 'best:nope' must be .*\(reg, unreg\)"):
        bad.parse(cfg.cartpole, "cartpole")


@pytest.fixture(scope="module")
def pendulum_inputs(tmp_path_factory):
    """initial.json of InvertedPendulum-v5's imitation and a two-run history whose runs hold that theta."""
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["exp=inverted_pendulum"])
    run, sections = load(cfg)
    exp = experiments.get("inverted_pendulum")(sections["inverted_pendulum"], run.seed)
    initial = exp.initial(exp.demonstrate()[0])
    folder = tmp_path_factory.mktemp("pendulum")
    (folder / "initial.json").write_bytes(json_bytes(initial))
    theta = np.asarray(initial["theta"], float)
    (folder / "train").mkdir()
    (folder / "train" / "history.npz").write_bytes(npz_bytes({
        "theta": np.stack([theta, theta])[:, None, :], "eval_reward": np.array([[1.0], [2.0]]),
        "trial_reward": np.array([[0.5], [1.5]])}))
    return folder


@pytest.mark.slow
def test_media_clips_a_configured_experiment(pendulum_inputs, tmp_path):
    out = tmp_path / "out"
    env = command_env()
    res = subprocess.run([PY, "-m", "pipeline.stages.media", "exp=inverted_pendulum", f"in_dir={pendulum_inputs}",
                          f"out_dir={out}", "inverted_pendulum.media.seconds=0.4", f"hydra.run.dir={tmp_path / 'run'}"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in (out / "media").iterdir()) == ["inverted_pendulum.gif", "inverted_pendulum.mp4"]
    video = _decode_mp4((out / "media" / "inverted_pendulum.mp4").read_bytes(), tmp_path)
    assert video.shape == (11, media.PANEL[1], 2 * media.PANEL[0], 3)  # the start and 0.4 s at 25 Hz: every frame
    data = (out / "media" / "inverted_pendulum.gif").read_bytes()
    assert len(data) < 1_000_000
    gif = Image.open(io.BytesIO(data))
    assert gif.size == (2 * media.PANEL[0], media.PANEL[1])
    frames = []
    for i in range(gif.n_frames):
        gif.seek(i)
        frames.append(np.asarray(gif.convert("RGB")))
    assert 2 <= len(frames) <= 11  # 0.4 s at 25 Hz (Pillow merges identical frames); the pendulum stays up
    left, right = frames[-1][:, :media.PANEL[0]], frames[-1][:, media.PANEL[0]:]
    body = slice(70, None)  # below the captions
    assert np.array_equal(left[body], right[body])  # the same theta: the same episode
    assert not np.array_equal(left[:70], right[:70])  # captions differ: imitation / enac's best run (1)
    assert "media/inverted_pendulum.gif" in res.stdout + res.stderr


@pytest.mark.slow
def test_render_draws_a_configured_experiments_learning_curve(pendulum_inputs, tmp_path):
    out = tmp_path / "out"
    env = command_env()
    res = subprocess.run([PY, "-m", "pipeline.stages.render", "exp=inverted_pendulum", f"in_dir={pendulum_inputs}",
                          f"out_dir={out}", f"hydra.run.dir={tmp_path / 'run'}"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert res.returncode == 0, res.stderr
    assert ([str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()]
            == ["figures/inverted_pendulum_learning.png"])
    image = Image.open(out / "figures/inverted_pendulum_learning.png")
    assert image.size[0] > 600 and np.asarray(image.convert("L")).std() > 10  # a drawn figure, not a blank canvas
