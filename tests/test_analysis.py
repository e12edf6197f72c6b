"""Oracle tests of zpolicy.analysis: the linearised cart-pole loop, its margins and its sensitivity.

References: the analytic cart-pole Jacobian discretised by hand (semi-implicit Euler)
and by scipy's zero-order hold, the nonlinear MuJoCo closed loop of the rollout engine,
the rollout engine's own controller state machine, closed-form margins of first-order
and delayed-integrator loops, the gain and delay at which the linear loop actually goes
unstable, the discrete LQR return-difference inequality, and finite differences.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from conftest import stable_ba
from scipy import linalg, signal

from zpolicy import analysis as za
from zpolicy.controllers import SumController
from zpolicy.demonstrators import pd_sample_controllers
from zpolicy.imitation import fit_zpolicy
from zpolicy.plants.cartpole import CartPole, CartPoleParams, discrete_lqr, linearise
from zpolicy.policy import ba_to_theta, theta_to_ba
from zpolicy.rollout import evaluate

DEMO_GAINS = (1.0, 2.0, 30.0, 5.0)  # conf/experiment/cartpole.yaml demo.gains: x, x_dot, angle, angle_dot


@pytest.fixture(scope="module")
def plant():
    return CartPole()


@pytest.fixture(scope="module")
def plant_ss(plant):
    return za.linearise_plant(plant)


@pytest.fixture(scope="module")
def pd(plant):
    return pd_sample_controllers(plant.control_period, *DEMO_GAINS)


@pytest.fixture(scope="module")
def imitation(plant, pd):
    """Degree-10 z-policies fitted to the PD demonstration from the experiment's demo start."""
    controller, theta = pd
    ep = evaluate(plant, controller, theta[None], np.array([[0.5, 0.05]]), 500)
    fits = [fit_zpolicy(ep.e[0, :, i], ep.applied[0, :, i], 10) for i in range(2)]
    return SumController((10, 10), 0.0), np.concatenate([f.policy.theta for f in fits])


def _first_order(a: float, b: float, dt: float = 0.1):
    return control.ss([[a]], [[b]], [[1.0]], [[0.0]], dt)


def _scaled(controller: SumController, theta, gain: float) -> np.ndarray:
    """theta of gain * controller: every numerator b scaled, the denominators kept."""
    parts = []
    for t, m in zip(controller.split(theta), controller.degrees):
        b, a = theta_to_ba(t, m)
        parts.append(ba_to_theta(gain * b, a))
    return np.concatenate(parts)


def _delayed(controller: SumController, theta, n: int):
    """The controller followed by n samples of delay: b <- [0]*n + b, a <- a + [0]*n (degree m + n)."""
    parts = []
    for t, m in zip(controller.split(theta), controller.degrees):
        b, a = theta_to_ba(t, m)
        parts.append(ba_to_theta(np.concatenate([np.zeros(n), b]), np.concatenate([a, np.zeros(n)])))
    return SumController(tuple(m + n for m in controller.degrees), 0.0), np.concatenate(parts)


# --------------------------------------------------------------------------- linearisation


