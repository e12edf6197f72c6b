"""The return a static full-state gain can reach while it keeps a region of attraction.

:func:`region_constrained_gain` searches the cart-pole's gains u = -K s,
s = (x, angle, x_dot, angle_dot), for the best noise-free eq. 67 return from one
start among those that succeed from at least a share ``floor`` of a set of region
starts (no failure within the horizon and the final state in the target region:
the generalisation rule). :func:`gain_front` does it for several floors: the
front between speed from the training start and region of attraction that a
static state feedback with perfect velocity measurements reaches, against which
the learned z-policies (position inputs only) are placed.

Pure functions of a plant, arrays and a seed; each generation of the search runs
its whole population from the start and from every region start in one batch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .references import N_GAINS, _check_count, _check_start  # the static-gain search's own checks

if TYPE_CHECKING:  # imported when called, as zpolicy.references does
    from .plants.cartpole import CartPole

__all__ = ["FrontPoint", "region_constrained_gain", "gain_front"]


@dataclass(frozen=True)
class FrontPoint:
    """The best gain a :func:`region_constrained_gain` search found for one floor.

    Attributes
    ----------
    floor : float
        The share of the region starts the gain had to succeed from.
    gains : ndarray, shape (4,)
        K of u = -K s.
    return_ : float
        Eq. 67 return of ``gains`` from the start.
    region_share : float
        Share of the region starts it succeeds from (>= ``floor`` when ``feasible``).
    feasible : bool
        Some member of the search met the floor; if not, ``gains`` is the member closest to it.
    evaluations : int
        Gains simulated in all (each from the start and from every region start).
    """

    floor: float
    gains: np.ndarray
    return_: float
    region_share: float
    feasible: bool
    evaluations: int


def _episodes(plant: CartPole, gains: np.ndarray, start: np.ndarray, region: np.ndarray, horizon: int,
              region_horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """Returns from ``start`` and region shares of every gain row of ``gains`` (S, 4)."""
    from .plants.cartpole import in_target, state_feedback_episodes

    s, n = gains.shape[0], region.shape[0]
    returns, _, _ = state_feedback_episodes(plant, gains, np.repeat(start[None, :], s, axis=0), horizon)
    _, failed, final = state_feedback_episodes(plant, np.repeat(gains, n, axis=0), np.tile(region, (s, 1)),
                                               region_horizon)
    success = ~failed
    success[success] = in_target(plant.params, final[success, :2])
    return np.asarray(returns, dtype=float), success.reshape(s, n).mean(axis=1)


def region_constrained_gain(plant: CartPole, start: ArrayLike, horizon: int, bounds: ArrayLike,
                            region_starts: ArrayLike, floor: float, *, region_horizon: int | None = None,
                            seed: int | np.random.SeedSequence | np.random.Generator = 0, maxiter: int = 40,
                            popsize: int = 10, x0: ArrayLike | None = None) -> FrontPoint:
    """The full-state gain with the best return from ``start`` whose region share is at least ``floor``.

    Differential evolution (scipy, ``vectorized=True``, deferred updating) over the box
    ``bounds`` of the energy ``-return`` for a gain that meets the floor and
    ``horizon + 1 + (floor - share) * 10 * horizon`` for one that does not: every gain that
    meets the floor ranks above every gain that does not (a return lies in [-horizon, 0]),
    and those that do not are ranked by their shortfall.

    Parameters
    ----------
    plant : CartPole
    start : array_like, shape (2,) or (4,)
        (x, angle) at rest, or (x, angle, x_dot, angle_dot).
    horizon : int
        Control steps of the episode from ``start``, >= 1.
    bounds : array_like, shape (4, 2)
        (low, high) of each gain entry, finite, low < high.
    region_starts : array_like, shape (N, 2) or (N, 4)
        The starts the region share counts (a coarse region-of-attraction grid, say), N >= 1.
    floor : float
        In [0, 1].
    region_horizon : int, optional
        Steps of each region episode, default ``horizon``.
    seed : int, numpy.random.SeedSequence or numpy.random.Generator
        Seeds the optimiser: the same seed gives the same search.
    maxiter, popsize : int
        scipy's generations (>= 0) and population multiplier (>= 1; ``popsize * 4`` gains).
    x0 : array_like, shape (4,), optional
        A gain put into the initial population (inside ``bounds``).

    Returns
    -------
    FrontPoint
        Among the final population's members of the lowest energy, the one with the larger
        region share, then the lowest index.

    Raises
    ------
    ValueError
        If an argument has the wrong shape or value; the message names it.
    """
    from scipy import optimize

    start = _check_start(start)
    region = np.atleast_2d(np.asarray(region_starts, dtype=float))
    if region.ndim != 2 or region.shape[1] != start.size or region.shape[0] < 1 or not np.all(np.isfinite(region)):
        raise ValueError(f"region_starts must be (N, {start.size}) finite rows like start, got shape {region.shape}")
    bounds = np.asarray(bounds, dtype=float)
    if bounds.shape != (N_GAINS, 2) or not np.all(np.isfinite(bounds)) or not np.all(bounds[:, 0] < bounds[:, 1]):
        raise ValueError(f"bounds must be ({N_GAINS}, 2) finite rows (low, high), low < high, got {bounds.tolist()}")
    horizon, maxiter, popsize = (_check_count(horizon, "horizon", 1), _check_count(maxiter, "maxiter", 0),
                                 _check_count(popsize, "popsize", 1))
    region_horizon = _check_count(horizon if region_horizon is None else region_horizon, "region_horizon", 1)
    if not (isinstance(floor, (int, float)) and 0.0 <= floor <= 1.0):
        raise ValueError(f"floor must be in [0, 1], got {floor!r}")
    if x0 is not None:
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (N_GAINS,) or np.any(x0 < bounds[:, 0]) or np.any(x0 > bounds[:, 1]):
            raise ValueError(f"x0 must be {N_GAINS} gains inside bounds {bounds.tolist()}, got {x0.tolist()}")

    evaluations = 0

    def energies(gains_by_column: np.ndarray) -> np.ndarray:
        nonlocal evaluations
        gains = np.ascontiguousarray(np.asarray(gains_by_column, dtype=float).reshape(N_GAINS, -1).T)
        evaluations += gains.shape[0]
        returns, share = _episodes(plant, gains, start, region, horizon, region_horizon)
        return np.where(share >= floor, -returns, horizon + 1 + (floor - share) * 10 * horizon)

    search = optimize.differential_evolution(energies, bounds, maxiter=maxiter, popsize=popsize, polish=False, x0=x0,
                                             rng=np.random.default_rng(seed), vectorized=True, updating="deferred")
    population = np.ascontiguousarray(search.population)
    energy = np.asarray(search.population_energies)
    tied = np.flatnonzero(energy == energy.min())
    returns, share = _episodes(plant, population[tied], start, region, horizon, region_horizon)
    evaluations += tied.size
    best = np.lexsort((np.arange(tied.size), -share))[0]
    return FrontPoint(floor=float(floor), gains=population[tied[best]].copy(), return_=float(returns[best]),
                      region_share=float(share[best]), feasible=bool(share[best] >= floor),
                      evaluations=int(evaluations))


def gain_front(plant: CartPole, start: ArrayLike, horizon: int, bounds: ArrayLike, region_starts: ArrayLike,
               floors: ArrayLike, **search: Any) -> list[FrontPoint]:
    """:func:`region_constrained_gain` for every floor of ``floors`` (each search seeded alike).

    ``search`` passes ``region_horizon``, ``seed``, ``maxiter``, ``popsize`` and ``x0`` on.
    """
    floors = np.atleast_1d(np.asarray(floors, dtype=float))
    if floors.ndim != 1 or floors.size < 1:
        raise ValueError(f"floors must be a non-empty list of shares, got {floors.tolist()}")
    return [region_constrained_gain(plant, start, horizon, bounds, region_starts, float(f), **search) for f in floors]
