"""Stage `generalise`: every learner's final policy of every run from a grid of start states.

For the experiments that configure it: the cart-pole (``cartpole.generalise``, a grid of positions
and angles) and every configured experiment with a ``generalise`` section (a slice over two start
coordinates; params.yaml's ``generalised`` lists them for dvc.yaml). Reads every trained learner's
history (``train/<learner>/history.npz``; a configured experiment's ``train/history.npz``) from
``in_dir`` (for a configured experiment also the imitation, ``initial.json``, as variant ``imitation``),
or tests the one policy file given as ``policy_file=<path>`` (a hand run; variant ``policy`` in
``generalise.json``). Success rule (``rule`` in the file): the episode ends without
failure and its final state lies in the target region (eq. 67 for the cart-pole; a configured
plant's ``target`` rules). Writes ``generalise.json``: per learner, the successes of every run,
every start's result, and the totals.
"""

from __future__ import annotations

import logging

from pipeline.core import app

OUTPUTS = ("generalise.json",)
log = logging.getLogger(__name__)


@app.stage("generalise", OUTPUTS)
def main(run: app.Run) -> None:
    """Generalisation test of the trained learners (exp=cartpole, or a configured experiment with generalise)."""
    exp = run.experiment
    if getattr(exp.cfg, "generalise", None) is None:  # one line, exit 2 (pipeline.core.app)
        raise AttributeError("generalise", name="generalise", obj=exp.cfg)
    result = {"rule": exp.generalise_rule, "horizon": exp.cfg.generalise.horizon, "variants": {}}
    if run.config.policy_file is not None:  # one policy file instead of the learners
        from zpolicy.policy_file import read

        thetas = {"policy": exp.check_policy(read(run.config.policy_file), run.config.policy_file)[None]}
        result["policy"] = run.config.policy_file
    else:
        inputs = run.require_inputs("train/<learner>/history.npz")
        thetas = {"imitation": exp.check_initial(inputs.json("initial.json"))[None]} if exp.generalise_imitation else {}
        thetas.update({v: inputs.npz(exp.history_file(v))["theta"][:, -1] for v in exp.trained_learners})
    for v, theta in thetas.items():
        res = exp.generalise(theta)
        result["starts"] = res.pop("starts")
        result["variants"][v] = res
        log.info("%s: %d of %d starts succeed (per run: %s)", v, res["successes"], res["attempts"],
                 res["successes_per_run"].tolist())
    run.out.write_json("generalise.json", result)


if __name__ == "__main__":
    main()