@pytest.mark.parametrize("substeps", [1, 4])
def test_mujoco_linearisation_matches_analytic_jacobian(substeps):
    """MuJoCo's one-period Jacobian against the analytic model, discretised two ways.

    The Euler integrator of MuJoCo is semi-implicit: v+ = v + h a(s, u), q+ = q + h v+, i.e.
    on the augmented matrix G = [[Ac, Bc], [0, 0]] one step is G_si = I + h G + h^2 E G,
    with E moving the velocity rows into the position rows. Composing it ``substeps`` times
    must reproduce MuJoCo up to the centred finite-difference error of mjd_transitionFD
    (truncation eps^2 ~ 1e-12 times third derivatives of order 10, rounding far below): 1e-10.

    Against the zero-order hold expm(G h)^n the difference is the integrator's O(h^2) error:
    per step |G_si - expm(G h)| <= h^2 |E G - G^2/2| + r3(h |G|), r3(x) = e^x - 1 - x - x^2/2,
    and over n steps at most n times that times max(|G_si|, |expm(G h)|)^(n-1) (spectral norms).
    """
    params = CartPoleParams(substeps=substeps)
    P = za.linearise_plant(CartPole(params))
    assert P.dt == params.control_period
    np.testing.assert_array_equal(P.C, [[1, 0, 0, 0], [0, 1, 0, 0]])
    np.testing.assert_array_equal(P.D, np.zeros((2, 1)))
    Ac, Bc = linearise(params)
    h = params.control_period / substeps
    G = np.zeros((5, 5))
    G[:4, :4], G[:4, 4:] = Ac, Bc
    E = np.zeros((5, 5))
    E[0, 2] = E[1, 3] = 1.0
    G_si = np.eye(5) + h * G + h**2 * E @ G
    AB = np.hstack([P.A, P.B])
    np.testing.assert_allclose(AB, np.linalg.matrix_power(G_si, substeps)[:4], rtol=0, atol=1e-10)

    Ad, Bd, *_ = signal.cont2discrete((Ac, Bc, np.eye(4), np.zeros((4, 1))), params.control_period, method="zoh")
    x = h * np.linalg.norm(G, 2)
    per_step = h**2 * np.linalg.norm(E @ G - G @ G / 2, 2) + (np.exp(x) - 1 - x - x**2 / 2)
    growth = max(np.linalg.norm(G_si, 2), np.linalg.norm(linalg.expm(G * h), 2))
    bound = substeps * per_step * growth ** (substeps - 1)
    difference = np.abs(AB - np.hstack([Ad, Bd])).max()
    assert difference <= bound, f"MuJoCo vs ZOH {difference:.3g} > O(h^2) bound {bound:.3g}"
    # the bound is tight enough to catch a wrong state order (entries of A - I are ~0.3)
    assert bound < 0.05 * np.abs(Ad - np.eye(4)).max()


def test_linearise_plant_rejects_eps_that_the_actuator_would_clip(plant):
    with pytest.raises(ValueError, match="eps"):
        za.linearise_plant(plant, eps=0.5)  # 1e-3 of the 10 N limit is 0.01
    with pytest.raises(ValueError, match="eps"):
        za.linearise_plant(plant, eps=0.0)


# --------------------------------------------------------------------------- controller and loop


@pytest.mark.parametrize("degrees", [(1,), (2, 2), (3, 5), (10, 10)])
def test_policy_ss_equals_the_rollout_state_machine(degrees, rng):
    """The python-control controller against ControllerRun.step on the same inputs (the z^-1 convention)."""
    controller = SumController(degrees, 0.0)
    theta = np.concatenate([ba_to_theta(*stable_ba(rng, m)[:2]) for m in degrees])
    e = rng.normal(size=(60, len(degrees)))
    run = controller.start(theta[None])
    expected = np.array([run.step(e[t][None])[0][0] for t in range(e.shape[0])])
    K = za.policy_ss(controller, theta, 0.02)
    got = np.ravel(control.forced_response(K, U=e.T).outputs)  # one output: (60,) or (1, 60)
    # the same linear recursion in two realisations; poles <= 0.85 keep rounding near 1e-13
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-10 * np.abs(expected).max())


def test_closed_loop_with_disturbance_equals_the_rollout_loop(plant_ss, pd, rng):
    """y of closed_loop under a disturbance d on u vs the engine's loop run on the linear plant by hand."""
    controller, theta = pd
    A, B, C = (np.asarray(m) for m in (plant_ss.A, plant_ss.B, plant_ss.C))
    d = rng.normal(size=80)
    run = controller.start(theta[None])
    s = np.zeros(4)
    expected = []
    for t in range(d.size):
        y = C @ s
        expected.append(y)
        u, _ = run.step(-y[None])  # e_t = -y_t, direct feedthrough on the current y
        s = A @ s + B[:, 0] * (u[0] + d[t])
    got = control.forced_response(za.closed_loop(plant_ss, controller, theta), U=d).outputs.T
    # one recursion in double precision, 80 steps of a loop with spectral radius 0.99
    np.testing.assert_allclose(got, np.array(expected), rtol=0, atol=1e-10 * np.abs(expected).max())


