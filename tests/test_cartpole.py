"""Cart-pole plant: physics against the analytic equations, task rules, lockstep batches, LQR."""

import mujoco
import numpy as np
import pytest

from zpolicy.plants.cartpole import (
    CartPole,
    CartPoleParams,
    analytic_accelerations,
    discrete_lqr,
    linearise,
    run_state_feedback,
)


@pytest.mark.parametrize("params", [CartPoleParams(), CartPoleParams(mass_pole=0.3, half_length=0.8, gravity=9.81),
                                    CartPoleParams(cart_damping=0.5, pole_damping=0.01)])
def test_accelerations_match_analytic_equations(params):
    plant = CartPole(params)
    data = mujoco.MjData(plant.model)
    rng = np.random.default_rng(1)
    for _ in range(200):
        x, angle = rng.uniform(-2, 2), rng.uniform(-np.pi, np.pi)
        x_dot, angle_dot = rng.normal(0, 2, size=2)
        force = rng.uniform(-15, 15)  # beyond the limit too: the actuator clips
        data.qpos[:] = [x, angle]
        data.qvel[:] = [x_dot, angle_dot]
        data.ctrl[:] = [force]
        mujoco.mj_forward(plant.model, data)
        x_ddot, angle_ddot = analytic_accelerations(params, x_dot, angle, angle_dot, force)
        # Both are the same rigid-body equations in double precision: agreement to round-off.
        np.testing.assert_allclose(data.qacc, [x_ddot, angle_ddot], rtol=0, atol=1e-10)


def test_linearisation_matches_finite_differences():
    params = CartPoleParams(cart_damping=0.2, pole_damping=0.05)
    A, B = linearise(params)

    def f(s, u):
        xdd, add = analytic_accelerations(params, s[2], s[1], s[3], u)
        return np.array([s[2], s[3], xdd, add])

    h = 1e-6
    A_fd = np.column_stack([(f(h * e, 0.0) - f(-h * e, 0.0)) / (2 * h) for e in np.eye(4)])
    B_fd = ((f(np.zeros(4), h) - f(np.zeros(4), -h)) / (2 * h))[:, None]
    # central differences of a smooth function: error O(h^2) plus round-off ~1e-10/h
    np.testing.assert_allclose(A, A_fd, atol=1e-7)
    np.testing.assert_allclose(B, B_fd, atol=1e-7)


def test_lqr_gain_solves_riccati_and_cost_matches():
    params = CartPoleParams()
    q, r = [10.0, 10.0, 1.0, 1.0], 0.5
    K, P = discrete_lqr(params, q, r)
    from scipy import signal

    A, B = linearise(params)
    Ad, Bd, *_ = signal.cont2discrete((A, B, np.eye(4), np.zeros((4, 1))), params.control_period)
    Q, R = np.diag(q), np.array([[r]])
    residual = Ad.T @ P @ Ad - P - Ad.T @ P @ Bd @ np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad) + Q
    assert np.max(np.abs(residual)) < 1e-8 * np.max(np.abs(P))
    # The closed loop is stable and the quadratic cost of the linear closed loop from s0 is s0' P s0.
    Acl = Ad - Bd @ K
    assert np.max(np.abs(np.linalg.eigvals(Acl))) < 1
    s0 = np.array([0.01, 0.005, 0.0, 0.0])
    cost, s = 0.0, s0.copy()
    for _ in range(5000):
        u = -K @ s
        cost += s @ Q @ s + u @ R @ u
        s = Acl @ s
    np.testing.assert_allclose(cost, s0 @ P @ s0, rtol=1e-9)
    # The nonlinear MuJoCo plant under that gain: a tiny start stays close to the linear prediction.
    plant = CartPole(params)
    batch = plant.batch(1)
    batch.reset(s0[None])
    s_lin = s0.copy()
    for _ in range(50):
        batch.apply(-(batch.state() @ K.T)[:, 0])
        s_lin = Acl @ s_lin
    # semi-implicit Euler vs zero-order hold and the nonlinearity: a few percent of the start size
    assert np.max(np.abs(batch.state()[0] - s_lin)) < 2e-3


