"""Oracle tests of zpolicy.policy: ZPolicy, BatchedFilter and the theta <-> (b, a) conversion.

References are scipy.signal.lfilter, a hand-written loop of the paper's eq. 55,
numpy.roots, scipy.signal.dimpulse and python-control.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import assert_same_roots, eq55_filter, stable_ba
from scipy import signal

from zpolicy.policy import BatchedFilter, ZPolicy, ba_to_theta, n_params, spectral_radius, theta_to_ba

DEGREES = list(range(1, 13))


def _tol(y) -> float:
    # Both sides are the same recursion in double precision; with poles up to 0.85 and
    # degree <= 12 the coefficients stay below ~1e3, so rounding stays far below 1e-10
    # relative to the signal size.
    return 1e-10 * max(1.0, float(np.max(np.abs(y))))


# --------------------------------------------------------------------------- filter


@pytest.mark.parametrize("degree", DEGREES)
def test_filter_equals_lfilter_on_random_stable_policies(degree, rng):
    b, a, _ = stable_ba(rng, degree)
    policy = ZPolicy(ba_to_theta(b, a), degree)
    e = rng.normal(size=200)
    expected = signal.lfilter(b, a, e)
    np.testing.assert_allclose(policy.filter(e), expected, rtol=0, atol=_tol(expected))


@pytest.mark.parametrize("degree", DEGREES)
def test_filter_equals_eq55_loop_from_theta(degree, rng):
    # Independent of theta_to_ba: the loop reads theta in the paper's order directly.
    theta = rng.normal(size=2 * degree - 1)
    theta[degree:] *= 0.3 / degree  # small feedback weights keep the filter from blowing up
    policy = ZPolicy(theta, degree)
    e = rng.normal(size=(3, 60))
    expected = eq55_filter(theta, degree, e)
    np.testing.assert_allclose(policy.filter(e, axis=-1), expected, rtol=0, atol=_tol(expected))


def test_filter_along_other_axis(rng):
    theta = np.array([0.2, -0.4, 1.0, 0.1, 0.3])
    policy = ZPolicy(theta, 3)
    e = rng.normal(size=(40, 4))
    expected = eq55_filter(theta, 3, e.T).T
    np.testing.assert_allclose(policy.filter(e, axis=0), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "theta, degree, e, expected",
    [
        # a(t) = 0.5 e(t-1) + 2 e(t) + 0.25 a(t-1): impulse -> 2, 0.5 + 0.5, 0.25, 0.0625
        ([0.5, 2.0, 0.25], 2, [1.0, 0.0, 0.0, 0.0], [2.0, 1.0, 0.25, 0.0625]),
        # same policy, step input: 2, 2.5 + 0.5, 2.5 + 0.75, 2.5 + 0.8125
        ([0.5, 2.0, 0.25], 2, [1.0, 1.0, 1.0, 1.0], [2.0, 3.0, 3.25, 3.3125]),
        # theta_1 weights the oldest input e(t-2): a pure two-step delay
        ([1.0, 0.0, 0.0, 0.0, 0.0], 3, [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]),
        # theta_4 weights a(t-2), theta_5 weights a(t-1): a(t) = e(t) + 0.5 a(t-2)
        ([0.0, 0.0, 1.0, 0.5, 0.0], 3, [1.0, 0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.5, 0.0, 0.25]),
        # a(t) = e(t) + 0.5 a(t-1)
        ([0.0, 0.0, 1.0, 0.0, 0.5], 3, [1.0, 0.0, 0.0, 0.0], [1.0, 0.5, 0.25, 0.125]),
        # degree 1: a pure gain
        ([-3.0], 1, [1.0, 2.0, -1.0], [-3.0, -6.0, 3.0]),
    ],
)
def test_filter_hand_checked_vectors(theta, degree, e, expected):
    # Values worked out by hand from eq. 55; all exactly representable, so exact equality up to 1 ulp.
    out = ZPolicy(theta, degree).filter(e)
    np.testing.assert_allclose(out, expected, rtol=1e-15, atol=0)


def test_theta_to_ba_hand_checked():
    # eq. 50: mu = (t1 z^-2 + t2 z^-1 + t3) / (1 - t4 z^-2 - t5 z^-1)
    b, a = theta_to_ba([1.0, 2.0, 3.0, 4.0, 5.0], 3)
    np.testing.assert_array_equal(b, [3.0, 2.0, 1.0])
    np.testing.assert_array_equal(a, [1.0, -5.0, -4.0])
    np.testing.assert_array_equal(ba_to_theta(b, a), [1.0, 2.0, 3.0, 4.0, 5.0])


@pytest.mark.parametrize("degree", [1, 2, 5])
def test_theta_ba_round_trip_batched(degree, rng):
    theta = rng.normal(size=(4, 2, 2 * degree - 1))
    b, a = theta_to_ba(theta, degree)
    assert b.shape == a.shape == (4, 2, degree)
    np.testing.assert_array_equal(a[..., 0], 1.0)
    np.testing.assert_array_equal(ba_to_theta(b, a), theta)


# --------------------------------------------------------------------------- batched filter


@pytest.mark.parametrize("degree", [1, 2, 3, 6, 12])
def test_batched_filter_step_equals_filter_per_trial(degree, rng):
    n_trials, horizon = 5, 80
    thetas = np.stack([ba_to_theta(*stable_ba(rng, degree)[:2]) for _ in range(n_trials)])
    e = rng.normal(size=(n_trials, horizon))
    machine = BatchedFilter(thetas, degree)
    out = np.stack([machine.step(e[:, t]) for t in range(horizon)], axis=1)
    for n in range(n_trials):
        expected = ZPolicy(thetas[n], degree).filter(e[n])
        np.testing.assert_allclose(out[n], expected, rtol=0, atol=_tol(expected))


@pytest.mark.parametrize("degree", [2, 4])
def test_batched_filter_with_noisy_feedback_is_eq55_on_applied_outputs(degree, rng):
    # State-mode feedback: the machine's output at t must be eq. 55 with the *applied*
    # past outputs (mu + noise) in place of its own outputs.
    n_trials, horizon = 3, 40
    thetas = np.stack([ba_to_theta(*stable_ba(rng, degree)[:2]) for _ in range(n_trials)])
    e = rng.normal(size=(n_trials, horizon))
    noise = 0.3 * rng.normal(size=(n_trials, horizon))
    machine = BatchedFilter(thetas, degree)
    applied = np.zeros((n_trials, horizon))
    mu = np.zeros((n_trials, horizon))
    for t in range(horizon):
        mu[:, t] = machine.output(e[:, t])
        applied[:, t] = mu[:, t] + noise[:, t]
        machine.advance(e[:, t], applied[:, t])
    m = degree
    for n in range(n_trials):
        for t in range(horizon):
            x = [e[n, t + i - m] if t + i - m >= 0 else 0.0 for i in range(1, m + 1)]
            x += [applied[n, t + i - m] if t + i - m >= 0 else 0.0 for i in range(1, m)]
            assert mu[n, t] == pytest.approx(np.dot(x, thetas[n]), rel=1e-12, abs=1e-12)


def test_batched_filter_reset_mask(rng):
    theta = np.tile([0.1, 1.0, 0.5], (3, 1))
    machine = BatchedFilter(theta, 2)
    machine.step(np.ones(3))
    machine.reset(mask=[True, False, True])
    out = machine.output(np.zeros(3))
    # state after one unit input: b1*1 - a1*y = 0.1 + 0.5*1.0 = 0.6 for the trial not reset
    np.testing.assert_allclose(out, [0.0, 0.6, 0.0], rtol=1e-15, atol=0)


# --------------------------------------------------------------------------- poles, stability, conversions


@pytest.mark.parametrize("degree", DEGREES)
def test_poles_are_the_constructed_ones(degree, rng):
    b, a, poles = stable_ba(rng, degree)
    policy = ZPolicy(ba_to_theta(b, a), degree)
    # root finding of a degree-11 polynomial with poles up to 0.85 apart by ~0.05: 1e-6 is ample
    assert_same_roots(policy.poles(), poles, tol=1e-6)
    assert_same_roots(policy.poles(), np.roots(a) if degree > 1 else [], tol=1e-9)
    assert policy.spectral_radius() == pytest.approx(np.max(np.abs(poles)) if degree > 1 else 0.0, abs=1e-6)
    assert policy.is_stable()


def test_spectral_radius_batched_equals_numpy_roots(rng):
    a = np.stack([stable_ba(rng, 5, max_radius=1.3)[1] for _ in range(6)])
    expected = [np.max(np.abs(np.roots(row))) for row in a]
    np.testing.assert_allclose(spectral_radius(a), expected, rtol=1e-10)
    np.testing.assert_array_equal(spectral_radius(np.ones((4, 1))), np.zeros(4))


def test_spectral_radius_keeps_leading_shape():
    # Documented as "(..., m) -> one radius per denominator": a single denominator (m,)
    # gives a scalar, a (2, 3, m) stack gives (2, 3).
    a = np.array([1.0, -0.5])  # pole at 0.5
    assert np.shape(spectral_radius(a)) == ()
    assert float(spectral_radius(a)) == pytest.approx(0.5, rel=1e-15)
    assert spectral_radius(np.tile(a, (2, 3, 1))).shape == (2, 3)


@pytest.mark.parametrize(
    "poles, margin, stable",
    [
        ([0.9], 0.0, True),
        ([0.9], 0.05, True),
        ([0.9], 0.2, False),
        ([1.1], 0.0, False),
        ([-1.0 + 0.0j], 0.0, False),  # on the circle is not stable
        ([0.5 + 0.8j, 0.5 - 0.8j], 0.0, True),  # |p| = 0.943
        ([0.7 + 0.8j, 0.7 - 0.8j], 0.0, False),  # |p| = 1.063
        ([0.2, -0.3, 1.01], 0.0, False),
    ],
)
def test_is_stable_follows_pole_magnitudes(poles, margin, stable):
    a = np.real(np.poly(poles))
    policy = ZPolicy(ba_to_theta(np.ones_like(a), a), len(a))
    assert policy.is_stable(margin=margin) is stable
    assert bool(np.max(np.abs(policy.poles())) < 1.0 - margin) is stable


@pytest.mark.parametrize("degree", [1, 2, 4, 8])
def test_to_dlti_impulse_response_equals_filtered_impulse(degree, rng):
    b, a, _ = stable_ba(rng, degree)
    policy = ZPolicy(ba_to_theta(b, a), degree)
    dt = 0.02
    sys = policy.to_dlti(dt)
    assert sys.dt == dt
    _, (y,) = signal.dimpulse(sys, n=50)
    impulse = np.zeros(50)
    impulse[0] = 1.0
    expected = policy.filter(impulse)
    # dimpulse simulates a state-space realisation: different rounding path, 1e-10 is ample
    np.testing.assert_allclose(y[:, 0], expected, rtol=0, atol=1e-10 * max(1.0, np.max(np.abs(expected))))


@pytest.mark.parametrize("degree", [1, 2, 3, 6])
def test_to_tf_poles_and_dcgain(degree, rng):
    import control  # a dependency of the library (python-control): missing is a failure, not a skip
    b, a, poles = stable_ba(rng, degree)
    policy = ZPolicy(ba_to_theta(b, a), degree)
    tf = policy.to_tf(0.01)
    assert tf.dt == 0.01
    assert_same_roots(control.poles(tf), poles, tol=1e-6)  # root finding, as above
    # DC gain of B(z)/A(z) at z = 1 is sum(b) / sum(a)
    assert tf.dcgain() == pytest.approx(b.sum() / a.sum(), rel=1e-10)
    # and it is the steady state of a long step response
    step = policy.filter(np.ones(2000))
    assert step[-1] == pytest.approx(b.sum() / a.sum(), rel=1e-8)


@pytest.mark.parametrize("method", ["to_dlti", "to_tf"])
@pytest.mark.parametrize("dt", [0.0, -1.0])
def test_conversions_reject_bad_dt(method, dt):
    with pytest.raises(ValueError, match="dt"):
        getattr(ZPolicy([0.0, 1.0, 0.5], 2), method)(dt)


# --------------------------------------------------------------------------- value semantics


def test_with_theta_returns_new_policy_and_leaves_original():
    original = ZPolicy([0.0, 1.0, 0.5], 2)
    new = original.with_theta([1.0, 2.0, 0.1])
    assert new is not original
    assert new.degree == 2
    np.testing.assert_array_equal(new.theta, [1.0, 2.0, 0.1])
    np.testing.assert_array_equal(original.theta, [0.0, 1.0, 0.5])
    np.testing.assert_allclose(original.filter([1.0, 0.0, 0.0]), [1.0, 0.5, 0.25], rtol=1e-15)


def test_theta_is_read_only_and_copied():
    source = np.array([0.0, 1.0, 0.5])
    policy = ZPolicy(source, 2)
    with pytest.raises(ValueError):
        policy.theta[0] = 3.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        policy.theta = np.zeros(3)
    source[0] = 99.0  # mutating the caller's array must not reach the policy
    np.testing.assert_array_equal(policy.theta, [0.0, 1.0, 0.5])


def test_n_params():
    assert [n_params(m) for m in (1, 2, 10)] == [1, 3, 19]
    assert ZPolicy(np.zeros(19), 10).n_params == 19


# --------------------------------------------------------------------------- errors


@pytest.mark.parametrize("degree", [0, -2])
def test_degree_below_one_is_rejected(degree):
    with pytest.raises((ValueError, TypeError), match="degree"):
        ZPolicy([1.0], degree)


@pytest.mark.parametrize("degree", [1.5, 2.0, "2", True])
def test_non_integer_degree_is_rejected(degree):
    with pytest.raises((ValueError, TypeError), match="degree"):
        ZPolicy([1.0, 1.0, 1.0], degree)


@pytest.mark.parametrize("theta, degree", [([1.0, 2.0], 2), ([1.0, 2.0, 3.0, 4.0], 2), ([], 1), ([1.0], 3)])
def test_wrong_theta_length_is_rejected(theta, degree):
    with pytest.raises((ValueError, TypeError), match="theta"):
        ZPolicy(theta, degree)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_theta_is_rejected(bad):
    with pytest.raises((ValueError, TypeError), match="theta"):
        ZPolicy([0.0, bad, 0.5], 2)
    with pytest.raises((ValueError, TypeError), match="theta"):
        BatchedFilter([[0.0, bad, 0.5]], 2)


def test_two_dimensional_theta_is_rejected_by_zpolicy():
    with pytest.raises((ValueError, TypeError), match="theta"):
        ZPolicy(np.zeros((2, 3)), 2)
