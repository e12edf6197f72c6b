"""The cart-pole's control analysis (stage ``analyse``): what the learned filters are as control structures.

From the imitation, both learners' histories and the LQR anchor: closed-loop spectral
radii of the linearised loop (every update of every run), whether linear stability
predicts the simulated outcome, long runs of the final policies, margins at the plant
input, the smallest destabilising parameter change, and the region of attraction.
The functions of :mod:`zpolicy.analysis` do the control theory; this module gathers the
policies and counts.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from zpolicy import analysis as za
from zpolicy.plants.cartpole import in_target, state_feedback_episodes
from zpolicy.rollout import evaluate

NAMES = {"reg": "regularised", "unreg": "unregularised"}


def _summary(values) -> dict:
    """median, min, max of the finite values, and their number (only the number when there are none:
    metrics hold finite numbers only)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if not v.size:
        return {"finite": 0}
    return {"median": float(np.median(v)), "min": float(v.min()), "max": float(v.max()), "finite": int(v.size)}


def analyse(exp, initial: dict, anchor: dict, histories: dict) -> tuple[dict, dict]:
    """``(summary, arrays)``: the contents of analysis.json and analysis.npz.

    Parameters
    ----------
    exp : CartPoleExperiment
    initial, anchor : dict
        initial.json and anchor.json.
    histories : dict
        learner name -> history.npz arrays.
    """
    cfg = exp.cfg.analyse
    plant_ss = za.linearise_plant(exp.plant)
    theta0 = np.asarray(initial["theta"], float)
    K = np.asarray(anchor["gain"], float).reshape(1, 4)
    # linearised state (x, angle, x_dot, angle_dot), outputs (x, angle): zpolicy.analysis.linearise_plant
    arrays, summary = {}, {"linearisation": {"dt": exp.plant.control_period}}
    arrays["plant_A"], arrays["plant_B"] = np.asarray(plant_ss.A), np.asarray(plant_ss.B)

    rho = {"imitation": float(za.closed_loop_spectral_radius(plant_ss, exp.controller, theta0)),
           "lqr": float(za.lqr_closed_loop_spectral_radius(plant_ss, K))}
    prediction, long_horizon, finals = {}, {}, {}
    disturbed = np.array([list(cfg.disturbance)])
    start = exp.start[None]
    unstable: Any  # a mask of radii >= 1 per learner, then a list of changes per group
    for v, h in histories.items():
        horizon = exp.cfg.learners[v].horizon
        radius = za.closed_loop_spectral_radius(plant_ss, exp.controller, h["theta"])  # (runs, U+1)
        arrays[f"{v}_spectral_radius"] = radius
        rho[f"{v}_final"] = radius[:, -1].tolist()
        unstable = radius >= 1.0
        good = ~h["eval_failed"] & (h["eval_reward"] > -horizon)   # reached the target, did not fail
        prediction[v] = {"stable_good": int((~unstable & good).sum()), "stable_bad": int((~unstable & ~good).sum()),
                         "unstable_good": int((unstable & good).sum()), "unstable_bad": int((unstable & ~good).sum()),
                         "unstable_good_final": int((unstable & good)[:, -1].sum())}
        finals[v] = h["theta"][:, -1]
        fail = {}
        for label, starts in (("training_start", start), ("disturbance", disturbed)):
            ep = evaluate(exp.plant, exp.controller, finals[v], np.repeat(starts, len(finals[v]), axis=0),
                          cfg.long_horizon, nthread=2)
            fail[label] = ep.failed
        either = fail["training_start"] | fail["disturbance"]
        long_horizon[v] = {"runs": int(len(finals[v])), "failed_from_training_start": int(fail["training_start"].sum()),
                           "failed_from_disturbance": int(fail["disturbance"].sum()),
                           "linearly_unstable_finals": int(unstable[:, -1].sum()),
                           "linearly_unstable_finals_failing": int((unstable[:, -1] & either).sum()),
                           "linearly_stable_finals_failing": int((~unstable[:, -1] & either).sum())}
    summary["closed_loop_spectral_radius"] = rho
    summary["linear_prediction"] = prediction
    summary["long_horizon"] = {"steps": cfg.long_horizon, "disturbance": list(cfg.disturbance), **long_horizon}

    groups = {"imitation": [theta0], **{f"{v}_final": list(t) for v, t in finals.items()}}
    margins = {g: [za.loop_margins(plant_ss, exp.controller, th) for th in thetas] for g, thetas in groups.items()}
    margins["lqr"] = [za.lqr_loop_margins(plant_ss, K)]
    keys = [k for k, val in margins["imitation"][0].items() if np.isscalar(val) and not isinstance(val, str)]
    summary["margins"] = {g: {k: _summary([m[k] for m in ms]) for k in keys} for g, ms in margins.items()}

    # The smallest change (2-norm) along the most sensitive direction that moves the spectral radius to 1:
    # destabilising for a linearly stable policy, stabilising (``crossed``) for an unstable one.
    changes = {g: [za.destabilising_change(plant_ss, exp.controller, th) for th in thetas]
               for g, thetas in groups.items()}
    sensitivity = {}
    for g, cs in changes.items():
        stable = [c for c in cs if not c["crossed"]]
        unstable = [c for c in cs if c["crossed"]]
        sensitivity[g] = {"policies": len(cs), "linearly_stable": len(stable),
                          "norm": _summary([c["norm"] for c in stable]),
                          "relative": _summary([c["relative"] for c in stable]),
                          "stabilising_norm": _summary([c["norm"] for c in unstable])}
    summary["sensitivity"] = sensitivity
    imitation_direction = changes["imitation"][0]["direction"]
    steps, step_norm = {}, {}
    for v, h in histories.items():
        step = np.diff(h["theta"], axis=1)                       # (runs, U, d): the steps taken
        along = [np.abs(za.step_components(c["direction"], step[i])) for i, c in enumerate(changes[f"{v}_final"])]
        steps[v] = {"step_norm": _summary(h["step_norm"]), "along_final_direction": _summary(np.concatenate(along)),
                    "along_imitation_direction": _summary(np.abs(za.step_components(
                        imitation_direction, step.reshape(-1, step.shape[-1]))))}
        step_norm[v] = {k: steps[v]["step_norm"][k] for k in ("median", "max") if k in steps[v]["step_norm"]}
    summary["steps"] = steps
    summary["step_norm"] = step_norm

    grid = exp.cfg.analyse.roa
    starts = grid.starts()
    evals = {v: histories[v]["eval_reward"][:, -1] for v in histories}
    order = {v: np.argsort(evals[v], kind="stable") for v in evals}     # worst .. best
    picks = {"imitation": theta0}
    if "reg" in finals:
        o = order["reg"]
        picks.update({"reg_best": finals["reg"][o[-1]], "reg_median": finals["reg"][o[len(o) // 2]],
                      "reg_worst": finals["reg"][o[0]]})
    if "unreg" in finals:
        picks["unreg_median"] = finals["unreg"][order["unreg"][len(order["unreg"]) // 2]]
    roa = {}
    for name, th in picks.items():
        ok = exp.generalise(th[None], grid)["success"][0]
        arrays[f"roa_{name}"] = ok.reshape(grid.angles.count, grid.positions.count)
        roa[name] = float(ok.mean())
    _, failed, final = state_feedback_episodes(exp.plant, K, starts, grid.horizon)
    ok = ~failed & in_target(exp.cfg.plant, final)
    arrays["roa_lqr"] = ok.reshape(grid.angles.count, grid.positions.count)
    roa["lqr"] = float(ok.mean())
    arrays["roa_positions"], arrays["roa_angles"] = grid.positions.values(), grid.angles.values()
    summary["region_of_attraction"] = {"grid": [grid.positions.count, grid.angles.count], "fraction": roa}
    return summary, arrays
