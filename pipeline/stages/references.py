"""Stage `references`: what the learned reward is measured against.

The cart-pole (``metrics/references.json``): the full-state LQR anchor, the best static full-state gain
u = -K s found by differential evolution on the true return from the training start
(:func:`zpolicy.references.best_static_gain`), and the best, median and worst run of the learner; each
with its return from the training start, its successes from the generalisation starts and its median
return and failure fraction under random relative errors of its gains (:mod:`zpolicy.references`).

A configured experiment with a ``references`` section (dvc.yaml's ``references_model``, over params.yaml's
``referenced``; ``references.json`` in ``out_dir``): a full-state discrete LQR on MuJoCo's linearisation
(:func:`zpolicy.state_feedback.full_state_lqr`), the demonstrator, the imitation and the deployed learned run,
each with its return from ``train.start`` and its median return and failure fraction under random relative
errors of its gains or z-policy parameters.
"""

from __future__ import annotations

import logging

from pipeline.core import app

log = logging.getLogger(__name__)


def outputs(experiment) -> tuple:
    """What the stage writes for ``experiment`` (a class of :mod:`pipeline.experiments`)."""
    return getattr(experiment, "references_outputs", ("metrics/references.json",))


@app.stage("references", outputs)
def main(run: app.Run) -> None:
    """References for the cart-pole learner ``variant`` (exp=cartpole), or a configured experiment's."""
    exp = run.experiment
    if getattr(exp, "references_outputs", None) is not None:  # a configured experiment
        if getattr(exp.cfg, "references", None) is None:  # one line, exit 2 (pipeline.core.app)
            raise AttributeError("references", name="references", obj=exp.cfg)
        result = exp.references(run.require_inputs("the demonstration, the imitation and the training"))
        run.out.write_json("references.json", result)
        pct = next(k for k in result["lqr"] if k.startswith("perturbed_"))
        log.info("from train.start (%s failing): %s", pct, ", ".join(
            f"{what} {result[what]['return']:.1f} ({result[what][pct]['failure_fraction']:.0%})"
            for what in ("lqr", "demonstrator", "imitation", "learned")))
        return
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
