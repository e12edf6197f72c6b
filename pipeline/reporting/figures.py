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
    """Figure 3: evaluation reward per update, mean +- std over runs (the paper's), the 95% bootstrap
    band of the mean (darker), worst run dotted.

    ``frame`` has ``update`` and per learner ``<name>_mean``, ``_std``, ``_min`` and, when there
    are at least two runs, ``_ci_low`` and ``_ci_high``; ``learners`` maps each name to
    ``(label, runs, colour)``.
    """
    plt = pyplot()
    updates = frame["update"]
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for name, (label, runs, colour) in learners.items():
        m, s = frame[f"{name}_mean"], frame[f"{name}_std"]
        ax.plot(updates, m, color=colour, label=f"{label}: mean of {runs} runs")
        ax.fill_between(updates, m - s, m + s, color=colour, alpha=0.12, linewidth=0)
        if f"{name}_ci_low" in frame:
            ax.fill_between(updates, frame[f"{name}_ci_low"], frame[f"{name}_ci_high"], color=colour, alpha=0.3,
                            linewidth=0)
        ax.plot(updates, frame[f"{name}_min"], color=colour, linestyle=":", linewidth=0.8, label=f"{name}: worst run")
    ax.axhline(anchor, color="k", linestyle="--", linewidth=1, label="full-state LQR (anchor)")
    ax.axhline(imitation, color="tab:green", linestyle="-.", linewidth=1, label="imitation")
    ax.set_xlabel("parameter update")
    ax.set_ylabel("reward (noise-free episode, eq. 67)")
    ax.set_ylim(-horizon * 1.02, 0)
    ax.set_title(f"Cart-pole: {trials_per_update} trials per update\nmean +- std (light), 95% CI of the mean (dark)",
                 fontsize=10)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig


# Figure 4's three curves (the paper's colours), also in its twin against time
FIG4_STYLES = {"demonstration": ("red", "-"), "initial imitation": ("green", "--"), "optimised": ("blue", ":")}


def fig4(curves: list):
    """Figure 4: commanded speed against estimated ball distance; ``curves``: (name, e, u)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for name, es, us in curves:
        c, ls = FIG4_STYLES[name]
        ax.plot(es, us, color=c, linestyle=ls, linewidth=1.4, label=name)
    ax.invert_xaxis()
    ax.set_xlabel("estimated ball distance (m), decreasing over time")
    ax.set_ylabel("commanded speed (m/s)")
    ax.set_title("Fig. 4: ball interception, degree-4 z-policy (seed 0 evaluation run)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def fig4_time(curves: list, dt: float):
    """Figure 4's twin against time: commanded speed (top) and estimated ball distance (bottom) per control
    step of ``dt`` s; ``curves``: (name, e, u) as for :func:`fig4`."""
    plt = pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.5, 5.5), sharex=True)
    for name, es, us in curves:
        c, ls = FIG4_STYLES[name]
        t = np.arange(len(us)) * dt
        top.plot(t, us, color=c, linestyle=ls, linewidth=1.4, label=name)
        bottom.plot(t, es, color=c, linestyle=ls, linewidth=1.0, label=name)
    bottom.axhline(0.0, color="0.5", linewidth=0.8)
    top.set_ylabel("commanded speed (m/s)")
    bottom.set_ylabel("estimated ball distance (m)")
    bottom.set_xlabel("time (s); each curve ends at its capture")
    top.set_title("Fig. 4 against time: the same three trials")
    top.legend(fontsize=8)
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


def learning_curve(trial_reward: np.ndarray, eval_reward: np.ndarray, name: str, trials_per_update: int,
                   reference: float | None = None):
    """A configured experiment's learning: the mean exploring-trial return per update of every run (thin) and
    their mean (bold), the noise-free evaluation's return dashed; ``reference`` (the imitation's) dotted.

    ``trial_reward`` and ``eval_reward``: (runs, updates + 1), from ``history.npz``.
    """
    plt = pyplot()
    trial_reward, eval_reward = np.atleast_2d(trial_reward), np.atleast_2d(eval_reward)
    runs = trial_reward.shape[0]
    updates = np.arange(trial_reward.shape[1])
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for i in range(runs):
        ax.plot(updates, trial_reward[i], color="tab:blue", linewidth=0.6, alpha=0.5,
                label="exploring trials, each run" if i == 0 else None)
    ax.plot(updates, trial_reward.mean(axis=0), color="tab:blue", linewidth=2,
            label=f"exploring trials, mean of {runs} run{'s' if runs > 1 else ''}")
    ax.plot(updates, eval_reward.mean(axis=0), color="tab:orange", linestyle="--", linewidth=1.2,
            label="noise-free evaluation from train.start")
    if reference is not None:
        ax.axhline(reference, color="tab:green", linestyle=":", linewidth=1, label="imitation (evaluation)")
    ax.set_xlabel("parameter update")
    ax.set_ylabel("return per episode")
    ax.set_title(f"{name}: learning, {trials_per_update} trials per update", fontsize=10)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig


def spectral_radius_over_updates(radius: dict, labels: dict):
    """Closed-loop spectral radius per update: median and the range over runs of each learner, unit line marked."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for i, (name, r) in enumerate(radius.items()):
        colour = ("tab:blue", "tab:red", "tab:purple")[i % 3]
        updates = np.arange(r.shape[1])
        ax.plot(updates, np.median(r, axis=0), color=colour,
                label=f"{labels.get(name, name)}: median of {r.shape[0]} runs")
        ax.fill_between(updates, r.min(axis=0), r.max(axis=0), color=colour, alpha=0.18, linewidth=0,
                        label=f"{labels.get(name, name)}: min to max")
    ax.axhline(1.0, color="k", linestyle="--", linewidth=1, label="stability limit |z| = 1")
    ax.set_xlabel("parameter update")
    ax.set_ylabel("spectral radius of the linearised closed loop")
    ax.set_title("Cart-pole: spectral radius of the closed loop (plant linearised upright)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def pole_zero_maps(policies: dict):
    """Poles (x) and zeros (o) of R1 and R2 for each policy, unit circle drawn; ``policies``: name -> [ZPolicy, ...]."""
    plt = pyplot()
    n = len(next(iter(policies.values())))
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 4.8))
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 400))
    for k, ax in enumerate(np.atleast_1d(axes)):
        ax.plot(circle.real, circle.imag, color="k", linewidth=0.8)
        for i, (name, parts) in enumerate(policies.items()):
            colour = ("tab:green", "tab:blue", "tab:red")[i % 3]
            p, z = parts[k].poles(), parts[k].zeros()
            ax.scatter(p.real, p.imag, marker="x", color=colour, label=f"{name}: poles")
            ax.scatter(z.real, z.imag, marker="o", facecolors="none", edgecolors=colour, label=f"{name}: zeros")
        ax.set_aspect("equal")
        ax.set_xlabel("Re z")
        ax.set_ylabel("Im z")
        ax.set_title(f"R{k + 1} ({'cart position' if k == 0 else 'pole angle'} -> force)")
        ax.legend(fontsize=6)
    fig.tight_layout()
    return fig


