"""Reference controllers (zpolicy.references, zpolicy.state_feedback) and per-row gains of state_feedback_episodes.

Oracles: separate episodes of each gain (per-row batches), the LQR gain of the
Riccati solution (the search must not do worse when it starts from it), the
unperturbed episode (relative = 0), :func:`zpolicy.rollout.evaluate` of the
perturbed parameters rebuilt here from the same seed.
"""

from __future__ import annotations

import numpy as np
import pytest

from zpolicy.controllers import SumController
from zpolicy.plants.cartpole import CartPole, discrete_lqr, in_target, run_state_feedback, state_feedback_episodes
from zpolicy.references import best_static_gain, gain_perturbation, parameter_perturbation
from zpolicy.rollout import evaluate

START = [0.5, 0.05]  # the training start of conf/experiment/cartpole.yaml
START4 = START + [0.0, 0.0]
# Per-row and shared gains sum the same four products in different code (einsum vs BLAS), so
# states agree to round-off; a stable closed loop does not amplify it over a few hundred steps.
# atol because final states near rest are O(1e-6) and their relative round-off is larger.
ROUND_OFF = dict(rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="module")
def plant():
    return CartPole()


@pytest.fixture(scope="module")
def lqr_gain(plant):
    K, _ = discrete_lqr(plant.params, [1000.0, 1000.0, 1.0, 1.0], 0.1)  # the anchor stage's q and r
    return K[0]


def _fragile_gain(lqr_gain):
    # 10 % more cart-position gain: fails from the training start (the LQR gain is tuned to its edge)
    return lqr_gain * np.array([1.1, 1.0, 1.0, 1.0])


def test_per_row_gains_equal_separate_episodes(plant, lqr_gain):
    gains = np.stack([lqr_gain, 0.7 * lqr_gain, _fragile_gain(lqr_gain), lqr_gain * [1.0, 1.0, 0.9, 1.2]])
    starts = np.array([START4, [0.3, -0.05, 0.0, 0.0], START4, [-0.8, 0.02, 0.1, 0.0]])
    returns, failed, final = state_feedback_episodes(plant, gains, starts, 300)
    assert failed.any() and not failed.all()  # both branches of the episode bookkeeping are exercised
    for i in range(4):
        one_return, one_failed, one_final = state_feedback_episodes(plant, gains[i], starts[i : i + 1], 300)
        assert returns[i] == one_return[0] and failed[i] == one_failed[0]
        np.testing.assert_allclose(final[i], one_final[0], **ROUND_OFF)


def test_per_row_identical_gains_match_the_shared_gain(plant, lqr_gain):
    starts = np.column_stack([np.linspace(-1.0, 1.0, 5), np.linspace(-0.1, 0.1, 5)])
    shared = state_feedback_episodes(plant, lqr_gain, starts, 300)
    per_row = state_feedback_episodes(plant, np.tile(lqr_gain, (5, 1)), starts, 300)
    np.testing.assert_array_equal(per_row[0], shared[0])
    np.testing.assert_array_equal(per_row[1], shared[1])
    np.testing.assert_allclose(per_row[2], shared[2], **ROUND_OFF)


def test_shared_gain_shapes_are_one_gain_and_wrong_shapes_are_refused(plant, lqr_gain):
    starts = np.array([START4, [0.2, 0.0, 0.0, 0.0]])
    flat = state_feedback_episodes(plant, lqr_gain, starts, 100)
    row = state_feedback_episodes(plant, lqr_gain[None], starts, 100)
    for a, b in zip(flat, row):
        np.testing.assert_array_equal(a, b)  # the same arithmetic, bit for bit
    with pytest.raises(ValueError, match=r"K must be \(4,\), \(1, 4\) or \(2, 4\)"):
        state_feedback_episodes(plant, np.tile(lqr_gain, (3, 1)), starts, 100)


