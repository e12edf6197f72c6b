"""The ball-interception dribbler: rollers that grip, a capture that needs contact, the keep test."""

import numpy as np
import pytest
import yaml

from zpolicy.demonstrators import teleoperator_demo
from zpolicy.plants.ball_interception import BallInterception, BallInterceptionParams, roller_frames
from zpolicy.plants.ball_interception.model import ROLLER_RADIUS, ROLLERS

PLANT = BallInterception()  # the dribbler and its capture rule (the defaults)
PROXIMITY = BallInterception(BallInterceptionParams(capture_rule="proximity"))  # same physics, old rule
LEGACY = BallInterception(BallInterceptionParams(dribbler=False, capture_rule="proximity"))
DT = PLANT.control_period


def roll_in(plant, d0, ball_speed, robot_speed=0.0, n_steps=60):
    """Ball at distance ``d0`` rolling (no slip) towards a robot that drives at ``robot_speed``; the batch after
    ``n_steps`` (or the capture) and the ``in_contact`` of every step."""
    batch = plant.batch(len(ball_speed))
    batch.reset(np.full((len(ball_speed), 1), d0))
    state = batch.state()
    v = plant.model.nq + plant.ball_qvel
    state[:, v] = -np.asarray(ball_speed)  # towards the robot (-x)
    state[:, v + 4] = -np.asarray(ball_speed) / plant.params.ball_radius  # rolling: w_y = v_x / r
    batch.set_state(state)
    contact = []
    for _ in range(n_steps):
        batch.apply(np.full(len(ball_speed), robot_speed))
        contact.append(batch.outcome().in_contact.copy())
        if batch.outcome().done.all():
            break
    return batch, np.array(contact)


def drive_until_captured(plant, starts, speed, n_steps=200):
    """Drive at constant ``speed`` from ``starts``; the state of each sim at its capture (NaN if none)."""
    batch = plant.batch(len(starts))
    batch.reset(starts)
    final = np.full((len(starts), plant.model.nq + plant.model.nv), np.nan)
    for _ in range(n_steps):
        batch.apply(np.full(len(starts), speed))
        now = batch.outcome().captured & np.isnan(final[:, 0])
        final[now] = batch.state()[now]
        if batch.outcome().done.all():
            break
    return batch, final


# --- parameters -----------------------------------------------------------------------------------


def test_unknown_capture_rule_names_it_and_the_choices():
    with pytest.raises(ValueError, match=r"capture_rule.*'dribbler'.*'proximity'.*'grab'"):
        BallInterceptionParams(capture_rule="grab")


def test_dribbler_rule_needs_the_dribbler():
    with pytest.raises(ValueError, match="dribbler"):
        BallInterceptionParams(dribbler=False)  # the default rule is "dribbler"
    BallInterceptionParams(dribbler=False, capture_rule="proximity")  # the old model is fine


@pytest.mark.parametrize("field, value", [
    ("dribbler", 1), ("roller_speed", -1.0), ("roller_friction", 0.0), ("roller_timeconst", 0.005),
    ("roller_dampratio", 0.0), ("roller_preload", 0.0), ("roller_preload", 0.02), ("roller_press", -5.0),
    ("keep_time", 0.0), ("keep_speed", -1.0), ("keep_yaw_rate", np.nan), ("roller_speed", True),
])
def test_bad_dribbler_params_raise_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        BallInterceptionParams(**{field: value})


def test_yaml_lists_the_fields_in_order():
    from dataclasses import fields
    from pathlib import Path

    conf = yaml.safe_load((Path(__file__).parents[1] / "conf/plant/ball_interception.yaml").read_text())
    assert list(conf) == [f.name for f in fields(BallInterceptionParams)]
    assert BallInterceptionParams(**conf) == BallInterceptionParams()


# --- model ----------------------------------------------------------------------------------------


def test_rollers_meet_only_the_ball_and_touch_it_on_the_bumper():
    m = PLANT.model
    ball = m.geom("ball").id
    for name in ROLLERS:
        g = m.geom(name)
        assert g.contype[0] == 0 and g.conaffinity[0] == 0  # no collisions but the explicit pair
        pair = m.pair(name)
        assert {pair.geom1[0], pair.geom2[0]} == {g.id, ball} and pair.dim[0] == 3
    assert m.npair == 2
    # the robot's total mass is still robot_mass
    assert m.body("robot").subtreemass[0] == pytest.approx(PLANT.params.robot_mass, rel=1e-12)
    # a ball resting on the bumper face touches each roller exactly at the spring's touching position
    for r in (0.11, 0.1):
        pos, _, normal = roller_frames(r)
        centre = np.array([0.22 + r, 0.0, r])
        np.testing.assert_allclose(np.linalg.norm(pos - centre, axis=1), r + ROLLER_RADIUS, rtol=1e-12)
        assert np.all(normal[:, 0] < 0) and np.all(normal[:, 2] > 0)  # on the ball's rear upper half


