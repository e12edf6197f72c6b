"""The configured plant (zpolicy.plants.model), the generic linearisation and the configured demonstrators.

Oracles: Gymnasium's own InvertedPendulum-v5 / InvertedDoublePendulum-v5 (the same unmodified
MJCF, stepped by Gymnasium's code), MuJoCo's mjd_transitionFD on an Euler model, and the nonlinear
simulation a linearisation must predict.
"""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from zpolicy.analysis import linearise_plant
from zpolicy.demonstrators import lqg_controllers, lqr_pd_gains, pd_controllers, pd_sample_controllers
from zpolicy.linearise import step_jacobians
from zpolicy.plants.cartpole import CartPole, CartPoleParams
from zpolicy.plants.model import (
    Bound,
    Input,
    ModelParams,
    ModelPlant,
    Penalty,
    Reward,
    StartDistribution,
    model_path,
    parse_quantity,
)
from zpolicy.rollout import evaluate

ASSETS = "gymnasium:envs/mujoco/assets/"


def pendulum(**changes) -> ModelParams:
    """Gymnasium's InvertedPendulum-v5 as values (gymnasium/envs/mujoco/inverted_pendulum_v5.py)."""
    values = dict(model=ASSETS + "inverted_pendulum.xml", actuator="slide", substeps=2,
                  inputs={"x": Input("qpos:slider"), "angle": Input("qpos:hinge")},
                  failure={"angle": Bound("qpos:hinge", -0.2, 0.2)}, reward=Reward("alive", 1.0, {}),
                  start=StartDistribution(qpos_noise="uniform", qvel_noise="uniform", qpos_scale=0.01, qvel_scale=0.01))
    values.update(changes)
    return ModelParams(**values)


def double_pendulum() -> ModelParams:
    """Gymnasium's InvertedDoublePendulum-v5 as values (inverted_double_pendulum_v5.py)."""
    return ModelParams(
        model=ASSETS + "inverted_double_pendulum.xml", actuator="slide", substeps=5,
        inputs={"x": Input("qpos:slider"), "angle1": Input("qpos:hinge"), "angle2": Input("qpos:hinge2")},
        failure={"tip": Bound("site:tip:z", 1.0, None)},
        reward=Reward("alive", 10.0, {"x": Penalty("site:tip:x", 0.01), "y": Penalty("site:tip:z", 1.0, 2.0),
                                       "v1": Penalty("qvel:hinge", 1e-3), "v2": Penalty("qvel:hinge2", 5e-3)}),
        start=StartDistribution(qpos_noise="uniform", qvel_noise="normal", qpos_scale=0.1, qvel_scale=0.1))


CASES = {"InvertedPendulum-v5": pendulum, "InvertedDoublePendulum-v5": double_pendulum}


@pytest.mark.parametrize("env_id", CASES)
def test_steps_are_gymnasiums_bit_for_bit(env_id):
    plant = ModelPlant(CASES[env_id]())
    env = gym.make(env_id)
    rng = np.random.default_rng(1)
    for seed in range(3):
        env.reset(seed=seed)
        data = env.unwrapped.data
        batch = plant.batch(1)
        batch.reset(np.concatenate([data.qpos, data.qvel])[None])
        for _ in range(40):
            u = rng.uniform(-0.4, 0.4)
            _, reward, terminated, _, _ = env.step(np.array([u]))
            batch.apply(np.array([u]))
            out = batch.outcome()
            np.testing.assert_array_equal(batch.state()[0], np.concatenate([data.qpos, data.qvel]))
            assert bool(out.failed[0]) == terminated
            # Gymnasium reads the tip after mj_step, one substep stale; the plant reads it current
            assert out.reward[0] == pytest.approx(reward, abs=1e-5)
            if terminated:
                break
    env.close()


@pytest.mark.parametrize("env_id", CASES)
def test_start_states_are_gymnasiums_reset(env_id):
    plant = ModelPlant(CASES[env_id]())
    env = gym.make(env_id)
    for seed in range(5):
        env.reset(seed=seed)
        data = env.unwrapped.data
        start = plant.start_states(np.random.default_rng(seed), 1)[0]
        np.testing.assert_array_equal(start, np.concatenate([data.qpos, data.qvel]))
    env.close()


def test_reward_forms_and_failure():
    plant = ModelPlant(pendulum(target={"angle": Bound("qpos:hinge", -0.05, 0.05)}, reward=Reward("target", 1.0, {})))
    batch = plant.batch(3)
    batch.reset(np.array([[0.0, 0.0], [0.0, 0.1], [0.0, 0.19]]))
    batch.apply(np.array([0.0, 0.0, 0.0]))
    out = batch.outcome()
    assert out.reward.tolist() == [0.0, -1.0, -1.0]
    np.testing.assert_array_equal(out.fill, [-1.0, -1.0, -1.0])
    batch.reset(np.array([[0.0, 0.0], [0.0, 0.25], [0.0, -0.3]]))
    batch.apply(np.zeros(3))
    assert batch.outcome().failed.tolist() == [False, True, True]
    e = batch.controller_inputs(None)
    np.testing.assert_array_equal(e, -batch.state()[:, :2])