def test_search_from_the_lqr_gain_is_no_worse_than_it(plant, lqr_gain):
    horizon = 200
    bounds = np.column_stack([3.0 * lqr_gain, np.zeros(4)])  # every LQR entry is negative
    result = best_static_gain(plant, START, horizon, bounds, maxiter=5, popsize=6, x0=lqr_gain)
    lqr_return = run_state_feedback(plant, lqr_gain, [START4], horizon)[0]
    assert result.return_ >= lqr_return
    # the reported return is that of the reported gain, re-run independently
    assert result.return_ == run_state_feedback(plant, result.gains, [START4], horizon)[0]
    assert result.gains.shape == (4,) and np.all((bounds[:, 0] <= result.gains) & (result.gains <= bounds[:, 1]))
    assert result.generations == 5 and not result.failed
    members = 6 * 4
    # initial population + one per generation, then the final tied members (1 to all of them)
    assert members * (result.generations + 1) < result.evaluations <= members * (result.generations + 2)


@pytest.mark.slow
def test_search_is_deterministic_for_a_seed_and_finds_a_balancing_gain(plant, lqr_gain):
    bounds = np.column_stack([3.0 * lqr_gain, np.zeros(4)])
    first, second = (best_static_gain(plant, START, 200, bounds, seed=7, maxiter=4, popsize=6) for _ in range(2))
    np.testing.assert_array_equal(first.gains, second.gains)
    assert (first.return_, first.evaluations, first.message) == (second.return_, second.evaluations, second.message)
    # without x0 the search must find a gain that balances and reaches the target on its own
    returns, failed, final = state_feedback_episodes(plant, first.gains, [START4], 200)
    assert not failed[0] and in_target(plant.params, final)[0] and first.return_ == returns[0]


def test_zero_perturbation_repeats_the_unperturbed_episode(plant, lqr_gain):
    for gain in (lqr_gain, _fragile_gain(lqr_gain)):
        nominal_return, nominal_failed, _ = state_feedback_episodes(plant, gain, [START4], 300)
        result = gain_perturbation(plant, gain, START, 300, 0.0, n_draws=8)
        np.testing.assert_array_equal(result.returns, np.full(8, nominal_return[0]))
        assert result.failure_fraction == float(nominal_failed[0])  # exactly 0 or exactly 1
        assert result.median_return == nominal_return[0] and result.relative == 0.0
    assert gain_perturbation(plant, _fragile_gain(lqr_gain), START, 300, 0.0, n_draws=3).failure_fraction == 1.0


def test_gain_perturbation_is_the_episodes_of_the_rebuilt_gains(plant, lqr_gain):
    result = gain_perturbation(plant, lqr_gain, START, 300, 0.2, n_draws=6, seed=3)
    z = np.random.default_rng(3).standard_normal((6, 4))
    for i in range(6):
        returns, failed, _ = state_feedback_episodes(plant, lqr_gain * (1.0 + 0.2 * z[i]), [START4], 300)
        assert result.returns[i] == returns[0] and result.failed[i] == failed[0]
    assert result.median_return == np.median(result.returns)
    assert result.failure_fraction == result.failed.mean()


def test_larger_perturbations_of_a_fragile_gain_fail_no_less_often(plant, lqr_gain):
    small, large = (gain_perturbation(plant, lqr_gain, START, 300, rel, n_draws=60, seed=1) for rel in (0.02, 0.3))
    again = gain_perturbation(plant, lqr_gain, START, 300, 0.3, n_draws=60, seed=1)
    np.testing.assert_array_equal(large.returns, again.returns)
    assert 0.0 <= small.failure_fraction <= large.failure_fraction <= 1.0
    assert large.failure_fraction > 0  # the LQR gain is fragile: 30 % errors do fail it
    assert large.median_return <= small.median_return


def test_zero_parameter_perturbation_reproduces_evaluate(cartpole_imitation):
    plant, theta = cartpole_imitation
    controller = SumController((10, 10), 0.0)
    nominal = evaluate(plant, controller, theta, np.array([START]), 300)
    result = parameter_perturbation(plant, controller, theta, START, 300, 0.0, n_draws=4)
    np.testing.assert_array_equal(result.returns, np.full(4, nominal.returns[0]))
    assert result.failure_fraction == float(nominal.failed[0])


