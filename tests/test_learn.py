"""The lockstep engine and the shared update loop: determinism, masking, equivalence with lfilter."""

import numpy as np
import pytest
from scipy import signal

from zpolicy import SumController
from zpolicy.demonstrators import pd_sample_controllers
from zpolicy.imitation import fit_zpolicy
from zpolicy.learn import LearnerConfig, propose_step, train, train_parallel
from zpolicy.plants.cartpole import CartPole
from zpolicy.policy import theta_to_ba
from zpolicy.rollout import rollout


@pytest.fixture(scope="module")
def setup():
    plant = CartPole()
    demo, theta_demo = pd_sample_controllers(plant.control_period, 1.0, 2.0, 30.0, 5.0)
    ep = rollout(plant.batch(1), demo, theta_demo[None], np.array([[0.5, 0.05]]), 300)
    parts = [fit_zpolicy(ep.e[0, :, i], ep.applied[0, :, i], 10).policy.theta for i in range(2)]
    return plant, np.concatenate(parts)


def small_cfg(**kw):
    base = dict(trials_per_update=6, updates=2, horizon=60, learning_rate=0.005)
    base.update(kw)
    return LearnerConfig(**base)


def test_imitation_of_pd_reproduces_demonstration_in_closed_loop(setup):
    plant, theta0 = setup
    demo, theta_demo = pd_sample_controllers(plant.control_period, 1.0, 2.0, 30.0, 5.0)
    a = rollout(plant.batch(1), demo, theta_demo[None], np.array([[0.5, 0.05]]), 300)
    b = rollout(plant.batch(1), SumController((10, 10), 0.0), theta0[None], np.array([[0.5, 0.05]]), 300)
    # the rank-deficient fit reproduces the PD law to round-off, amplified little by the closed loop
    np.testing.assert_allclose(b.u, a.u, atol=1e-6)
    assert a.returns[0] == b.returns[0]


@pytest.mark.parametrize("mode", ["output", "state"])
def test_rollout_records_what_lfilter_gives(setup, mode):
    plant, theta0 = setup
    ctrl = SumController((10, 10), 2.0, mode)
    rng = np.random.default_rng(0)
    n, H = 4, 80
    noise = 2.0 * rng.standard_normal((n, H, ctrl.n_noise))
    ep = rollout(plant.batch(n), ctrl, np.tile(theta0, (n, 1)), np.tile([0.5, 0.05], (n, 1)), H, noise)
    for i, (t, d) in enumerate(zip(ctrl.split(theta0), ctrl.degrees)):
        b, a = theta_to_ba(t, d)
        if mode == "output":
            # the filter state runs on the mean: applied output is lfilter of the recorded input
            expected = signal.lfilter(b, a, ep.e[..., i], axis=-1)
        else:
            # the applied output y = B e - (A - 1) y + eps: lfilter of the input plus noise through 1/A
            expected = signal.lfilter(b, a, ep.e[..., i], axis=-1) + signal.lfilter([1.0], a, noise[..., i], axis=-1)
        alive = ep.alive
        np.testing.assert_allclose(ep.applied[..., i][alive], expected[alive], rtol=1e-9, atol=1e-9)
    # output mode adds the one noise to the sum; state mode's per-filter noise is inside applied
    extra = noise[..., 0] * ep.alive if mode == "output" else 0.0
    np.testing.assert_allclose(ep.u, ep.applied.sum(axis=-1) + extra, atol=1e-12)


def test_failed_episodes_are_masked_and_count_minus_one(setup):
    plant, theta0 = setup
    ctrl = SumController((10, 10), 0.0)
    starts = np.array([[0.5, 0.05], [0.0, 0.6]])  # the second cannot be saved and fails early
    ep = rollout(plant.batch(2), ctrl, np.tile(theta0, (2, 1)), starts, 100)
    assert not ep.failed[0] and ep.failed[1]
    end = ep.end_step[1]
    assert end < 50
    assert not ep.alive[1, end + 1 :].any() and ep.alive[1, : end + 1].all()
    np.testing.assert_array_equal(ep.rewards[1, end:], -1.0)
    np.testing.assert_array_equal(ep.e[1, end + 1 :], 0.0)
    dlogpi = SumController((10, 10), 1.0).scores(theta0, ep.e, np.ones((2, 100, 1)), alive=ep.alive)
    assert np.all(dlogpi[1, end + 1 :] == 0)


