"""Reference controllers that the learned z-policies' eq. 67 return is measured against.

:func:`best_static_gain` searches the full-state gains u = -K s of the cart-pole
(s = (x, angle, x_dot, angle_dot)) for the best noise-free return from one start:
what a static state feedback with perfect velocity measurements can do, against
the z-policies' position-only inputs. :func:`gain_perturbation` and
:func:`parameter_perturbation` measure how fragile a controller is: the returns
of random relative perturbations of its gain or parameters.

The same for any MuJoCo plant with ``nq == nv`` (a configured
:class:`~zpolicy.plants.model.ModelPlant`): :mod:`zpolicy.state_feedback`.

All are pure functions of a plant, arrays and a seed; every episode of a
call runs in one lockstep batch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .controllers import SumController
from .plants.base import Plant
from .rollout import evaluate

if TYPE_CHECKING:  # the cart-pole's functions import it when called: parameter_perturbation runs without it
    from .plants.cartpole import CartPole

__all__ = ["StaticGainResult", "PerturbationResult", "best_static_gain", "gain_perturbation",
           "parameter_perturbation"]

N_GAINS = 4  # one per state entry (x, angle, x_dot, angle_dot)


@dataclass(frozen=True)
class StaticGainResult:
    """The best full-state gain a :func:`best_static_gain` search found.

    Attributes
    ----------
    gains : ndarray, shape (4,)
        K of u = -K s, s = (x, angle, x_dot, angle_dot).
    return_ : float
        Eq. 67 return of ``gains`` from the start, from one more episode after the search.
    failed : bool
        That episode failed.
    evaluations : int
        Episodes simulated in all (search, polish and the final episodes).
    generations : int
        Generations of differential evolution run.
    message : str
        The optimiser's reason for stopping.
    """

    gains: np.ndarray
    return_: float
    failed: bool
    evaluations: int
    generations: int
    message: str


@dataclass(frozen=True)
class PerturbationResult:
    """Returns of randomly perturbed copies of one controller, from one start.

    Attributes
    ----------
    relative : float
        Standard deviation of the relative perturbation of every entry.
    returns : ndarray, shape (n_draws,)
        Eq. 67 return of each perturbed controller.
    failed : ndarray of bool, shape (n_draws,)
        Its episode failed (left the limits, or the simulation or the filter diverged).
    median_return : float
    failure_fraction : float
        ``failed.mean()``, in [0, 1].
    """

    relative: float
    returns: np.ndarray
    failed: np.ndarray
    median_return: float
    failure_fraction: float


def best_static_gain(plant: CartPole, start: ArrayLike, horizon: int, bounds: ArrayLike, *,
                     seed: int | np.random.SeedSequence | np.random.Generator = 0, maxiter: int = 60, popsize: int = 15,
                     polish: bool = False, x0: ArrayLike | None = None) -> StaticGainResult:
    """The full-state gain K with the best noise-free eq. 67 return from ``start``.

    Differential evolution (Storn & Price 1997) over the box ``bounds``; each
    generation's whole population runs as one batch of episodes (per-row gains of
    :func:`zpolicy.plants.cartpole.state_feedback_episodes`).

    Parameters
    ----------
    plant : CartPole
    start : array_like, shape (2,) or (4,)
        (x, angle) at rest, or (x, angle, x_dot, angle_dot).
    horizon : int
        Control steps per episode, >= 1.
    bounds : array_like, shape (4, 2)
        (low, high) of each gain entry, finite, low < high.
    seed : int, numpy.random.SeedSequence or numpy.random.Generator
        Seeds the optimiser's ``rng``: the same seed gives the same search and result.
    maxiter : int
        Generations at most, >= 0 (0: the initial population only).
    popsize : int
        Population = ``popsize * 4`` gains (scipy's multiplier), >= 1.
    polish : bool
        Finish with L-BFGS-B as scipy does. On a step-count objective its finite-difference
        gradient is zero almost everywhere, so it costs episodes and rarely moves.
    x0 : array_like, shape (4,) or (1, 4), optional
        A gain put into the initial population (e.g. the LQR gain of
        :func:`zpolicy.plants.cartpole.discrete_lqr`); the result's return is then at
        least x0's. Must lie inside ``bounds``.

    Returns
    -------
    StaticGainResult

    Raises
    ------
    ValueError
        If an argument has the wrong shape or value; the message names it.

    Notes
    -----
    The return sum_t r_t with r_t in {0, -1} (eq. 67) counts steps outside the
    target region, so it is piecewise constant in K: its gradient is zero almost
    everywhere and undefined on the jumps. A population search that only compares
    returns needs neither, and the objective -return is minimised as it is.

    Ties: DE keeps a trial whose return equals its parent's, so a plateau of equal
    returns fills the final population. Among the final members with the best
    return, all are run once more from ``start`` (one batch) and the result is the
    one with the larger return, then the one that ends deepest inside the target
    region (smallest max(|x| / target_x, |angle| / target_angle) of the final state,
    the most margin before eq. 67 counts a step again), then the lowest population
    index. ``return_`` is that episode's return.

    References
    ----------
    Eq. 67 of the paper (reward and target region); R. Storn and K. Price,
    "Differential evolution", J. Global Optimization 11, 341-359, 1997.
    """
    from scipy import optimize

    from .plants.cartpole import state_feedback_episodes

    start = _check_start(start)
    horizon = _check_count(horizon, "horizon", 1)
    maxiter = _check_count(maxiter, "maxiter", 0)
    popsize = _check_count(popsize, "popsize", 1)
    bounds = np.asarray(bounds, dtype=float)
    if bounds.shape != (N_GAINS, 2):
        raise ValueError(f"bounds must be ({N_GAINS}, 2) rows (low, high), got shape {bounds.shape}")
    if not np.all(np.isfinite(bounds)) or not np.all(bounds[:, 0] < bounds[:, 1]):
        raise ValueError(f"bounds must be finite with low < high in every row, got {bounds.tolist()}")
    if x0 is not None:
        x0 = _check_gain(x0, "x0")
        if np.any(x0 < bounds[:, 0]) or np.any(x0 > bounds[:, 1]):
            raise ValueError(f"x0 must lie inside bounds {bounds.tolist()}, got {x0.tolist()}")

    evaluations = 0

    def negative_returns(gains_by_column: np.ndarray) -> np.ndarray:
        # vectorized=True: gains_by_column is (4, S), one candidate per column; returns (S,)
        nonlocal evaluations
        gains = np.ascontiguousarray(np.asarray(gains_by_column, dtype=float).reshape(N_GAINS, -1).T)
        evaluations += gains.shape[0]
        returns, _, _ = state_feedback_episodes(plant, gains, _repeat(start, gains.shape[0]), horizon)
        return -returns

    search = optimize.differential_evolution(
        negative_returns, bounds, maxiter=maxiter, popsize=popsize, polish=polish, x0=x0,
        rng=np.random.default_rng(seed), vectorized=True, updating="deferred")

    energies = np.asarray(search.population_energies)
    tied = np.flatnonzero(energies == energies.min())
    candidates = np.ascontiguousarray(np.asarray(search.population)[tied])
    returns, failed, final = state_feedback_episodes(plant, candidates, _repeat(start, tied.size), horizon)
    evaluations += tied.size
    params = plant.params
    depth = np.maximum(np.abs(final[:, 0]) / params.target_x, np.abs(final[:, 1]) / params.target_angle)
    best = np.lexsort((np.arange(tied.size), depth, -returns))[0]
    return StaticGainResult(gains=candidates[best].copy(), return_=float(returns[best]), failed=bool(failed[best]),
                            evaluations=int(evaluations), generations=int(search.nit), message=str(search.message))


def gain_perturbation(plant: CartPole, K: ArrayLike, start: ArrayLike, horizon: int, relative: float,
                      n_draws: int = 200,
                      seed: int | np.random.SeedSequence | np.random.Generator = 0) -> PerturbationResult:
    """Returns of u = -(K * (1 + relative * z)) s, z ~ N(0, 1) per gain entry and draw.

    Parameters
    ----------
    plant : CartPole
    K : array_like, shape (4,) or (1, 4)
        The nominal full-state gain.
    start : array_like, shape (2,) or (4,)
    horizon : int
        >= 1.
    relative : float
        Standard deviation of the relative perturbation, finite, >= 0 (0: every draw is K).
    n_draws : int
        Perturbed gains, >= 1, run as one batch of noise-free episodes from ``start``.
    seed : int, numpy.random.SeedSequence or numpy.random.Generator
        Seeds ``numpy.random.default_rng`` for z.

    Returns
    -------
    PerturbationResult

    Raises
    ------
    ValueError
        If an argument has the wrong shape or value; the message names it.
    """
    from .plants.cartpole import state_feedback_episodes

    K = _check_gain(K, "K")
    start = _check_start(start)
    horizon = _check_count(horizon, "horizon", 1)
    relative = _check_relative(relative)
    n_draws = _check_count(n_draws, "n_draws", 1)
    z = np.random.default_rng(seed).standard_normal((n_draws, N_GAINS))
    gains = K * (1.0 + relative * z)
    returns, failed, _ = state_feedback_episodes(plant, gains, _repeat(start, n_draws), horizon)
    return _summarise(relative, returns, failed)


def parameter_perturbation(plant: Plant, controller: SumController, theta: ArrayLike, start: ArrayLike,
                           horizon: int, relative: float, n_draws: int = 200,
                           seed: int | np.random.SeedSequence | np.random.Generator = 0) -> PerturbationResult:
    """Returns of a z-policy controller with parameters theta * (1 + relative * z), z ~ N(0, 1) per entry and draw.

    Noise-free episodes of :func:`zpolicy.rollout.evaluate`, one batch. A perturbed
    policy whose filter goes unstable or whose simulation diverges is a failure, as
    ``evaluate`` records it (``failed``, with the plant's fill reward for the rest).

    Parameters
    ----------
    plant : Plant
    controller : SumController
    theta : array_like, shape (n_params,)
        The nominal parameters (eq. 55 order of each z-policy, concatenated).
    start : array_like, shape (n_start,)
        One start state in the plant's layout.
    horizon : int
        >= 1.
    relative : float
        Finite, >= 0 (0: every draw is theta).
    n_draws : int
        >= 1.
    seed : int, numpy.random.SeedSequence or numpy.random.Generator
        Seeds ``numpy.random.default_rng`` for z.

    Returns
    -------
    PerturbationResult

    Raises
    ------
    ValueError
        If an argument has the wrong shape or value; the message names it.
    """
    theta = np.asarray(theta, dtype=float)
    if theta.shape != (controller.n_params,):
        raise ValueError(f"theta must be ({controller.n_params},), got shape {theta.shape}")
    if not np.all(np.isfinite(theta)):
        raise ValueError(f"theta must be finite, got {theta.tolist()}")
    start = np.asarray(start, dtype=float)
    if start.ndim != 1 or not np.all(np.isfinite(start)):
        raise ValueError(f"start must be one finite state vector, got {start.tolist()}")
    horizon = _check_count(horizon, "horizon", 1)
    relative = _check_relative(relative)
    n_draws = _check_count(n_draws, "n_draws", 1)
    z = np.random.default_rng(seed).standard_normal((n_draws, theta.size))
    episodes = evaluate(plant, controller, theta * (1.0 + relative * z), _repeat(start, n_draws), horizon)
    return _summarise(relative, episodes.returns, episodes.failed)


def _summarise(relative: float, returns: ArrayLike, failed: ArrayLike) -> PerturbationResult:
    returns, failed = np.asarray(returns, dtype=float), np.asarray(failed, dtype=bool)
    return PerturbationResult(relative=relative, returns=returns, failed=failed,
                              median_return=float(np.median(returns)), failure_fraction=float(failed.mean()))


def _repeat(start: np.ndarray, n: int) -> np.ndarray:
    return np.repeat(start[None, :], n, axis=0)


def _check_start(start: ArrayLike) -> np.ndarray:
    start = np.asarray(start, dtype=float)
    if start.shape not in ((2,), (4,)) or not np.all(np.isfinite(start)):
        raise ValueError(f"start must be finite (x, angle) or (x, angle, x_dot, angle_dot), got {start.tolist()}")
    return start


def _check_gain(gain: ArrayLike, name: str) -> np.ndarray:
    gain = np.asarray(gain, dtype=float)
    if gain.shape not in ((N_GAINS,), (1, N_GAINS)):
        raise ValueError(f"{name} must be ({N_GAINS},) or (1, {N_GAINS}), got shape {gain.shape}")
    if not np.all(np.isfinite(gain)):
        raise ValueError(f"{name} must be finite, got {gain.tolist()}")
    return gain.reshape(N_GAINS)


def _check_count(value: object, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an int >= {minimum}, got {value!r}")
    return int(value)


def _check_relative(relative: object) -> float:
    if isinstance(relative, bool) or not isinstance(relative, (int, float, np.integer, np.floating)) \
            or not np.isfinite(relative) or relative < 0:
        raise ValueError(f"relative must be a finite number >= 0, got {relative!r}")
    return float(relative)
