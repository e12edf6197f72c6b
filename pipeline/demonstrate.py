"""Stage `demonstrate`: one demonstration trajectory, split into (e_i, u_i) per sample controller.

Output ``data/<experiment>/demo.npz`` (schema in README, "Data files"):
``e`` (H, k) controller inputs, ``u_parts`` (H, k) each sample controller's own
output, ``u`` (H,) applied control, ``reward`` (H,), ``alive`` (H,), ``t`` (H,) s,
``state`` (H+1, n_state) plant state; and ``demo.json`` with its summary.
"""

from __future__ import annotations

import numpy as np

from pipeline import app
from pipeline.config import ConfigError, experiment, make_plant


def cartpole_demo(exp: dict) -> tuple[dict, dict]:
    from zpolicy.demonstrators import pd_sample_controllers
    from zpolicy.learn import evaluate

    plant = make_plant(exp["plant"])
    demo = exp["demo"]
    gains = demo["gains"]
    unknown = set(gains) - {"x", "x_dot", "angle", "angle_dot"}
    if unknown:
        raise ConfigError(f"unknown cartpole.demo.gains key(s) {sorted(unknown)}")
    ctrl, theta = pd_sample_controllers(plant.control_period, gains["x"], gains["x_dot"], gains["angle"],
                                        gains["angle_dot"])
    start = np.asarray(demo["start"], float)[None]
    ep = evaluate(plant, ctrl, theta[None], start, int(demo["horizon"]), record_state=True)
    alive = ep.alive[0]
    arrays = {
        "t": np.arange(alive.size) * plant.control_period,
        "e": ep.e[0],
        "u_parts": ep.applied[0],
        "u": ep.u[0],
        "reward": ep.rewards[0],
        "alive": alive,
        "state": ep.extra["states"][0],
    }
    summary = {
        "experiment": "cartpole",
        "return": float(ep.returns[0]),
        "failed": bool(ep.failed[0]),
        "steps": int(alive.sum()),
        "controllers": ["R1: cart position, e1 = -x", "R2: pole angle, e2 = -angle"],
        "sample_theta": theta,
    }
    return arrays, summary


@app.stage
def main(cfg) -> None:
    """Record one demonstration of the selected experiment."""
    exp = experiment(cfg)
    name = cfg.exp
    with app.Timer() as timer:
        if name == "cartpole":
            arrays, summary = cartpole_demo(exp)
        else:
            from pipeline.robot import robot_demo

            arrays, summary = robot_demo(exp, int(cfg.seed))
    if summary["failed"]:
        raise RuntimeError(f"the {name} demonstration failed (return {summary['return']}); fix demo settings")
    if not np.all(np.isfinite(arrays["e"])) or not np.all(np.isfinite(arrays["u_parts"])):
        raise RuntimeError("the demonstration contains NaN or inf")
    summary["wall_time_s"] = timer.seconds
    out = app.output_dir("data", name)
    app.write_npz(out / "demo.npz", **arrays)
    app.write_json(out / "demo.json", summary)
    print(f"demonstration ({name}): return {summary['return']:.1f}, {summary['steps']} steps -> {out}")


if __name__ == "__main__":
    main()
