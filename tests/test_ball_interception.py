"""Ball-interception plant (paper section V-B): physics, sensing, task, demonstrator, lockstep batches."""

import pickle

import numpy as np
import pytest

from zpolicy.controllers import SumController
from zpolicy.demonstrators import teleoperator_demo
from zpolicy.plants.ball_interception import (
    BallInterception,
    BallInterceptionParams,
    restitution,
)
from zpolicy.rollout import rollout

PLANT = BallInterception()
# The model before the dribbler and its capture rule, for the tests of the bumper's bounce and the proximity rule.
LEGACY = BallInterception(BallInterceptionParams(dribbler=False, capture_rule="proximity"))
DT = PLANT.control_period
START = 2.0  # the paper's start: the ball at rest 2 m straight ahead (V-B)


def straight_ahead(n, distance=START):
    """(n, 1) start rows: the ball at rest ``distance`` m straight ahead."""
    return np.full((n, 1), distance)


def run_constant(plant, starts, speeds, n_steps):
    """Drive each sim at its constant speed command; record ball speed and outcomes per step."""
    batch = plant.batch(len(starts))
    batch.reset(starts)
    ball_speed, robot_speed = [], []
    for _ in range(n_steps):
        batch.apply(np.asarray(speeds, dtype=float))
        ball_speed.append(batch.ball_speed().copy())
        robot_speed.append(batch.robot_speed().copy())
        if batch.outcome().done.all():
            break
    return batch, np.array(ball_speed), np.array(robot_speed)


# --- parameters and model -------------------------------------------------------------------------


@pytest.mark.parametrize("field, value", [
    ("robot_mass", 0.0), ("max_speed", -1.0), ("max_force", np.nan), ("ball_radius", 0.2),
    ("ball_rolling_friction", -0.001), ("bumper_dampratio", 0.0), ("control_period", np.inf),
    ("substeps", 2.5), ("capture_steps", 0), ("sensor_noise_std", -0.1), ("outlier_probability", 1.5),
    ("bumper_timeconst", 0.001), ("lose_distance", 0.0), ("capture_speed", 0.0), ("capture_steps", True),
    ("yaw_gain", "4"),
])
def test_bad_params_raise_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        BallInterceptionParams(**{field: value})


def test_the_start_is_not_a_plant_parameter():
    # the start belongs to the experiment: the plant accepts a short lose_distance, the reset checks it
    assert not hasattr(BallInterceptionParams(), "start_distance")
    with pytest.raises(TypeError):
        BallInterceptionParams(start_distance=2.0)
    plant = BallInterception(BallInterceptionParams(lose_distance=1.5))
    batch = plant.batch(1)
    batch.reset(straight_ahead(1, 1.0))  # centre distance 1.0 + 0.33 m < 1.5 m
    with pytest.raises(ValueError, match="lose_distance"):
        batch.reset(straight_ahead(1, 1.2))


@pytest.mark.parametrize("n_sims", [0, -2, 2.5, True])
def test_batch_size_must_be_a_positive_int(n_sims):
    with pytest.raises(ValueError, match="n_sims"):
        PLANT.batch(n_sims)


def test_params_of_another_plant_are_refused():
    from zpolicy.plants.cartpole import CartPoleParams

    with pytest.raises(TypeError, match="params"):
        BallInterception(CartPoleParams())


def test_model_carries_the_parameters():
    p = BallInterceptionParams(robot_mass=25.0, ball_mass=0.45, ball_radius=0.1, substeps=8)
    m = BallInterception(p).model
    assert m.body("robot").subtreemass[0] == pytest.approx(25.0)  # chassis and the dribbler's rollers
    assert m.body("ball").mass[0] == pytest.approx(0.45)
    assert m.body("ball").inertia == pytest.approx([2 / 3 * 0.45 * 0.1**2] * 3)  # thin shell
    assert m.geom("ball").size[0] == pytest.approx(0.1)
    assert m.opt.timestep == pytest.approx(p.control_period / 8)
    assert m.actuator("vx").forcerange == pytest.approx([-p.max_force, p.max_force])
    # the robot never touches the floor: its contype/conaffinity bits miss the floor's
    floor = m.geom("floor")
    for name in ("chassis", "bumper", "arm_left", "arm_right"):
        g = m.geom(name)
        assert (g.contype[0] & floor.conaffinity[0]) == 0 and (floor.contype[0] & g.conaffinity[0]) == 0
        assert (g.contype[0] & m.geom("ball").conaffinity[0]) != 0


