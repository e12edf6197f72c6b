"""Stage `generalise`: every learner's final policy of every run from a grid of start states.

Reads ``train/<learner>/history.npz`` from ``in_dir``, or tests the one policy file given as
``policy_file=<path>`` (a hand run; variant ``policy`` in ``generalise.json``). Success rule: the episode ends
without failure and its final state lies in the target region of eq. 67. Writes
``generalise.json``: per learner, the successes of every run, every start's result,
and the totals.
"""

from __future__ import annotations

import logging

from pipeline import app

OUTPUTS = ("generalise.json",)
log = logging.getLogger(__name__)


@app.stage("generalise", OUTPUTS)
def main(run: app.Run) -> None:
    """Generalisation test of the trained learners (exp=cartpole)."""
    exp = run.experiment
    result = {"rule": "no failure within the horizon and |x| <= target_x, |angle| <= target_angle at its end",
              "horizon": exp.cfg.generalise.horizon, "variants": {}}
    if run.config.policy_file is not None:  # one policy file instead of the learners
        from zpolicy.policy_file import read

        thetas = {"policy": exp.check_policy(read(run.config.policy_file), run.config.policy_file)[None]}
        result["policy"] = run.config.policy_file
    else:
        inputs = run.require_inputs("train/<learner>/history.npz")
        thetas = {v: inputs.npz(f"train/{v}/history.npz")["theta"][:, -1] for v in sorted(exp.cfg.learners)}
    for v, theta in thetas.items():
        res = exp.generalise(theta)
        result["starts"] = res.pop("starts")
        result["variants"][v] = res
        log.info("%s: %d of %d starts succeed (per run: %s)", v, res["successes"], res["attempts"],
                 res["successes_per_run"].tolist())
    run.out.write_json("generalise.json", result)


if __name__ == "__main__":
    main()
