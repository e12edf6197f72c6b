"""What a learning run records: :class:`History` (per round and per update), :class:`Estimate`.

Also the reasons an update is skipped (``History.method``) and what the stability guard did to
a step (:class:`GuardEvent`).
"""

from __future__ import annotations

import enum
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["GuardEvent", "Estimate", "History", "SKIPPED", "is_skipped"]

# History fields recorded per round (U+1 of them); the others are per update (U).
_ROUND_FIELDS = ("theta", "trial_reward", "eval_reward", "trial_failures", "eval_failed", "diverged",
                 "spectral_radius", "trial_steps", "eval_steps")

# History.method of an update that was skipped (no step taken), by reason
SKIPPED_DIVERGED = "diverged"  # fewer than two exploring trials stayed finite
SKIPPED_OVERFLOW = "overflow"  # the estimate or the step overflowed (FloatingPointError)
SKIPPED_UNCERTIFIED = "uncertified"  # certify: no halving of the step certified the new policy
SKIPPED = (SKIPPED_DIVERGED, SKIPPED_OVERFLOW, SKIPPED_UNCERTIFIED)


def is_skipped(method: ArrayLike) -> np.ndarray:
    """Which updates were skipped, from ``History.method`` (an array of str)."""
    return np.isin(np.asarray(method), SKIPPED)


class GuardEvent(enum.IntEnum):
    """What the stability guard of :func:`propose_step` did to a step (``History.guard`` holds the values)."""

    NONE = 0  # the step kept its poles inside the margin, or the guard is off
    SHRUNK = 1  # the step was halved until its poles were inside the margin
    REJECTED = 2  # no halving helped (or ``guard="reject"``): the step was dropped


@dataclass(frozen=True)
class Estimate:
    """One update's gradient estimate and its diagnostics (see :class:`zpolicy.estimators.ENACResult`).

    Attributes
    ----------
    gradient : ndarray, shape (n_params,)
    lam : float
        Regularisation weight (0 for REINFORCE).
    cond : float
        Condition number of the unregularised Fisher estimate (NaN for REINFORCE).
    rank : int
        Its numerical rank (-1 for REINFORCE).
    fisher_quadratic : float
        w^T F w / n_trials (NaN for REINFORCE), used by ``step_size="kl"``.
    method : str
        How eNAC solved (``"listing"``, ``"lstsq"``, ``"ridge-lstsq"``) or ``"reinforce"``.
    """

    gradient: np.ndarray
    lam: float
    cond: float
    rank: int
    fisher_quadratic: float
    method: str


