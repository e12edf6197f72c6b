"""How fast a run learns, from its learning curve: trials to a threshold, trials to settle.

A curve holds one run's evaluation reward per round ``k = 0..U`` (round ``k`` after ``k``
updates, column 0 the start; :mod:`pipeline.reporting.metrics`); the statistics over runs are
:mod:`pipeline.reporting.stats`'.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.reporting.stats import _finite_array, _positive_int

__all__ = ["trials_to_reach", "trials_to_settle", "efficiency"]


def _curve(curve) -> np.ndarray:
    curve = _finite_array(curve, "curve", ndim=1)
    if curve.size == 0:
        raise ValueError("curve must hold at least one round (k = 0), got an empty sequence")
    return curve


def trials_to_reach(curve, threshold: float, trials_per_update: int) -> int | None:
    """Trials a run spent before its reward first reached ``threshold``.

    Parameters
    ----------
    curve : array_like, shape (updates + 1,)
        One run's reward per round k = 0..U; round k is evaluated after k updates.
    threshold : float
        Reward to reach (``>=``), finite.
    trials_per_update : int
        Trials each update spends, ``>= 1``.

    Returns
    -------
    int or None
        ``k * trials_per_update`` for the first round k with ``curve[k] >= threshold``
        (0 when the start already reaches it); None when no round does.

    Raises
    ------
    ValueError
        If ``curve`` is empty, not 1-D or non-finite, ``threshold`` is not finite, or
        ``trials_per_update`` is not a positive integer.
    """
    curve = _curve(curve)
    threshold = float(threshold)
    if not math.isfinite(threshold):
        raise ValueError(f"threshold must be a finite number, got {threshold!r}")
    trials_per_update = _positive_int(trials_per_update, "trials_per_update")
    reached = np.flatnonzero(curve >= threshold)
    if reached.size == 0:
        return None
    return int(reached[0]) * trials_per_update


def trials_to_settle(curve, trials_per_update: int, tolerance: float = 0.10) -> int:
    """Trials a run spent before its reward stayed near its final value.

    Parameters
    ----------
    curve : array_like, shape (updates + 1,)
        One run's reward per round k = 0..U; round k is evaluated after k updates.
    trials_per_update : int
        Trials each update spends, ``>= 1``.
    tolerance : float, default 0.10
        Relative half-width of the band around the final value, ``>= 0``.

    Returns
    -------
    int
        ``k * trials_per_update`` for the first round k from which every value stays in the
        band. Never None: the last round always lies in its own band, so the result is at
        most ``U * trials_per_update``.

    Raises
    ------
    ValueError
        If ``curve`` is empty, not 1-D or non-finite, ``trials_per_update`` is not a
        positive integer, or ``tolerance`` is negative or not finite.

    Notes
    -----
    With final value :math:`f = c_U`, the band is :math:`|c_j - f| \\le \\tau |f|`
    (boundary included), or :math:`|c_j - f| \\le \\tau` when :math:`f = 0`, and the result
    is the smallest k with every :math:`j \\ge k` in the band. A curve that leaves the band
    and comes back has not settled until after its last excursion.
    """
    curve = _curve(curve)
    trials_per_update = _positive_int(trials_per_update, "trials_per_update")
    tolerance = float(tolerance)
    if not (math.isfinite(tolerance) and tolerance >= 0.0):
        raise ValueError(f"tolerance must be a finite number >= 0, got {tolerance!r}")
    final = curve[-1]
    half_width = tolerance * abs(final) if final != 0.0 else tolerance
    outside = np.flatnonzero(np.abs(curve - final) > half_width)
    k = int(outside[-1]) + 1 if outside.size else 0
    return k * trials_per_update


def _spread(per_run: list) -> dict:
    """Median, min and max of the non-None entries; None for each when there are none."""
    present = [value for value in per_run if value is not None]
    if not present:
        return {"median": None, "min": None, "max": None}
    return {"median": float(np.median(present)), "min": int(min(present)), "max": int(max(present))}


def efficiency(curves, threshold: float, trials_per_update: int, tolerance: float = 0.10) -> dict:
    """Sample efficiency of a set of runs: trials to reach a threshold and to settle.

    Parameters
    ----------
    curves : array_like, shape (runs, updates + 1)
        One run's reward per round in each row, all finite, ``runs >= 1``.
    threshold : float
        Reward to reach, as in :func:`trials_to_reach`.
    trials_per_update : int
        Trials each update spends, ``>= 1``.
    tolerance : float, default 0.10
        Relative band around the final value, as in :func:`trials_to_settle`.

    Returns
    -------
    dict
        ``reach``: ``per_run`` (list of int or None, None where the run never reached the
        threshold), ``n_reached`` (int), ``median`` (float), ``min``, ``max`` (int), taken
        over the runs that reached it; all three are None when no run did.
        ``settle``: ``per_run`` (list of int), ``median`` (float), ``min``, ``max`` (int);
        never None.

    Raises
    ------
    ValueError
        If ``curves`` is not 2-D, has no run or no round, or holds non-finite entries; and
        as :func:`trials_to_reach` and :func:`trials_to_settle` for the other arguments.
    """
    curves = _finite_array(curves, "curves", ndim=2)
    if curves.shape[0] < 1 or curves.shape[1] < 1:
        raise ValueError(f"curves must hold at least one run and one round, got shape {curves.shape}")
    reach = [trials_to_reach(curve, threshold, trials_per_update) for curve in curves]
    settle = [trials_to_settle(curve, trials_per_update, tolerance) for curve in curves]
    n_reached = sum(value is not None for value in reach)
    return {
        "reach": {"per_run": reach, "n_reached": n_reached, **_spread(reach)},
        "settle": {"per_run": settle, **_spread(settle)},
    }


# ---------------------------------------------------------------------------------------
# tables
# ---------------------------------------------------------------------------------------
