"""The paper's figures, drawn from arrays (the experiments gather the data and write the files)."""

from __future__ import annotations

import numpy as np


def pyplot():
    """matplotlib's pyplot on the Agg backend (no screen needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def fig3(frame, learners: dict, anchor: float, imitation: float, horizon: int, trials_per_update: int):
    """Figure 3: evaluation reward per update, mean +- std over runs, worst run dotted.

    ``frame`` has ``update`` and per learner ``<name>_mean``, ``_std``, ``_min``;
    ``learners`` maps each name to ``(label, runs, colour)``.
    """
    plt = pyplot()
    updates = frame["update"]
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for name, (label, runs, colour) in learners.items():
        m, s = frame[f"{name}_mean"], frame[f"{name}_std"]
        ax.plot(updates, m, color=colour, label=f"{label}: mean of {runs} runs")
        ax.fill_between(updates, m - s, m + s, color=colour, alpha=0.18, linewidth=0)
        ax.plot(updates, frame[f"{name}_min"], color=colour, linestyle=":", linewidth=0.8, label=f"{name}: worst run")
    ax.axhline(anchor, color="k", linestyle="--", linewidth=1, label="full-state LQR (anchor)")
    ax.axhline(imitation, color="tab:green", linestyle="-.", linewidth=1, label="imitation")
    ax.set_xlabel("parameter update")
    ax.set_ylabel("reward (noise-free episode, eq. 67)")
    ax.set_ylim(-horizon * 1.02, 0)
    ax.set_title(f"Cart-pole: {trials_per_update} trials per update, mean +- std")
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig


def fig4(curves: list):
    """Figure 4: commanded speed against estimated ball distance; ``curves``: (name, e, u)."""
    plt = pyplot()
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
    return fig


def fig5(trial_reward: np.ndarray, mean, std, trials_per_update: int):
    """Figure 5: mean trial reward per update, every seed thin, mean +- std bold."""
    plt = pyplot()
    updates = np.arange(trial_reward.shape[1])
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for s in range(trial_reward.shape[0]):
        ax.plot(updates, trial_reward[s], color="tab:blue", alpha=0.25, linewidth=0.8)
    ax.errorbar(updates, mean, yerr=std, color="tab:blue", capsize=3, linewidth=2,
                label=f"mean +- std of {trial_reward.shape[0]} seeds")
    ax.set_xlabel("parameter update")
    ax.set_ylabel(f"mean reward of the {trials_per_update} trials")
    ax.set_title("Fig. 5: reward history of the ball interception")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def close(fig) -> None:
    pyplot().close(fig)
