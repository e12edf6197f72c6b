"""Gaussian exploration (eq. 44-48) and exact scores of recorded episodes.

Two ways exploration can enter a z-policy, chosen by ``mode``:

``"output"`` (default)
    The applied action is u(t) = mu(t) + eps(t) with eps ~ N(0, sigma^2), and the
    filter state runs on the noise-free mean mu. Then mu(t) depends on theta
    through the recursion, and d mu / d theta is produced by the derivative state
    machines of eq. 52 and 60-61, computed here for whole episodes with ``lfilter``.
``"state"``
    The applied (noisy) output is what the filter feeds back: the ARX form of
    eq. 55, mu(t) = x_t . theta with the regressor row x_t of eq. 57 built from
    the inputs and the *applied* past outputs, so d mu_t / d theta = x_t.

In both modes grad log pi(u_t) = eps_t / sigma^2 * d mu_t / d theta (eq. 48).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .policy import theta_to_ba

__all__ = [
    "MODES",
    "check_mode",
    "mean_gradient_output",
    "regressor_rows",
    "score",
    "lagged_score_sums",
    "gaussian_log_likelihood",
    "mean_output",
    "mean_state",
]

MODES = ("output", "state")


def check_mode(mode: str) -> str:
    if mode not in MODES:
        raise ValueError(f"exploration mode must be one of {MODES}, got {mode!r}")
    return mode


def _shift(x: np.ndarray, k: int) -> np.ndarray:
    """x delayed by k steps along the last axis, zeros shifted in."""
    if k == 0:
        return x
    out = np.zeros_like(x)
    out[..., k:] = x[..., :-k]
    return out


def mean_gradient_output(theta: ArrayLike, degree: int, e: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Noise-free output mu and its exact gradient d mu / d theta (``output`` mode).

    Parameters
    ----------
    theta : array_like, shape (2*degree - 1,)
    degree : int
    e : array_like, shape (n_trials, horizon)
        Filter input of each recorded episode, from zero initial state.

    Returns
    -------
    mu : ndarray, shape (n_trials, horizon)
        ``lfilter(b, a, e)``.
    dmu : ndarray, shape (n_trials, horizon, 2*degree - 1)

    Notes
    -----
    With mu = B/A e (eq. 52, 60-61): d mu / d b_k = z^-k (1/A) e and
    d mu / d a_k = -z^-k (1/A) mu. So two filterings through 1/A give every
    derivative as a delayed copy; theta[j] = b[m-1-j] and theta[m+i] = -a[m-1-i].
    """
    from scipy import signal

    b, a = theta_to_ba(theta, degree)
    e = np.atleast_2d(np.asarray(e, dtype=float))
    m = int(degree)
    mu = signal.lfilter(b, a, e, axis=-1)
    p = signal.lfilter([1.0], a, e, axis=-1)
    q = signal.lfilter([1.0], a, mu, axis=-1)
    dmu = np.empty(e.shape + (2 * m - 1,))
    for j in range(m):
        dmu[..., j] = _shift(p, m - 1 - j)
    for i in range(m - 1):
        dmu[..., m + i] = _shift(q, m - 1 - i)
    return mu, dmu


def regressor_rows(e: ArrayLike, fed_back: ArrayLike, degree: int) -> np.ndarray:
    """Regressor rows x_t of eq. 57 (``state`` mode gradient, teacher forcing).

    Parameters
    ----------
    e : array_like, shape (..., horizon)
        Inputs e(0..H-1); values before t = 0 are zero.
    fed_back : array_like, shape (..., horizon)
        Outputs a(0..H-1) that the filter feeds back.
    degree : int

    Returns
    -------
    rows : ndarray, shape (..., horizon, 2*degree - 1)
        ``rows[..., t, :] = [e(t+1-m) .. e(t), a(t+1-m) .. a(t-1)]``.
    """
    e = np.asarray(e, dtype=float)
    fed_back = np.asarray(fed_back, dtype=float)
    if e.shape != fed_back.shape:
        raise ValueError(f"e and fed_back must have the same shape, got {e.shape} and {fed_back.shape}")
    m = int(degree)
    rows = np.empty(e.shape + (2 * m - 1,))
    for j in range(m):
        rows[..., j] = _shift(e, m - 1 - j)
    for i in range(m - 1):
        rows[..., m + i] = _shift(fed_back, m - 1 - i)
    return rows


def mean_output(theta: ArrayLike, degree: int, e: ArrayLike) -> np.ndarray:
    """Noise-free mean of the ``output`` mode: ``lfilter(b, a, e)``."""
    from scipy import signal

    b, a = theta_to_ba(theta, degree)
    return signal.lfilter(b, a, np.asarray(e, dtype=float), axis=-1)


