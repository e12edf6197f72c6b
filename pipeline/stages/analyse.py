"""Stage `analyse`: the learned cart-pole z-policies analysed as control structures.

Reads from ``in_dir`` the imitation (``initial.json``), the LQR anchor (``anchor.json``) and
every learner's ``train/<learner>/history.npz``. Writes ``analysis.json`` (spectral radii,
linear-stability prediction counts, long runs, margins, sensitivity, region of attraction)
and ``analysis.npz`` (the spectral radius of every update of every run, the linearised
plant, the region-of-attraction grids). See :mod:`pipeline.reporting.analysis`.
"""

from __future__ import annotations

import logging

from pipeline.core import app

OUTPUTS = ("analysis.json", "analysis.npz")
log = logging.getLogger(__name__)


@app.stage("analyse", OUTPUTS)
def main(run: app.Run) -> None:
    """Control analysis of the trained learners (exp=cartpole)."""
    summary, arrays = run.experiment.analyse(run.require_inputs("initial.json, anchor.json, train/<learner>/"))
    run.out.write_json("analysis.json", summary)
    run.out.write_npz("analysis.npz", arrays)
    rho = summary["closed_loop_spectral_radius"]
    log.info("closed-loop spectral radius: imitation %.4f, LQR %.4f", rho["imitation"], rho["lqr"])
    log.info("region of attraction: %s", summary["region_of_attraction"]["fraction"])


if __name__ == "__main__":
    main()