def test_rollers_spin_to_give_backspin():
    # a free roller's surface at the contact moves back towards the robot and down
    pos, quat, normal = roller_frames(0.11)
    import mujoco

    for i in range(2):
        frame = np.zeros(9)
        mujoco.mju_quat2Mat(frame, quat[i])
        axle = frame.reshape(3, 3)[:, 2]
        surface = np.cross(axle * PLANT.params.roller_speed / ROLLER_RADIUS, -ROLLER_RADIUS * normal[i])
        assert surface[0] < 0 and surface[2] < 0 and abs(surface[1]) < 1e-12
        assert np.linalg.norm(surface) == pytest.approx(PLANT.params.roller_speed)


def test_reset_puts_the_rollers_at_rest_and_drives_them():
    batch = PLANT.batch(2)
    batch.reset([[1.0], [0.5]])
    nq = PLANT.model.nq
    state = batch.state()
    assert state.shape == (2, 27) and PLANT.ball_qpos == 7
    np.testing.assert_array_equal(state[:, 3:7], 0.0)  # arms at their rest, rollers at angle 0
    np.testing.assert_array_equal(state[:, nq:], 0.0)  # everything at rest
    np.testing.assert_allclose(batch.ctrl[:, 3:5], PLANT.params.roller_speed / ROLLER_RADIUS)
    assert not batch.outcome().in_contact.any()
    with pytest.raises(ValueError, match="starts"):
        batch.reset([[0.05, 0.3], [1.0, 0.0]])  # off the mouth's axis and close: refused as before


def test_without_the_dribbler_the_physics_is_the_old_one_bit_for_bit():
    # final states computed with the code before the dribbler (commit 1b53ad9), same starts and controls, under
    # the pinned numerics (pipeline.core.numerics; numpy's sin below rounds differently with AVX-512 loops)
    m = LEGACY.model
    assert (m.nq, m.nv, m.nu, m.nsensor, m.npair, m.ngeom) == (10, 9, 3, 0, 0, 6)
    batch = LEGACY.batch(3)
    batch.reset(np.array([[2.0, 0.0], [0.5, 0.0], [1.0, 0.3]]))
    states = []
    for t in range(120):
        batch.apply(np.array([0.8, 0.15, 1.2 * (1 + 0.5 * np.sin(0.1 * t))]))
        states.append(batch.state().copy())
    recorded_119_2 = [
        4.307775560746193, 1.4307978158597892, 0.43235605726961873, 4.898029006993513, 1.7141346885726843,
        0.10994697915420715, -0.980837050122926, -0.10269912308760129, 0.06442937112660024,
        -0.1525136956454267, 0.6738721827626482, 0.3174498354967658, 0.05423444839618638, 0.9717068479511086,
        0.5102139556581228, -0.018800261127904207, -1.6172533897356862, 9.39869399079301, -1.0716191500811265]
    recorded_59_2 = [
        2.019249076948181, 0.6063839336210813, 0.2767319596055311, 2.8334576769238855, 0.8452380646636096,
        0.10998681753286331, 0.9626349943522313, 0.15217162311673574, -0.20272783395211122,
        0.09528425949537644, 0.826967896732892, 0.23913733824894717, 0.026755600864071707,
        1.1125212487164706, 0.35797629757765537, 0.009173836832977034, -1.3115143913060754, 9.958381912206786,
        -1.8323451015293108]
    recorded_119_0_x = [3.0748306304668502, 3.409841194876479, 0.7994630949403934, 0.7820537045104685]
    recorded_119_1_x = [0.5840340456349925, 0.9151734068121917, 0.14945154521156773, 0.14885937164115434]
    np.testing.assert_array_equal(states[119][2], recorded_119_2)  # bit for bit: MuJoCo is deterministic
    np.testing.assert_array_equal(states[59][2], recorded_59_2)
    np.testing.assert_array_equal(states[119][0][[0, 3, 10, 13]], recorded_119_0_x)
    np.testing.assert_array_equal(states[119][1][[0, 3, 10, 13]], recorded_119_1_x)


# --- capture --------------------------------------------------------------------------------------


def test_a_ball_rolled_gently_into_the_mouth_is_captured_and_kept():
    batch, contact = roll_in(PLANT, 0.1, [0.3, 0.5])
    out = batch.outcome()
    assert out.captured.all() and not out.failed.any()
    assert contact[-1].all() and out.has_ball.all()
    assert PLANT.keep_test(batch.state()).all()


def test_a_creeping_robot_captures_and_keeps_the_ball():
    p = PLANT.params
    batch, final = drive_until_captured(PLANT, [[0.2], [0.5]], 0.1)
    out = batch.outcome()
    assert out.captured.all()
    # no capture before contact: the rollers touch the ball below d ~ 1.76 roller_preload
    lag = p.robot_mass / p.speed_gain
    earliest = (0.5 - 1.8 * p.roller_preload) / 0.1 + lag
    assert (batch.capture_step[1] + 1) * DT >= earliest
    assert PLANT.keep_test(final).all()
    assert PLANT.keep_test(final, duration=1.0, speed=2.0, yaw_rate=0.0).all()  # straight on, faster


