"""Oracle tests of zpolicy.exploration and SumController.scores.

The analytic scores (eq. 48 with the derivative machines of eq. 52, 60-61, or the
regressor rows of eq. 57) are compared with central finite differences of the
log-likelihood of a fixed recorded episode, computed here from eq. 55 by hand.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import eq55_filter, eq57_rows, stable_ba

from zpolicy.controllers import SumController
from zpolicy.exploration import (
    gaussian_log_likelihood,
    mean_gradient_output,
    mean_output,
    mean_state,
    regressor_rows,
    score,
)
from zpolicy.policy import ba_to_theta

SIGMA = 0.3
# Central differences: truncation error ~ h^2 |f'''|, rounding ~ eps |f| / h. With h = 1e-6
# relative to |theta| (at least 1e-6) and |f| ~ 1e2, both stay near 1e-9 relative to the
# gradient, so 1e-6 relative error (norm-wise, with the same absolute floor per component)
# leaves a wide margin yet catches any wrong sign, index or delay.
FD_RTOL = 1e-6


def _central_difference(f, theta):
    theta = np.asarray(theta, dtype=float)
    grad = np.empty_like(theta)
    for j in range(theta.size):
        h = 1e-6 * max(1.0, abs(theta[j]))
        up, down = theta.copy(), theta.copy()
        up[j] += h
        down[j] -= h
        grad[j] = (f(up) - f(down)) / (2 * h)
    return grad


def _assert_gradient_close(analytic, fd):
    scale = np.linalg.norm(fd)
    assert scale > 0
    np.testing.assert_allclose(analytic, fd, rtol=FD_RTOL, atol=FD_RTOL * scale)


def _log_normal(x, mean, sigma):
    return -0.5 * ((x - mean) / sigma) ** 2 - np.log(sigma) - 0.5 * np.log(2 * np.pi)


def _stable_theta(rng, degree):
    return ba_to_theta(*stable_ba(rng, degree, max_radius=0.8)[:2])


def _alive_mask(n_trials, horizon, lengths):
    return np.arange(horizon)[None, :] < np.asarray(lengths)[:, None]


# --------------------------------------------------------------------------- output mode


@pytest.mark.parametrize("degree", [1, 2, 3, 5])
def test_output_mode_score_matches_finite_differences(degree, rng):
    n_trials, horizon = 3, 40
    theta0 = _stable_theta(rng, degree)
    e = rng.normal(size=(n_trials, horizon))
    eps = SIGMA * rng.normal(size=(n_trials, horizon))
    actions = eq55_filter(theta0, degree, e) + eps  # recorded, fixed from here on

    def log_p(theta):
        return _log_normal(actions, eq55_filter(theta, degree, e), SIGMA).sum()

    mu, dmu = mean_gradient_output(theta0, degree, e)
    np.testing.assert_allclose(mu, eq55_filter(theta0, degree, e), rtol=0, atol=1e-12)
    analytic = score(eps, SIGMA, dmu).sum(axis=(0, 1))
    _assert_gradient_close(analytic, _central_difference(log_p, theta0))


@pytest.mark.parametrize("degree", [2, 4])
def test_output_mode_mean_gradient_matches_finite_differences_per_step(degree, rng):
    # d mu_t / d theta itself, step by step, not only its eps-weighted sum.
    theta0 = _stable_theta(rng, degree)
    e = rng.normal(size=(1, 30))
    _, dmu = mean_gradient_output(theta0, degree, e)
    fd = np.stack(
        [_central_difference(lambda th, t=t: eq55_filter(th, degree, e)[0, t], theta0) for t in range(30)]
    )
    np.testing.assert_allclose(dmu[0], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


# --------------------------------------------------------------------------- state mode


@pytest.mark.parametrize("degree", [1, 2, 3, 5])
def test_state_mode_score_matches_finite_differences(degree, rng):
    n_trials, horizon = 3, 40
    theta0 = _stable_theta(rng, degree)
    e = rng.normal(size=(n_trials, horizon))
    eps = SIGMA * rng.normal(size=(n_trials, horizon))
    # Record an episode: the filter feeds back its applied (noisy) output.
    applied = np.zeros((n_trials, horizon))
    for n in range(n_trials):
        for t in range(horizon):
            x = eq57_rows(e[n, : t + 1], applied[n, : t + 1], degree)[t]
            applied[n, t] = x @ theta0 + eps[n, t]
    rows = np.stack([eq57_rows(e[n], applied[n], degree) for n in range(n_trials)])

    def log_p(theta):
        return _log_normal(applied, rows @ theta, SIGMA).sum()

    dmu = regressor_rows(e, applied, degree)
    np.testing.assert_array_equal(dmu, rows)
    np.testing.assert_allclose(mean_state(theta0, degree, e, applied), applied - eps, rtol=0, atol=1e-12)
    analytic = score(eps, SIGMA, dmu).sum(axis=(0, 1))
    _assert_gradient_close(analytic, _central_difference(log_p, theta0))


# --------------------------------------------------------------------------- alive mask


@pytest.mark.parametrize("degree", [1, 3])
def test_score_is_zero_where_not_alive_and_matches_truncated_likelihood(degree, rng):
    n_trials, horizon = 4, 25
    lengths = [25, 10, 1, 17]
    alive = _alive_mask(n_trials, horizon, lengths)
    theta0 = _stable_theta(rng, degree)
    e = rng.normal(size=(n_trials, horizon))
    eps = SIGMA * rng.normal(size=(n_trials, horizon))
    actions = eq55_filter(theta0, degree, e) + eps
    _, dmu = mean_gradient_output(theta0, degree, e)

    masked = score(eps, SIGMA, dmu, alive=alive)
    assert np.all(masked[~alive] == 0.0)
    np.testing.assert_array_equal(masked[alive], score(eps, SIGMA, dmu)[alive])

    def log_p(theta):
        return (_log_normal(actions, eq55_filter(theta, degree, e), SIGMA) * alive).sum()

    _assert_gradient_close(masked.sum(axis=(0, 1)), _central_difference(log_p, theta0))
    # the library's own log-likelihood agrees with the hand-written one
    ll = gaussian_log_likelihood(actions, mean_output(theta0, degree, e), SIGMA, alive=alive)
    expected = (_log_normal(actions, eq55_filter(theta0, degree, e), SIGMA) * alive).sum(axis=1)
    np.testing.assert_allclose(ll, expected, rtol=1e-12)


def test_score_rejects_bad_sigma_and_shapes(rng):
    dmu = rng.normal(size=(2, 5, 3))
    with pytest.raises(ValueError, match="sigma"):
        score(np.zeros((2, 5)), 0.0, dmu)
    with pytest.raises(ValueError, match="dmu"):
        score(np.zeros((2, 4)), 1.0, dmu)


# --------------------------------------------------------------------------- SumController


DEGREES = (2, 3)


def _record_sum_controller_episode(rng, mode, thetas, n_trials=3, horizon=30):
    """Hand-rolled closed-loop-free recording of a 2-filter SumController episode."""
    e = rng.normal(size=(n_trials, horizon, len(DEGREES)))
    if mode == "output":
        eps = SIGMA * rng.normal(size=(n_trials, horizon, 1))
        mus = [eq55_filter(th, d, e[..., i]) for i, (th, d) in enumerate(zip(thetas, DEGREES))]
        u = mus[0] + mus[1] + eps[..., 0]
        applied = np.stack(mus, axis=-1)
    else:
        eps = SIGMA * rng.normal(size=(n_trials, horizon, len(DEGREES)))
        applied = np.zeros((n_trials, horizon, len(DEGREES)))
        for i, (th, d) in enumerate(zip(thetas, DEGREES)):
            for n in range(n_trials):
                for t in range(horizon):
                    x = eq57_rows(e[n, : t + 1, i], applied[n, : t + 1, i], d)[t]
                    applied[n, t, i] = x @ th + eps[n, t, i]
        u = applied.sum(axis=-1)
    return e, eps, applied, u


@pytest.mark.parametrize("mode", ["output", "state"])
def test_sum_controller_scores_match_finite_differences(mode, rng):
    controller = SumController(DEGREES, SIGMA, mode)
    thetas = [_stable_theta(rng, d) for d in DEGREES]
    theta0 = np.concatenate(thetas)
    e, eps, applied, u = _record_sum_controller_episode(rng, mode, thetas)
    n_trials, horizon = u.shape
    lengths = [horizon, 12, 21]
    alive = _alive_mask(n_trials, horizon, lengths)

    def log_p(theta):
        parts = controller.split(theta)
        if mode == "output":
            # one noise on the sum: u ~ N(mu_1 + mu_2, sigma^2)
            mean = sum(eq55_filter(p, d, e[..., i]) for i, (p, d) in enumerate(zip(parts, DEGREES)))
            return (_log_normal(u, mean, SIGMA) * alive).sum()
        # each filter has its own noise: applied_i ~ N(x_i(applied_i) . theta_i, sigma^2)
        total = 0.0
        for i, (p, d) in enumerate(zip(parts, DEGREES)):
            rows = np.stack([eq57_rows(e[n, :, i], applied[n, :, i], d) for n in range(n_trials)])
            total += (_log_normal(applied[..., i], rows @ p, SIGMA) * alive).sum()
        return total

    scores = controller.scores(theta0, e, eps, applied=applied if mode == "state" else None, alive=alive)
    assert scores.shape == (n_trials, horizon, controller.n_params)
    assert np.all(scores[~alive] == 0.0)
    _assert_gradient_close(scores.sum(axis=(0, 1)), _central_difference(log_p, theta0))


@pytest.mark.parametrize("mode", ["output", "state"])
def test_controller_run_reproduces_recorded_episode(mode, rng):
    # The state machines that act in rollouts must produce the episode the scores assume.
    controller = SumController(DEGREES, SIGMA, mode)
    thetas = [_stable_theta(rng, d) for d in DEGREES]
    e, eps, applied, u = _record_sum_controller_episode(rng, mode, thetas)
    n_trials, horizon = u.shape
    run = controller.start(np.tile(np.concatenate(thetas), (n_trials, 1)))
    for t in range(horizon):
        u_t, applied_t = run.step(e[:, t, :], eps[:, t, :])
        np.testing.assert_allclose(u_t, u[:, t], rtol=0, atol=1e-10)  # same recursion, rounding only
        np.testing.assert_allclose(applied_t, applied[:, t, :], rtol=0, atol=1e-10)


def test_sum_controller_state_mode_needs_applied(rng):
    controller = SumController(DEGREES, SIGMA, "state")
    theta = np.zeros(controller.n_params)
    with pytest.raises(ValueError, match="applied"):
        controller.scores(theta, rng.normal(size=(2, 5, 2)), rng.normal(size=(2, 5, 2)))


def test_sum_controller_rejects_wrong_noise_shape(rng):
    controller = SumController(DEGREES, SIGMA, "output")
    theta = np.zeros(controller.n_params)
    with pytest.raises(ValueError, match="noise"):
        controller.scores(theta, rng.normal(size=(2, 5, 2)), rng.normal(size=(2, 5, 2)))
