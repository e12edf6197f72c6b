"""The ball-interception experiment's own steps: demonstration, evaluation and Figures 4-5.

Called by the stage modules (demonstrate, imitate, evaluate, render) when ``exp=robot``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline import app
from pipeline.config import SUB_KEYS, ConfigError, make_controller, make_plant

DEMO_KEYS = SUB_KEYS[("robot", "demo")]  # the teleoperator's keyword arguments
DEMO_STREAM = 0xDE30  # spawn key of the demonstration's random stream under the root seed
EVAL_STREAM = 0xE7A1


def robot_demo(exp: dict, seed: int) -> tuple[dict, dict]:
    from zpolicy.plants.ball_interception import teleoperator_demo

    plant = make_plant(exp["plant"])
    node = dict(exp["demo"])
    unknown = set(node) - DEMO_KEYS
    if unknown:
        raise ConfigError(f"unknown robot.demo key(s) {sorted(unknown)}; allowed: {sorted(DEMO_KEYS)}")
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(DEMO_STREAM,)))
    start = float(exp["train"]["start"][0])
    demo = teleoperator_demo(plant, rng, start_distance=start, **node)
    steps = demo.e.size
    arrays = {
        "t": np.arange(steps) * plant.control_period,
        "e": demo.e[:, None],
        "u_parts": demo.u[:, None],
        "u": demo.u,
        "reward": demo.rewards,
        "alive": np.ones(steps, bool),
        "robot_speed": demo.robot_speed,
        "ball_distance": demo.ball_distance,
    }
    summary = {
        "experiment": "robot",
        "return": demo.total_reward,
        "failed": not demo.captured,
        "captured": demo.captured,
        "capture_time_s": demo.capture_time,
        "steps": steps,
        "controllers": ["R1: estimated ball distance (bumper to ball surface, m) -> desired speed (m/s)"],
    }
    return arrays, summary


def evaluate_policies(exp: dict, thetas: np.ndarray, trials: int, seed: int) -> dict:
    """``trials`` noise-seeded episodes (sensor noise, no exploration) of each theta row."""
    from zpolicy.learn import evaluate

    plant = make_plant(exp["plant"])
    ctrl = make_controller(exp["policy"])
    horizon = int(exp["learner"]["horizon"])
    n = thetas.shape[0] * trials
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(EVAL_STREAM,)))
    sensor = plant.sample_sensor_noise(rng, n, horizon)
    starts = np.full((n, 1), float(exp["train"]["start"][0]))
    ep = evaluate(plant, ctrl, np.repeat(thetas, trials, axis=0), starts, horizon, nthread=2, sensor_noise=sensor)
    captured = (ep.end_step < horizon) & ~ep.failed
    time_s = np.where(captured, (ep.end_step + 1) * plant.control_period, np.nan)
    shape = (thetas.shape[0], trials)
    return {
        "returns": ep.returns.reshape(shape),
        "captured": captured.reshape(shape),
        "capture_time_s": time_s.reshape(shape),
        "example": {"e": ep.e[0, :, 0][ep.alive[0]], "u": ep.u[0][ep.alive[0]]},
    }


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def render_robot(exp: dict) -> None:
    timer = app.Timer().__enter__()
    plt = _plt()
    ev = app.read_json(app.input_path("data", "robot", "evaluate.json", hint="run `dvc repro evaluate`"))
    with np.load(app.input_path("data", "robot", "demo.npz", hint="run `dvc repro demonstrate@robot`")) as d:
        demo_e, demo_u = d["e"][:, 0], d["u"]
    path = app.input_path("data", "robot", "train", "enac", "history.npz", hint="run `dvc repro train@robot-enac`")
    with np.load(path) as h:
        trial_reward = h["trial_reward"]
        guard = h["guard"]
        lam = h["lam"]
    demo_json = app.read_json(app.input_path("data", "robot", "demo.json", hint="run `dvc repro demonstrate@robot`"))
    initial = app.read_json(app.input_path("data", "robot", "initial.json", hint="run `dvc repro imitate@robot`"))

    curves = [("demonstration", demo_e, demo_u), ("initial imitation", np.asarray(ev["initial"]["example"]["e"]),
              np.asarray(ev["initial"]["example"]["u"])),
              ("optimised", np.asarray(ev["final"]["example"]["e"]), np.asarray(ev["final"]["example"]["u"]))]
    rows = [{"curve": name, "step": i, "distance": x, "speed": y} for name, es, us in curves
            for i, (x, y) in enumerate(zip(es, us))]
    pd.DataFrame(rows).to_csv(app.fresh_file(app.ROOT / "reports" / "plots" / "fig4.csv"), index=False,
                              float_format="%.6g")
    fig, ax = plt.subplots(figsize=(6.5, 4))
    styles = {"demonstration": ("red", "-"), "initial imitation": ("green", "--"), "optimised": ("blue", ":")}
    for name, es, us in curves:
        c, ls = styles[name]
        ax.plot(es, us, color=c, linestyle=ls, linewidth=1.4, label=name)
    ax.invert_xaxis()
    ax.set_xlabel("estimated ball distance (m), decreasing over time")
    ax.set_ylabel("commanded speed (m/s)")
    ax.set_title("Fig. 4: ball interception, degree-4 z-policy (seed 0 evaluation run)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(app.fresh_file(app.ROOT / "reports" / "figures" / "fig4.png"), dpi=120)
    plt.close(fig)

    updates = np.arange(trial_reward.shape[1])
    table = pd.DataFrame({"update": updates, "mean": trial_reward.mean(axis=0), "std": trial_reward.std(axis=0),
                          "min": trial_reward.min(axis=0), "max": trial_reward.max(axis=0)})
    for s in range(trial_reward.shape[0]):
        table[f"seed_{s}"] = trial_reward[s]
    table.to_csv(app.fresh_file(app.ROOT / "reports" / "plots" / "fig5.csv"), index=False, float_format="%.6g")
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for s in range(trial_reward.shape[0]):
        ax.plot(updates, trial_reward[s], color="tab:blue", alpha=0.25, linewidth=0.8)
    ax.errorbar(updates, table["mean"], yerr=table["std"], color="tab:blue", capsize=3, linewidth=2,
                label=f"mean +- std of {trial_reward.shape[0]} seeds")
    ax.set_xlabel("parameter update")
    ax.set_ylabel(f"mean reward of the {exp['learner']['trials_per_update']} trials")
    ax.set_title("Fig. 5: reward history of the ball interception")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(app.fresh_file(app.ROOT / "reports" / "figures" / "fig5.png"), dpi=120)
    plt.close(fig)

    def nanmean(x):
        x = np.asarray(x, float)
        return float(np.nanmean(x)) if np.any(np.isfinite(x)) else None

    learner = exp["learner"]
    metrics = {
        "trials_per_update": int(learner["trials_per_update"]),
        "updates": int(learner["updates"]),
        "seeds": int(trial_reward.shape[0]),
        "reward_initial_mean": float(trial_reward[:, 0].mean()),
        "reward_final_mean": float(trial_reward[:, -1].mean()),
        "reward_final_std": float(trial_reward[:, -1].std()),
        "seeds_improved": int(np.sum(trial_reward[:, -1] > trial_reward[:, 0])),
        "intercept_time_initial_s": nanmean(ev["initial"]["capture_time_s"]),
        "intercept_time_final_s": nanmean(ev["final"]["capture_time_s"]),
        "capture_rate_initial": float(np.mean(ev["initial"]["captured"])),
        "capture_rate_final": float(np.mean(ev["final"]["captured"])),
        "eval_reward_initial_mean": float(np.mean(ev["initial"]["returns"])),
        "eval_reward_final_mean": float(np.mean(ev["final"]["returns"])),
        "eval_trials_per_seed": int(ev["trials"]),
        "demo_reward": demo_json["return"],
        "demo_capture_time_s": demo_json["capture_time_s"],
        "imitation_rms_free_run": initial["policies"][0]["rms_free_run"],
        "imitation_spectral_radius": initial["policies"][0]["spectral_radius"],
        "guard_events": int((guard > 0).sum()),
        "mean_lam": float(lam.mean()) if lam.size else 0.0,
        "line_search_rollouts_per_update": (len(learner["line_search_scales"]) * int(learner["line_search_trials"])
                                            if learner["step_rule"] == "line_search" else 0),
        "render_wall_time_s": timer.elapsed,
    }
    app.write_json(app.ROOT / "reports" / "metrics" / "robot.json", metrics)
    print(f"fig4, fig5, robot.json written; reward {metrics['reward_initial_mean']:.1f} -> "
          f"{metrics['reward_final_mean']:.1f}, intercept {metrics['intercept_time_initial_s']} -> "
          f"{metrics['intercept_time_final_s']} s")
