"""Rational z-transform policies (z-policies) of the paper's eq. 50-51.

The one place where the paper's parameter order (eq. 55) is converted into
the ``scipy.signal.lfilter`` convention is :func:`theta_to_ba` (and its
inverse :func:`ba_to_theta`); everything else works on ``b, a``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np
from numpy.typing import ArrayLike

# python-control is the optional `analysis` extra, imported by to_tf only; scipy.signal is slow to import,
# imported by filter and to_dlti when called
if TYPE_CHECKING:
    import control
    from scipy import signal

__all__ = [
    "ZPolicy",
    "BatchedFilter",
    "theta_to_ba",
    "ba_to_theta",
    "n_params",
    "spectral_radius",
]


def n_params(degree: int) -> int:
    """Number of parameters of a z-policy of ``degree`` m: ``2*m - 1``."""
    _check_degree(degree)
    return 2 * int(degree) - 1


def _check_degree(degree: object) -> None:
    if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)):
        raise TypeError(f"degree must be an int, got {degree!r} ({type(degree).__name__})")
    if degree < 1:
        raise ValueError(f"degree must be >= 1, got {degree}")


def _check_theta(theta: ArrayLike, degree: int) -> np.ndarray:
    theta = np.asarray(theta, dtype=float)
    d = n_params(degree)
    if theta.ndim < 1 or theta.shape[-1] != d:
        raise ValueError(
            f"theta must have {d} = 2*degree-1 entries on its last axis for degree {degree}, "
            f"got shape {theta.shape}"
        )
    if not np.all(np.isfinite(theta)):
        raise ValueError("theta contains NaN or inf")
    return theta


def theta_to_ba(theta: ArrayLike, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Convert the paper's theta (eq. 55) into ``lfilter`` coefficients.

    Parameters
    ----------
    theta : array_like, shape (..., 2*degree - 1)
        ``theta[..., :m]`` weight the inputs e(t+1-m) .. e(t) (oldest first);
        ``theta[..., m:]`` weight the past outputs a(t+1-m) .. a(t-1).
    degree : int
        The degree m >= 1.

    Returns
    -------
    b : ndarray, shape (..., m)
        Numerator in powers of z^-1: ``b[k]`` multiplies e(t-k).
    a : ndarray, shape (..., m)
        Denominator in powers of z^-1 with ``a[0] == 1``.

    Notes
    -----
    Eq. 50 reads mu(z) = (theta_1 z^(1-m) + ... + theta_m) /
    (1 - theta_(m+1) z^(1-m) - ... - theta_(2m-1) z^-1), so
    ``b[k] = theta[m-1-k]`` and ``a[k] = -theta[2m-1-k]`` for k >= 1.
    """
    _check_degree(degree)
    theta = _check_theta(theta, degree)
    m = int(degree)
    b = theta[..., :m][..., ::-1].copy()
    a = np.empty(theta.shape[:-1] + (m,), dtype=float)
    a[..., 0] = 1.0
    if m > 1:
        a[..., 1:] = -theta[..., m:][..., ::-1]
    return b, a


def ba_to_theta(b: ArrayLike, a: ArrayLike) -> np.ndarray:
    """Inverse of :func:`theta_to_ba`; ``a[..., 0]`` must be 1 and ``len(b) == len(a)``."""
    b = np.asarray(b, dtype=float)
    a = np.asarray(a, dtype=float)
    if b.shape != a.shape or b.ndim < 1:
        raise ValueError(f"b and a must have the same shape (..., m), got {b.shape} and {a.shape}")
    if not np.allclose(a[..., 0], 1.0, rtol=0, atol=1e-12):
        raise ValueError("a[..., 0] must be 1 (normalise the denominator first)")
    m = b.shape[-1]
    theta = np.empty(b.shape[:-1] + (2 * m - 1,), dtype=float)
    theta[..., :m] = b[..., ::-1]
    if m > 1:
        theta[..., m:] = -a[..., 1:][..., ::-1]
    return theta


def spectral_radius(a: ArrayLike) -> np.ndarray:
    """Largest pole magnitude of each denominator ``a`` (shape (..., m)); 0 for m == 1."""
    a = np.asarray(a, dtype=float)
    if a.ndim < 1:
        raise ValueError("a must have shape (..., m), got a scalar")
    lead = a.shape[:-1]
    flat = a.reshape(-1, a.shape[-1])
    m = flat.shape[-1]
    if m == 1:
        return np.zeros(lead)
    # Companion matrices of the monic denominators, eigenvalues in one batched call.
    comp = np.zeros((flat.shape[0], m - 1, m - 1))
    comp[:, 0, :] = -flat[:, 1:]
    if m > 2:
        comp[:, 1:, :-1] = np.eye(m - 2)
    radius = np.abs(np.linalg.eigvals(comp)).max(axis=-1)
    return radius.reshape(lead)