def bode(policies: dict, dt: float):
    """Magnitude and phase of R1 and R2 over frequency up to Nyquist; ``policies``: name -> [ZPolicy, ...]."""
    from scipy import signal

    plt = pyplot()
    n = len(next(iter(policies.values())))
    fig, axes = plt.subplots(2, n, figsize=(5.2 * n, 6), sharex=True)
    axes = np.asarray(axes).reshape(2, n)
    for k in range(n):
        for i, (name, parts) in enumerate(policies.items()):
            colour = ("tab:green", "tab:blue", "tab:red")[i % 3]
            w, h = signal.freqz(parts[k].b, parts[k].a, worN=512)
            f = w / (2 * np.pi * dt)
            axes[0, k].semilogx(f[1:], 20 * np.log10(np.abs(h[1:]) + 1e-300), color=colour, label=name)
            axes[1, k].semilogx(f[1:], np.degrees(np.unwrap(np.angle(h[1:]))), color=colour, label=name)
        axes[0, k].set_title(f"R{k + 1} ({'cart position' if k == 0 else 'pole angle'} -> force)")
        axes[0, k].set_ylabel("gain (dB, N per m or rad)")
        axes[1, k].set_ylabel("phase (deg)")
        axes[1, k].set_xlabel(f"frequency (Hz; Nyquist {0.5 / dt:g} Hz)")
        axes[0, k].legend(fontsize=7)
    fig.tight_layout()
    return fig


def region_of_attraction(maps: dict, positions, angles, box):
    """Success over the start grid for each policy, with the generalisation test's box drawn on top."""
    plt = pyplot()
    n = len(maps)
    cols = min(3, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.3 * cols, 3.6 * rows), squeeze=False)
    extent = [positions[0], positions[-1], angles[0], angles[-1]]
    for ax, (name, ok) in zip(axes.ravel(), maps.items()):
        ax.imshow(ok, origin="lower", extent=extent, aspect="auto", cmap="Greens", vmin=0, vmax=1)
        (x0, x1), (a0, a1) = box
        ax.plot([x0, x1, x1, x0, x0], [a0, a0, a1, a1, a0], color="tab:red", linewidth=1.2)
        ax.set_title(f"{name}: {ok.mean():.0%} of the grid", fontsize=9)
        ax.set_xlabel("start position x (m)")
        ax.set_ylabel("start angle (rad)")
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    fig.suptitle("Region of attraction: green = balanced into the target region (red box: the 66-start test)",
                 fontsize=10)
    fig.tight_layout()
    return fig
