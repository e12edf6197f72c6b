"""Stage `references`: what the learned cart-pole reward is measured against (``metrics/references.json``).

The full-state LQR anchor, the best static full-state gain u = -K s found by differential
evolution on the true return from the training start (:func:`zpolicy.references.best_static_gain`),
and the best, median and worst run of the learner; each with its return from the training start,
its successes from the generalisation starts and its median return and failure fraction under
random relative errors of its gains (:mod:`zpolicy.references`).
"""

from __future__ import annotations

import logging

from pipeline import app

OUTPUTS = ("metrics/references.json",)
log = logging.getLogger(__name__)


@app.stage("references", OUTPUTS)
def main(run: app.Run) -> None:
    """References for the cart-pole learner ``variant`` (exp=cartpole)."""
    exp = run.experiment
    variant, _ = exp.learner(run.config.variant)
    inputs = run.require_inputs("the learner's history and the generalisation test")
    result = exp.references(inputs.npz(f"train/{variant}/history.npz"), inputs.json("generalise.json"), variant)
    run.out.write_metrics("references", result)
    log.info("from the training start: LQR %.0f, best static gain %.0f (%s), learned best %.0f, median %.0f, worst "
             "%.0f", result["lqr"]["return"], result["static_gain"]["return"],
             ", ".join(f"{k:.1f}" for k in result["static_gain"]["gains"]), result["learned"]["best"]["return"],
             result["learned"]["median"]["return"], result["learned"]["worst"]["return"])


if __name__ == "__main__":
    main()
