"""Stage `analyse_model`: the control analysis of a configured experiment's controllers.

For the demonstrator (``demo.json``), the imitation (``initial.json``) and every learning run's final
policy (``train/history.npz``), on MuJoCo's own linearisation of the plant over one control period
(:func:`zpolicy.analysis.linearise_plant`; finite differences of the control-period step for RK4):
the closed-loop spectral radius and its largest poles, and the margins at the plant input
(:func:`zpolicy.analysis.loop_margins`). Then a region-of-attraction slice: the closed loop run
from every start of a grid over two coordinates of the start state (``analyse.roa``, around
``train.start``) for ``analyse.roa.horizon`` steps; a start counts when the episode does not fail.
Writes ``analysis.json``.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from pipeline.core import app

OUTPUTS = ("analysis.json",)
log = logging.getLogger(__name__)


def _finite_or_none(x):
    x = float(x)
    return x if np.isfinite(x) else None


def loop_summary(plant_ss, controller, theta) -> dict:
    """Spectral radius, the four largest closed-loop poles and the margins of one controller."""
    from zpolicy.analysis import closed_loop_matrix, loop_margins

    A = closed_loop_matrix(plant_ss, controller, np.asarray(theta, float)[None])[0]
    poles = np.linalg.eigvals(A)
    order = np.argsort(-np.abs(poles))[:4]
    margins = loop_margins(plant_ss, controller, theta)
    return {"spectral_radius": float(np.abs(poles).max()), "stable": bool(np.abs(poles).max() < 1.0),
            "largest_poles": [[float(p.real), float(p.imag)] for p in poles[order]],
            "margins": {k: _finite_or_none(v) for k, v in margins.items() if np.isscalar(v)}}


@app.stage("analyse_model", OUTPUTS)
def main(run: app.Run) -> None:
    """Analyse the selected configured experiment's demonstrator, imitation and learned policies."""
    from pipeline.core.config import ConfigError
    from zpolicy.analysis import linearise_plant
    from zpolicy.controllers import SumController
    from zpolicy.rollout import evaluate

    exp = run.experiment
    cfg = getattr(exp.cfg, "analyse", None)
    if cfg is None:
        raise ConfigError(f"exp={exp.name}: stage analyse_model runs configured experiments (their analyse section)")
    inputs = run.require_inputs("the demonstration, the imitation and the training")
    plant = exp.plant
    plant_ss = linearise_plant(plant)
    demo = inputs.json("demo.json")
    demonstrator = SumController(tuple(demo["degrees"]), exp.controller.sigma)
    theta_demo = np.asarray(demo["theta"], float)
    theta_imitation = exp.check_initial(inputs.json("initial.json"))
    history = inputs.npz("train/history.npz")
    finals = np.asarray(history["theta"])[:, -1]
    best = int(np.argmax(np.asarray(history["eval_reward"])[:, -1]))
    result: dict[str, Any]
    result = {"linearisation": {"states": plant_ss.nstates, "dt": float(plant_ss.dt),
                                "open_loop_spectral_radius": float(np.abs(np.linalg.eigvals(plant_ss.A)).max())},
              "demonstrator": loop_summary(plant_ss, demonstrator, theta_demo),
              "imitation": loop_summary(plant_ss, exp.controller, theta_imitation),
              "learned": [loop_summary(plant_ss, exp.controller, t) for t in finals], "deployed_run": best}
    roa = cfg.roa
    xs, ys = roa.first.values(), roa.second.values()
    grid = exp.slice_starts(roa)
    result["roa"] = {"coordinates": [roa.first.coordinate, roa.second.coordinate], "first": xs.tolist(),
                     "second": ys.tolist(), "horizon": roa.horizon}
    for what, ctrl, theta in (("demonstrator", demonstrator, theta_demo),
                              ("imitation", exp.controller, theta_imitation),
                              ("learned", exp.controller, finals[best])):
        ep = evaluate(plant, ctrl, np.tile(theta, (grid.shape[0], 1)), grid, roa.horizon)
        ok = ~np.asarray(ep.failed)
        result["roa"][what] = {"fraction": float(ok.mean()),
                               "success": ok.reshape(ys.size, xs.size).astype(int).tolist()}
        log.info("%s %s: spectral radius %.4f, region of attraction %.0f %% of the grid", exp.name, what,
                 result[what]["spectral_radius"] if what != "learned" else result["learned"][best]["spectral_radius"],
                 100 * ok.mean())
    run.out.write_json("analysis.json", result)


if __name__ == "__main__":
    main()
