"""Stage `media`: short clips of the learned controllers for the README and the report (``media/``).

Cart-pole (``exp=cartpole``, ``in_dir=data/cartpole``): from the training start, the imitation (left)
beside the best regularised run's final policy (right), ``cartpole_reg.gif``; and the unregularised
run that ends worst, ``cartpole_unreg.gif``. Robot (``exp=robot``): the imitation (left) beside the
final policy of the seed whose training ended best (right), ``robot.gif``. Every clip is one
noise-free episode per panel (:func:`zpolicy.render.render_episode`), ``HORIZON_S`` seconds (per
experiment) at
``FPS`` frames per second, ``PANEL`` pixels per panel: small enough (well under 1 MB) to commit.
Rendering and GIF encoding are deterministic, so the same policies give the same bytes.
"""

from __future__ import annotations

import logging

import numpy as np

from pipeline import app
from zpolicy.render import gif_bytes, render_episode

HORIZON_S = {"cartpole": 4.0, "robot": 7.0}  # simulated seconds per clip (the imitated robot captures after 6.2 s)
FPS = 10              # frames per simulated second (the cart-pole runs at 50 Hz, the robot at 30 Hz)
PANEL = (160, 120)    # width, height of each panel, pixels


def outputs(experiment) -> tuple:
    return {"cartpole": ("media/cartpole_reg.gif", "media/cartpole_unreg.gif"),
            "robot": ("media/robot.gif",)}.get(experiment.name, ())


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


def clip(exp, *thetas) -> tuple[np.ndarray, list]:
    """Rendered panels of each theta from the training start, side by side, and each episode's outcome."""
    steps = int(round(HORIZON_S[exp.name] / exp.plant.control_period))
    panels, outcomes = [], []
    for theta in thetas:
        frames, episode = render_episode(exp.plant, exp.controller, theta, exp.start, steps, width=PANEL[0],
                                         height=PANEL[1], fps=frame_rate(exp))
        panels.append(frames)
        outcomes.append(exp.episode_outcome(episode))
    return side_by_side(*panels), outcomes


@app.stage("media", outputs)
def main(run: app.Run) -> None:
    """Render the experiment's clips into ``out_dir/media/``."""
    exp = run.experiment
    inputs = run.require_inputs("initial.json and the learners' histories")
    imitation = exp.check_initial(inputs.json("initial.json"))
    clips = {}
    if exp.name == "cartpole":
        reg, unreg = (inputs.npz(f"train/{v}/history.npz") for v in ("reg", "unreg"))
        best = int(np.argmax(reg["eval_reward"][:, -1]))
        worst = int(np.argmin(unreg["eval_reward"][:, -1]))
        clips["media/cartpole_reg.gif"] = clip(exp, imitation, reg["theta"][best, -1])
        clips["media/cartpole_unreg.gif"] = clip(exp, unreg["theta"][worst, -1])
    elif exp.name == "robot":
        variant, _ = exp.learner(run.config.variant)
        h = inputs.npz(f"train/{variant}/history.npz")
        best = int(np.argmax(h["trial_reward"][:, -1]))
        clips["media/robot.gif"] = clip(exp, imitation, h["theta"][best, -1])
    for name, (frames, outcomes) in clips.items():
        run.out.write_bytes(name, gif_bytes(frames, frame_rate(exp)))
        log.info("%s: %d frames, outcomes %s", name, frames.shape[0],
                 "; ".join(f"{o['outcome']} (return {o['return']:.0f})" for o in outcomes))


if __name__ == "__main__":
    main()
