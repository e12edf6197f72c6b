"""Outcomes of learning runs, defined once for every stage that reports them.

All functions take the noise-free evaluation returns of a set of runs, ``eval_reward`` of
shape ``(runs, updates + 1)``: column 0 is the imitation the runs start from, column ``k``
the policy after update ``k``. A step outside the target region costs -1, so an episode
of ``horizon`` steps returns ``-horizon`` at worst (the floor).
"""

from __future__ import annotations

import numpy as np


def _as_runs_by_updates(eval_reward) -> np.ndarray:
    eval_reward = np.asarray(eval_reward, dtype=float)
    if eval_reward.ndim != 2 or eval_reward.shape[1] < 1:
        raise ValueError(f"eval_reward must have shape (runs, updates + 1) with at least one column, "
                         f"got shape {eval_reward.shape}")
    return eval_reward


def hit_floor(eval_reward, horizon: int) -> np.ndarray:
    """Which runs an update left at the floor reward ``-horizon``.

    Parameters
    ----------
    eval_reward : array_like, shape (runs, updates + 1)
        Noise-free evaluation returns; column 0 is the imitation.
    horizon : int
        Episode length H; the floor is -H.

    Returns
    -------
    np.ndarray of bool, shape (runs,)
        True when the reward after some update (column >= 1) is <= -H or NaN.
        With no update (one column), False.
    """
    eval_reward = _as_runs_by_updates(eval_reward)
    if not horizon > 0:
        raise ValueError(f"horizon must be a positive number of steps, got {horizon!r}")
    # written as "not above the floor" so that a NaN return counts as hitting it
    return ~np.all(eval_reward[:, 1:] > -horizon, axis=1)


def collapsed(eval_reward, horizon: int) -> np.ndarray:
    """Which runs collapsed: the one definition, exactly :func:`hit_floor`.

    A run collapsed when some update left its noise-free evaluation at -H: the pole fell,
    or the target was never reached. Ending below the start is a separate outcome,
    :func:`below_start`.

    Parameters
    ----------
    eval_reward : array_like, shape (runs, updates + 1)
        Noise-free evaluation returns; column 0 is the imitation.
    horizon : int
        Episode length H.

    Returns
    -------
    np.ndarray of bool, shape (runs,)
    """
    return hit_floor(eval_reward, horizon)


def below_start(eval_reward) -> np.ndarray:
    """Which runs ended below the reward they started from.

    Parameters
    ----------
    eval_reward : array_like, shape (runs, updates + 1)
        Noise-free evaluation returns; column 0 is the imitation.

    Returns
    -------
    np.ndarray of bool, shape (runs,)
        True when the final reward is below the initial one, or either is NaN.
    """
    eval_reward = _as_runs_by_updates(eval_reward)
    return ~(eval_reward[:, -1] >= eval_reward[:, 0])


def runs_without_step(step_norm) -> np.ndarray:
    """Which runs took no step in any of their updates: theta never moved.

    Parameters
    ----------
    step_norm : array_like, shape (runs, updates)
        ``History.step_norm``: the norm of each update's step, 0 for an update that took none
        (skipped, rejected by the guard, or a zero gradient estimate, as when the exploration
        noise ``policy.sigma`` is too small to change any return).

    Returns
    -------
    np.ndarray of bool, shape (runs,)
        True when every step norm of the run is 0. With no update (zero columns), False.
    """
    step_norm = np.asarray(step_norm, dtype=float)
    if step_norm.ndim != 2:
        raise ValueError(f"step_norm must have shape (runs, updates), got shape {step_norm.shape}")
    return np.zeros(step_norm.shape[0], bool) if step_norm.shape[1] == 0 else ~np.any(step_norm > 0, axis=1)