@dataclass(frozen=True, eq=False)
class ZPolicy:
    """A z-policy mu(z) = B(z)/A(z) of degree m (eq. 50-51), an immutable value.

    Parameters
    ----------
    theta : array_like, shape (2*degree - 1,)
        Parameters in the paper's order (eq. 55), see :func:`theta_to_ba`.
    degree : int
        The degree m >= 1.

    Notes
    -----
    With ``b, a = theta_to_ba(theta, degree)`` the output follows the
    difference equation of ``scipy.signal.lfilter``::

        a[0]*y(t) = b[0]*e(t) + ... + b[m-1]*e(t-m+1)
                    - a[1]*y(t-1) - ... - a[m-1]*y(t-m+1)

    which is eq. 55: y(t) = sum_i theta_i e(t+i-m) + sum_i theta_(m+i) y(t+i-m).

    Examples
    --------
    >>> p = ZPolicy([0.0, 1.0, 0.5], degree=2)   # y(t) = e(t) + 0.5 y(t-1)
    >>> p.filter([1.0, 0.0, 0.0]).tolist()
    [1.0, 0.5, 0.25]
    """

    theta: np.ndarray
    degree: int

    def __post_init__(self) -> None:
        _check_degree(self.degree)
        theta = np.asarray(self.theta, dtype=float)
        if theta.ndim != 1:
            raise ValueError(f"theta must be one-dimensional, got shape {theta.shape}")
        theta = _check_theta(theta, self.degree).copy()
        theta.setflags(write=False)
        object.__setattr__(self, "theta", theta)
        object.__setattr__(self, "degree", int(self.degree))

    @property
    def n_params(self) -> int:
        return 2 * self.degree - 1

    @property
    def b(self) -> np.ndarray:
        return theta_to_ba(self.theta, self.degree)[0]

    @property
    def a(self) -> np.ndarray:
        return theta_to_ba(self.theta, self.degree)[1]

    def with_theta(self, theta: ArrayLike) -> ZPolicy:
        """A new policy of the same degree with parameters ``theta``."""
        return ZPolicy(cast(np.ndarray, theta), self.degree)  # ZPolicy converts and checks theta

    def filter(self, e: ArrayLike, axis: int = -1) -> np.ndarray:
        """Output for input ``e`` along ``axis`` from zero initial state, ``lfilter(b, a, e)``."""
        from scipy import signal

        e = np.asarray(e, dtype=float)
        return signal.lfilter(self.b, self.a, e, axis=axis)

    def poles(self) -> np.ndarray:
        """Roots of A(z) z^(m-1), i.e. ``numpy.roots(a)`` (m-1 of them)."""
        return np.roots(self.a) if self.degree > 1 else np.zeros(0, dtype=complex)

    def zeros(self) -> np.ndarray:
        """Roots of B(z) z^(m-1), i.e. ``numpy.roots(b)`` (leading zeros of b dropped)."""
        return np.roots(self.b)

    def spectral_radius(self) -> float:
        """Largest pole magnitude (0 for a pure FIR policy)."""
        poles = self.poles()
        return float(np.max(np.abs(poles))) if poles.size else 0.0

    def is_stable(self, margin: float = 0.0) -> bool:
        """True when every pole lies strictly inside the circle of radius ``1 - margin``."""
        return self.spectral_radius() < 1.0 - margin

    def to_dlti(self, dt: float) -> signal.dlti:
        """The policy as ``scipy.signal.dlti`` with sampling time ``dt``."""
        from scipy import signal

        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        # dlti takes coefficients in descending powers of z; b, a padded to equal length are.
        return signal.dlti(self.b, self.a, dt=dt)

    def to_tf(self, dt: float) -> control.TransferFunction:
        """The policy as a python-control ``TransferFunction`` with sampling time ``dt``."""
        import control

        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        return control.tf(self.b, self.a, dt)

    def __repr__(self) -> str:
        return f"ZPolicy(degree={self.degree}, theta={np.array2string(self.theta, precision=4)})"


class BatchedFilter:
    """State machines of N z-policies run in lockstep, each with its own theta.

    The realisation is the transposed direct form II of the paper's Fig. 1:
    with state s (length m-1) and input x,

        y      = b[0] x + s[0]
        s[i]   = b[i+1] x + s[i+1] - a[i+1] y_fb      (i < m-2)
        s[m-2] = b[m-1] x - a[m-1] y_fb

    where ``y_fb`` is the value fed back: the noise-free output y itself for
    the ``output`` exploration mode (then the machine equals ``lfilter``), the
    applied noisy output for the ``state`` mode.

    Parameters
    ----------
    theta : array_like, shape (n_trials, 2*degree - 1)
        One parameter vector per trial.
    degree : int
    """

    def __init__(self, theta: ArrayLike, degree: int):
        theta = _check_theta(np.atleast_2d(theta), degree)
        if theta.ndim != 2:
            raise ValueError(f"theta must be (n_trials, n_params), got shape {theta.shape}")
        self.degree = int(degree)
        self.b, self.a = theta_to_ba(theta, degree)
        self.n_trials = theta.shape[0]
        self.state = np.zeros((self.n_trials, max(self.degree - 1, 0)))

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Zero the state of all trials, or of those where ``mask`` is true."""
        if mask is None:
            self.state[:] = 0.0
        else:
            self.state[np.asarray(mask, bool)] = 0.0

    def output(self, x: ArrayLike) -> np.ndarray:
        """Noise-free output y(t) for input x(t), shape (n_trials,); the state is unchanged."""
        x = np.asarray(x, dtype=float)
        if self.degree == 1:
            return self.b[:, 0] * x
        return self.b[:, 0] * x + self.state[:, 0]

    def advance(self, x: ArrayLike, y_feedback: ArrayLike) -> None:
        """Shift the state after input x(t), feeding back ``y_feedback`` as output y(t)."""
        if self.degree == 1:
            return
        x = np.asarray(x, dtype=float)[:, None]
        y = np.asarray(y_feedback, dtype=float)[:, None]
        s = self.state
        new = self.b[:, 1:] * x - self.a[:, 1:] * y
        new[:, :-1] += s[:, 1:]
        self.state = new

    def step(self, x: ArrayLike) -> np.ndarray:
        """One noise-free step: ``y = output(x)``, then ``advance(x, y)``; returns y."""
        y = self.output(x)
        self.advance(x, y)
        return y
