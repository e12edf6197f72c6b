"""Stage `anchor`: a full-state discrete LQR on the linearised cart-pole, the upper reference.

It sees velocities the learned positions-only policy does not, so it bounds what the
learner can be expected to approach. Writes ``anchor.json``.
"""

from __future__ import annotations

import logging

from pipeline.core import app

OUTPUTS = ("anchor.json",)
log = logging.getLogger(__name__)


@app.stage("anchor", OUTPUTS)
def main(run: app.Run) -> None:
    """Reward of the full-state LQR from the training start (exp=cartpole)."""
    result = run.experiment.anchor()
    run.out.write_json("anchor.json", result)
    log.info("full-state LQR from %s: return %.1f", list(run.experiment.cfg.train.start), result["return"])


if __name__ == "__main__":
    main()
