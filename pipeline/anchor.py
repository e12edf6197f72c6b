"""Stage `anchor`: a full-state discrete LQR on the linearised cart-pole, the upper reference.

It sees velocities the learned positions-only policy does not, so it bounds what the
learner can be expected to approach. Output ``data/cartpole/anchor.json``.
"""

from __future__ import annotations

import numpy as np

from pipeline import app
from pipeline.config import experiment, make_plant
from zpolicy.plants.cartpole import discrete_lqr, run_state_feedback


@app.stage
def main(cfg) -> None:
    """Reward of the full-state LQR from the training start."""
    exp = experiment(cfg, "cartpole")
    with app.Timer() as timer:
        plant = make_plant(exp["plant"])
        K, _ = discrete_lqr(plant.params, exp["anchor"]["q"], exp["anchor"]["r"])
        start = list(exp["train"]["start"]) + [0.0, 0.0]
        horizon = int(exp["learner"]["horizon"])
        ret = float(run_state_feedback(plant, K, [start], horizon)[0])
    app.write_json(app.output_dir("data", "cartpole") / "anchor.json",
                   {"gain": K, "q": exp["anchor"]["q"], "r": exp["anchor"]["r"], "return": ret, "horizon": horizon,
                    "wall_time_s": timer.seconds})
    print(f"full-state LQR from {start}: return {ret:.1f}")


if __name__ == "__main__":
    main()