def test_parameter_perturbation_is_evaluate_of_the_rebuilt_parameters(cartpole_imitation):
    plant, theta = cartpole_imitation
    controller = SumController((10, 10), 0.0)
    result = parameter_perturbation(plant, controller, theta, START, 200, 0.05, n_draws=5, seed=2)
    z = np.random.default_rng(2).standard_normal((5, theta.size))
    episodes = evaluate(plant, controller, theta * (1.0 + 0.05 * z), np.tile(START, (5, 1)), 200)
    np.testing.assert_array_equal(result.returns, episodes.returns)
    np.testing.assert_array_equal(result.failed, episodes.failed)


def test_an_exploding_perturbed_policy_is_a_failure_with_finite_returns(cartpole_imitation):
    plant, theta = cartpole_imitation
    # relative 1e150: coefficients of ~1e150 make the filter output or the control overflow
    result = parameter_perturbation(plant, SumController((10, 10), 0.0), theta, START, 100, 1e150, n_draws=3)
    assert result.failure_fraction == 1.0 and np.all(np.isfinite(result.returns))
    assert np.all(result.returns == -100)  # never in the target before it failed: -1 for every step


@pytest.mark.parametrize("call, message", [
    (lambda p, K: gain_perturbation(p, K, START, 0, 0.1), "horizon must be an int >= 1, got 0"),
    (lambda p, K: gain_perturbation(p, K, START, 10, -0.1), "relative must be a finite number >= 0, got -0.1"),
    (lambda p, K: gain_perturbation(p, K, START, 10, np.nan), "relative must be a finite number >= 0"),
    (lambda p, K: gain_perturbation(p, K, START, 10, 0.1, n_draws=0), "n_draws must be an int >= 1, got 0"),
    (lambda p, K: gain_perturbation(p, K[:3], START, 10, 0.1), r"K must be \(4,\) or \(1, 4\), got shape \(3,\)"),
    (lambda p, K: gain_perturbation(p, K, [0.5], 10, 0.1), "start must be finite"),
    (lambda p, K: best_static_gain(p, START, 10, np.tile([1.0, -1.0], (4, 1))), "bounds must be finite with low < h"),
    (lambda p, K: best_static_gain(p, START, 10, np.tile([-np.inf, 1.0], (4, 1))), "bounds must be finite"),
    (lambda p, K: best_static_gain(p, START, 10, np.tile([-1.0, 1.0], (3, 1))), r"bounds must be \(4, 2\)"),
    (lambda p, K: best_static_gain(p, START, 10, np.tile([-1.0, 1.0], (4, 1)), x0=K), "x0 must lie inside bounds"),
    (lambda p, K: best_static_gain(p, START, 10, np.tile([-1.0, 1.0], (4, 1)), maxiter=-1), "maxiter must be"),
    (lambda p, K: best_static_gain(p, START, 0, np.tile([-1.0, 1.0], (4, 1))), "horizon must be an int >= 1"),
    (lambda p, K: parameter_perturbation(p, SumController((2, 2), 0.0), np.zeros(5), START, 10, 0.1),
     r"theta must be \(6,\), got shape \(5,\)"),
    (lambda p, K: parameter_perturbation(p, SumController((2, 2), 0.0), np.zeros(6), START, 10, 0.1, n_draws=1.5),
     "n_draws must be an int >= 1, got 1.5"),
])
def test_bad_arguments_are_refused_by_name(plant, lqr_gain, call, message):
    with pytest.raises(ValueError, match=message):
        call(plant, lqr_gain)


# The generic full-state feedback (any MuJoCo plant with nq == nv): on the cart-pole it must be the cart-pole's own
# episodes, and on a configured Gymnasium plant its LQR must stabilise MuJoCo's linearisation.