def test_states_in_target_reads_the_target_rules_from_each_state():
    target = {"angle": Bound("qpos:hinge", -0.05, 0.05), "x": Bound("qpos:slider", None, 0.5)}
    plant = ModelPlant(pendulum(target=target, reward=Reward("target", 1.0, {})))
    states = np.array([[0.0, 0.0, 0.0, 0.0], [0.0, 0.1, 0.0, 0.0], [0.6, 0.0, 0.0, 0.0], [-5.0, -0.05, 1.0, 1.0]])
    assert plant.states_in_target(states).tolist() == [True, False, False, True]
    assert ModelPlant(pendulum()).states_in_target(states).tolist() == [True] * 4  # no target rule: every state
    with pytest.raises(ValueError):
        plant.states_in_target(np.array([[0.0, np.nan, 0.0, 0.0]]))


@pytest.mark.parametrize("change, words", [
    ({"model": "no/such/file.xml"}, ["no/such/file.xml", "no such file"]),
    ({"model": "nosuchpackage:assets/x.xml"}, ["nosuchpackage", "not installed"]),
    ({"actuator": "motor"}, ["actuator", "'motor'", "'slide'"]),
    ({"inputs": {"x": Input("qpos:cart")}}, ["inputs", "qpos:cart", "no joint named 'cart'"]),
    ({"failure": {"a": Bound("sensor:gyro", -1.0, 1.0)}}, ["failure", "no sensor named 'gyro'"]),
    ({"start": StartDistribution(qpos=[0.0, 0.0, 0.0])}, ["start.qpos", "nq = 2"]),
])
def test_bad_names_are_one_line_errors(change, words):
    with pytest.raises(ValueError) as info:
        ModelPlant(pendulum(**change))
    message = str(info.value)
    assert "\n" not in message
    for word in words:
        assert word in message


@pytest.mark.parametrize("spec", ["qpos", "joint:hinge", "qpos:hinge:1", "site:tip", "site:tip:w", "sensor:s:x", 3])
def test_malformed_quantities(spec):
    with pytest.raises(ValueError, match="quantity"):
        parse_quantity(spec)


def test_model_path_reads_package_files():
    path = model_path(ASSETS + "inverted_pendulum.xml")
    assert path.is_file() and path.name == "inverted_pendulum.xml"


def test_transition_and_step_methods_agree_on_an_euler_model():
    plant = CartPole(CartPoleParams(substeps=5))
    assert int(plant.model.opt.integrator) == int(mujoco.mjtIntegrator.mjINT_EULER)
    for qpos, qvel, u in ((np.zeros(2), np.zeros(2), 0.0), (np.array([0.3, 0.1]), np.array([0.2, -0.3]), 1.0)):
        A1, B1 = step_jacobians(plant.model, 0, 5, qpos, qvel, u, method="transition")
        A2, B2 = step_jacobians(plant.model, 0, 5, qpos, qvel, u, method="step")
        np.testing.assert_allclose(A2, A1, atol=1e-8)
        np.testing.assert_allclose(B2, B1, atol=1e-8)
    # at rest with one substep, the chain is the cart-pole's own linearisation
    ss = linearise_plant(CartPole())
    A, B = step_jacobians(CartPole().model, 0, 1, np.zeros(2), np.zeros(2), method="transition")
    np.testing.assert_allclose(A, ss.A, atol=1e-12)
    np.testing.assert_allclose(B, ss.B, atol=1e-12)


@pytest.mark.parametrize("env_id", CASES)
def test_rk4_linearisation_predicts_the_simulation(env_id):
    plant = ModelPlant(CASES[env_id]())
    with pytest.raises(ValueError, match="RK4"):
        step_jacobians(plant.model, 0, plant.params.substeps, np.zeros(plant.model.nq), np.zeros(plant.model.nv),
                       method="transition")
    ss = linearise_plant(plant)
    n = 2 * plant.model.nv
    assert ss.A.shape == (n, n) and ss.dt == plant.control_period
    rng = np.random.default_rng(0)
    batch = plant.batch(2)
    for _ in range(3):
        dx, du = 1e-4 * rng.standard_normal(n), 1e-4 * rng.standard_normal()
        batch.reset(np.vstack([np.zeros(n), dx]))  # qpos = 0 is not quite an equilibrium (Gymnasium's pole
        batch.apply(np.array([0.0, du]))           # leans by 1 mm): the model is of deviations from the nominal step
        nominal, moved = batch.state()
        change = ss.A @ dx + ss.B[:, 0] * du
        # linear to second order: the error is O(|dx|^2), far below the change itself
        assert np.abs(moved - nominal - change).max() < 1e-3 * np.abs(change).max()


def test_pd_sample_controllers_are_two_pd_laws():
    ctrl, theta = pd_sample_controllers(0.02, 1.0, 2.0, 30.0, 5.0)
    ctrl2, theta2 = pd_controllers(0.02, [(1.0, 2.0), (30.0, 5.0)])
    assert ctrl.degrees == ctrl2.degrees == (2, 2)
    np.testing.assert_array_equal(theta, [2.0 / 0.02, -(1.0 + 2.0 / 0.02), 0.0, 5.0 / 0.02, -(30.0 + 5.0 / 0.02), 0.0])
    np.testing.assert_array_equal(theta, theta2)
    with pytest.raises(ValueError, match="gains"):
        pd_controllers(0.02, [(1.0, np.nan)])


