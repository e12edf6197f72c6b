"""Stage `imitate`: teacher-forced regression (eq. 55-58) of each part of the demonstration.

Output ``data/<experiment>/initial.json``: ``theta`` (the learner's initial vector),
and per z-policy its theta, b, a, poles, zeros, rank, RMS errors and stability;
``imitated_return``: the noise-free closed loop of the imitation from the training start.
"""

from __future__ import annotations

import warnings

import numpy as np

from pipeline import app
from pipeline.config import experiment, make_controller, make_plant
from zpolicy.imitation import UnstableImitationWarning, fit_zpolicy


def load_demo(path) -> dict:
    with np.load(path) as data:
        demo = {k: data[k] for k in data.files}
    for key in ("e", "u_parts", "alive"):
        if key not in demo:
            raise ValueError(f"{path}: demonstration file has no array {key!r}")
    if demo["e"].shape != demo["u_parts"].shape or demo["e"].ndim != 2:
        raise ValueError(f"{path}: e {demo['e'].shape} and u_parts {demo['u_parts'].shape} must both be (H, k)")
    alive = demo["alive"].astype(bool)
    for key in ("e", "u_parts"):
        if not np.all(np.isfinite(demo[key][alive])):
            raise ValueError(f"{path}: demonstration array {key!r} contains NaN or inf")
    return demo


def imitate(exp: dict, demo: dict) -> dict:
    """Fit one z-policy per controller input; returns the initial.json content."""
    ctrl = make_controller(exp["policy"])
    alive = demo["alive"].astype(bool)
    if demo["e"].shape[1] != ctrl.n_inputs:
        raise ValueError(f"the demonstration has {demo['e'].shape[1]} parts but policy.degrees has {ctrl.n_inputs}")
    parts, thetas = [], []
    for i, degree in enumerate(ctrl.degrees):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", UnstableImitationWarning)
            fit = fit_zpolicy(demo["e"][alive, i], demo["u_parts"][alive, i], degree, ridge=exp["imitate"]["ridge"])
        for w in caught:
            print(f"warning: z-policy {i + 1}: {w.message}")
        p = fit.policy
        thetas.append(p.theta)
        parts.append({
            "degree": degree, "theta": p.theta, "b": p.b, "a": p.a,
            "poles": [[z.real, z.imag] for z in p.poles()], "zeros": [[z.real, z.imag] for z in p.zeros()],
            "rank": fit.rank, "n_params": p.n_params, "n_rows": fit.n_rows,
            "rms_teacher_forced": fit.rms_teacher_forced, "rms_free_run": fit.rms_free_run,
            "stable": fit.stable, "spectral_radius": fit.spectral_radius,
        })
    theta = np.concatenate(thetas)
    return {"theta": theta, "policies": parts, "degrees": list(ctrl.degrees)}


IMITATION_CHECK_STREAM = 0x1417  # spawn key of the closed-loop check's sensor noise under the root seed


def closed_loop_return(exp: dict, theta, start, seed: int) -> tuple[float, bool]:
    from zpolicy.learn import evaluate

    plant = make_plant(exp["plant"])
    ctrl = make_controller(exp["policy"])
    horizon = int(exp["learner"]["horizon"])
    start = np.asarray(start, float)[None]
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(IMITATION_CHECK_STREAM,)))
    sensor = plant.sample_sensor_noise(rng, 1, horizon)
    ep = evaluate(plant, ctrl, np.asarray(theta)[None], start, horizon, sensor_noise=sensor)
    return float(ep.returns[0]), bool(ep.failed[0])


def initial_for(exp: dict, name: str, seed: int) -> dict:
    """Demonstration and imitation in-process (hand runs, sweeps over degree or plant)."""
    if name == "cartpole":
        from pipeline.demonstrate import cartpole_demo

        arrays, _ = cartpole_demo(exp)
    else:
        from pipeline.robot import robot_demo

        arrays, _ = robot_demo(exp, seed)
    return imitate(exp, arrays)


@app.stage
def main(cfg) -> None:
    """Imitate the recorded demonstration of the selected experiment."""
    exp = experiment(cfg)
    name = cfg.exp
    out = app.output_dir("data", name)
    app.check_fresh(out / "initial.json")
    with app.Timer() as timer:
        if app.dvc_mode():
            demo = load_demo(app.input_path("data", name, "demo.npz", hint="run `dvc repro demonstrate`"))
            result = imitate(exp, demo)
        else:
            result = initial_for(exp, name, int(cfg.seed))
        ret, failed = closed_loop_return(exp, result["theta"], exp["train"]["start"], int(cfg.seed))
    result["imitated_return"] = ret
    result["imitated_failed"] = failed
    result["wall_time_s"] = timer.seconds
    if failed:
        raise RuntimeError(
            f"the imitated controller fails from the training start {exp['train']['start']} "
            f"(return {ret}); change the demonstration or the policy degrees"
        )
    app.write_json(out / "initial.json", result)
    for i, p in enumerate(result["policies"]):
        print(f"R{i + 1}: degree {p['degree']}, rank {p['rank']}/{p['n_params']}, rms free-run "
              f"{p['rms_free_run']:.3g}, spectral radius {p['spectral_radius']:.4f}")
    print(f"imitated closed loop from the training start: return {ret:.1f} -> {out}")


if __name__ == "__main__":
    main()
