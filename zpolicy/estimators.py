"""Policy-gradient estimators: REINFORCE (eq. 24), eNAC (Listings 1-2), regularisation (eq. 64-66).

All estimators are pure functions on arrays:

``dlogpi``  (n_trials, horizon, n_params): grad_theta log pi(a_t | x_t) per step,
            zero after an episode ended.
``rewards`` (n_trials, horizon): reward per step.

Glossary: psi_n = sum_t dlogpi[n, t] (the eligibility of trial n), R_n = sum_t rewards[n, t],
F = sum_n psi_n psi_n^T (Fisher information estimate, Listing 1), lam = regularisation weight.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "ENACResult",
    "ReinforceResult",
    "REGULARISERS",
    "BASELINES",
    "enac",
    "reinforce",
    "regularisation_weight",
]

REGULARISERS = ("paper", "fixed", "trace", "pinv")
BASELINES = ("constant", "time-variant")


@dataclass(frozen=True)
class ENACResult:
    """Result of :func:`enac`.

    Attributes
    ----------
    gradient : ndarray, shape (n_params,)
        Natural gradient estimate w (eq. 39 / 64).
    baseline : float or ndarray of shape (horizon,)
        J_0 (constant baseline) or the per-step baselines (time-variant).
    lam : float
        Regularisation weight added to the diagonal of F.
    cond : float
        Condition number of the unregularised F (inf when singular).
    rank : int
        Numerical rank of the unregularised F.
    method : str
        ``"listing"`` (matrix-inversion-lemma formulas of the listing), ``"lstsq"``
        (minimum-norm least squares, baseline unpenalised) or ``"ridge-lstsq"`` (the same
        ridge solution as the listing, solved as augmented least squares because
        F + lam I is numerically singular).
    regulariser : str
    alpha : float
    fisher_quadratic : float
        w^T F w / n_trials with the unregularised F: twice the KL divergence
        (per trial) that a step of length 1 along w would cause, to second order.
    """

    gradient: np.ndarray
    baseline: float | np.ndarray
    lam: float
    cond: float
    rank: int
    method: str
    regulariser: str
    alpha: float
    fisher_quadratic: float = float("nan")


@dataclass(frozen=True)
class ReinforceResult:
    """Result of :func:`reinforce`: ``gradient`` (n_params,), ``baseline`` (n_params,)."""

    gradient: np.ndarray
    baseline: np.ndarray


def _check_inputs(dlogpi, rewards):
    dlogpi = np.asarray(dlogpi, dtype=float)
    rewards = np.asarray(rewards, dtype=float)
    if dlogpi.ndim != 3:
        raise ValueError(f"dlogpi must be (n_trials, horizon, n_params), got shape {dlogpi.shape}")
    if rewards.shape != dlogpi.shape[:2]:
        raise ValueError(
            f"rewards must be (n_trials, horizon) = {dlogpi.shape[:2]} to match dlogpi, got shape {rewards.shape}"
        )
    if dlogpi.shape[0] < 2:
        raise ValueError(f"need at least 2 trials, got n_trials = {dlogpi.shape[0]}")
    if not np.all(np.isfinite(dlogpi)):
        raise ValueError("dlogpi contains NaN or inf")
    if not np.all(np.isfinite(rewards)):
        raise ValueError("rewards contain NaN or inf")
    return dlogpi, rewards


def regularisation_weight(F: np.ndarray, alpha: float, regulariser: str = "paper") -> float:
    """The weight lam added to the diagonal of F.

    Parameters
    ----------
    F : ndarray, shape (d, d)
        Unregularised Fisher estimate.
    alpha : float
        Strength, >= 0 (the paper uses 0.01).
    regulariser : {"paper", "fixed", "trace", "pinv"}
        ``paper``: lam = alpha / (det F + 1) (eq. 65), det from ``slogdet`` so it
        never overflows; a numerically rank-deficient F or a non-positive determinant
        counts as det F = 0.
        ``fixed``: lam = alpha. ``trace``: lam = alpha * trace(F) / d, which scales
        with the score like F does. ``pinv``: lam = 0 (the caller takes the
        minimum-norm solution instead).

    Notes
    -----
    det F scales with the 2d-th power of the score's scale, so with d = 38 the
    paper's rule is alpha for any F that is singular or small and 0 for any F
    that is large; the other kinds are offered for that reason.
    """
    if regulariser not in REGULARISERS:
        raise ValueError(f"regulariser must be one of {REGULARISERS}, got {regulariser!r}")
    if not (np.isfinite(alpha) and alpha >= 0):
        raise ValueError(f"alpha must be finite and >= 0, got {alpha}")
    if regulariser == "pinv" or alpha == 0:
        return 0.0
    if regulariser == "fixed":
        return float(alpha)
    if regulariser == "trace":
        return float(alpha * np.trace(F) / F.shape[0])
    if int(np.linalg.matrix_rank(F)) < F.shape[0]:
        # Rank-deficient (e.g. 29 trials for 38 parameters): det F is 0 in exact arithmetic,
        # while slogdet of the round-off eigenvalues returns an arbitrary sign and size.
        return float(alpha)
    sign, logdet = np.linalg.slogdet(F)
    if sign <= 0 or not np.isfinite(logdet):
        return float(alpha)  # a non-positive determinant counts as 0
    # alpha / (exp(logdet) + 1) without overflow
    return float(alpha * np.exp(-np.logaddexp(0.0, logdet)))


def _full_rank(M: np.ndarray) -> bool:
    return int(np.linalg.matrix_rank(M)) == M.shape[0]


def enac(dlogpi, rewards, *, baseline: str = "constant", alpha: float = 0.01, regulariser: str = "paper") -> ENACResult:
    """Episodic natural actor-critic gradient, optionally regularised.

    Parameters
    ----------
    dlogpi : array_like, shape (n_trials, horizon, n_params)
    rewards : array_like, shape (n_trials, horizon)
    baseline : {"constant", "time-variant"}
        Listing 1 (one baseline J_0) or Listing 2 (one baseline per time step).
    alpha : float
        Regularisation strength; 0 is the paper's unregularised estimator.
    regulariser : {"paper", "fixed", "trace", "pinv"}
        How lam follows from alpha and F, see :func:`regularisation_weight`.

    Returns
    -------
    ENACResult

    Notes
    -----
    Listing 1, with F replaced by F + lam I throughout (eq. 64), sums over trials n::

        F = sum psi_n psi_n^T,  Phi = sum psi_n,  r = sum R_n,  g = sum psi_n R_n
        b = (1 + Phi^T (m F - Phi Phi^T)^-1 Phi) (r - Phi^T F^-1 g) / m
        w = F^-1 (g - Phi b)

    which is the ridge solution of min sum_n (R_n - psi_n.w - J)^2 + lam |w|^2
    with the baseline J unpenalised (eq. 66). Listing 2 uses the cumulative
    scores psi_{n,t} = sum_{k<=t} dlogpi[n, k] as regressors of r_{n,t} with one
    baseline per step (eq. 40-43). When F + lam I is singular (alpha = 0 or
    ``pinv``) the minimum-norm least-squares solution is returned, the baseline
    still unpenalised, so the estimate stays finite.

    References
    ----------
    Listings 1 and 2, eq. 29-31, 40-43 and 64-66 of the paper; J. Peters,
    "Machine learning of motor skills for robotics", PhD thesis, 2007.
    """
    dlogpi, rewards = _check_inputs(dlogpi, rewards)
    if baseline not in BASELINES:
        raise ValueError(f"baseline must be one of {BASELINES}, got {baseline!r}")
    m, horizon, d = dlogpi.shape

    if baseline == "constant":
        psi = dlogpi.sum(axis=1)  # (m, d)
        R = rewards.sum(axis=1)  # (m,)
        F = psi.T @ psi
        Phi = psi.sum(axis=0)[:, None]  # (d, 1)
        r = np.array([R.sum()])
        g = psi.T @ R
        rows, targets = psi[:, None, :], R[:, None]  # one baseline column
    else:
        psi_t = np.cumsum(dlogpi, axis=1)  # (m, H, d)
        F = np.einsum("nti,ntj->ij", psi_t, psi_t)
        Phi = psi_t.sum(axis=0).T  # (d, H)
        r = rewards.sum(axis=0)  # (H,)
        g = np.einsum("nti,nt->i", psi_t, rewards)
        rows, targets = psi_t, rewards

    lam = regularisation_weight(F, alpha, regulariser)
    rank = int(np.linalg.matrix_rank(F))
    with np.errstate(divide="ignore"):
        cond = float(np.linalg.cond(F)) if rank == d else float("inf")
    Freg = F + lam * np.eye(d)
    schur = m * Freg - Phi @ Phi.T

    if regulariser != "pinv" and _full_rank(Freg) and _full_rank(schur):
        Finv_g = np.linalg.solve(Freg, g)
        b = (np.eye(Phi.shape[1]) + Phi.T @ np.linalg.solve(schur, Phi)) @ (r - Phi.T @ Finv_g) / m
        w = np.linalg.solve(Freg, g - Phi @ b)
        method = "listing"
    else:
        # Least squares with the baseline unpenalised: centre each baseline's column group
        # (per trial for constant, per step for time-variant). With lam > 0 (F + lam I
        # numerically singular, e.g. huge scores) it stays the ridge solution, stacked as
        # an augmented least-squares problem; with lam = 0 it is the minimum-norm solution.
        centred = (rows - rows.mean(axis=0, keepdims=True)).reshape(-1, d)
        target_c = (targets - targets.mean(axis=0, keepdims=True)).reshape(-1)
        if lam > 0:
            centred = np.vstack([centred, np.sqrt(lam) * np.eye(d)])
            target_c = np.concatenate([target_c, np.zeros(d)])
            method = "ridge-lstsq"
        else:
            method = "lstsq"
        w = np.linalg.lstsq(centred, target_c, rcond=None)[0]
        b = (targets - rows @ w).mean(axis=0)

    base = float(b[0]) if baseline == "constant" else np.asarray(b, dtype=float)
    if not np.all(np.isfinite(w)):
        raise FloatingPointError("eNAC produced a non-finite gradient")
    quad = float(w @ F @ w) / m
    return ENACResult(w, base, lam, cond, rank, method, regulariser, float(alpha), quad)


def reinforce(dlogpi, rewards) -> ReinforceResult:
    """REINFORCE gradient with the per-component optimal baseline (eq. 16, 20, 24).

    Parameters
    ----------
    dlogpi : array_like, shape (n_trials, horizon, n_params)
    rewards : array_like, shape (n_trials, horizon)

    Returns
    -------
    ReinforceResult

    Notes
    -----
    With psi_n = sum_t dlogpi[n, t] and R_n = sum_t rewards[n, t]::

        b_i = sum_n psi_ni^2 R_n / sum_n psi_ni^2        (eq. 24)
        g_i = mean_n psi_ni (R_n - b_i)                  (eq. 20)

    A component whose score is zero in every trial gets b_i = 0 and g_i = 0.
    """
    dlogpi, rewards = _check_inputs(dlogpi, rewards)
    psi = dlogpi.sum(axis=1)
    R = rewards.sum(axis=1)
    sq = psi**2
    den = sq.sum(axis=0)
    b = np.divide(sq.T @ R, den, out=np.zeros_like(den), where=den > 0)
    g = (psi * (R[:, None] - b[None, :])).mean(axis=0)
    return ReinforceResult(g, b)