@pytest.mark.slow
def test_lqr_split_and_lqg_balance_the_pendulum():
    plant = ModelPlant(pendulum())
    ss = linearise_plant(plant)
    starts = plant.start_states(np.random.default_rng(0), 20)
    gains = lqr_pd_gains(ss, [1.0, 10.0, 0.1, 0.1], 1.0)
    ctrl, theta = pd_controllers(plant.control_period, gains)
    assert evaluate(plant, ctrl, np.tile(theta, (20, 1)), starts, 1000).returns.min() == 1000.0
    ctrl, theta = lqg_controllers(ss, [1.0, 10.0, 0.1, 0.1], 1.0, [1e-4] * 4, [1e-4] * 2)
    assert ctrl.degrees == (5, 5)
    assert evaluate(plant, ctrl, np.tile(theta, (20, 1)), starts, 1000).returns.min() == 1000.0
    with pytest.raises(ValueError, match="coordinates"):
        single = ModelPlant(pendulum(inputs={"angle": Input("qpos:hinge")}))
        lqr_pd_gains(linearise_plant(single), [1.0, 10.0, 0.1, 0.1], 1.0)


@pytest.mark.slow
def test_the_cartpole_on_the_generic_plant_is_bit_for_bit_given_its_exact_mjcf(tmp_path):
    """The paper's cart-pole as a configured plant gives CartPole's bits (issue 21's measurement).

    ``build_model`` writes the pole's inertia m (2l)^2 / 12 into the model; cartpole.xml holds it
    rounded to 14 digits, so the generic plant, which compiles a file as it is, needs the file with
    that value in full precision. Then every rollout and evaluation output is the same bytes (the
    inputs up to the sign of zero: ``w - y`` against CartPole's ``-y``).
    """
    from zpolicy.controllers import SumController
    from zpolicy.plants.cartpole import XML_PATH, discrete_lqr
    from zpolicy.rollout import rollout

    params = CartPoleParams()
    inertia = params.mass_pole * (2 * params.half_length) ** 2 / 12.0
    rounded = "0.0083333333333333 0.0083333333333333 1e-6"
    text = XML_PATH.read_text()
    assert rounded in text, "cartpole.xml's pole inertia changed: update this test"
    exact = tmp_path / "cartpole_exact.xml"
    exact.write_text(text.replace(rounded, f"{inertia!r} {inertia!r} 1e-6"))
    generic = ModelPlant(ModelParams(
        model=str(exact), actuator="force", substeps=1, ctrl_limits=[-params.force_max, params.force_max],
        inputs={"x": Input("qpos:slider"), "angle": Input("qpos:hinge")},
        failure={"x": Bound("qpos:slider", -params.x_limit, params.x_limit),
                 "angle": Bound("qpos:hinge", -params.angle_limit, params.angle_limit)},
        target={"x": Bound("qpos:slider", -params.target_x, params.target_x),
                "angle": Bound("qpos:hinge", -params.target_angle, params.target_angle)},
        reward=Reward("target"), start=StartDistribution(qpos=[0.5, 0.05])))
    cartpole = CartPole(params)
    # two PD laws from the full-state LQR (u = kp e + kd de/dt as degree-2 z-policies), a controller that balances
    K, _ = discrete_lqr(params, [1000.0, 1000.0, 1.0, 1.0], 0.1)
    K, dt = np.asarray(K, float).ravel(), cartpole.control_period
    controller = SumController((2, 2), 2.0, "output")
    theta = np.concatenate([[-K[i + 2] / dt, K[i] + K[i + 2] / dt, 0.0] for i in (0, 1)])
    starts = np.array([(x, a) for a in np.linspace(-0.1, 0.1, 6) for x in np.linspace(-1.0, 1.0, 11)])
    runs = [evaluate(p, controller, np.repeat(theta[None], len(starts), 0), starts, 500) for p in (cartpole, generic)]
    noise = np.random.default_rng(0).standard_normal((29, 500, 1)) * 2.0
    runs += [rollout(p.batch(29), controller, np.repeat(theta[None], 29, 0), np.repeat([[0.5, 0.05]], 29, 0), 500,
                     noise) for p in (cartpole, generic)]
    for a, b in (runs[:2], runs[2:]):
        assert int(a.alive.sum()) > 0.5 * a.alive.size, "the test controller should balance most episodes"
        for field in ("u", "applied", "rewards", "alive", "end_step", "failed", "diverged", "final_state", "returns"):
            x, y = getattr(a, field, None), getattr(b, field, None)
            if x is None and y is None:
                continue
            assert np.asarray(x).tobytes() == np.asarray(y).tobytes(), field
        assert np.array_equal(a.e, b.e), "e"  # equal values; -0.0 in CartPole where the generic plant has +0.0