def test_the_final_reward_is_the_relative_speed_at_capture():
    p = PLANT.params
    batch = PLANT.batch(1)
    batch.reset([[0.3]])
    rewards = []
    while not batch.outcome().done[0]:
        batch.apply(np.array([0.15]))
        rewards.append(batch.outcome().reward[0])
    out = batch.outcome()
    assert out.captured[0] and out.in_contact[0]
    assert rewards[:-1] == [-1.0] * (len(rewards) - 1)
    assert rewards[-1] == pytest.approx(-p.final_reward_scale * out.relative_speed[0])
    assert out.relative_speed[0] <= p.capture_speed


def test_a_ball_rolled_in_fast_bounces_away():
    batch, contact = roll_in(PLANT, 0.3, [2.0, 3.0], n_steps=60)
    out = batch.outcome()
    assert not out.captured.any()
    assert (out.ball_distance > 0.1).all()  # bounced back out of the mouth
    assert not contact[-1].any()


def test_a_robot_hitting_the_ball_fast_does_not_capture_it():
    # commanded 2 m/s from 0.6 m (about 1.9 m/s at the impact) : the ball bounces off at ~(1 + e) v and is pushed on
    batch, _ = drive_until_captured(PLANT, [[0.6]], 2.0, n_steps=45)
    assert not batch.outcome().captured[0] and batch.capture_step[0] == -1


def test_a_ball_near_but_not_touching_is_captured_only_by_the_proximity_rule():
    # 1 cm of gap, robot stopped: the rollers (touching below ~7 mm) never reach it
    states = {}
    for plant, captured in ((PLANT, False), (PROXIMITY, True), (LEGACY, True)):
        batch = plant.batch(1)
        batch.reset([[0.01]])
        for _ in range(30):
            batch.apply(np.array([0.0]))
        out = batch.outcome()
        assert not out.in_contact[0]
        assert out.captured[0] == captured, plant.params.capture_rule
        if captured:  # the proximity rule: capture_steps steps, at once
            assert batch.capture_step[0] == plant.params.capture_steps - 1
        states[plant] = batch.state()
    assert not PLANT.keep_test(states[PROXIMITY])[0]  # a proximity capture the rollers do not hold


def test_the_teleoperator_still_captures_under_the_dribbler_rule():
    from pathlib import Path

    from zpolicy import streams

    demo_args = yaml.safe_load((Path(__file__).parents[1] / "conf/experiment/robot.yaml").read_text())["demo"]
    demo = teleoperator_demo(PLANT, streams.generator(0, "demonstration"), start_distance=2.0, **demo_args)
    assert demo.captured and not demo.failed
    assert 4.0 <= demo.capture_time <= 7.5
    old = teleoperator_demo(PROXIMITY, streams.generator(0, "demonstration"), start_distance=2.0, **demo_args)
    assert demo.capture_step >= old.capture_step  # the contact comes after the proximity


# --- keep test ------------------------------------------------------------------------------------


def test_state_rows_resume_the_physics():
    batch = PLANT.batch(1)
    batch.reset([[0.3]])
    for _ in range(20):
        batch.apply(np.array([0.3]))
    resumed = PLANT.batch(1)
    resumed.set_state(batch.state())
    for _ in range(20):
        batch.apply(np.array([0.3]))
        resumed.apply(np.array([0.3]))
    # only the solver's warm start is not in the row: the same trajectory to the solver's tolerance
    np.testing.assert_allclose(resumed.state(), batch.state(), atol=1e-6)
    with pytest.raises(ValueError, match="states"):
        resumed.set_state(np.zeros((1, 19)))


def test_keep_test_checks_its_arguments():
    batch, final = drive_until_captured(PLANT, [[0.2]], 0.1)
    states = np.vstack([final, np.full_like(final, np.nan)])
    np.testing.assert_array_equal(PLANT.keep_test(states, duration=0.3), [True, False])  # NaN row: not kept
    for name, bad in (("duration", 0.0), ("speed", -1.0), ("yaw_rate", np.inf), ("duration", True)):
        with pytest.raises(ValueError, match=name):
            PLANT.keep_test(final, **{name: bad})
    with pytest.raises(ValueError, match="states"):
        PLANT.keep_test(final[:, :19])
    with pytest.raises(ValueError, match="dribbler"):
        LEGACY.keep_test(np.zeros((1, 19)))


def test_a_hard_turn_loses_the_ball():
    # 2 m/s while turning at 2 rad/s: 4 m/s^2 sideways, beyond what the rollers' grip gives
    _, final = drive_until_captured(PLANT, [[0.2]], 0.1)
    assert PLANT.keep_test(final)[0]
    assert not PLANT.keep_test(final, speed=2.0, yaw_rate=2.0)[0]
