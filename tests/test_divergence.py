"""A diverging or unstable learner is a recorded outcome: the run goes on, the history says what happened."""

import numpy as np
import pytest

from zpolicy import SumController
from zpolicy.estimators import enac
from zpolicy.exploration import score
from zpolicy.learn import SKIPPED, LearnerConfig, _robust_estimate, propose_step, train
from zpolicy.rollout import Episodes, rollout


def test_score_is_exactly_zero_on_dead_steps_even_where_the_filter_overflowed():
    eps = np.ones((2, 4))
    dmu = np.ones((2, 4, 3))
    dmu[0, 3] = np.inf  # an unstable filter's derivative after the episode ended
    alive = np.ones((2, 4), bool)
    alive[0, 3] = False
    out = score(eps, 1.0, dmu, alive)
    assert np.all(np.isfinite(out))
    assert np.all(out[0, 3] == 0)


def test_a_step_whose_control_is_not_finite_is_not_alive_and_leaves_a_finite_record(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    ctrl = SumController((10, 10), 2.0)
    theta = np.tile(theta0, (2, 1))
    theta[1, 10:19] = 0.0
    theta[1, 18] = 1e200  # y(t) += 1e200 y(t-1): the filter output overflows within a few steps
    ep = rollout(plant.batch(2), ctrl, theta, np.tile([0.5, 0.05], (2, 1)), 100,
                 2.0 * np.random.default_rng(0).standard_normal((2, 100, 1)))
    assert ep.diverged[1] and ep.failed[1] and not ep.diverged[0]
    end = ep.end_step[1]
    assert not ep.alive[1, end:].any()
    for rec in (ep.e, ep.applied, ep.u, ep.rewards, ep.noise):
        assert np.all(np.isfinite(rec))


def test_diverged_trials_are_left_out_of_the_estimate(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    ctrl = SumController((10, 10), 2.0)
    rng = np.random.default_rng(1)
    n, H = 8, 60
    ep = rollout(plant.batch(n), ctrl, np.tile(theta0, (n, 1)), np.tile([0.5, 0.05], (n, 1)), H,
                 2.0 * rng.standard_normal((n, H, 1)))
    cfg = LearnerConfig(trials_per_update=n, updates=1, horizon=H, alpha=0.01)
    whole, excluded = _robust_estimate(cfg, ctrl, theta0, ep, slice(0, n))
    assert excluded == 0
    marked = Episodes(**{**ep.__dict__, "diverged": np.r_[True, True, np.zeros(n - 2, bool)]})
    est, excluded = _robust_estimate(cfg, ctrl, theta0, marked, slice(0, n))
    assert excluded == 2
    dlogpi = ctrl.scores(theta0, ep.e, ep.noise, ep.applied, ep.alive)
    expected = enac(dlogpi[2:], ep.rewards[2:], alpha=0.01)
    np.testing.assert_array_equal(est.gradient, expected.gradient)
    assert not np.array_equal(whole.gradient, est.gradient)
    # fewer than two usable trials: the update is skipped, with the reason
    all_gone = Episodes(**{**ep.__dict__, "diverged": np.r_[np.ones(n - 1, bool), False]})
    assert _robust_estimate(cfg, ctrl, theta0, all_gone, slice(0, n)) == ("diverged", n - 1)


def test_learning_rate_5_ends_as_a_recorded_outcome_not_a_crash(cartpole_imitation):
    """The issue's reproducer: learning rate 5 at the paper's horizon raised 'dlogpi contains NaN or inf'."""
    plant, theta0 = cartpole_imitation
    ctrl = SumController((10, 10), 2.0)
    cfg = LearnerConfig(trials_per_update=12, updates=3, horizon=500, learning_rate=5.0)
    h = train(plant, ctrl, theta0, [0.5, 0.05], cfg, 0, [0, 1])
    assert h.n_runs == 2 and h.n_updates == 3
    assert np.all(np.isfinite(h.theta)) and np.all(np.isfinite(h.eval_reward))
    # the first step throws every run's policy far outside the unit circle, and the history says so
    assert h.spectral_radius[:, 0].max() < 1
    assert np.all(h.spectral_radius[:, 1:] > 1)
    skipped = np.isin(h.method, SKIPPED)
    assert np.all(np.isnan(h.lam[skipped])) and np.all(h.rank[skipped] == -1)
    assert np.all(h.step_norm[skipped] == 0)


def test_unstable_policies_are_recorded_per_round(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    ctrl = SumController((10, 10), 2.0)
    cfg = LearnerConfig(trials_per_update=6, updates=2, horizon=60, learning_rate=0.005)
    h = train(plant, ctrl, theta0, [0.5, 0.05], cfg, 0, [0])
    np.testing.assert_allclose(h.spectral_radius[0], ctrl.spectral_radius(h.theta[0]))
    assert h.spectral_radius.shape == (1, 3)


def test_propose_step_refuses_a_non_finite_gradient_and_an_overflowing_step():
    ctrl = SumController((3,), 1.0)
    cfg = LearnerConfig(trials_per_update=4, updates=1, horizon=10, learning_rate=1.0)
    theta = np.array([0.1, 0.2, 0.3, 0.1, 0.0])
    with pytest.raises(ValueError, match="NaN or inf"):
        propose_step(ctrl, theta, np.full(5, np.nan), cfg)
    with pytest.raises(FloatingPointError, match="overflowed"):
        propose_step(ctrl, theta, np.full(5, 1e308), LearnerConfig(trials_per_update=4, updates=1, horizon=10,
                                                                  learning_rate=10.0))
