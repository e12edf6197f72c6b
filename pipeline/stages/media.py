"""Stage `media`: short clips of the learned controllers for the README, the docs and the report (``media/``).

Each experiment names its clips (``Experiment.clips``: clip stem -> panels side by side): the
cart-pole's imitation beside the best regularised run's final policy (``cartpole_reg.gif``) and
the unregularised run that ends worst (``cartpole_unreg.gif``); the robot's imitation beside the
seed whose training ended best (``robot.gif``); a configured experiment's imitation beside its
deployed run (``<experiment>.gif``, the run with the best final evaluation, as stage ``score``
deploys). Every panel is one noise-free episode from the training start
(:func:`zpolicy.render.render_episode`), ``Experiment.clip_seconds`` long, ``FPS`` frames per
simulated second, ``PANEL`` pixels, captioned with the policy, its return and the time
(:func:`zpolicy.render.caption`). Each clip is written twice: ``<clip>.gif`` (plays everywhere, also in
GitHub's Markdown) and ``<clip>.mp4`` beside it (H.264, a tenth of the size or less;
:func:`zpolicy.render.mp4_bytes`, extra ``video``). Rendering, captions and both encodings are
deterministic, so the same policies give the same bytes.
"""

from __future__ import annotations

import logging

import numpy as np

from pipeline.core import app
from zpolicy.render import caption, gif_bytes, mp4_bytes, render_episode

FPS = 10              # frames per simulated second (one per control step where 10 does not divide the control rate)
PANEL = (320, 240)    # width, height of each panel, pixels


def outputs(experiment) -> tuple:
    return experiment.media_outputs()


log = logging.getLogger(__name__)


def side_by_side(*clips) -> np.ndarray:
    """Frames (T, H, W, 3) of each clip next to each other; a clip that ended early holds its last frame."""
    n = max(c.shape[0] for c in clips)
    padded = [np.concatenate([c, np.repeat(c[-1:], n - c.shape[0], axis=0)]) for c in clips]
    return np.concatenate(padded, axis=2)


def frame_rate(exp) -> float:
    """``FPS``, or one frame per control step when ``FPS`` does not divide the control rate."""
    rate = round(1 / exp.plant.control_period)
    return FPS if rate % FPS == 0 else rate


def panel(exp, label: str, theta) -> tuple[np.ndarray, dict]:
    """One captioned panel: ``theta``'s noise-free episode from the training start, and its outcome."""
    import mujoco

    fps = frame_rate(exp)
    steps = int(round(exp.clip_seconds / exp.plant.control_period))
    camera = exp.clip_camera  # a name, a placed free camera, or None: MuJoCo's free camera
    if isinstance(camera, str) and mujoco.mj_name2id(exp.plant.model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
        camera = None
    frames, episode = render_episode(exp.plant, exp.controller, theta, exp.start, steps, width=PANEL[0],
                                     height=PANEL[1], fps=fps, camera=-1 if camera is None else camera)
    outcome = exp.episode_outcome(episode)
    texts = [f"{label}\nreturn {outcome['return']:.0f}, t = {i / fps:.1f} s" for i in range(frames.shape[0])]
    return caption(frames, texts), outcome


def pick(exp, spec: str, imitation, inputs) -> tuple[str, np.ndarray]:
    """``(caption label, theta)`` of one panel spec: "imitation", "best:<learner>" or "worst:<learner>"."""
    if spec == "imitation":
        return "imitation", imitation
    kind, _, learner = spec.partition(":")  # checked against the learners by Experiment.parse
    h = inputs.npz(exp.history_file(learner))
    score = h[exp.clip_rank][:, -1]
    run = int(np.argmax(score) if kind == "best" else np.argmin(score))
    return f"{learner}: {kind} of {score.size} runs (run {run})", h["theta"][run, -1]


@app.stage("media", outputs)
def main(run: app.Run) -> None:
    """Render the experiment's clips into ``out_dir/media/``."""
    exp = run.experiment
    inputs = run.require_inputs("initial.json and the learners' histories")
    imitation = exp.check_initial(inputs.json("initial.json"))
    fps = frame_rate(exp)
    for stem, specs in exp.clips.items():
        panels, outcomes = zip(*(panel(exp, *pick(exp, spec, imitation, inputs)) for spec in specs))
        frames = side_by_side(*panels)
        name = f"media/{stem}.gif"
        run.out.write_bytes(name, gif_bytes(frames, fps))
        run.out.write_bytes(f"media/{stem}.mp4", mp4_bytes(frames, fps))
        log.info("%s (and .mp4): %d frames, outcomes %s", name, frames.shape[0],
                 "; ".join(f"{o['outcome']} (return {o['return']:.0f})" for o in outcomes))


if __name__ == "__main__":
    main()
