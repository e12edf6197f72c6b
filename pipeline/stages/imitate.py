"""Stage `imitate`: teacher-forced regression (eq. 55-58) of each part of the demonstration.

Reads ``demo.npz`` from ``in_dir`` (a hand run without ``in_dir`` records the
demonstration in-process). Writes ``initial.json``: ``theta`` (the learners' initial
vector), per z-policy its theta, b, a, poles, zeros, rank, RMS errors and stability,
and ``imitated_return``: the imitation's closed loop from the training start.
"""

from __future__ import annotations

import logging

from pipeline.core import app

OUTPUTS = ("initial.json",)
log = logging.getLogger(__name__)


@app.stage("imitate", OUTPUTS)
def main(run: app.Run) -> None:
    """Imitate the demonstration of the selected experiment."""
    exp = run.experiment
    demo = run.inputs.npz("demo.npz") if run.inputs is not None else exp.demonstrate()[0]
    result = exp.initial(demo)
    run.out.write_json("initial.json", result)
    for i, p in enumerate(result["policies"]):
        log.info("R%d: degree %d, rank %d/%d, rms free-run %.3g, spectral radius %.4f", i + 1, p["degree"], p["rank"],
                 p["n_params"], p["rms_free_run"], p["spectral_radius"])
    log.info("imitated closed loop from the training start: return %.1f -> %s", result["imitated_return"],
             run.out.root)


if __name__ == "__main__":
    main()