@dataclass(frozen=True)
class History:
    """The record of S learning runs (seeds) of U updates each, as :func:`train` returns it.

    Round k = 0 .. U evaluates theta_k; updates k = 0 .. U-1 go from theta_k to theta_(k+1).

    Attributes
    ----------
    theta : ndarray, shape (S, U+1, n_params)
        Parameters of each round.
    trial_reward : ndarray, shape (S, U+1)
        Mean return of the round's exploring trials.
    eval_reward : ndarray, shape (S, U+1)
        Return of the round's noise-free evaluation episode.
    trial_failures : ndarray of int, shape (S, U+1)
        Exploring trials that failed.
    eval_failed : ndarray of bool, shape (S, U+1)
        The evaluation episode failed.
    diverged : ndarray of int, shape (S, U+1)
        Diverged episodes among the round's trials and evaluation.
    spectral_radius : ndarray, shape (S, U+1)
        Largest pole magnitude over the round's z-policies (>= 1: the policy itself is unstable).
    lam, grad_norm, cond : ndarray, shape (S, U)
        Regularisation weight, gradient norm and condition number (see :class:`Estimate`);
        NaN for a skipped update.
    rank : ndarray of int, shape (S, U)
        Numerical rank of F (-1 for REINFORCE and for a skipped update).
    excluded : ndarray of int, shape (S, U)
        Exploring trials left out of the update's estimate: the episode diverged, or its
        scores or rewards are not finite.
    step_norm : ndarray, shape (S, U)
        Length of the step taken, after cap, line-search scale and guard.
    guard : ndarray of int, shape (S, U)
        :class:`GuardEvent` values (0 none, 1 shrunk, 2 rejected).
    step_scale : ndarray, shape (S, U)
        Line-search scale kept (1 without line search).
    trial_steps, eval_steps : ndarray of int, shape (S, U+1)
        Control steps simulated by the round's exploring trials (summed) and by its evaluation
        episode, up to each episode's end: the environment steps a real plant would take.
    search_steps : ndarray of int, shape (S, U)
        Control steps of the update's line-search rollouts (0 without line search).
    certified_scale, certified_rho, certified_disk, certified_unstable : ndarray, shape (S, U)
        With ``certify``: the factor the certificate applied to the step (1 unchanged, 0 none
        certified), and the closed-loop spectral radius, disk margin alpha and unstable share of
        the perturbed copies of the policy kept (NaN without ``certify``; the disk margin NaN also
        when ``disk_min`` is 0, the share without ``certify_perturbation``).
    method : ndarray of str, shape (S, U)
        The estimator's method (see :class:`Estimate`), or why the update was skipped:
        ``"diverged"`` (fewer than two finite exploring trials), ``"overflow"`` (the
        estimate or the step overflowed) or ``"uncertified"`` (``certify``: no halving of the
        step was certified). A skipped update keeps theta.
    seed_index : ndarray of int, shape (S,)
        The run's index in the learning streams (:func:`seed_streams`).
    """

    theta: np.ndarray
    trial_reward: np.ndarray
    eval_reward: np.ndarray
    trial_failures: np.ndarray
    eval_failed: np.ndarray
    diverged: np.ndarray
    spectral_radius: np.ndarray
    lam: np.ndarray
    grad_norm: np.ndarray
    cond: np.ndarray
    rank: np.ndarray
    excluded: np.ndarray
    step_norm: np.ndarray
    guard: np.ndarray
    step_scale: np.ndarray
    method: np.ndarray
    trial_steps: np.ndarray
    eval_steps: np.ndarray
    search_steps: np.ndarray
    certified_scale: np.ndarray
    certified_rho: np.ndarray
    certified_disk: np.ndarray
    certified_unstable: np.ndarray
    seed_index: np.ndarray

    @property
    def n_runs(self) -> int:
        """S, the number of learning runs."""
        return int(self.seed_index.shape[0])

    @property
    def n_updates(self) -> int:
        """U, the number of updates per run."""
        return int(self.lam.shape[1])

    @property
    def skipped(self) -> np.ndarray:
        """(S, U) bool: the update was skipped (see ``method``)."""
        return is_skipped(self.method)

    def arrays(self) -> dict[str, np.ndarray]:
        """Field name -> array, in field order (the order files are written in)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, ArrayLike]) -> History:
        """The history from a mapping of field name -> array (e.g. a loaded ``.npz``).

        Raises
        ------
        ValueError
            If a field is missing, a key is not a field, or the arrays' shapes disagree.
        """
        names = [f.name for f in fields(cls)]
        missing = [n for n in names if n not in arrays]
        unexpected = sorted(str(k) for k in arrays if k not in names)
        if missing:
            raise ValueError(f"arrays lack the history field(s) {missing}")
        if unexpected:
            raise ValueError(f"arrays have unexpected key(s) {unexpected}; the fields are {names}")
        out = {n: np.asarray(arrays[n]) for n in names}
        if out["seed_index"].ndim != 1 or out["theta"].ndim != 3:
            raise ValueError(f"history fields seed_index and theta must be 1-d and 3-d, got shapes "
                             f"{out['seed_index'].shape} and {out['theta'].shape}")
        S, U = out["seed_index"].shape[0], out["theta"].shape[1] - 1
        for n, a in out.items():
            want = (S,) if n == "seed_index" else (S, U + 1) if n in _ROUND_FIELDS else (S, U)
            if a.shape[:2] != want or a.ndim != len(want) + (n == "theta"):
                raise ValueError(f"history field {n} has shape {a.shape}, expected {want}"
                                 f"{' + (n_params,)' if n == 'theta' else ''} for {S} runs of {U} updates")
        return cls(**out)

    @classmethod
    def concatenate(cls, parts: Iterable[History]) -> History:
        """Histories of disjoint runs (same updates) joined along the run axis, in the given order."""
        parts = list(parts)
        if not parts:
            raise ValueError("parts must hold at least one History")
        return cls(**{f.name: np.concatenate([getattr(p, f.name) for p in parts], axis=0) for f in fields(cls)})