def mean_state(theta: ArrayLike, degree: int, e: ArrayLike, applied: ArrayLike) -> np.ndarray:
    """Mean of the ``state`` mode given the applied outputs: ``regressor_rows @ theta``."""
    return regressor_rows(e, applied, degree) @ np.asarray(theta, dtype=float)


def score(eps: ArrayLike, sigma: float, dmu: ArrayLike, alive: ArrayLike | None = None) -> np.ndarray:
    """Per-step score grad log pi = eps / sigma^2 * d mu / d theta (eq. 48).

    Parameters
    ----------
    eps : array_like, shape (n_trials, horizon)
        Exploration noise actually applied, u - mu.
    sigma : float
        Standard deviation of the exploration, > 0.
    dmu : array_like, shape (n_trials, horizon, n_params)
    alive : array_like of bool, shape (n_trials, horizon), optional
        Steps at which an action was taken; the score is exactly zero elsewhere, whatever
        ``dmu`` holds there (an unstable filter's derivatives may be inf).

    Returns
    -------
    ndarray, shape (n_trials, horizon, n_params)
    """
    if not sigma > 0:
        raise ValueError(f"sigma must be > 0, got {sigma}")
    eps = np.asarray(eps, dtype=float)
    dmu = np.asarray(dmu, dtype=float)
    if dmu.shape[:-1] != eps.shape:
        raise ValueError(f"dmu shape {dmu.shape} does not match eps shape {eps.shape} + (n_params,)")
    out = (eps / sigma**2)[..., None] * dmu
    if alive is not None:
        # where(), not a product: a diverging filter's inf times a dead step's 0 would be NaN
        out = np.where(np.asarray(alive, dtype=bool)[..., None], out, 0.0)
    return out


def lagged_score_sums(c: ArrayLike, sources: tuple[ArrayLike, ArrayLike], degree: int) -> np.ndarray:
    """psi = sum_t c_t * x_t over an episode, x_t the lagged rows of eq. 57, without the rows.

    Parameters
    ----------
    c : array_like, shape (n_trials, horizon)
        The per-step weight eps_t / sigma^2 (zero on steps not taken).
    sources : (array_like, array_like), each shape (n_trials, horizon)
        The two signals whose delayed copies make the rows: (p, q) of
        :func:`mean_gradient_output` in ``output`` mode, (e, fed back) in ``state`` mode.
        Values on steps not taken must be finite (they are multiplied by c = 0).
    degree : int

    Returns
    -------
    ndarray, shape (n_trials, 2*degree - 1)
        Bit for bit ``score(...).sum(axis=1)`` of the full (n_trials, horizon, n_params) tensor:
        the same products, summed over t in the same (sequential) order, in O(n_trials * n_params)
        memory instead of O(n_trials * horizon * n_params).

    Notes
    -----
    Row element j < m of step t is ``first[t - k]`` with lag k = m-1-j, and element m + i is
    ``second[t - k]`` with k = m-1-i (0 before t = 0). So every parameter's sum is a lagged
    dot product, sum_{t >= k} c_t first[t - k], over the leading axis of time-major arrays
    (``einsum("tn,tn->n")``, which accumulates in order t = k, k+1, ..., exactly as the sum over
    the tensor's time axis does; the terms before t = k are zeros there). The tests check the
    two bit for bit.
    """
    c = np.asarray(c, dtype=float)
    n, horizon = c.shape
    m = int(degree)
    c_t = np.ascontiguousarray(c.T)  # (horizon, n): reductions over axis 0 run in time order
    first, second = (np.ascontiguousarray(np.asarray(src, dtype=float).T) for src in sources)
    out = np.zeros((n, 2 * m - 1))
    for j in range(m):
        k = m - 1 - j
        if k < horizon:
            out[:, j] = np.einsum("tn,tn->n", c_t[k:], first[: horizon - k])
    for i in range(m - 1):
        k = m - 1 - i
        if k < horizon:
            out[:, m + i] = np.einsum("tn,tn->n", c_t[k:], second[: horizon - k])
    return out


def gaussian_log_likelihood(actions: ArrayLike, mu: ArrayLike, sigma: float,
                            alive: ArrayLike | None = None) -> np.ndarray:
    """log prod_t N(actions_t; mu_t, sigma^2) per trial, over the last axis (eq. 45)."""
    r = (np.asarray(actions, float) - np.asarray(mu, float)) / sigma
    ll = -0.5 * r**2 - np.log(sigma) - 0.5 * np.log(2 * np.pi)
    if alive is not None:
        ll = ll * np.asarray(alive, dtype=bool)
    return ll.sum(axis=-1)
