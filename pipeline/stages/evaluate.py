"""Stage `evaluate`: ball interception before and after learning, in noise-seeded trials.

Each run's initial (imitated) and final policy of the learner ``variant`` drives
``robot.evaluate.trials`` episodes with sensor noise and no exploration. Writes
``evaluate.json``: per run and trial the returns, capture flags and capture times (s) under the
plant's own capture rule (the one learning used; with the dribbler also ``kept``, the keep test
after capture), the same under every rule of ``robot.evaluate.rules`` (``rules``: same noise
draws, other capture parameters), and one example trajectory (estimated distance, commanded
speed) of run 0 for Figure 4. With ``policy_file=<path>`` (a hand run) it evaluates that
policy file instead (key ``policy``).
"""

from __future__ import annotations

import logging

import numpy as np

from pipeline.core import app

OUTPUTS = ("evaluate.json",)
log = logging.getLogger(__name__)


@app.stage("evaluate", OUTPUTS)
def main(run: app.Run) -> None:
    """Evaluate the trained policies (exp=robot)."""
    exp = run.experiment
    result = {"trials": exp.cfg.evaluate.trials}
    if run.config.policy_file is not None:  # one policy file instead of the learner's runs
        from zpolicy.policy_file import read

        policies = {"policy": exp.check_policy(read(run.config.policy_file), run.config.policy_file)[None]}
        result["policy_file"] = run.config.policy_file
    else:
        variant, _ = exp.learner(run.config.variant)
        theta = run.require_inputs(f"train/{variant}/history.npz").npz(f"train/{variant}/history.npz")["theta"]
        policies = {"initial": theta[:, 0], "final": theta[:, -1]}
    for label, thetas in policies.items():
        res = exp.evaluate(thetas)
        res["rules"] = {}
        for rule in exp.cfg.evaluate.rules:
            judged = exp.evaluate(thetas, rule)
            del judged["example"]
            res["rules"][rule] = judged
        result[label] = res
        log.info("%s: capture rate %.3f, mean capture time %.2f s, mean return %.1f", label, res["captured"].mean(),
                 np.nanmean(res["capture_time_s"]), res["returns"].mean())
    run.out.write_json("evaluate.json", result)


if __name__ == "__main__":
    main()