@pytest.mark.parametrize("which", ["pd", "imitation"])
def test_linear_closed_loop_predicts_the_mujoco_closed_loop(which, plant, plant_ss, request):
    """From 1 cm / 1 mrad the linear loop and the MuJoCo rollout agree to the nonlinearity.

    The dynamics' relative nonlinearity is O(angle^2) (sin, cos, angle_dot^2 sin): with the
    largest angle angle_max (rad) of the run, each step errs by ~angle_max^2 of the state,
    and the loop remembers an error for ~1/(1 - rho) steps, so |s - s_lin| <= angle_max^2 /
    (1 - rho) times the amplitude (the linearisation's finite-difference error, ~1e-13
    measured in the test above, is far smaller). That the residual is the nonlinearity is
    checked by its scaling: a start ten times smaller must shrink it by 10^3 (cubic), not
    by 10 (a linear-model error).
    """
    controller, theta = request.getfixturevalue(which)
    horizon = 300
    Acl = za.closed_loop_matrix(plant_ss, controller, theta)
    rho = za.closed_loop_spectral_radius(plant_ss, controller, theta)
    residuals = []
    for scale in (1.0, 0.1):
        s0 = scale * np.array([0.01, 0.001, 0.0, 0.0])
        ep = evaluate(plant, controller, theta[None], s0[None], horizon, record_state=True)
        assert not ep.failed[0]
        states = ep.extra["states"][0]
        z = np.concatenate([s0, np.zeros(Acl.shape[0] - 4)])  # filters start from zero, as in the rollouts
        linear = [s0]
        for _ in range(horizon):
            z = Acl @ z
            linear.append(z[:4])
        linear = np.array(linear)
        # python-control's construction of the same loop, outputs only
        cl = za.closed_loop(plant_ss, controller, theta)
        response = control.initial_response(cl, np.arange(horizon + 1) * plant.control_period,
                                            np.concatenate([s0, np.zeros(cl.nstates - 4)]))
        np.testing.assert_allclose(response.outputs.T, linear[:, :2], rtol=0, atol=1e-12 * scale)
        amplitude = np.abs(states).max(axis=0)
        angle_max = amplitude[1]
        residual = np.abs(states - linear).max(axis=0)
        assert np.all(residual <= angle_max**2 / (1 - rho) * amplitude), (residual, amplitude)
        residuals.append(residual.max())
    # cubic to 1 %: the next order (amplitude^5) is angle_max^2 ~ 1e-5 relative, and the
    # finite-difference floor (~1e-13 per step, ~80 steps of memory) is ~1e-4 of the small residual
    assert 0.99e-3 < residuals[1] / residuals[0] < 1.01e-3


def test_vectorised_spectral_radius_equals_python_control_poles(plant_ss, pd, imitation, rng):
    cases = [pd, imitation]
    controller = SumController((3, 4), 0.0)
    for _ in range(5):
        cases.append((controller, np.concatenate([ba_to_theta(*stable_ba(rng, m)[:2]) for m in (3, 4)]) * 20))
    for controller, theta in cases:
        thetas = theta + rng.normal(scale=0.01 * (1 + np.abs(theta)), size=(2, 3, theta.size))
        radius = za.closed_loop_spectral_radius(plant_ss, controller, thetas)
        assert radius.shape == (2, 3)
        expected = np.array([[np.abs(za.closed_loop(plant_ss, controller, t).poles()).max() for t in row]
                             for row in thetas])
        # eigenvalues of two realisations of one loop: a simple dominant eigenvalue moves by
        # ~condition number * 1e-16 * |A|, far below 1e-8
        np.testing.assert_allclose(radius, expected, rtol=1e-8, atol=0)


