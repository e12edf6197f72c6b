"""The lockstep engine, the named random streams and the shared update loop: determinism, masking,
equivalence with lfilter, the line search, the history record."""

import numpy as np
import pytest
from scipy import signal

from zpolicy import SumController, streams
from zpolicy.demonstrators import pd_sample_controllers
from zpolicy.learn import GuardEvent, History, LearnerConfig, propose_step, seed_streams, train
from zpolicy.parallel import train_parallel
from zpolicy.policy import theta_to_ba
from zpolicy.rollout import evaluate, rollout


def small_cfg(**kw):
    base = dict(trials_per_update=6, updates=2, horizon=60, learning_rate=0.005)
    base.update(kw)
    return LearnerConfig(**base)


def test_imitation_of_pd_reproduces_demonstration_in_closed_loop(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    demo, theta_demo = pd_sample_controllers(plant.control_period, 1.0, 2.0, 30.0, 5.0)
    a = rollout(plant.batch(1), demo, theta_demo[None], np.array([[0.5, 0.05]]), 300)
    b = rollout(plant.batch(1), SumController((10, 10), 0.0), theta0[None], np.array([[0.5, 0.05]]), 300)
    # the rank-deficient fit reproduces the PD law to round-off, amplified little by the closed loop
    np.testing.assert_allclose(b.u, a.u, atol=1e-6)
    assert a.returns[0] == b.returns[0]


@pytest.mark.parametrize("mode", ["output", "state"])
def test_rollout_records_what_lfilter_gives(cartpole_imitation, mode):
    plant, theta0 = cartpole_imitation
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


def test_failed_episodes_are_masked_and_count_minus_one(cartpole_imitation):
    plant, theta0 = cartpole_imitation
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


def test_unstable_policy_is_a_recorded_divergence_not_nan(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    ctrl = SumController((2, 2), 0.0)
    theta = np.array([[0.0, 1.0, 3.0, 0.0, 1.0, 3.0]])  # y(t) = e(t) + 3 y(t-1): explodes
    ep = rollout(plant.batch(1), ctrl, theta, np.array([[0.5, 0.05]]), 500)
    assert ep.failed[0]
    assert np.all(np.isfinite(ep.rewards)) and np.all(np.isfinite(ep.u))


def test_same_seed_same_numbers_and_adding_seeds_changes_nothing(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    ctrl = SumController((10, 10), 2.0)
    cfg = small_cfg()
    a = train(plant, ctrl, theta0, [0.5, 0.05], cfg, root_seed=7, seed_indices=[0, 1])
    b = train(plant, ctrl, theta0, [0.5, 0.05], cfg, root_seed=7, seed_indices=[0, 1])
    c = train(plant, ctrl, theta0, [0.5, 0.05], cfg, root_seed=7, seed_indices=[0, 1, 2])
    d = train(plant, ctrl, theta0, [0.5, 0.05], cfg, root_seed=8, seed_indices=[0, 1])
    for key, value in a.arrays().items():
        np.testing.assert_array_equal(value, getattr(b, key))  # bit for bit
        np.testing.assert_array_equal(value, getattr(c, key)[:2])
    assert not np.array_equal(a.theta[:, -1], d.theta[:, -1])
    assert np.any(a.theta[:, 1] != a.theta[:, 0])  # it did update


@pytest.mark.slow
def test_parallel_workers_give_the_single_process_numbers(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    ctrl = SumController((10, 10), 2.0)
    cfg = small_cfg(updates=1)
    a = train(plant, ctrl, theta0, [0.5, 0.05], cfg, root_seed=3, seed_indices=[0, 1, 2])
    b = train_parallel(plant, ctrl, theta0, [0.5, 0.05], cfg, root_seed=3, seed_indices=[0, 1, 2], workers=2)
    assert isinstance(b, History)
    for key, value in a.arrays().items():
        np.testing.assert_array_equal(value, getattr(b, key))


def test_line_search_with_one_scale_takes_that_fraction_of_the_fixed_step(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    ctrl = SumController((10, 10), 2.0)
    # 300 steps: long enough to reach the target, so the returns and the gradient are not constant
    fixed = train(plant, ctrl, theta0, [0.5, 0.05], small_cfg(updates=1, horizon=300), root_seed=0,
                  seed_indices=[0, 1])
    half = train(plant, ctrl, theta0, [0.5, 0.05],
                 small_cfg(updates=1, horizon=300, step_rule="line_search", line_search_scales=(0.5,),
                           line_search_trials=2),
                 root_seed=0, seed_indices=[0, 1])
    assert np.all(fixed.step_norm > 1e-3)  # a real step, far above the rounding of theta
    # the line search draws from its own stream, so the first gradient is the fixed rule's; its only
    # candidate is half that step (skipping the search would keep scale 1 and the whole step)
    np.testing.assert_array_equal(half.step_scale, 0.5)
    np.testing.assert_allclose(half.step_norm, 0.5 * fixed.step_norm, rtol=1e-12)
    # theta is O(300): its rounding, ~1e-13, bounds the error of the differences
    np.testing.assert_allclose(half.theta[:, 1] - theta0, 0.5 * (fixed.theta[:, 1] - theta0), rtol=0, atol=1e-12)


def test_line_search_keeps_the_scale_with_the_best_mean_return(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    ctrl = SumController((10, 10), 2.0)
    scales, trials, horizon = (0.5, 1.0, 2.0), 2, 300
    cfg = small_cfg(updates=1, horizon=horizon, step_rule="line_search", line_search_scales=scales,
                    line_search_trials=trials)
    h = train(plant, ctrl, theta0, [0.5, 0.05], cfg, root_seed=0, seed_indices=[0])
    fixed = train(plant, ctrl, theta0, [0.5, 0.05], small_cfg(updates=1, horizon=horizon), root_seed=0,
                  seed_indices=[0])
    # independently: the candidates theta0 + c lr g (lr g is the fixed rule's step: no cap, no guard),
    # each run on `trials` episodes with exploration noise from the run's "search" stream
    step = fixed.theta[0, 1] - theta0
    search = seed_streams(0, 0)["search"]
    noise = ctrl.sigma * search.standard_normal((len(scales) * trials, horizon, ctrl.n_noise))
    rows = np.repeat([theta0 + c * step for c in scales], trials, axis=0)
    ep = rollout(plant.batch(len(rows)), ctrl, rows, np.tile([0.5, 0.05], (len(rows), 1)), horizon, noise)
    means = ep.returns.reshape(len(scales), trials).mean(axis=1)
    assert len(set(means)) == len(scales)  # no tie: the choice is decided by the returns
    assert h.step_scale[0, 0] == scales[int(np.argmax(means))]
    np.testing.assert_allclose(h.theta[0, 1], theta0 + h.step_scale[0, 0] * step, rtol=0, atol=1e-12)


def test_stability_guard_shrinks_or_rejects():
    ctrl = SumController((2,), 1.0)
    theta = np.array([0.0, 1.0, 0.5])  # pole at 0.5
    push = np.array([0.0, 0.0, 1.0])  # would move the pole to 0.5 + lr * g
    cfg = LearnerConfig(learning_rate=1.0, guard="shrink", guard_halvings=4)
    new, norm, event = propose_step(ctrl, theta, push, cfg)
    assert event is GuardEvent.SHRUNK and ctrl.spectral_radius(new) < 1 and norm == pytest.approx(0.25)
    new, norm, event = propose_step(ctrl, theta, push, LearnerConfig(learning_rate=1.0, guard="reject"))
    assert event is GuardEvent.REJECTED and norm == 0 and np.array_equal(new, theta)
    new, norm, event = propose_step(ctrl, theta, push, LearnerConfig(learning_rate=1.0, guard="off"))
    assert event is GuardEvent.NONE and ctrl.spectral_radius(new) >= 1
    assert [int(e) for e in GuardEvent] == [0, 1, 2]  # the values History.guard stores


@pytest.mark.parametrize("field, value, message", [
    ("alpha", -1, "alpha must be finite and >= 0, got -1"),
    ("alpha", np.inf, "alpha must be finite and >= 0, got inf"),
    ("learning_rate", np.nan, "learning_rate must be finite and > 0, got nan"),
    ("max_step", np.inf, "max_step must be finite"),
    ("guard_margin", np.nan, "guard_margin must be finite"),
    ("line_search_scales", (0.5, np.inf), "line_search_scales must be"),
    ("line_search_scales", (), "line_search_scales must be"),
    ("baseline", "sometimes", "baseline must be one of"),
    ("horizon", 10.0, "horizon must be an int"),
    ("updates", True, "updates must be an int"),
    ("alpha", True, "alpha must be finite"),
])
def test_learner_config_errors_name_the_field(field, value, message):
    with pytest.raises(ValueError) as info:
        LearnerConfig(**{field: value})
    # the message starts with the bare field name: the caller prefixes the config path
    assert str(info.value).startswith(message)


def test_learner_config_keeps_valid_values():
    cfg = LearnerConfig(alpha=0, line_search_scales=[1, 2], horizon=np.int64(7))
    assert cfg.line_search_scales == (1.0, 2.0) and cfg.alpha == 0 and cfg.horizon == 7


# --- history --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def history(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    cfg = small_cfg(updates=2)
    return train(plant, SumController((10, 10), 2.0), theta0, [0.5, 0.05], cfg, root_seed=5, seed_indices=[0, 1, 2])


def test_history_shapes_and_field_order(history):
    names = ["theta", "trial_reward", "eval_reward", "trial_failures", "eval_failed", "diverged",
             "spectral_radius", "lam", "grad_norm", "cond", "rank", "excluded", "step_norm", "guard",
             "step_scale", "method", "trial_steps", "eval_steps", "search_steps", "certified_scale",
             "certified_rho", "certified_disk", "certified_unstable", "seed_index"]
    arrays = history.arrays()
    assert list(arrays) == names
    assert history.n_runs == 3 and history.n_updates == 2
    assert arrays["theta"].shape == (3, 3, 38) and arrays["eval_failed"].dtype == bool
    assert arrays["guard"].shape == (3, 2) and arrays["guard"].dtype.kind == "i"
    np.testing.assert_array_equal(history.seed_index, [0, 1, 2])
    # environment steps: every episode's steps up to its end (a failed one stops early)
    cfg = small_cfg(updates=2)
    full = cfg.trials_per_update * cfg.horizon
    assert (history.trial_steps <= full).all() and (history.trial_steps[history.trial_failures == 0] == full).all()
    assert (history.trial_steps[history.trial_failures > 0] < full).all()
    assert (history.eval_steps[~history.eval_failed] == cfg.horizon).all()
    assert (history.search_steps == 0).all()  # no line search
    with pytest.raises(AttributeError):
        history.theta = None  # frozen


def test_history_from_arrays_round_trips_and_rejects_bad_keys(history, tmp_path):
    np.savez(tmp_path / "h.npz", **history.arrays())
    with np.load(tmp_path / "h.npz") as f:
        back = History.from_arrays(f)
    for key, value in history.arrays().items():
        np.testing.assert_array_equal(getattr(back, key), value)
    arrays = history.arrays()
    del arrays["step_scale"]
    with pytest.raises(ValueError, match="step_scale"):
        History.from_arrays(arrays)
    with pytest.raises(ValueError, match="reward_by_accident"):
        History.from_arrays({**history.arrays(), "reward_by_accident": np.zeros(3)})
    with pytest.raises(ValueError, match="lam"):
        History.from_arrays({**history.arrays(), "lam": history.lam[:, :1]})


def test_history_concatenate_equals_one_process_train(cartpole_imitation, history):
    plant, theta0 = cartpole_imitation
    cfg = small_cfg(updates=2)
    parts = [train(plant, SumController((10, 10), 2.0), theta0, [0.5, 0.05], cfg, root_seed=5, seed_indices=s)
             for s in ([0], [1, 2])]
    joined = History.concatenate(parts)
    for key, value in history.arrays().items():
        np.testing.assert_array_equal(getattr(joined, key), value)
    with pytest.raises(ValueError, match="parts"):
        History.concatenate([])


def test_evaluate_is_a_noise_free_rollout(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    ctrl = SumController((10, 10), 2.0)
    starts = np.array([[0.5, 0.05], [0.2, -0.05]])
    ep = evaluate(plant, ctrl, np.tile(theta0, (2, 1)), starts, 80)
    ref = rollout(plant.batch(2), ctrl, np.tile(theta0, (2, 1)), starts, 80)
    np.testing.assert_array_equal(ep.u, ref.u)  # sigma is ignored: no exploration noise
    np.testing.assert_array_equal(ep.noise, 0.0)


# --- named random streams -------------------------------------------------------------------------


def test_streams_same_seed_and_purpose_give_the_same_numbers():
    for purpose, index in (("learning", 3), ("demonstration", None), ("evaluation", None),
                           ("imitation_check", None)):
        a = streams.generator(11, purpose, index).random(20)
        b = streams.generator(11, purpose, index).random(20)
        np.testing.assert_array_equal(a, b)
        assert not np.array_equal(a, streams.generator(12, purpose, index).random(20))


def test_streams_of_different_purposes_differ():
    draws = [streams.generator(0, p, 0 if p == "learning" else None).random(20) for p in streams.PURPOSES]
    draws.append(streams.generator(0, "learning", 1).random(20))
    for i in range(len(draws)):
        for j in range(i):
            assert not np.array_equal(draws[i], draws[j])


@pytest.mark.parametrize("purpose, key", [("demonstration", 0xDE30), ("evaluation", 0xE7A1),
                                          ("imitation_check", 0x1417)])
def test_streams_keep_the_historical_spawn_keys(purpose, key):
    expected = np.random.default_rng(np.random.SeedSequence(4, spawn_key=(key,))).random(10)
    np.testing.assert_array_equal(streams.generator(4, purpose).random(10), expected)


@pytest.mark.parametrize("index", [0, 1, 7, 5142])
def test_learning_stream_is_the_seed_sequence_of_the_run(index):
    ss = np.random.SeedSequence(9, spawn_key=(index,))
    assert streams.sequence(9, "learning", index).generate_state(4).tolist() == ss.generate_state(4).tolist()
    np.testing.assert_array_equal(streams.generator(9, "learning", index).random(5),
                                  np.random.default_rng(ss).random(5))
    # seed_streams: the three children of that sequence, in the order explore, sensor, search
    gens = seed_streams(9, index)
    for name, child in zip(("explore", "sensor", "search"), ss.spawn(3)):
        np.testing.assert_array_equal(gens[name].random(5), np.random.default_rng(child).random(5))


@pytest.mark.parametrize("args, name", [
    ((0, "warmup"), "purpose"),
    ((0, "learning"), "index"),
    ((0, "learning", -1), "index"),
    ((0, "learning", 1.0), "index"),
    ((0, "demonstration", 0), "index"),
    ((None, "evaluation"), "root_seed"),
    ((-3, "evaluation"), "root_seed"),
    ((True, "evaluation"), "root_seed"),
])
def test_streams_reject_bad_arguments(args, name):
    with pytest.raises(ValueError, match=name):
        streams.sequence(*args)
    with pytest.raises(ValueError, match=name):
        streams.generator(*args)


def test_trial_starts_drawn_per_trial_from_the_runs_stream(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    ctrl, point = SumController((10, 10), 2.0), small_cfg(updates=2)
    cfg = small_cfg(updates=2, trial_starts="distribution")
    start = np.array([0.5, 0.05])
    plain = train(plant, ctrl, theta0, start, point, root_seed=5, seed_indices=[0, 1])
    # a sampler that always returns the start point: the same history bit for bit (its stream is apart)
    same = train(plant, ctrl, theta0, start, cfg, root_seed=5, seed_indices=[0, 1],
                 trial_starts=lambda rng, n: np.tile(start, (n, 1)) + 0.0 * rng.standard_normal((n, 1)))
    for key, value in plain.arrays().items():
        np.testing.assert_array_equal(getattr(same, key), value)
    drawn = []

    def box(rng, n):
        rows = np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-0.05, 0.05, n)])
        drawn.append(rows)
        return rows

    moved = train(plant, ctrl, theta0, start, cfg, root_seed=5, seed_indices=[0, 1], trial_starts=box)
    assert len(drawn) == 2 * 3 and all(d.shape == (cfg.trials_per_update, 2) for d in drawn)  # 2 runs x 3 rounds
    assert not np.array_equal(moved.trial_reward, plain.trial_reward)
    np.testing.assert_array_equal(moved.eval_reward[:, 0], plain.eval_reward[:, 0])  # the evaluation stays at start
    again = train(plant, ctrl, theta0, start, cfg, root_seed=5, seed_indices=[0, 1], trial_starts=box)
    np.testing.assert_array_equal(again.theta, moved.theta)
    with pytest.raises(ValueError, match="trial_starts returned shape"):
        train(plant, ctrl, theta0, start, cfg, root_seed=5, seed_indices=[0],
              trial_starts=lambda rng, n: np.zeros((n, 3)))
    with pytest.raises(ValueError, match="needs a start distribution"):
        train(plant, ctrl, theta0, start, cfg, root_seed=5, seed_indices=[0])
    # with "point" a sampler is not used
    ignored = train(plant, ctrl, theta0, start, point, root_seed=5, seed_indices=[0, 1], trial_starts=box)
    np.testing.assert_array_equal(ignored.theta, plain.theta)