def test_linear_feedback_episodes_are_the_cartpoles_own(plant, lqr_gain):
    from zpolicy.state_feedback import linear_feedback_episodes

    starts = np.array([START4, [0.0, 0.1, 0.0, 0.0], [0.0, 0.9, 0.0, 0.0]])  # the last one fails
    want = state_feedback_episodes(plant, lqr_gain, starts, 300)
    got = linear_feedback_episodes(plant, np.ravel(lqr_gain), starts, 300, np.zeros(4))
    assert want[1].tolist() == [False, False, True]
    for a, b in zip(want, got):
        np.testing.assert_array_equal(a, b)


def test_state_gain_perturbation_is_the_cartpoles_gain_perturbation(plant, lqr_gain):
    from zpolicy.state_feedback import state_gain_perturbation

    want = gain_perturbation(plant, lqr_gain, START4, 200, 0.3, 40, seed=3)
    got = state_gain_perturbation(plant, np.ravel(lqr_gain), np.zeros(4), START4, 200, 0.3, 40, seed=3)
    np.testing.assert_array_equal(want.returns, got.returns)
    np.testing.assert_array_equal(want.failed, got.failed)
    assert 0 < got.failure_fraction < 1  # 30 % errors: some copies fail, so the comparison sees both outcomes


@pytest.fixture(scope="module")
def gym_pendulum():
    from pipeline.core.composition import compose_config, load
    from pipeline.experiments import experiment_class

    run, sections = load(compose_config(["profile=smoke", "exp=inverted_pendulum"]), only_run_experiment=True)
    return experiment_class("inverted_pendulum")(sections["inverted_pendulum"], run.seed)


@pytest.mark.slow
def test_full_state_lqr_stabilises_the_linearisation_and_balances_the_plant(gym_pendulum):
    from zpolicy.analysis import linearise_plant
    from zpolicy.state_feedback import full_state_lqr, linear_feedback_episodes

    plant = gym_pendulum.plant
    ss = linearise_plant(plant)
    K = full_state_lqr(ss, [1.0, 10.0, 0.1, 0.1], 1.0)
    closed = np.asarray(ss.A) - np.asarray(ss.B) @ K[None]
    assert np.abs(np.linalg.eigvals(closed)).max() < 1.0
    returns, failed, _ = linear_feedback_episodes(plant, K, [[0.0, 0.1, 0.0, 0.0]], 300, np.zeros(4))
    assert not failed[0] and returns[0] == 300.0  # Gymnasium's alive reward, 1 per step
    returns, failed, _ = linear_feedback_episodes(plant, np.zeros(4), [[0.0, 0.1, 0.0, 0.0]], 300, np.zeros(4))
    assert failed[0] and returns[0] < 300.0       # no control: the tilted pole falls


@pytest.mark.parametrize("q, r, message", [([1.0, 1.0], 1.0, "q must be 4 finite weights"),
                                           ([1.0, -1.0, 0.0, 0.0], 1.0, "q must be 4 finite weights"),
                                           ([1.0, 1.0, 0.0, 0.0], 0.0, "r must be finite and > 0")])
def test_full_state_lqr_refuses_bad_weights_by_name(gym_pendulum, q, r, message):
    from zpolicy.analysis import linearise_plant
    from zpolicy.state_feedback import full_state_lqr

    with pytest.raises(ValueError, match=message):
        full_state_lqr(linearise_plant(gym_pendulum.plant), q, r)


def test_linear_feedback_refuses_wrong_shapes(gym_pendulum):
    from zpolicy.state_feedback import linear_feedback_episodes

    plant = gym_pendulum.plant
    with pytest.raises(ValueError, match="starts must be finite rows of 4"):
        linear_feedback_episodes(plant, np.zeros(4), [[0.0, 0.1]], 10, np.zeros(4))
    with pytest.raises(ValueError, match=r"K must be finite, \(4,\) or \(1, 4\)"):
        linear_feedback_episodes(plant, np.zeros(3), [[0.0, 0.1, 0.0, 0.0]], 10, np.zeros(4))
    with pytest.raises(ValueError, match="point must be 4 finite"):
        linear_feedback_episodes(plant, np.zeros(4), [[0.0, 0.1, 0.0, 0.0]], 10, np.zeros(2))
