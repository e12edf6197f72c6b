"""Stage `render`: an experiment's figures, the CSVs behind them and its metrics.

Reads the experiment's stage outputs from ``in_dir``; writes into ``out_dir`` the files
its experiment class lists in ``figures`` (cart-pole: Figure 3, ``plots/fig3.csv``,
``metrics/cartpole.json``; robot: Figures 4 and 5 and ``metrics/robot.json``).
"""

from __future__ import annotations

import logging

from pipeline.core import app

log = logging.getLogger(__name__)


def outputs(experiment) -> tuple:
    return tuple(experiment.figures)


@app.stage("render", outputs)
def main(run: app.Run) -> None:
    """Render the selected experiment's figures and metrics."""
    run.experiment.render(run.require_inputs("the experiment's stage outputs"), run.out)
    log.info("%s -> %s", ", ".join(run.experiment.figures), run.out.root)


if __name__ == "__main__":
    main()