def test_closed_loop_rejects_a_plant_that_does_not_fit(pd):
    controller, theta = pd
    with pytest.raises(ValueError, match="outputs"):
        za.closed_loop_spectral_radius(_first_order(0.5, 1.0), controller, theta)
    with pytest.raises(ValueError, match="D = 0"):
        za.closed_loop(control.ss([[0.5]], [[1.0]], [[1.0], [1.0]], [[0.1], [0.0]], 0.1), controller, theta)
    with pytest.raises(ValueError, match="dt"):
        za.closed_loop(control.ss([[0.5]], [[1.0]], [[1.0], [1.0]], [[0.0], [0.0]]), controller, theta)


# --------------------------------------------------------------------------- margins


@pytest.mark.parametrize("a, b, k", [(0.5, 1.0, 0.3), (0.9, 0.5, 1.0), (1.2, 1.0, 0.5), (-0.4, 1.0, 0.4)])
def test_margins_of_a_first_order_loop_match_the_closed_form(a, b, k):
    """P(z) = b / (z - a) under u = k e = -k y: L(z) = k b / (z - a), closed-loop pole p = a - k b.

    Gain g L puts the pole a - g k b on the unit circle at z = -1 for g = (1 + a) / (k b)
    (upper margin, L(-1) = -k b / (1 + a) < 0 is the Nyquist-frequency phase crossover) and
    at z = +1 for g = (a - 1) / (k b), a lower margin when a > 1 (else no positive one: 0).
    |L| = 1 where |e^{j w dt} - a| = k b, i.e. cos(w dt) = (1 + a^2 - (k b)^2) / (2 a) when
    |1 - a| <= k b <= 1 + a; there arg L = -arg(e^{j w dt} - a), PM = 180 deg + arg L, and
    the delay margin is PM (rad) / w. The balanced disk margin is 2 / max |S - T| with
    (S - T)(z) = (z - q) / (z - p), q = a + k b, whose modulus on the circle is monotone in
    cos(w dt): alpha = 2 / max(|1 - q| / |1 - p|, |1 + q| / |1 + p|).
    Tolerances: root refinement to ~1e-14 rad/s and rounding: 1e-9 relative.
    """
    dt = 0.1
    m = za.loop_margins(_first_order(a, b, dt), SumController((1,), 0.0), [k])
    kb, p, q = k * b, a - k * b, a + k * b
    assert abs(p) < 1
    upper = (1 + a) / kb
    lower = (a - 1) / kb if a > 1 else 0.0
    np.testing.assert_allclose([m["gain_margin_upper"], m["gain_margin_lower"]], [upper, lower],
                               rtol=1e-9, atol=1e-12)
    expected_gm = min([g for g in (upper, lower) if g > 0], key=lambda g: abs(np.log(g)))
    np.testing.assert_allclose(m["gain_margin"], expected_gm, rtol=1e-9)
    np.testing.assert_allclose(m["gain_margin_db"], 20 * np.log10(expected_gm), rtol=1e-9)
    if abs(1 - a) <= kb <= 1 + a:
        wc = np.arccos((1 + a**2 - kb**2) / (2 * a)) / dt
        pm = 180.0 - np.angle(np.exp(1j * wc * dt) - a, deg=True)
        np.testing.assert_allclose([m["gain_crossover_frequency"], m["phase_margin_deg"]], [wc, pm], rtol=1e-9)
        np.testing.assert_allclose(m["delay_margin_s"], np.deg2rad(pm) / wc, rtol=1e-9)
        np.testing.assert_allclose(m["delay_margin_periods"], np.deg2rad(pm) / wc / dt, rtol=1e-9)
    else:
        assert m["phase_margin_deg"] == np.inf and m["delay_margin_s"] == np.inf
        assert np.isnan(m["gain_crossover_frequency"])
    alpha = 2.0 / max(abs(1 - q) / abs(1 - p), abs(1 + q) / abs(1 + p))
    # the disk-margin grid contains z = +-1, where this loop's worst case lies
    np.testing.assert_allclose(m["disk_margin_alpha"], alpha, rtol=1e-9)
    np.testing.assert_allclose(m["stability_margin"], min(abs(1 + kb / (1 - a)), abs(1 - kb / (1 + a))), rtol=1e-7)


