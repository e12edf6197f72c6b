"""The region-constrained static gain (zpolicy.gain_front).

Oracles: episodes of the found gain run here one start at a time (its return and its
region share recomputed by the generalisation rule), the LQR gain put into the initial
population (with floor 0 the search must not do worse than it), a floor no gain can meet.
"""

from __future__ import annotations

import numpy as np
import pytest

from zpolicy.gain_front import gain_front, region_constrained_gain
from zpolicy.plants.cartpole import CartPole, discrete_lqr, in_target, state_feedback_episodes

START = np.array([0.5, 0.05])  # the training start of conf/experiment/cartpole.yaml
REGION = np.array([[x, a] for x in (-1.5, 0.0, 1.5) for a in (-0.3, 0.0, 0.3)])
HORIZON = 300
SMALL = dict(maxiter=3, popsize=3, seed=0)


@pytest.fixture(scope="module")
def plant():
    return CartPole()


@pytest.fixture(scope="module")
def lqr_gain(plant):
    K, _ = discrete_lqr(plant.params, [100.0, 10.0, 1.0, 1.0], 1.0)  # a moderate gain: large region, decent return
    return K[0]


def _bounds(K):
    return np.column_stack([3.0 * np.minimum(K, 0.0) - 1.0, 3.0 * np.maximum(K, 0.0) + 1.0])


def _independent(plant, K):
    ret = state_feedback_episodes(plant, K, START[None], HORIZON)[0][0]
    wins = 0
    for row in REGION:  # one episode per start, not the search's batch
        _, failed, final = state_feedback_episodes(plant, K, row[None], HORIZON)
        wins += int(not failed[0] and in_target(plant.params, final[:, :2])[0])
    return float(ret), wins / REGION.shape[0]


@pytest.mark.slow
def test_found_gain_meets_its_floor_and_its_numbers_are_its_episodes(plant, lqr_gain):
    point = region_constrained_gain(plant, START, HORIZON, _bounds(lqr_gain), REGION, 0.8, x0=lqr_gain, **SMALL)
    ret, share = _independent(plant, point.gains)
    assert point.feasible and point.region_share >= 0.8
    assert point.return_ == ret and point.region_share == pytest.approx(share, abs=1e-12)
    assert point.evaluations > 0 and point.floor == 0.8


@pytest.mark.slow
def test_floor_zero_is_no_worse_than_the_gain_it_starts_from(plant, lqr_gain):
    point = region_constrained_gain(plant, START, HORIZON, _bounds(lqr_gain), REGION, 0.0, x0=lqr_gain, **SMALL)
    lqr_return, _ = _independent(plant, lqr_gain)
    assert point.return_ >= lqr_return


@pytest.mark.slow
def test_a_floor_no_gain_meets_is_reported_infeasible(plant, lqr_gain):
    # the pole starts beyond its failure limit (0.7 rad): no gain succeeds from that start
    region = np.vstack([REGION, [[0.0, 0.75]]])
    point = region_constrained_gain(plant, START, HORIZON, _bounds(lqr_gain), region, 1.0, x0=lqr_gain, **SMALL)
    assert not point.feasible and point.region_share < 1.0


@pytest.mark.slow
def test_the_same_seed_gives_the_same_front(plant, lqr_gain):
    a = gain_front(plant, START, HORIZON, _bounds(lqr_gain), REGION, [0.5, 0.9], x0=lqr_gain, **SMALL)
    b = gain_front(plant, START, HORIZON, _bounds(lqr_gain), REGION, [0.5, 0.9], x0=lqr_gain, **SMALL)
    assert [p.floor for p in a] == [0.5, 0.9]
    assert all(np.array_equal(p.gains, q.gains) and p.return_ == q.return_ for p, q in zip(a, b))


@pytest.mark.parametrize("kwargs, key", [
    (dict(floor=1.5), "floor"),
    (dict(floor=-0.1), "floor"),
    (dict(region_starts=np.zeros((3, 3))), "region_starts"),
    (dict(bounds=np.zeros((4, 2))), "bounds"),
    (dict(horizon=0), "horizon"),
    (dict(region_horizon=0), "region_horizon"),
    (dict(x0=np.full(4, 1e6)), "x0"),
])
def test_bad_input_names_the_argument(plant, lqr_gain, kwargs, key):
    args = dict(start=START, horizon=HORIZON, bounds=_bounds(lqr_gain), region_starts=REGION, floor=0.5)
    args.update(kwargs)
    with pytest.raises(ValueError, match=key):
        region_constrained_gain(plant, **args, maxiter=0, popsize=1)


def test_gain_front_refuses_no_floors(plant, lqr_gain):
    with pytest.raises(ValueError, match="floors"):
        gain_front(plant, START, HORIZON, _bounds(lqr_gain), REGION, [])
