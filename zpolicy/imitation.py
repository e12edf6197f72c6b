"""Initial parameters by imitating one demonstration (eq. 55-58, teacher forcing)."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .exploration import regressor_rows
from .policy import ZPolicy

__all__ = ["ImitationResult", "UnstableImitationWarning", "fit_zpolicy"]


class UnstableImitationWarning(UserWarning):
    """The teacher-forced fit produced a policy with a pole on or outside the unit circle."""


@dataclass(frozen=True)
class ImitationResult:
    """Outcome of :func:`fit_zpolicy`.

    Attributes
    ----------
    policy : ZPolicy
    rank : int
        Rank of the regression matrix X of eq. 57 (below ``n_params`` the
        minimum-norm solution was taken).
    n_rows : int
    rms_teacher_forced : float
        RMS of Y - X theta (one-step prediction with the demonstrated outputs fed back).
    rms_free_run : float
        RMS of the policy run freely (its own outputs fed back) on the demonstrated
        inputs, against the demonstrated outputs; NaN where it blows up.
    stable : bool
    spectral_radius : float
    """

    policy: ZPolicy
    rank: int
    n_rows: int
    rms_teacher_forced: float
    rms_free_run: float
    stable: bool
    spectral_radius: float


def _segments(e: ArrayLike | Sequence[ArrayLike],
              a: ArrayLike | Sequence[ArrayLike]) -> list[tuple[np.ndarray, np.ndarray]]:
    if isinstance(e, (list, tuple)) or isinstance(a, (list, tuple)):
        if not isinstance(e, (list, tuple)) or not isinstance(a, (list, tuple)):
            raise ValueError("e and a must both be arrays or both be lists of segments")
        if len(e) != len(a):
            raise ValueError(f"e has {len(e)} segments but a has {len(a)}")
        if len(e) == 0:
            raise ValueError("no segments given")
        pairs = list(zip(e, a))
    else:
        pairs = [(e, a)]
    out = []
    for k, (ek, ak) in enumerate(pairs):
        ek = np.asarray(ek, dtype=float)
        ak = np.asarray(ak, dtype=float)
        if ek.ndim != 1 or ak.ndim != 1:
            raise ValueError(f"segment {k}: e and a must be one-dimensional, got shapes {ek.shape} and {ak.shape}")
        if ek.shape != ak.shape:
            raise ValueError(f"segment {k}: e has length {ek.size} but a has length {ak.size}")
        if not np.all(np.isfinite(ek)):
            raise ValueError(f"segment {k}: e contains NaN or inf")
        if not np.all(np.isfinite(ak)):
            raise ValueError(f"segment {k}: a contains NaN or inf")
        out.append((ek, ak))
    return out


def fit_zpolicy(e: ArrayLike | Sequence[ArrayLike], a: ArrayLike | Sequence[ArrayLike], degree: int,
                ridge: float = 0.0, *, rcond: float | None = None) -> ImitationResult:
    """Fit a z-policy to a demonstration by teacher-forced least squares.

    Parameters
    ----------
    e : array_like, shape (horizon,), or list of such arrays
        Controller input of the demonstration (one segment or several).
    a : array_like, same shapes as ``e``
        Demonstrated controller output.
    degree : int
        The degree m >= 1; the fit has 2*m - 1 parameters.
    ridge : float
        Tikhonov weight on |theta|^2; 0 gives (minimum-norm) least squares.
    rcond : float, optional
        Cut-off for small singular values, as ``numpy.linalg.lstsq``.

    Returns
    -------
    ImitationResult

    Raises
    ------
    ValueError
        Degree < 1, NaN or inf in the data, mismatched lengths, or fewer
        regression rows than parameters.

    Warns
    -----
    UnstableImitationWarning
        When the fitted policy has a pole on or outside the unit circle.

    Notes
    -----
    Every step t of a segment gives one equation 55,
    a(t) = [e(t+1-m) .. e(t), a(t+1-m) .. a(t-1)] . theta, with the
    demonstrated outputs fed back (teacher forcing) and zeros before the
    segment starts, as the zero initial state of the policy. Stacking them
    gives X theta = Y (eq. 56-58), solved by ``lstsq`` (minimum norm if X is
    rank-deficient) or by the ridge normal equations.

    References
    ----------
    Eq. 55-58 of the paper.
    """
    if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)) or degree < 1:
        raise ValueError(f"degree must be an int >= 1, got {degree!r}")
    if not (np.isfinite(ridge) and ridge >= 0):
        raise ValueError(f"ridge must be finite and >= 0, got {ridge}")
    segments = _segments(e, a)
    d = 2 * int(degree) - 1
    X = np.concatenate([regressor_rows(ek, ak, degree) for ek, ak in segments])
    Y = np.concatenate([ak for _, ak in segments])
    if X.shape[0] < d:
        raise ValueError(
            f"need at least {d} demonstrated steps for degree {degree} (2*degree-1 parameters), got {X.shape[0]}"
        )
    rank = int(np.linalg.matrix_rank(X))
    if ridge > 0:
        theta = np.linalg.solve(X.T @ X + ridge * np.eye(d), X.T @ Y)
    else:
        theta = np.linalg.lstsq(X, Y, rcond=rcond)[0]
    policy = ZPolicy(theta, degree)
    rms_tf = float(np.sqrt(np.mean((Y - X @ theta) ** 2)))
    with np.errstate(over="ignore", invalid="ignore"):
        free = np.concatenate([policy.filter(ek) for ek, _ in segments])
        rms_free = float(np.sqrt(np.mean((free - Y) ** 2)))
    if not np.isfinite(rms_free):
        rms_free = float("nan")
    radius = policy.spectral_radius()
    stable = radius < 1.0
    if not stable:
        warnings.warn(
            f"imitated z-policy of degree {degree} is unstable (largest pole magnitude {radius:.4f})",
            UnstableImitationWarning,
            stacklevel=2,
        )
    return ImitationResult(policy, rank, X.shape[0], rms_tf, rms_free, stable, radius)
