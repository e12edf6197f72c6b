"""Stage `evaluate`: ball interception before and after learning, in noise-seeded trials.

Each run's initial (imitated) and final policy drives ``robot.evaluate.trials``
episodes with sensor noise and no exploration. Output ``data/robot/evaluate.json``:
returns, capture flags and capture times (s) per run and trial, and one example
trajectory (estimated distance, commanded speed) of run 0 for Figure 4.
"""

from __future__ import annotations

import numpy as np

from pipeline import app
from pipeline.config import experiment
from pipeline.robot import evaluate_policies


@app.stage
def main(cfg) -> None:
    """Evaluate the trained robot policies."""
    exp = experiment(cfg, "robot")
    app.check_fresh(app.output_dir("data", "robot") / "evaluate.json")
    trials = int(exp["evaluate"]["trials"])
    if trials < 1:
        raise ValueError(f"robot.evaluate.trials must be >= 1, got {trials}")
    path = app.input_path("data", "robot", "train", "enac", "history.npz", hint="run `dvc repro train@robot-enac`")
    with np.load(path) as h:
        theta = h["theta"]
    result = {"trials": trials}
    with app.Timer() as timer:
        for label, index in (("initial", 0), ("final", -1)):
            res = evaluate_policies(exp, theta[:, index], trials, int(cfg.seed))
            result[label] = res
            print(f"{label}: capture rate {res['captured'].mean():.3f}, mean capture time "
                  f"{np.nanmean(res['capture_time_s']):.2f} s, mean return {res['returns'].mean():.1f}")
    result["wall_time_s"] = timer.seconds
    app.write_json(app.output_dir("data", "robot") / "evaluate.json", result)


if __name__ == "__main__":
    main()