def test_plant_pickles_and_rebuilds_the_same_physics():
    plant = BallInterception(BallInterceptionParams(max_speed=2.0))
    clone = pickle.loads(pickle.dumps(plant))
    assert clone.params == plant.params
    a, _, _ = run_constant(plant, [[1.0]], [1.0], 40)
    b, _, _ = run_constant(clone, [[1.0]], [1.0], 40)
    np.testing.assert_array_equal(a.state(), b.state())


def test_reset_places_the_ball_at_the_start_distance():
    batch = PLANT.batch(3)
    batch.reset([[2.0, 0.0], [1.0, 0.4], [0.0, 0.0]])
    # d is a difference of exact geometry, so only rounding separates it from the request
    np.testing.assert_allclose(batch.controller_inputs(None)[:, 0], [2.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(batch.state()[:, PLANT.ball_qpos + 2], PLANT.params.ball_radius)
    with pytest.raises(ValueError, match="starts"):
        batch.reset([[2.0], [-0.1], [1.0]])
    with pytest.raises(ValueError, match="starts"):
        batch.reset([[2.0], [1.0]])
    with pytest.raises(ValueError, match="lose_distance"):
        batch.reset([[2.0], [1.0], [3.9]])


# --- physics and task -----------------------------------------------------------------------------


def test_acceleration_is_bounded_by_the_force_limit():
    p = PLANT.params
    _, _, robot_speed = run_constant(PLANT, [[3.5]], [p.max_speed], 30)
    # the dribbler's rollers (0.2 of the 30 kg) ride on sprung arms and may lag: the chassis alone bounds it
    a_max = p.max_force / PLANT.model.body("robot").mass[0]
    t = DT * np.arange(1, len(robot_speed) + 1)
    # straight ahead only the x slide works, so |v| <= a_max t; 1e-9 for rounding
    assert np.all(robot_speed[:, 0] <= a_max * t + 1e-9)
    assert robot_speed[-1, 0] > 0.9 * p.max_speed


def test_heading_turns_onto_the_ball():
    batch = PLANT.batch(1)
    batch.reset([[1.5, 0.5]])
    for _ in range(45):
        batch.apply(np.array([0.0]))
    # yaw_gain 4/s: the error of 0.5 rad decays like exp(-4 t), ~1e-3 after 1.5 s
    assert batch.state()[0, 2] == pytest.approx(0.5, abs=0.01)
    for _ in range(10):
        batch.apply(np.array([0.5]))
    v = batch.state()[0, PLANT.model.nq : PLANT.model.nq + 2]
    assert np.arctan2(v[1], v[0]) == pytest.approx(0.5, abs=0.01)  # translation towards the ball


def test_fast_approach_pushes_the_ball_away_slow_ones_capture_it():
    # the bumper's bounce and the proximity rule, on the model without the dribbler (whose rollers absorb
    # part of the impact: tests/test_dribbler.py)
    p = LEGACY.params
    starts = [[2.0], [2.0], [0.5]]
    speeds = [p.max_speed, 0.5, 0.15]
    batch, ball_speed, robot_speed = run_constant(LEGACY, starts, speeds, 300)
    out = batch.outcome()

    # fast: the ball leaves the bumper at about (1 + e) v_robot (robot 70x heavier than the ball);
    # 0.2 of tolerance because MuJoCo's soft contact is a spring-damper only roughly
    contact = int(np.argmax(ball_speed[:, 0] > 0.05))
    ratio = ball_speed[contact : contact + 10, 0].max() / robot_speed[contact, 0]
    assert ratio == pytest.approx(1 + restitution(p.bumper_dampratio), abs=0.2)
    assert ratio > 1.3
    assert out.lost[0] and out.failed[0] and not out.captured[0] and batch.capture_step[0] == -1
    assert out.fill[0] == -1.0 and not out.diverged[0]
    ball_x = batch.state()[0, LEGACY.ball_qpos]
    assert ball_x - (2.0 + LEGACY.touch_distance) > p.max_ball_travel  # pushed beyond the region, not fled 4 m

    # moderate 0.5 m/s from 2 m: captured after a small bounce, final reward within the threshold
    assert out.captured[1] and not out.failed[1] and out.fill[1] == 0.0
    assert 2.0 / 0.5 < batch.capture_step[1] * DT < 2.0 / 0.5 + 0.5

    # creeping at 0.15 m/s < capture_speed: captured as the gap closes to capture_gap, the ball still
    # at rest; the robot lags its target by the velocity-loop time constant m / kv
    assert out.captured[2]
    lag = p.robot_mass / p.speed_gain
    expected = (0.5 - p.capture_gap) / 0.15 + lag + (p.capture_steps - 1) * DT
    assert (batch.capture_step[2] + 1) * DT == pytest.approx(expected, abs=2 * DT)


def test_final_reward_is_the_relative_speed_at_capture():
    # proximity rule: captured before the bumper touches the ball (the dribbler rule: tests/test_dribbler.py)
    p = LEGACY.params
    batch = LEGACY.batch(1)
    batch.reset([[0.5]])
    rewards = []
    while not batch.outcome().done[0]:
        batch.apply(np.array([0.15]))
        out = batch.outcome()
        rewards.append(out.reward[0])
    assert out.captured[0]
    assert rewards[:-1] == [-1.0] * (len(rewards) - 1)
    assert rewards[-1] == pytest.approx(-p.final_reward_scale * out.relative_speed[0])
    # the ball was still at rest, so the relative speed is the robot's (0.15 m/s, within 1 %)
    assert rewards[-1] == pytest.approx(-p.final_reward_scale * 0.15, rel=0.01)
    batch.apply(np.array([0.0]))
    assert batch.outcome().reward[0] == 0.0  # fill after capture


def test_rollout_engine_drives_the_plant():
    p = PLANT.params
    controller = SumController((1,), 0.0)
    theta = np.array([[1.0], [2.0], [50.0]])  # u = k e; k = 50 saturates at max_speed
    batch = PLANT.batch(3)
    horizon = 200
    ep = rollout(batch, controller, theta, straight_ahead(3), horizon)
    assert np.all(np.isfinite(ep.rewards))
    np.testing.assert_array_equal(ep.end_step[:2], batch.capture_step[:2])
    for i in (0, 1):  # -1 per step, the final reward, then fill 0
        t = ep.end_step[i]
        assert ep.rewards[i, t] >= -p.final_reward_scale * p.capture_speed
        assert ep.returns[i] == pytest.approx(-t + ep.rewards[i, t])
    assert ep.failed[2] and not ep.diverged[2]
    assert ep.returns[2] == -horizon  # lost: -1 per step, then fill -1


# --- divergence -----------------------------------------------------------------------------------


def test_nan_control_is_a_diverged_failure_without_nan_rewards():
    batch = PLANT.batch(3)
    batch.reset(straight_ahead(3))
    batch.apply(np.array([np.nan, 0.5, np.inf]))
    out = batch.outcome()
    np.testing.assert_array_equal(out.diverged, [True, False, True])
    np.testing.assert_array_equal(out.done, out.diverged)
    np.testing.assert_array_equal(out.failed, out.diverged)
    assert np.all(np.isfinite(out.reward)) and np.all(np.isfinite(batch.state()))
    assert out.fill[0] == -1.0 and out.fill[2] == -1.0
    for _ in range(5):
        batch.apply(np.array([0.0, 0.5, 0.0]))
    assert batch.outcome().reward[0] == -1.0  # stays ended, counted at fill
    single = PLANT.batch(1)
    single.reset(straight_ahead(1))
    for _ in range(6):
        single.apply(np.array([0.5]))
    np.testing.assert_array_equal(batch.state()[1], single.state()[0])  # the healthy sim is untouched


def test_exploding_state_is_diverged():
    batch = PLANT.batch(2)
    batch.reset(straight_ahead(2))
    batch.qvel[0, PLANT.ball_qvel] = 1e3  # a ball shot off at 1 km/s
    batch.apply(np.array([0.5, 0.5]))
    out = batch.outcome()
    np.testing.assert_array_equal(out.diverged, [True, False])
    assert out.failed[0] and out.done[0] and np.all(np.isfinite(out.reward))


# --- lockstep -------------------------------------------------------------------------------------


STARTS = np.array([[2.0, 0.0], [1.5, 0.3], [1.0, -0.5], [2.5, 0.0]])


def _run(indices, nthread=1, n_steps=150):
    batch = PLANT.batch(len(indices), nthread=nthread)
    batch.reset(STARTS[indices])
    states, rewards = [], []
    for t in range(n_steps):
        u = 1.5 * (1 + 0.5 * np.sin(0.1 * t + np.asarray(indices)))
        batch.apply(u)
        states.append(batch.state().copy())
        rewards.append(batch.outcome().reward.copy())
    return np.array(states), np.array(rewards)


@pytest.mark.slow
def test_batch_of_n_matches_batches_of_one():
    states, rewards = _run([0, 1, 2, 3])
    for i in range(4):
        s1, r1 = _run([i])
        # the same floating-point operations per simulation: bit-identical
        np.testing.assert_array_equal(states[:, i], s1[:, 0])
        np.testing.assert_array_equal(rewards[:, i], r1[:, 0])
    s2, r2 = _run([0, 1, 2, 3], nthread=2)
    np.testing.assert_array_equal(states, s2)
    np.testing.assert_array_equal(rewards, r2)


# --- sensing --------------------------------------------------------------------------------------


def test_sensor_noise_statistics():
    std, prob, mag = 0.02, 0.05, 0.6
    plant = BallInterception(BallInterceptionParams(sensor_noise_std=std, outlier_probability=prob,
                                                    outlier_magnitude=mag))
    noise = plant.sample_sensor_noise(np.random.default_rng(7), 400, 250)
    assert noise.shape == (400, 250, 1)
    n = noise.ravel()
    # outliers are at least mag/2 = 0.3 from 0, inliers within 7.5 sigma of it
    outlier = np.abs(n) > mag / 4
    size = n.size
    # binomial standard error sqrt(p (1-p) / n) = 0.0007; 4 of them
    assert outlier.mean() == pytest.approx(prob, abs=4 * np.sqrt(prob * (1 - prob) / size))
    # sample std of 95,000 Gaussians has relative standard error 1/sqrt(2n) = 0.2 %; 1 % allowed
    assert n[~outlier].std() == pytest.approx(std, rel=0.01)
    assert abs(n[~outlier].mean()) < 4 * std / np.sqrt(size)
    # outlier sizes ~ U(mag/2, mag) plus the Gaussian: mean 0.75 mag, SE 0.087 mag / sqrt(5000)
    assert np.abs(n[outlier]).mean() == pytest.approx(0.75 * mag, abs=0.01)
    assert np.abs(n[outlier]).max() < mag + 5 * std
    assert (n[outlier] > 0).mean() == pytest.approx(0.5, abs=0.03)


def test_sensor_noise_is_reproducible_and_can_be_off():
    plant = PLANT
    a = plant.sample_sensor_noise(np.random.default_rng(3), 5, 40)
    b = plant.sample_sensor_noise(np.random.default_rng(3), 5, 40)
    c = plant.sample_sensor_noise(np.random.default_rng(4), 5, 40)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    quiet = BallInterception(BallInterceptionParams(sensor_noise_std=0.0, outlier_probability=0.0))
    assert quiet.sample_sensor_noise(np.random.default_rng(3), 5, 40) is None
    only_outliers = BallInterception(BallInterceptionParams(sensor_noise_std=0.0, outlier_probability=0.1))
    n = only_outliers.sample_sensor_noise(np.random.default_rng(3), 5, 40)
    assert np.all((n == 0) | (np.abs(n) >= 0.25))
    with pytest.raises(TypeError, match="rng"):
        plant.sample_sensor_noise(3, 5, 40)
    # the controller input is the true distance plus exactly the given noise
    batch = plant.batch(5)
    batch.reset(straight_ahead(5))
    np.testing.assert_allclose(batch.controller_inputs(a[:, 0]), START + a[:, 0], atol=1e-12)


# --- demonstrator ---------------------------------------------------------------------------------


def test_teleoperator_captures_the_ball_slowly_accelerating_then_braking():
    p = PLANT.params
    demo = teleoperator_demo(PLANT, np.random.default_rng(0), start_distance=START)
    assert demo.captured and not demo.failed
    assert 4.0 <= demo.capture_time <= 7.0  # the paper's human needed ~198 steps (6.6 s at 30 Hz)
    n = demo.capture_step + 1
    assert demo.e.shape == demo.u.shape == demo.rewards.shape == (n,)
    assert demo.total_reward == pytest.approx(-(n - 1) + demo.rewards[-1])
    assert demo.rewards[-1] >= -p.final_reward_scale * p.capture_speed
    # the commanded speed rises, peaks in the middle, falls before the ball
    peak = int(np.argmax(np.convolve(demo.u, np.ones(9) / 9, mode="same")))
    assert 0.15 * n < peak < 0.75 * n
    assert demo.u[:5].max() < 0.1 and demo.u[-10:].mean() < 0.5 * demo.u.max()
    # e is the noisy distance: starts near 2 m, ends near 0
    assert np.median(demo.e[:10]) == pytest.approx(2.0, abs=0.1)
    assert np.median(demo.e[-10:]) < 0.1
    again = teleoperator_demo(PLANT, np.random.default_rng(0), start_distance=START)
    np.testing.assert_array_equal(demo.u, again.u)
    np.testing.assert_array_equal(demo.e, again.e)


def test_teleoperator_starts_where_it_is_told():
    near = teleoperator_demo(PLANT, np.random.default_rng(0), start_distance=1.0)
    sensor = PLANT.sample_sensor_noise(np.random.default_rng(0), 1, 1)  # the rng's first draws
    # before the first step the operator sees the true start distance plus that noise
    assert near.e[0] == pytest.approx(1.0 + sensor[0, 0, 0], abs=1e-12)
    assert near.captured and near.capture_step < teleoperator_demo(
        PLANT, np.random.default_rng(0), start_distance=START).capture_step


def test_teleoperator_validates_its_arguments():
    rng = np.random.default_rng(0)
    with pytest.raises(TypeError, match="start_distance"):
        teleoperator_demo(PLANT, rng)  # required: the start belongs to the experiment
    for bad in (-0.5, np.nan, np.inf, None, True):
        with pytest.raises(ValueError, match="start_distance"):
            teleoperator_demo(PLANT, rng, start_distance=bad)
    with pytest.raises(ValueError, match="cruise_speed"):
        teleoperator_demo(PLANT, rng, start_distance=START, cruise_speed=0.0)
    with pytest.raises(ValueError, match="reaction_delay"):
        teleoperator_demo(PLANT, rng, start_distance=START, reaction_delay=-0.1)
    with pytest.raises(TypeError, match="rng"):
        teleoperator_demo(PLANT, 0, start_distance=START)