def test_unstable_policy_is_a_recorded_divergence_not_nan(setup):
    plant, theta0 = setup
    ctrl = SumController((2, 2), 0.0)
    theta = np.array([[0.0, 1.0, 3.0, 0.0, 1.0, 3.0]])  # y(t) = e(t) + 3 y(t-1): explodes
    ep = rollout(plant.batch(1), ctrl, theta, np.array([[0.5, 0.05]]), 500)
    assert ep.failed[0]
    assert np.all(np.isfinite(ep.rewards)) and np.all(np.isfinite(ep.u))


def test_same_seed_same_numbers_and_adding_seeds_changes_nothing(setup):
    plant, theta0 = setup
    ctrl = SumController((10, 10), 2.0)
    cfg = small_cfg()
    a = train(plant, ctrl, theta0, [0.5, 0.05], cfg, root_seed=7, seed_indices=[0, 1])
    b = train(plant, ctrl, theta0, [0.5, 0.05], cfg, root_seed=7, seed_indices=[0, 1])
    c = train(plant, ctrl, theta0, [0.5, 0.05], cfg, root_seed=7, seed_indices=[0, 1, 2])
    d = train(plant, ctrl, theta0, [0.5, 0.05], cfg, root_seed=8, seed_indices=[0, 1])
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])  # bit for bit
        np.testing.assert_array_equal(a[key], c[key][:2])
    assert not np.array_equal(a["theta"][:, -1], d["theta"][:, -1])
    assert np.any(a["theta"][:, 1] != a["theta"][:, 0])  # it did update


def test_parallel_workers_give_the_single_process_numbers(setup):
    plant, theta0 = setup
    ctrl = SumController((10, 10), 2.0)
    cfg = small_cfg(updates=1)
    a = train(plant, ctrl, theta0, [0.5, 0.05], cfg, root_seed=3, seed_indices=[0, 1, 2])
    b = train_parallel(plant, ctrl, theta0, [0.5, 0.05], cfg, root_seed=3, seed_indices=[0, 1, 2], workers=2)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])


def test_line_search_keeps_one_of_the_scales(setup):
    plant, theta0 = setup
    ctrl = SumController((10, 10), 2.0)
    cfg = small_cfg(step_rule="line_search", line_search_scales=(0.5, 1.0, 2.0), line_search_trials=2)
    h = train(plant, ctrl, theta0, [0.5, 0.05], cfg, root_seed=0, seed_indices=[0])
    assert set(np.unique(h["step_scale"])) <= {0.5, 1.0, 2.0}


def test_stability_guard_shrinks_or_rejects():
    ctrl = SumController((2,), 1.0)
    theta = np.array([0.0, 1.0, 0.5])  # pole at 0.5
    push = np.array([0.0, 0.0, 1.0])  # would move the pole to 0.5 + lr * g
    cfg = LearnerConfig(learning_rate=1.0, guard="shrink", guard_halvings=4)
    new, norm, event = propose_step(ctrl, theta, push, cfg)
    assert event == 1 and ctrl.spectral_radius(new) < 1 and norm == pytest.approx(0.25)
    new, norm, event = propose_step(ctrl, theta, push, LearnerConfig(learning_rate=1.0, guard="reject"))
    assert event == 2 and norm == 0 and np.array_equal(new, theta)
    new, norm, event = propose_step(ctrl, theta, push, LearnerConfig(learning_rate=1.0, guard="off"))
    assert event == 0 and ctrl.spectral_radius(new) >= 1


def test_learner_config_errors_name_the_key():
    with pytest.raises(ValueError, match="learner.alpha"):
        LearnerConfig(alpha=-1)
    with pytest.raises(ValueError, match="learner.baseline"):
        LearnerConfig(baseline="sometimes")
