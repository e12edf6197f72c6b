"""Full-state linear feedback on any MuJoCo plant whose state is (qpos, qvel) with ``nq == nv``.

The configured plants' references (:class:`~zpolicy.plants.model.ModelPlant`, hinges and slides):
:func:`full_state_lqr` designs the discrete LQR on the plant's linearisation
(:func:`zpolicy.analysis.linearise_plant`), :func:`linear_feedback_episodes` runs u = -K (s - s0)
noise-free in one lockstep batch and :func:`state_gain_perturbation` measures its fragility under
random relative errors of its gain, as :func:`zpolicy.references.gain_perturbation` does for the
cart-pole (whose own episodes these equal, gain for gain).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np
from numpy.typing import ArrayLike

from .references import PerturbationResult, _check_count, _check_relative, _repeat, _summarise

if TYPE_CHECKING:
    import control

    from .plants.base import MujocoPlant

__all__ = ["full_state_lqr", "linear_feedback_episodes", "state_gain_perturbation"]


def full_state_lqr(plant_ss: control.StateSpace, q: ArrayLike, r: float) -> np.ndarray:
    """The discrete LQR gain K (u = -K s) of a linearised plant with one input.

    Parameters
    ----------
    plant_ss : control.StateSpace
        Discrete time (``dt`` > 0), one input; from :func:`zpolicy.analysis.linearise_plant`.
    q : array_like, shape (n_states,)
        Diagonal state weights, finite, >= 0.
    r : float
        Control weight, finite, > 0.

    Returns
    -------
    ndarray, shape (n_states,)

    Raises
    ------
    ValueError
        If the weights are malformed, or the Riccati equation has no stabilising solution.
    """
    import control

    A, B = np.asarray(plant_ss.A, dtype=float), np.asarray(plant_ss.B, dtype=float)
    if B.shape != (A.shape[0], 1):
        raise ValueError(f"full_state_lqr needs one input, the linearisation has B of shape {B.shape}")
    q = np.asarray(q, dtype=float)
    if q.shape != (A.shape[0],) or not np.all(np.isfinite(q)) or q.min() < 0:
        raise ValueError(f"q must be {A.shape[0]} finite weights >= 0 (one per state), got {q.tolist()}")
    # cast: numpy's isscalar is typed a TypeGuard, which would narrow the float to numpy's scalars
    if isinstance(r, bool) or not (np.isscalar(cast(float, r)) and np.isfinite(r) and r > 0):
        raise ValueError(f"r must be finite and > 0, got {r!r}")
    try:
        K, _, _ = control.dlqr(A, B, np.diag(q), np.array([[float(r)]]))
    except (ValueError, np.linalg.LinAlgError) as err:  # python-control's message for an unstabilisable pair
        raise ValueError(f"no discrete LQR for these weights: {err}") from None
    return np.asarray(K, dtype=float).ravel()


def linear_feedback_episodes(plant: MujocoPlant, K: ArrayLike, starts: ArrayLike, horizon: int,
                             point: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Noise-free episodes of u = -K (s - point) on the full state s = (qpos, qvel), from each start row.

    Parameters
    ----------
    plant : MujocoPlant
        Its batch's ``state()`` is (qpos, qvel); ``nq == nv`` (so a tangent-space gain, such as
        :func:`full_state_lqr`'s on :func:`zpolicy.analysis.linearise_plant`, applies to qpos).
    K : array_like, shape (n,) or (N, n)
        One gain for every start, or one row per start row (n = nq + nv).
    starts : array_like, shape (N, n)
    horizon : int
        >= 1.
    point : array_like, shape (n,)
        The operating point the gain was designed at (the linearisation's).

    Returns
    -------
    returns : ndarray, shape (N,)
        The plant's rewards summed; after the episode ends every remaining step counts its fill reward.
    failed : ndarray of bool, shape (N,)
    final_state : ndarray, shape (N, n)
        State at the end of the episode (its failure), or after the last step.

    Raises
    ------
    ValueError
        If an argument has the wrong shape or value, or the plant has ``nq != nv``.
    """
    model = plant.model
    n = model.nq + model.nv
    if model.nq != model.nv:
        raise ValueError(f"full-state feedback needs nq == nv (hinge and slide joints), the model has nq={model.nq}, "
                         f"nv={model.nv}")
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    if starts.ndim != 2 or starts.shape[1] != n or not np.all(np.isfinite(starts)):
        raise ValueError(f"starts must be finite rows of {n} values (qpos, qvel), got shape {starts.shape}")
    m = starts.shape[0]
    K = np.asarray(K, dtype=float)
    if K.shape == (n,):
        K = np.broadcast_to(K, (m, n))
    if K.shape != (m, n) or not np.all(np.isfinite(K)):
        raise ValueError(f"K must be finite, ({n},) or ({m}, {n}) (one row per start), got shape {K.shape}")
    point = np.asarray(point, dtype=float)
    if point.shape != (n,) or not np.all(np.isfinite(point)):
        raise ValueError(f"point must be {n} finite values (qpos, qvel), got {point.tolist()}")
    horizon = _check_count(horizon, "horizon", 1)
    batch = plant.batch(m)
    batch.reset(starts)
    total = np.zeros(m)
    active = np.ones(m, dtype=bool)
    failed = np.zeros(m, dtype=bool)
    final = np.zeros((m, n))
    for _t in range(horizon):
        u = -np.einsum("ij,ij->i", batch.state() - point, K)
        batch.apply(np.where(active, u, 0.0))
        out = batch.outcome()
        total += np.where(active, out.reward, out.fill)
        ended = active & out.done
        final[ended] = batch.state()[ended]
        failed |= ended & out.failed
        active &= ~out.done
    final[active] = batch.state()[active]
    return total, failed, final


def state_gain_perturbation(plant: MujocoPlant, K: ArrayLike, point: ArrayLike, start: ArrayLike, horizon: int,
                            relative: float, n_draws: int = 200,
                            seed: int | np.random.SeedSequence | np.random.Generator = 0) -> PerturbationResult:
    """Returns of u = -(K * (1 + relative * z)) (s - point), z ~ N(0, 1) per gain entry and draw, from ``start``.

    :func:`gain_perturbation` for any plant :func:`linear_feedback_episodes` runs; the arguments are
    theirs, ``start`` one state row.
    """
    K = np.asarray(K, dtype=float)
    if K.ndim != 1:
        raise ValueError(f"K must be one gain row, got shape {K.shape}")
    start = np.asarray(start, dtype=float)
    if start.ndim != 1:
        raise ValueError(f"start must be one state vector, got shape {start.shape}")
    relative = _check_relative(relative)
    n_draws = _check_count(n_draws, "n_draws", 1)
    z = np.random.default_rng(seed).standard_normal((n_draws, K.size))
    returns, failed, _ = linear_feedback_episodes(plant, K * (1.0 + relative * z), _repeat(start, n_draws), horizon,
                                                  point)
    return _summarise(relative, returns, failed)