@pytest.mark.parametrize("delay", [0, 1, 3])
def test_delay_margin_of_a_delayed_integrator(delay):
    """P(z) = dt / (z - 1), u(t) = k e(t - d): L(z) = k dt z^-d / (z - 1).

    |e^{j th} - 1| = 2 sin(th / 2), so the gain crossover is th_c = 2 arcsin(k dt / 2) with
    arg L = -(pi/2 + th_c/2) - d th_c, PM = pi/2 - th_c/2 - d th_c and a delay margin of
    PM / th_c periods. Independently of any frequency response: n extra samples of delay
    keep the loop stable for n below that margin and destabilise it above.
    """
    dt, k = 0.1, 2.0
    plant = _first_order(1.0, dt, dt)
    controller = SumController((delay + 1,), 0.0)
    theta = np.zeros(2 * delay + 1)
    theta[0] = k  # theta[0] weights e(t + 1 - m), the oldest input
    m = za.loop_margins(plant, controller, theta)
    th_c = 2 * np.arcsin(k * dt / 2)
    pm = np.pi / 2 - th_c / 2 - delay * th_c
    np.testing.assert_allclose(m["phase_margin_deg"], np.rad2deg(pm), rtol=1e-9)
    np.testing.assert_allclose(m["delay_margin_periods"], pm / th_c, rtol=1e-9)
    np.testing.assert_allclose(m["delay_margin_s"], pm / th_c * dt, rtol=1e-9)
    below = int(np.floor(m["delay_margin_periods"]))
    for extra, stable in ((below, True), (below + 1, False)):
        c, t = _delayed(controller, theta, extra)
        assert (za.closed_loop_spectral_radius(plant, c, t) < 1) == stable, (extra, stable)


def test_cartpole_margins_predict_where_the_linear_loop_goes_unstable(plant_ss, pd):
    """The PD demonstrator: gains just inside (lower, upper) keep rho < 1, just outside do not;
    n < delay margin extra samples of delay keep it stable, the next integer does not."""
    controller, theta = pd
    m = za.loop_margins(plant_ss, controller, theta)
    def rho(g):
        return za.closed_loop_spectral_radius(plant_ss, controller, _scaled(controller, theta, g))

    lower, upper = m["gain_margin_lower"], m["gain_margin_upper"]
    assert 0 < lower < 1 < upper < np.inf
    # the crossings are refined to ~1e-14; 1e-6 relative steps move rho by ~1e-7, far above rounding
    for g, stable in ((lower * (1 + 1e-6), True), (lower * (1 - 1e-6), False),
                      (upper * (1 - 1e-6), True), (upper * (1 + 1e-6), False)):
        assert (rho(g) < 1) == stable, (g, rho(g))
    below = int(np.floor(m["delay_margin_periods"]))
    assert below >= 1
    for extra, stable in ((below, True), (below + 1, False)):
        c, t = _delayed(controller, theta, extra)
        assert (za.closed_loop_spectral_radius(plant_ss, c, t) < 1) == stable, (extra, stable)


@pytest.mark.slow
def test_classical_margins_contain_the_disk_margins(plant_ss, pd, imitation):
    """The disk of alpha guarantees simultaneous gain and phase changes, so each classical margin
    is at least the disk-based one. 1e-6 slack: the disk margin is a maximum over a grid."""
    for controller, theta in (pd, imitation):
        m = za.loop_margins(plant_ss, controller, theta)
        assert m["gain_margin_upper"] >= m["disk_gain_margin"] * (1 - 1e-6)
        assert m["gain_margin_lower"] <= 1 / m["disk_gain_margin"] * (1 + 1e-6)
        assert abs(m["phase_margin_deg"]) >= m["disk_phase_margin_deg"] * (1 - 1e-6)
        np.testing.assert_allclose(m["disk_gain_margin_db"], 20 * np.log10(m["disk_gain_margin"]), rtol=1e-12)