def test_lqr_balances_from_training_start():
    params = CartPoleParams()
    K, _ = discrete_lqr(params, [1000, 1000, 1, 1], 0.1)
    ret = run_state_feedback(CartPole(params), K, [[0.5, 0.05, 0, 0]], 500)[0]
    assert -150 < ret < 0  # reaches the target and stays; the 1983 PD demonstrator needs 150 steps


def test_reward_and_failure_rules():
    plant = CartPole()
    batch = plant.batch(5)
    starts = np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 0.65], [2.39, 0.0], [0.05, -0.05]])
    batch.reset(starts)
    batch.apply(np.array([0.0, 0.0, 0.0, 10.0, 0.0]))
    out = batch.outcome()
    np.testing.assert_array_equal(out.reward, [0, -1, -1, -1, 0])
    # the leaning pole falls past 0.7 rad within a few steps; the cart at 2.39 m pushed outwards leaves 2.4 m
    for _ in range(20):
        batch.apply(np.array([0.0, 0.0, 0.0, 10.0, 0.0]))
        out = batch.outcome()
        if out.done[2] and out.done[3]:
            break
    assert out.done[2] and out.done[3] and not out.done[0]
    assert np.all(out.fill == -1)


def test_nan_state_is_a_diverged_failure_not_a_nan_reward():
    plant = CartPole()
    batch = plant.batch(2)
    batch.reset(np.zeros((2, 2)))
    batch.qvel[1, 1] = np.nan
    batch.apply(np.zeros(2))
    out = batch.outcome()
    assert out.diverged[1] and out.failed[1] and out.done[1] and not out.failed[0]
    assert np.all(np.isfinite(out.reward))


def test_lockstep_batch_equals_single_simulations():
    plant = CartPole()
    rng = np.random.default_rng(3)
    starts = np.column_stack([rng.uniform(-1, 1, 6), rng.uniform(-0.1, 0.1, 6)])
    forces = rng.uniform(-10, 10, size=(40, 6))
    batch = plant.batch(6)
    batch.reset(starts)
    for f in forces:
        batch.apply(f)
    together = batch.state()
    for i in range(6):
        single = plant.batch(1)
        single.reset(starts[i : i + 1])
        for f in forces:
            single.apply(f[i : i + 1])
        np.testing.assert_array_equal(single.state()[0], together[i])  # bit-identical


@pytest.mark.parametrize("field, value, message", [
    ("mass_pole", -1, "cart-pole parameter mass_pole must be > 0, got -1"),
    ("gravity", -9.8, "cart-pole parameter gravity must be >= 0, got -9.8"),
    ("force_max", np.inf, "cart-pole parameter force_max must be finite, got inf"),
    ("substeps", 0, "cart-pole parameter substeps must be an int >= 1, got 0"),
    ("substeps", 1.5, "cart-pole parameter substeps must be an int >= 1, got 1.5"),
    ("half_length", True, "cart-pole parameter half_length must be a number, got True"),
])
def test_bad_params_name_the_field_and_value(field, value, message):
    with pytest.raises(ValueError) as info:
        CartPoleParams(**{field: value})
    assert str(info.value) == message


def test_bad_batches_and_starts_are_refused():
    with pytest.raises(ValueError, match="starts"):
        CartPole().batch(2).reset(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="n_sims"):
        CartPole().batch(0)
    with pytest.raises(TypeError, match="params"):
        CartPole(params={"mass_pole": 0.1})


def test_plant_pickles_and_rebuilds_the_same_physics():
    import pickle

    plant = CartPole(CartPoleParams(mass_pole=0.2, substeps=2))
    clone = pickle.loads(pickle.dumps(plant))
    assert clone.params == plant.params and clone.control_period == 0.02
    states = []
    for p in (plant, clone):
        batch = p.batch(2, nthread=2)
        batch.reset(np.array([[0.1, 0.05], [-0.2, 0.0]]))
        for _ in range(30):
            batch.apply(np.array([1.0, -2.0]))
        states.append(batch.state())
    np.testing.assert_array_equal(states[0], states[1])
    assert states[0].shape == (2, 4)
