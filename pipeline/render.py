"""Stage `render`: figures, the CSVs behind them, and the metrics of an experiment.

cart-pole: ``reports/figures/fig3.png``, ``reports/plots/fig3.csv``,
``reports/metrics/cartpole.json``. robot: Figures 4 and 5 and ``reports/metrics/robot.json``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline import app
from pipeline.config import experiment

REG, UNREG = "reg", "unreg"
NAMES = {REG: "regularised", UNREG: "unregularised"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _history(name: str, variant: str) -> dict:
    path = app.input_path("data", name, "train", variant, "history.npz", hint=f"run `dvc repro train@{name}-{variant}`")
    with np.load(path) as h:
        return {k: h[k] for k in h.files}


def learner_metrics(h: dict, gen: dict | None, horizon: int, starts=None) -> dict:
    ev, tr = h["eval_reward"], h["trial_reward"]
    out = {
        "reward_initial_mean": float(ev[:, 0].mean()),
        "reward_final_mean": float(ev[:, -1].mean()),
        "reward_final_std": float(ev[:, -1].std()),
        "reward_final_best": float(ev[:, -1].max()),
        "reward_final_worst": float(ev[:, -1].min()),
        "reward_best_any_update": float(ev.max()),
        "trial_reward_initial_mean": float(tr[:, 0].mean()),
        "trial_reward_final_mean": float(tr[:, -1].mean()),
        "reward_min": float(ev[:, 1:].min()) if ev.shape[1] > 1 else float(ev[:, 0].min()),
        "largest_one_update_drop": float(np.max(ev[:, :-1] - ev[:, 1:])) if ev.shape[1] > 1 else 0.0,
        # the reward reached right after that largest single-update drop (the paper's "-370")
        "reward_after_largest_drop": (float(ev[:, 1:].ravel()[np.argmax((ev[:, :-1] - ev[:, 1:]).ravel())])
                                      if ev.shape[1] > 1 else float(ev[0, 0])),
        "mean_curve_min": float(ev.mean(axis=0).min()),
        "mean_curve_argmin": int(ev.mean(axis=0).argmin()),
        # a run collapsed when some update left it failing at once: -1 on every step
        "runs_collapsed": int(np.sum(ev[:, 1:].min(axis=1) <= -horizon)) if ev.shape[1] > 1 else 0,
        "runs_ending_below_initial": int(np.sum(ev[:, -1] < ev[:, 0])),
        "runs_failing_at_end": int(np.sum(h["eval_failed"][:, -1])),
        "mean_step_norm": float(h["step_norm"].mean()) if h["step_norm"].size else 0.0,
        "mean_lam": float(h["lam"].mean()) if h["lam"].size else 0.0,
        "max_rank": int(h["rank"].max()) if h["rank"].size else 0,
        "guard_events": int((h["guard"] > 0).sum()),
        "diverged_trials": int(h["diverged"].sum()),
    }
    if gen is not None:
        out["generalisation_successes"] = int(gen["successes"])
        out["generalisation_starts"] = int(gen["attempts"])
        out["generalisation_per_run"] = list(gen["successes_per_run"])
        out["generalisation_runs_all_starts"] = int(sum(s == len(starts) for s in gen["successes_per_run"]))
        fails = (~np.asarray(gen["success"], bool)).sum(axis=0)
        # which starts failed, and in how many runs: [x, angle, runs]
        out["generalisation_failed_starts"] = [[float(x), float(a), int(c)] for (x, a), c in zip(starts, fails) if c]
    return out


def render_cartpole(exp: dict) -> None:
    timer = app.Timer().__enter__()
    plt = _plt()
    hist = {v: _history("cartpole", v) for v in (REG, UNREG)}
    gen = app.read_json(app.input_path("data", "cartpole", "generalise.json", hint="run `dvc repro generalise`"))
    anchor = app.read_json(app.input_path("data", "cartpole", "anchor.json", hint="run `dvc repro anchor`"))
    initial = app.read_json(app.input_path("data", "cartpole", "initial.json", hint="run `dvc repro imitate@cartpole`"))
    demo = app.read_json(app.input_path("data", "cartpole", "demo.json", hint="run `dvc repro demonstrate@cartpole`"))
    summaries = {v: app.read_json(app.input_path("data", "cartpole", "train", v, "summary.json", hint="train first"))
                 for v in (REG, UNREG)}
    alphas = {v: summaries[v]["learner"]["alpha"] for v in (REG, UNREG)}
    labels = {v: f"{NAMES[v]} (alpha = {alphas[v]:g})" for v in (REG, UNREG)}
    updates = np.arange(hist[REG]["eval_reward"].shape[1])
    table = {"update": updates}
    for v, h in hist.items():
        table[f"{v}_mean"] = h["eval_reward"].mean(axis=0)
        table[f"{v}_std"] = h["eval_reward"].std(axis=0)
        table[f"{v}_min"] = h["eval_reward"].min(axis=0)
        table[f"{v}_trial_mean"] = h["trial_reward"].mean(axis=0)
    table["lqr_anchor"] = np.full(updates.size, anchor["return"])
    frame = pd.DataFrame(table)
    frame.to_csv(app.fresh_file(app.ROOT / "reports" / "plots" / "fig3.csv"), index=False, float_format="%.6g")

    fig, ax = plt.subplots(figsize=(7, 4.2))
    colours = {REG: "tab:blue", UNREG: "tab:red"}
    for v in (REG, UNREG):
        m, s = frame[f"{v}_mean"], frame[f"{v}_std"]
        ax.plot(updates, m, color=colours[v], label=f"{labels[v]}: mean of {hist[v]['eval_reward'].shape[0]} runs")
        ax.fill_between(updates, m - s, m + s, color=colours[v], alpha=0.18, linewidth=0)
        ax.plot(updates, frame[f"{v}_min"], color=colours[v], linestyle=":", linewidth=0.8, label=f"{v}: worst run")
    ax.axhline(anchor["return"], color="k", linestyle="--", linewidth=1, label="full-state LQR (anchor)")
    ax.axhline(initial["imitated_return"], color="tab:green", linestyle="-.", linewidth=1, label="imitation")
    ax.set_xlabel("parameter update")
    ax.set_ylabel("reward (noise-free episode, eq. 67)")
    ax.set_ylim(-exp["learner"]["horizon"] * 1.02, 0)
    ax.set_title(f"Cart-pole: {exp['learner']['trials_per_update']} trials per update, mean +- std")
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(app.fresh_file(app.ROOT / "reports" / "figures" / "fig3.png"), dpi=120)
    plt.close(fig)

    learner = exp["learner"]
    metrics = {
        "trials_per_update": int(learner["trials_per_update"]),
        "updates": int(learner["updates"]),
        "runs": int(hist[REG]["eval_reward"].shape[0]),
        "horizon": int(learner["horizon"]),
        "demo_reward": demo["return"],
        "imitation_reward": initial["imitated_return"],
        "lqr_anchor_reward": anchor["return"],
        "regularised": learner_metrics(hist[REG], gen["variants"].get(REG), int(learner["horizon"]), gen["starts"]),
        "unregularised": learner_metrics(hist[UNREG], gen["variants"].get(UNREG), int(learner["horizon"]),
                                         gen["starts"]),
        "alpha": alphas,
        "train_wall_time_s": {v: summaries[v]["wall_time_s"] for v in (REG, UNREG)},
    }
    metrics["render_wall_time_s"] = timer.elapsed
    app.write_json(app.ROOT / "reports" / "metrics" / "cartpole.json", metrics)
    print(f"fig3, fig3.csv, cartpole.json written; regularised final {metrics['regularised']['reward_final_mean']:.1f}, "
          f"unregularised final {metrics['unregularised']['reward_final_mean']:.1f}")


@app.stage
def main(cfg) -> None:
    """Render the selected experiment's figures and metrics."""
    exp = experiment(cfg)
    if cfg.exp == "cartpole":
        render_cartpole(exp)
    else:
        from pipeline.robot import render_robot

        render_robot(exp)


if __name__ == "__main__":
    main()