def learning_faults(h) -> dict:
    """What went wrong during learning, from a history (``History.arrays()`` or a loaded history.npz).

    Returns finite numbers only (the metrics files hold no NaN):

    ``diverged_trials``
        Episodes (exploring trials and evaluations) that diverged.
    ``excluded_trials``
        Exploring trials left out of an update's estimate (diverged, or non-finite scores).
    ``skipped_updates``
        Updates that took no step: fewer than two usable trials, or the estimate or the step
        overflowed (``History.method`` says which).
    ``runs_with_skipped_updates``
    ``runs_without_step``
        Runs that took no step in any update (:func:`runs_without_step`): learning did nothing.
    ``unstable_policy_rounds``
        Rounds (run x update) whose policy has a pole on or outside the unit circle.
    ``runs_unstable_at_end``
        Runs whose final policy is unstable.
    ``max_spectral_radius``, ``final_spectral_radius_max``
        Largest pole magnitude over all rounds, and over the final policies.
    """
    from zpolicy.learn import is_skipped

    skipped = is_skipped(h["method"])
    radius = np.asarray(h["spectral_radius"], float)
    return {
        "diverged_trials": int(np.sum(h["diverged"])),
        "excluded_trials": int(np.sum(h["excluded"])),
        "skipped_updates": int(skipped.sum()),
        "runs_with_skipped_updates": int(skipped.any(axis=1).sum()) if skipped.ndim == 2 else 0,
        "runs_without_step": int(runs_without_step(h["step_norm"]).sum()),
        "unstable_policy_rounds": int(np.sum(radius >= 1.0)),
        "runs_unstable_at_end": int(np.sum(radius[:, -1] >= 1.0)),
        "max_spectral_radius": float(radius.max()),
        "final_spectral_radius_max": float(radius[:, -1].max()),
    }


def mean_over_taken(values, method) -> float:
    """Mean of a per-update diagnostic (lam, step norm) over the updates that were not skipped; 0 if none."""
    from zpolicy.learn import is_skipped

    values = np.asarray(values, float)
    taken = ~is_skipped(method)
    if taken.all():
        return float(values.mean()) if values.size else 0.0
    return float(values[taken].mean()) if taken.any() else 0.0


def lam_metrics(lam, method) -> dict:
    """``{"mean_lam_log10": log10 of the mean lam}`` over the updates taken, or ``{}`` when lam was 0 throughout.

    lam = alpha / (det F + 1) spans tens of orders of magnitude (the robot's is about 1e-36), which DVC's
    views round to 0.0; its logarithm reads at any size. lam is exactly 0 when alpha is 0 (the
    unregularised learner), and then there is no logarithm to report: the learner's alpha says why.
    """
    mean = mean_over_taken(lam, method)
    return {"mean_lam_log10": float(np.log10(mean))} if mean > 0 else {}


THRESHOLD = -62.0  # the paper's best single cart-pole run (Fig. 3): "trials to reach" counts to it
PAPER_TRIALS = {"paper": 5800, "riedmiller": 5050}  # trials the paper and Riedmiller et al. needed


def summary_metrics(prefix: str, values) -> dict:
    """``<prefix>_mean``, ``_ci_low``, ``_ci_high`` (95% bootstrap), ``_median``, ``_iqm`` of values."""
    from pipeline.reporting.stats import summary

    s = summary(values)
    return {f"{prefix}_{k}": s[k] for k in ("mean", "ci_low", "ci_high", "median", "iqm")}


def learner_statistics(eval_reward, horizon: int, trials_per_update: int) -> dict:
    """Statistics of one learner's runs for the metrics files (every value a finite number).

    Final reward: mean with its 95% bootstrap interval, median and IQM; collapsed runs as a fraction
    with a Wilson interval; per run the trials to first reach :data:`THRESHOLD` (median, min, max
    over the runs that reach it; ``runs_reaching_threshold`` says how many, and the three keys are
    absent when none does) and to stay within 10% of the final reward.
    """
    from pipeline.reporting.efficiency import efficiency
    from pipeline.reporting.stats import wilson

    ev = _as_runs_by_updates(eval_reward)
    n_collapsed = int(collapsed(ev, horizon).sum())
    frac = wilson(n_collapsed, ev.shape[0])
    out = {**summary_metrics("final", ev[:, -1]),
           "collapse_fraction": frac["fraction"], "collapse_ci_low": frac["ci_low"],
           "collapse_ci_high": frac["ci_high"]}
    eff = efficiency(ev, THRESHOLD, trials_per_update)
    out["runs_reaching_threshold"] = eff["reach"]["n_reached"]
    if eff["reach"]["n_reached"]:
        out.update({f"trials_to_reach_{k}": eff["reach"][k] for k in ("median", "min", "max")})
    out.update({f"trials_to_settle_{k}": eff["settle"][k] for k in ("median", "min", "max")})
    return out


def comparison(a, b) -> dict:
    """Mann-Whitney U test of final rewards a against b: U, two-sided p, P(a > b) and rank-biserial r."""
    from pipeline.reporting.stats import mann_whitney

    m = mann_whitney(a, b)
    return {k: m[k] for k in ("u", "p_value", "effect_size", "rank_biserial", "n_a", "n_b")}
