"""Policy-gradient estimators: REINFORCE (eq. 24), eNAC (Listings 1-2), regularisation (eq. 64-66).

All estimators are pure functions on arrays:

``dlogpi``  (n_trials, horizon, n_params): grad_theta log pi(a_t | x_t) per step,
            zero after an episode ended.
``rewards`` (n_trials, horizon): reward per step.

Glossary: psi_n = sum_t dlogpi[n, t] (the eligibility of trial n), R_n = sum_t rewards[n, t],
F = sum_n psi_n psi_n^T (Fisher information estimate, Listing 1), lam = regularisation weight.

Numerics: rank decisions and least-squares cutoffs are relative to the uncentred data
(m F + m lam I, the group means of the scores), never to a matrix that may itself be pure
round-off, and every intermediate is checked: an estimate that overflows float64 raises
``FloatingPointError`` (non-finite *inputs* raise ``ValueError``) and no LAPACK routine is
ever handed a non-finite array.

One module of about 450 lines on purpose: its job is the gradient estimate of one batch of
trials (eNAC, eq. 60-65, and REINFORCE with its baseline), and both share the input checks, the
overflow guard and the rank rules above; the step rules that use the estimates are
:mod:`zpolicy.step_rules`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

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
        F + lam I or the Schur complement is numerically singular). Both least-squares
        methods drop directions below the rounding error of the centred rows.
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


def _check_inputs(dlogpi: ArrayLike, rewards: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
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


_EPS = np.finfo(float).eps


class _Overflow:
    """Raises FloatingPointError naming the first non-finite intermediate, with the size of the data."""

    def __init__(self, estimator: str, dlogpi: np.ndarray, rewards: np.ndarray):
        self.estimator, self.dlogpi, self.rewards = estimator, dlogpi, rewards

    def check(self, what: str, value: ArrayLike) -> None:
        if np.all(np.isfinite(value)):
            return
        with np.errstate(over="ignore", invalid="ignore"):
            score = float(np.max(np.abs(self.dlogpi.sum(axis=1))))
            ret = float(np.max(np.abs(self.rewards.sum(axis=1))))
        raise FloatingPointError(
            f"{self.estimator} overflowed: {what} is not finite (largest |score| psi_n = {score:.3g}, "
            f"largest |return| R_n = {ret:.3g}); the scores or rewards are too large for float64"
        )


def _centring_error(rows: np.ndarray) -> float:
    """Bound on the 2-norm of the rounding error of ``rows - rows.mean(axis=0)``, rows reshaped to (-1, d).

    The mean of m numbers summed in sequence is off by at most m eps mean_n |x_n| (first order),
    and that error repeats in each of the m rows it is subtracted from, so the error matrix has
    Frobenius norm <= m^(3/2) eps |mean_n |rows_n||_F. A centred matrix (or a direction of it)
    below this size cannot be told from zero: e.g. identical trials centre to round-off.
    """
    m = rows.shape[0]
    return float(m * np.sqrt(m) * _EPS * np.linalg.norm(np.abs(rows).mean(axis=0)))


def _lstsq_rcond(A: np.ndarray, floor: float) -> float | None:
    """``rcond`` for ``np.linalg.lstsq(A, ...)``: treat singular values <= max(lstsq's default, floor) as 0.

    lstsq's own default (eps * max(A.shape), relative to sigma_max(A)) is returned unchanged
    whenever it is the larger cutoff, so such calls are bit for bit those with ``rcond=None``.
    ``floor`` is an absolute cutoff, converted to lstsq's relative one. None when every
    singular value is below it: the least-squares solution is then 0.
    """
    default = _EPS * max(A.shape)
    fro = np.linalg.norm(A)  # sigma_max in [fro / sqrt(min(A.shape)), fro]: decide without an SVD if possible
    if floor <= default * fro / np.sqrt(min(A.shape)):
        return default
    smax = float(np.linalg.norm(A, 2))
    if smax <= floor:
        return None
    return max(default, floor / smax)


def _schur_regular(centred: np.ndarray, lam: float, m: int, tol: float) -> bool:
    """The exact Schur complement m (C^T C + lam I) has its smallest eigenvalue above ``tol``.

    C = ``centred``; its smallest singular value comes from C itself, so an exactly singular C
    (identical trials) is seen even where the computed Schur complement is all round-off.
    """
    if m * lam > tol:
        return True  # the ridge alone keeps it above tol
    s = np.linalg.svd(centred, compute_uv=False)
    smin = s[-1] if s.size == centred.shape[1] else 0.0
    return bool(m * (smin**2 + lam) > tol)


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

    Raises
    ------
    ValueError
        If ``regulariser`` is unknown, ``alpha`` is negative or not finite, or F is not finite.
        For ``trace`` lam may be inf when F's trace overflows (:func:`enac` then raises
        ``FloatingPointError``).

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
    if not np.all(np.isfinite(F)):
        raise ValueError("F contains NaN or inf")
    return _regularisation_weight(F, alpha, regulariser, None)


def _regularisation_weight(F: np.ndarray, alpha: float, regulariser: str, rank: int | None) -> float:
    """:func:`regularisation_weight` of checked arguments; ``rank`` is F's if the caller has it."""
    if regulariser == "pinv" or alpha == 0:
        return 0.0
    if regulariser == "fixed":
        return float(alpha)
    if regulariser == "trace":
        return float(alpha * np.trace(F) / F.shape[0])
    if (int(np.linalg.matrix_rank(F)) if rank is None else rank) < F.shape[0]:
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


def _rank_and_cond(F: np.ndarray) -> tuple[int, float]:
    """``matrix_rank(F)`` and ``cond(F)`` (inf when rank-deficient) from one SVD, as numpy computes each."""
    s = np.linalg.svd(F, compute_uv=False)
    rank = int(np.count_nonzero(s > s.max(initial=0) * (max(F.shape) * _EPS)))
    if rank < F.shape[0]:
        return rank, float("inf")
    with np.errstate(all="ignore"):
        cond = s[0] / s[-1]
    return rank, float(np.inf if np.isnan(cond) else cond)


def enac(dlogpi: ArrayLike, rewards: ArrayLike, *, baseline: str = "constant", alpha: float = 0.01,
         regulariser: str = "paper") -> ENACResult:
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

    Raises
    ------
    ValueError
        If the shapes disagree, there are fewer than 2 trials, ``dlogpi`` or ``rewards`` hold
        NaN or inf, or an option is unknown or out of range.
    FloatingPointError
        If the estimate overflows float64 although the inputs are finite: any of the scores
        psi, the returns R, F, Phi, r, g, lam, F + lam I, the Schur complement, the centred
        rows, the solution, the baseline, |w| or the Fisher quadratic is not finite. The
        message names the first such quantity and gives the largest |psi_n| and |R_n|. No
        LAPACK routine is called on a non-finite array.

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

    Which path is taken, and what least squares truncates, is decided against the
    data rather than against matrices that may be pure round-off. The Schur
    complement S = m (F + lam I) - Phi Phi^T = m (C^T C + lam I), with C the rows
    centred per baseline, counts as singular when its computed smallest singular
    value or its exact smallest eigenvalue m (s_min(C)^2 + lam) is at most
    d eps |m (F + lam I)|_2, the round-off of the matrix S is computed from. Least
    squares drops the singular values up to the larger of lstsq's default cutoff
    (eps max(shape) sigma_max) and the rounding error of the centring itself,
    m^(3/2) eps |mean_n |rows_n||_F; if the whole centred design is below it, w = 0.
    So identical trials give w = 0 and the baseline R, as in exact arithmetic.

    References
    ----------
    Listings 1 and 2, eq. 29-31, 40-43 and 64-66 of the paper; J. Peters,
    "Machine learning of motor skills for robotics", PhD thesis, 2007.
    """
    dlogpi, rewards = _check_inputs(dlogpi, rewards)
    if baseline not in BASELINES:
        raise ValueError(f"baseline must be one of {BASELINES}, got {baseline!r}")
    overflow = _Overflow("eNAC", dlogpi, rewards)
    with np.errstate(over="ignore", invalid="ignore"):  # every result is checked by `overflow`
        return _enac(dlogpi, rewards, baseline, alpha, regulariser, overflow)


def _enac(dlogpi: np.ndarray, rewards: np.ndarray, baseline: str, alpha: float, regulariser: str,
          overflow: _Overflow) -> ENACResult:
    m, horizon, d = dlogpi.shape
    if baseline == "constant":
        psi = dlogpi.sum(axis=1)  # (m, d)
        R = rewards.sum(axis=1)  # (m,)
        overflow.check("the summed score psi_n", psi)
        overflow.check("the return R_n", R)
        F = psi.T @ psi
        Phi = psi.sum(axis=0)[:, None]  # (d, 1)
        r = np.array([R.sum()])
        g = psi.T @ R
        rows, targets = psi[:, None, :], R[:, None]  # one baseline column
    else:
        psi_t = np.cumsum(dlogpi, axis=1)  # (m, H, d)
        overflow.check("the cumulative score psi_(n,t)", psi_t)
        F = np.einsum("nti,ntj->ij", psi_t, psi_t)
        Phi = psi_t.sum(axis=0).T  # (d, H)
        r = rewards.sum(axis=0)  # (H,)
        g = np.einsum("nti,nt->i", psi_t, rewards)
        rows, targets = psi_t, rewards
    overflow.check("the Fisher estimate F", F)
    overflow.check("the score sum Phi", Phi)
    overflow.check("the reward sum r", r)
    overflow.check("the score-return product g", g)

    if regulariser not in REGULARISERS:
        raise ValueError(f"regulariser must be one of {REGULARISERS}, got {regulariser!r}")
    if not (np.isfinite(alpha) and alpha >= 0):
        raise ValueError(f"alpha must be finite and >= 0, got {alpha}")
    rank, cond = _rank_and_cond(F)  # F is finite (checked above)
    lam = _regularisation_weight(F, alpha, regulariser, rank)
    overflow.check("the regularisation weight lam", lam)
    Freg = F + lam * np.eye(d)
    overflow.check("F + lam I", Freg)
    scaled = m * Freg
    schur = scaled - Phi @ Phi.T
    overflow.check("the Schur complement m (F + lam I) - Phi Phi^T", schur)
    # Centred rows: the least-squares design with the baseline columns projected out (the
    # group of each baseline: the trials for constant, the trials at one step for time-variant).
    centred = (rows - rows.mean(axis=0, keepdims=True)).reshape(-1, d)
    target_c = (targets - targets.mean(axis=0, keepdims=True)).reshape(-1)
    overflow.check("the centred scores", centred)
    overflow.check("the centred returns", target_c)

    # The listing divides by the Schur complement, formed by cancellation: its round-off is
    # relative to m (F + lam I), not to itself (for identical trials it is all round-off). So it
    # counts as regular only if both its computed smallest singular value and its exact smallest
    # eigenvalue m (s_min(C)^2 + lam), C the centred rows, exceed d eps |m (F + lam I)|.
    tol = d * _EPS * np.linalg.norm(scaled, 2)
    if (regulariser != "pinv" and _full_rank(Freg) and int(np.linalg.matrix_rank(schur, tol=tol)) == d
            and _schur_regular(centred, lam, m, tol)):
        Finv_g = np.linalg.solve(Freg, g)
        overflow.check("the solution (F + lam I)^-1 g", Finv_g)
        b = (np.eye(Phi.shape[1]) + Phi.T @ np.linalg.solve(schur, Phi)) @ (r - Phi.T @ Finv_g) / m
        overflow.check("the baseline", b)
        rhs = g - Phi @ b
        overflow.check("g - Phi b", rhs)
        w = np.linalg.solve(Freg, rhs)
        method = "listing"
    else:
        # Least squares with the baseline unpenalised, on the centred rows. With lam > 0 (F + lam I
        # numerically singular, e.g. huge scores) it stays the ridge solution, stacked as an
        # augmented least-squares problem; with lam = 0 it is the minimum-norm solution.
        # Directions below the rounding error of the centring are dropped: they cannot be told from 0.
        if lam > 0:
            centred = np.vstack([centred, np.sqrt(lam) * np.eye(d)])
            target_c = np.concatenate([target_c, np.zeros(d)])
            method = "ridge-lstsq"
        else:
            method = "lstsq"
        rcond = _lstsq_rcond(centred, _centring_error(rows))
        w = np.zeros(d) if rcond is None else np.linalg.lstsq(centred, target_c, rcond=rcond)[0]
        overflow.check("the least-squares solution w", w)
        b = (targets - rows @ w).mean(axis=0)

    overflow.check("the gradient w", w)
    overflow.check("the baseline", b)
    overflow.check("the gradient's norm |w|", np.linalg.norm(w))
    base = float(b[0]) if baseline == "constant" else np.asarray(b, dtype=float)
    quad = float(w @ F @ w) / m
    overflow.check("the Fisher quadratic w^T F w / m", quad)
    return ENACResult(w, base, lam, cond, rank, method, regulariser, float(alpha), quad)


def reinforce(dlogpi: ArrayLike, rewards: ArrayLike) -> ReinforceResult:
    """REINFORCE gradient with the per-component optimal baseline (eq. 16, 20, 24).

    Parameters
    ----------
    dlogpi : array_like, shape (n_trials, horizon, n_params)
    rewards : array_like, shape (n_trials, horizon)

    Returns
    -------
    ReinforceResult

    Raises
    ------
    ValueError
        If the shapes disagree, there are fewer than 2 trials, or ``dlogpi`` or ``rewards``
        hold NaN or inf.
    FloatingPointError
        If the estimate overflows float64 although the inputs are finite: any of psi_n, R_n,
        sum_n psi_ni^2, sum_n psi_ni^2 R_n, the baseline, the gradient or its norm is not finite.
        The message names the first such quantity and gives the largest |psi_n| and |R_n|.

    Notes
    -----
    With psi_n = sum_t dlogpi[n, t] and R_n = sum_t rewards[n, t]::

        b_i = sum_n psi_ni^2 R_n / sum_n psi_ni^2        (eq. 24)
        g_i = mean_n psi_ni (R_n - b_i)                  (eq. 20)

    A component whose score is zero in every trial gets b_i = 0 and g_i = 0.
    """
    dlogpi, rewards = _check_inputs(dlogpi, rewards)
    overflow = _Overflow("REINFORCE", dlogpi, rewards)
    with np.errstate(over="ignore", invalid="ignore"):  # every result is checked by `overflow`
        psi = dlogpi.sum(axis=1)
        R = rewards.sum(axis=1)
        overflow.check("the summed score psi_n", psi)
        overflow.check("the return R_n", R)
        sq = psi**2
        den = sq.sum(axis=0)
        num = sq.T @ R
        overflow.check("the squared score sum sum_n psi_ni^2", den)
        overflow.check("the weighted return sum sum_n psi_ni^2 R_n", num)
        b = np.divide(num, den, out=np.zeros_like(den), where=den > 0)
        overflow.check("the baseline", b)
        g = (psi * (R[:, None] - b[None, :])).mean(axis=0)
        overflow.check("the gradient", g)
        overflow.check("the gradient's norm |g|", np.linalg.norm(g))
    return ReinforceResult(g, b)