@pytest.mark.slow
def test_lqr_anchor_is_stable_with_lqr_margins(plant, plant_ss):
    """The anchor (q = [1000, 1000, 1, 1], r = 0.1) on the ZOH model it was designed for and on MuJoCo's.

    Discrete LQR's return difference: (1 + L(1/z)) (r + B'PB) (1 + L(z)) = r + |Q^(1/2) H(z)|^2
    gives |1 + L| >= beta = sqrt(r / (r + B'PB)) on the unit circle, so gains in
    [1/(1 + beta), 1/(1 - beta)] and phase changes up to 2 arcsin(beta/2) are tolerated; the
    continuous-time (1/2, inf) and 60 deg hold only as dt -> 0. For the MuJoCo plant, which differs
    from ZOH by O(dt^2), the test asks for the looser classical bounds gain margin > 2 and phase
    margin > 30 deg. Tolerance 1e-9: the minimum of |1 + L| is refined to ~1e-12.
    """
    params = plant.params
    K, P = discrete_lqr(params, [1000.0, 1000.0, 1.0, 1.0], 0.1)
    Ac, Bc = linearise(params)
    Ad, Bd, *_ = signal.cont2discrete((Ac, Bc, np.eye(4), np.zeros((4, 1))), params.control_period)
    zoh = control.ss(Ad, Bd, np.eye(4)[:2], np.zeros((2, 1)), params.control_period)
    np.testing.assert_allclose(za.lqr_closed_loop_spectral_radius(zoh, K),
                               np.abs(linalg.eigvals(Ad - Bd @ K)).max(), rtol=1e-12)
    beta = float(np.sqrt(0.1 / (0.1 + Bd.T @ P @ Bd))[0, 0])
    m = za.lqr_loop_margins(zoh, K)
    assert m["stability_margin"] >= beta * (1 - 1e-9)
    assert m["gain_margin_upper"] >= 1 / (1 - beta) * (1 - 1e-9)
    assert m["gain_margin_lower"] <= 1 / (1 + beta) * (1 + 1e-9)
    assert m["phase_margin_deg"] >= np.rad2deg(2 * np.arcsin(beta / 2)) * (1 - 1e-9)

    assert za.lqr_closed_loop_spectral_radius(plant_ss, K) < 1
    m = za.lqr_loop_margins(plant_ss, K)
    assert m["gain_margin_upper"] > 2 and m["gain_margin_lower"] < 0.5
    assert m["phase_margin_deg"] > 30


# --------------------------------------------------------------------------- sensitivity


@pytest.mark.parametrize("a, b, k", [(0.5, 1.0, 0.3), (0.5, 2.0, 0.6), (0.9, -0.5, 2.0), (1.0, 1.0, 2.5)])
def test_destabilising_change_of_a_first_order_loop(a, b, k):
    """Closed-loop pole p = a - b k: rho = |p| is affine in k along sign, so the distance to
    |p| = 1 is exactly (1 - |p|) / |b| (stable) or (|p| - 1) / |b| (unstable, ``crossed``);
    the direction is sign(d rho / dk) = -sign(b p) (the opposite when crossed).
    Tolerance: bisection to tol = 1e-9 plus rounding."""
    m = za.destabilising_change(_first_order(a, b), SumController((1,), 0.0), [k], tol=1e-9)
    p = a - b * k
    assert m["crossed"] == (abs(p) >= 1)
    sign = -np.sign(b * p) * (-1 if m["crossed"] else 1)
    np.testing.assert_allclose(m["spectral_radius"], abs(p), rtol=1e-14)
    np.testing.assert_allclose(m["direction"], [sign], rtol=1e-14)
    assert abs(m["norm"] - abs(1 - abs(p)) / abs(b)) <= 2e-9
    np.testing.assert_allclose(m["relative"], m["norm"] / abs(k), rtol=1e-14)


def test_destabilising_change_in_two_parameters():
    """One state, two outputs y = (x, c x), u = k1 e1 + k2 e2: p = a - b (k1 + c k2), so grad rho
    is along -sign(b p) (1, c) and the distance to |p| = 1 is (1 - |p|) / (|b| sqrt(1 + c^2))."""
    a, b, c = 0.6, 0.8, -2.0
    plant = control.ss([[a]], [[b]], [[1.0], [c]], [[0.0], [0.0]], 0.05)
    theta = np.array([0.2, -0.1])
    m = za.destabilising_change(plant, SumController((1, 1), 0.0), theta)
    p = a - b * (theta[0] + c * theta[1])
    np.testing.assert_allclose(m["direction"], -np.sign(b * p) * np.array([1.0, c]) / np.hypot(1, c), rtol=1e-12)
    assert abs(m["norm"] - (1 - abs(p)) / (abs(b) * np.hypot(1, c))) <= 2e-9
    assert not m["crossed"]


