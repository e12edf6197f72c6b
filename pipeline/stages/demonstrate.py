"""Stage `demonstrate`: one demonstration trajectory, split into (e_i, u_i) per sample controller.

Writes ``demo.npz`` (schema in docs/reproducing.md, "Data files": ``e`` (H, k) controller inputs,
``u_parts`` (H, k) each sample controller's own output, ``u`` (H,) applied control,
``reward``, ``alive``, ``t`` and the experiment's own traces) and ``demo.json`` (its summary).
"""

from __future__ import annotations

import logging

import numpy as np

from pipeline.core import app

OUTPUTS = ("demo.npz", "demo.json")
log = logging.getLogger(__name__)


@app.stage("demonstrate", OUTPUTS)
def main(run: app.Run) -> None:
    """Record one demonstration of the selected experiment (exp=cartpole|robot)."""
    arrays, summary = run.experiment.demonstrate()
    if summary["failed"]:
        raise ValueError(f"the {run.config.exp} demonstration failed (return {summary['return']}); "
                         f"change {run.config.exp}.demo")
    if not (np.all(np.isfinite(arrays["e"])) and np.all(np.isfinite(arrays["u_parts"]))):
        raise ValueError("the demonstration contains NaN or inf")
    run.out.write_npz("demo.npz", arrays)
    run.out.write_json("demo.json", summary)
    log.info("demonstration (%s): return %.1f, %d steps -> %s", run.config.exp, summary["return"], summary["steps"],
             run.out.root)


if __name__ == "__main__":
    main()
