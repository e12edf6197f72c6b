"""Stage `render_analysis`: the control analysis's figures and ``metrics/analysis.json``.

Reads ``analysis.{json,npz}``, ``initial.json`` and ``train/<learner>/history.npz`` from
``in_dir``; writes into ``out_dir`` the files the experiment lists in ``analysis_figures``:
the closed-loop spectral radius over the updates, pole-zero maps and Bode plots of R1 and R2,
the region-of-attraction maps and the metrics.
"""

from __future__ import annotations

import logging

from pipeline.core import app

log = logging.getLogger(__name__)


def outputs(experiment) -> tuple:
    return tuple(getattr(experiment, "analysis_figures", ()))


@app.stage("render_analysis", outputs)
def main(run: app.Run) -> None:
    """Render the control analysis of the selected experiment (exp=cartpole)."""
    run.experiment.render_analysis(run.require_inputs("analysis.json, analysis.npz"), run.out)
    log.info("%s -> %s", ", ".join(run.experiment.analysis_figures), run.out.root)


if __name__ == "__main__":
    main()