@pytest.mark.parametrize("which", ["pd", "imitation"])
def test_spectral_radius_gradient_matches_finite_differences(which, plant_ss, request):
    """Eigenvalue sensitivity vs central differences with h_j = 1e-5 max(1, |theta_j|): truncation
    h^2 rho''' / 6 and rounding 1e-16 / h are both ~1e-10 here (measured: 7e-11 at 1e-5, 7e-9 at 1e-4)."""
    controller, theta = request.getfixturevalue(which)
    rho, grad = za.spectral_radius_gradient(plant_ss, controller, theta)
    np.testing.assert_allclose(rho, za.closed_loop_spectral_radius(plant_ss, controller, theta), rtol=1e-12)
    h = 1e-5 * np.maximum(1.0, np.abs(theta))
    plus = za.closed_loop_spectral_radius(plant_ss, controller, theta + np.diag(h))
    minus = za.closed_loop_spectral_radius(plant_ss, controller, theta - np.diag(h))
    np.testing.assert_allclose(grad, (plus - minus) / (2 * h), rtol=0, atol=1e-8)
    assert np.linalg.norm(grad) > 1e-4  # a non-trivial comparison


def test_destabilising_change_of_the_pd_demonstrator_lands_on_the_unit_circle(plant_ss, pd):
    controller, theta = pd
    tol = 1e-9
    m = za.destabilising_change(plant_ss, controller, theta, tol=tol)
    assert not m["crossed"] and m["spectral_radius"] < 1
    _, grad = za.spectral_radius_gradient(plant_ss, controller, theta)
    np.testing.assert_allclose(m["direction"], grad / np.linalg.norm(grad), rtol=1e-12)
    def radius(s):
        return za.closed_loop_spectral_radius(plant_ss, controller, theta + np.multiply.outer(s, m["direction"]))

    assert radius(m["norm"]) >= 1 > radius(m["norm"] - 2 * tol)
    # nowhere closer along the ray (the scan's claim), checked on a fine grid
    assert np.all(radius(np.linspace(0, m["norm"] - 2 * tol, 2001)) < 1)
    np.testing.assert_allclose(m["relative"], m["norm"] / np.linalg.norm(theta), rtol=1e-14)


def test_stabilising_change_of_an_unstable_gain(plant_ss, pd):
    """Past the upper gain margin the search goes the other way and reports ``crossed``."""
    controller, theta = pd
    upper = za.loop_margins(plant_ss, controller, theta)["gain_margin_upper"]
    unstable = _scaled(controller, theta, upper * 1.01)
    m = za.destabilising_change(plant_ss, controller, unstable)
    assert m["crossed"] and m["spectral_radius"] >= 1
    def radius(s):
        changed = unstable + np.multiply.outer(s, m["direction"])
        return za.closed_loop_spectral_radius(plant_ss, controller, changed)

    assert radius(m["norm"]) < 1 <= radius(m["norm"] - 2e-9)


def test_step_components(rng):
    direction = rng.normal(size=6)
    unit = direction / np.linalg.norm(direction)
    other = rng.normal(size=(2, 5, 6))
    other -= (other @ unit)[..., None] * unit  # orthogonal to the direction
    along = rng.normal(size=(2, 5))
    steps = along[..., None] * unit + other
    np.testing.assert_allclose(za.step_components(7.0 * direction, steps), along, rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="direction"):
        za.step_components(np.zeros(6), steps)
    with pytest.raises(ValueError, match="steps"):
        za.step_components(direction, steps[..., :5])
    with pytest.raises(ValueError, match="tol"):
        za.destabilising_change(_first_order(0.5, 1.0), SumController((1,), 0.0), [0.1], tol=0.0)
