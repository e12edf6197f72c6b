"""Oracle tests of zpolicy.estimators: eNAC (Listings 1-2, eq. 29-31, 40-43, 64-66) and REINFORCE (eq. 20, 24).

The references are regression problems written out here as design matrices and
solved with numpy.linalg (lstsq, solve, pinv), and a one-step linear-Gaussian
problem whose value, vanilla gradient, Fisher matrix and natural gradient are
known in closed form.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from zpolicy.estimators import enac, regularisation_weight, reinforce

BASELINES = ["constant", "time-variant"]


def _design(dlogpi, rewards, baseline):
    """Eq. 29-31 (constant) or 40-41 (time-variant) as (score rows, baseline columns, targets)."""
    n_trials, horizon, d = dlogpi.shape
    if baseline == "constant":
        rows = dlogpi.sum(axis=1)  # psi_n
        basis = np.ones((n_trials, 1))
        targets = rewards.sum(axis=1)  # R_n
    else:
        rows = np.cumsum(dlogpi, axis=1).reshape(-1, d)  # psi_{n,t}, trial-major
        basis = np.tile(np.eye(horizon), (n_trials, 1))  # unit vector e_t
        targets = rewards.reshape(-1)  # r_{n,t}
    return rows, basis, targets


def _lstsq_reference(dlogpi, rewards, baseline):
    rows, basis, targets = _design(dlogpi, rewards, baseline)
    sol = np.linalg.lstsq(np.hstack([rows, basis]), targets, rcond=None)[0]
    d = rows.shape[1]
    return sol[:d], sol[d:]


def _ridge_reference(dlogpi, rewards, baseline, lam):
    """Minimiser of |Y - rows w - basis b|^2 + lam |w|^2 (eq. 66), b unpenalised, by the block normal equations."""
    rows, basis, targets = _design(dlogpi, rewards, baseline)
    D = np.hstack([rows, basis])
    d = rows.shape[1]
    penalty = np.diag(np.r_[np.full(d, lam), np.zeros(basis.shape[1])])
    sol = np.linalg.solve(D.T @ D + penalty, D.T @ targets)
    return sol[:d], sol[d:]


def _min_norm_reference(dlogpi, rewards, baseline):
    """Least squares, minimum |w| among all minimisers, baselines free: project the baseline columns out."""
    rows, basis, targets = _design(dlogpi, rewards, baseline)
    P = np.eye(basis.shape[0]) - basis @ np.linalg.pinv(basis)
    w = np.linalg.pinv(P @ rows) @ (P @ targets)
    b = np.linalg.pinv(basis) @ (targets - rows @ w)
    return w, b


def _fisher(dlogpi, baseline):
    rows, _, _ = _design(dlogpi, np.zeros(dlogpi.shape[:2]), baseline)
    return rows.T @ rows


def _baseline_array(result):
    return np.atleast_1d(np.asarray(result.baseline, dtype=float))


def _random_problem(rng, n_trials, horizon, d, scale=1.0):
    dlogpi = scale * rng.normal(size=(n_trials, horizon, d))
    w_true = rng.normal(size=d)
    rewards = np.einsum("ntd,d->nt", dlogpi, w_true) / horizon + rng.normal(size=(n_trials, horizon)) - 1.0
    return dlogpi, rewards


# --------------------------------------------------------------------------- eNAC against lstsq


@pytest.mark.parametrize("baseline", BASELINES)
@pytest.mark.parametrize("shape", [(40, 5, 4), (12, 3, 2), (60, 1, 7)])
def test_enac_unregularised_equals_lstsq(baseline, shape, rng):
    dlogpi, rewards = _random_problem(rng, *shape)
    F = _fisher(dlogpi, baseline)
    assert np.linalg.matrix_rank(F) == shape[2]  # full rank, so the listing formulas apply
    result = enac(dlogpi, rewards, baseline=baseline, alpha=0.0)
    w, b = _lstsq_reference(dlogpi, rewards, baseline)
    # same least-squares problem, cond(design) ~ 10: agreement to rounding, 1e-9 relative
    np.testing.assert_allclose(result.gradient, w, rtol=1e-9, atol=1e-9 * np.abs(w).max())
    np.testing.assert_allclose(_baseline_array(result), b, rtol=1e-9, atol=1e-9 * np.abs(b).max())
    assert result.lam == 0.0
    assert result.rank == shape[2]
    assert result.cond == pytest.approx(np.linalg.cond(F), rel=1e-8)
    if baseline == "constant":
        assert isinstance(result.baseline, float)
    else:
        assert np.shape(result.baseline) == (shape[1],)


@pytest.mark.parametrize("baseline", BASELINES)
@pytest.mark.parametrize("regulariser, lam_of_F", [("fixed", lambda F, a: a),
                                                   ("trace", lambda F, a: a * np.trace(F) / len(F))])
def test_enac_regularised_equals_ridge_with_unpenalised_baseline(baseline, regulariser, lam_of_F, rng):
    alpha = 0.3
    dlogpi, rewards = _random_problem(rng, 30, 4, 5, scale=0.5)
    F = _fisher(dlogpi, baseline)
    lam = lam_of_F(F, alpha)
    result = enac(dlogpi, rewards, baseline=baseline, alpha=alpha, regulariser=regulariser)
    assert result.lam == pytest.approx(lam, rel=1e-12)
    w, b = _ridge_reference(dlogpi, rewards, baseline, lam)
    # block normal equations vs matrix-inversion-lemma formulas: rounding only
    np.testing.assert_allclose(result.gradient, w, rtol=1e-9, atol=1e-9 * np.abs(w).max())
    np.testing.assert_allclose(_baseline_array(result), b, rtol=1e-9, atol=1e-9 * np.abs(b).max())
    # and the regularisation did something: it differs from the unregularised solution
    w0, _ = _lstsq_reference(dlogpi, rewards, baseline)
    assert np.linalg.norm(result.gradient - w0) > 1e-3 * np.linalg.norm(w0)


# --------------------------------------------------------------------------- regularisation weight


def test_paper_lam_is_alpha_over_det_plus_one(rng):
    # A small well-scaled F: det is computable directly and of order one.
    psi = 0.3 * rng.normal(size=(20, 3))
    F = psi.T @ psi
    det = np.linalg.det(F)
    assert 0.05 < det < 50
    alpha = 0.01
    assert regularisation_weight(F, alpha, "paper") == pytest.approx(alpha / (det + 1.0), rel=1e-12)
    dlogpi = psi[:, None, :]
    result = enac(dlogpi, rng.normal(size=(20, 1)), alpha=alpha, regulariser="paper")
    assert result.lam == pytest.approx(alpha / (det + 1.0), rel=1e-12)


@pytest.mark.parametrize("scale", [1.0, 10.0, 100.0, 1e3])
@pytest.mark.parametrize("n_trials, d", [(2, 5), (29, 38), (10, 38)])
def test_paper_lam_is_alpha_for_singular_F(n_trials, d, scale, rng):
    # The paper's own setting is 29 trials for 38 parameters (3/2 n trials per update,
    # two controllers of 19 parameters): F has rank 29 whatever the scale of the scores,
    # so det F = 0 and eq. 65 gives lam = alpha / (0 + 1) = alpha. Several draws, since
    # a wrong answer may depend on the rounding noise in F's zero eigenvalues.
    lams = []
    for _ in range(8):
        psi = scale * rng.normal(size=(n_trials, d))
        F = psi.T @ psi  # rank n_trials < d
        assert np.linalg.matrix_rank(F) == n_trials
        lams.append(regularisation_weight(F, 0.01, "paper"))
    np.testing.assert_allclose(lams, 0.01, rtol=1e-12)
    F_exact = np.zeros((3, 3))
    assert regularisation_weight(F_exact, 0.01, "paper") == 0.01


def test_paper_lam_does_not_overflow_for_huge_det(rng):
    # d = 38 and scores scaled by 1e3: det F ~ (1e6 * n_trials)^38 overflows a float.
    d, n_trials = 38, 200
    dlogpi = 1e3 * rng.normal(size=(n_trials, 2, d))
    rewards = rng.normal(size=(n_trials, 2))
    psi = dlogpi.sum(axis=1)
    F = psi.T @ psi
    sign, logdet = np.linalg.slogdet(F)
    assert sign > 0 and logdet > np.log(np.finfo(float).max)  # np.linalg.det would give inf
    with warnings.catch_warnings(), np.errstate(over="raise", invalid="raise", divide="raise"):
        warnings.simplefilter("error")
        lam = regularisation_weight(F, 0.01, "paper")
        result = enac(dlogpi, rewards, alpha=0.01, regulariser="paper")
    # exact value alpha * exp(-logdet) is below the smallest subnormal: 0 or a subnormal
    assert np.isfinite(lam) and 0.0 <= lam <= 1e-300
    assert np.isfinite(result.lam) and 0.0 <= result.lam <= 1e-300
    assert np.all(np.isfinite(result.gradient))
    w, b = _lstsq_reference(dlogpi, rewards, "constant")
    np.testing.assert_allclose(result.gradient, w, rtol=1e-8, atol=1e-8 * np.abs(w).max())


def test_trace_lam_and_pinv_lam(rng):
    psi = rng.normal(size=(8, 4))
    F = psi.T @ psi
    assert regularisation_weight(F, 0.2, "trace") == pytest.approx(0.2 * np.trace(F) / 4, rel=1e-12)
    assert regularisation_weight(F, 0.2, "fixed") == 0.2
    assert regularisation_weight(F, 0.2, "pinv") == 0.0
    for regulariser in ("paper", "fixed", "trace", "pinv"):
        assert regularisation_weight(F, 0.0, regulariser) == 0.0


# --------------------------------------------------------------------------- singular F (29 trials, 38 params)


@pytest.mark.parametrize("scale", [1.0, 10.0])
@pytest.mark.parametrize("regulariser", ["paper", "fixed"])
def test_singular_F_regularised_equals_ridge(regulariser, scale, rng):
    dlogpi, rewards = _random_problem(rng, 29, 6, 38, scale=scale)
    assert np.linalg.matrix_rank(_fisher(dlogpi, "constant")) == 29
    alpha = 0.01
    result = enac(dlogpi, rewards, alpha=alpha, regulariser=regulariser)
    assert result.lam == pytest.approx(alpha, rel=1e-12)  # det F = 0 for "paper"
    assert result.rank == 29 and result.cond == np.inf
    w, b = _ridge_reference(dlogpi, rewards, "constant", alpha)
    # F + lam I has condition ~ max eig / lam <= 1e7; 1e-7 relative covers that rounding
    assert np.all(np.isfinite(result.gradient))
    np.testing.assert_allclose(result.gradient, w, rtol=1e-7, atol=1e-7 * np.abs(w).max())
    assert result.baseline == pytest.approx(b[0], rel=1e-7)


@pytest.mark.parametrize(
    "baseline, shape", [("constant", (29, 6, 38)), ("time-variant", (10, 3, 38))]
)
@pytest.mark.parametrize("alpha, regulariser", [(0.0, "paper"), (0.01, "pinv")])
def test_singular_F_unregularised_is_minimum_norm_least_squares(baseline, shape, alpha, regulariser, rng):
    dlogpi, rewards = _random_problem(rng, *shape)
    assert np.linalg.matrix_rank(_fisher(dlogpi, baseline)) < shape[2]
    result = enac(dlogpi, rewards, baseline=baseline, alpha=alpha, regulariser=regulariser)
    assert result.lam == 0.0
    assert np.all(np.isfinite(result.gradient))
    w, b = _min_norm_reference(dlogpi, rewards, baseline)
    # SVD-based pseudo-inverse vs lstsq on the centred rows: rounding only
    np.testing.assert_allclose(result.gradient, w, rtol=1e-8, atol=1e-8 * np.abs(w).max())
    np.testing.assert_allclose(_baseline_array(result), b, rtol=1e-8, atol=1e-8 * np.abs(b).max())
    # It is a least-squares solution: the normal equations of the full design hold.
    rows, basis, targets = _design(dlogpi, rewards, baseline)
    D = np.hstack([rows, basis])
    residual = targets - D @ np.r_[result.gradient, _baseline_array(result)]
    assert np.abs(D.T @ residual).max() < 1e-8 * np.abs(D.T @ targets).max()
    # And the limit of the ridge solution as lam -> 0, the ridge problem solved as the
    # augmented least-squares problem [D; sqrt(lam) [I 0]] (normal equations would square
    # the condition number). Its distance to the limit is O(lam / smallest nonzero
    # eigenvalue of the centred F, ~1), so 1e-6 relative at lam = 1e-8.
    lam = 1e-8
    d = rows.shape[1]
    augmented = np.vstack([D, np.hstack([np.sqrt(lam) * np.eye(d), np.zeros((d, basis.shape[1]))])])
    w_ridge = np.linalg.lstsq(augmented, np.r_[targets, np.zeros(d)], rcond=None)[0][:d]
    np.testing.assert_allclose(result.gradient, w_ridge, rtol=0, atol=1e-6 * np.abs(w).max())


# --------------------------------------------------------------------------- closed-form linear-Gaussian problem


def _linear_gaussian(rng, n_trials, theta, k, sigma):
    """One step: s ~ N(0, I), a = theta.s + eps, r = -(a - k.s)^2; returns dlogpi (N,1,d), rewards (N,1)."""
    d = theta.size
    s = rng.normal(size=(n_trials, d))
    eps = sigma * rng.normal(size=n_trials)
    a = s @ theta + eps
    rewards = -((a - s @ k) ** 2)
    dlogpi = (eps / sigma**2)[:, None] * s  # grad_theta log N(a; theta.s, sigma^2)
    return dlogpi[:, None, :], rewards[:, None]


def test_estimators_converge_to_closed_form_linear_gaussian_values():
    # J = -|theta-k|^2 - sigma^2, grad J = -2 (theta-k), Fisher = I / sigma^2,
    # natural gradient = -2 sigma^2 (theta-k). Over 40 seeds the RMS relative error at
    # N = 20000 was ~0.025 for both gradients and ~0.008 for J, so at N = 100000 it is
    # ~0.011 / 0.004: 0.05 (0.02 for J) is more than four standard errors.
    theta = np.array([0.4, -0.3])
    k = np.array([-0.1, 0.2])
    sigma = 0.5
    delta = theta - k
    J = -delta @ delta - sigma**2
    vanilla = -2.0 * delta
    natural = -2.0 * sigma**2 * delta

    def errors(n_trials, seed):
        dlogpi, rewards = _linear_gaussian(np.random.default_rng(seed), n_trials, theta, k, sigma)
        e_nac = enac(dlogpi, rewards, alpha=0.0)
        e_rf = reinforce(dlogpi, rewards)
        psi = dlogpi[:, 0, :]
        fisher = psi.T @ psi / n_trials
        return (
            np.linalg.norm(e_nac.gradient - natural) / np.linalg.norm(natural),
            abs(e_nac.baseline - J) / abs(J),
            np.linalg.norm(e_rf.gradient - vanilla) / np.linalg.norm(vanilla),
            np.linalg.norm(fisher - np.eye(2) / sigma**2) / np.linalg.norm(np.eye(2) / sigma**2),
        )

    large = errors(100_000, seed=1)
    assert large[0] < 0.05, f"eNAC natural gradient relative error {large[0]:.3f}"
    assert large[1] < 0.02, f"eNAC baseline relative error {large[1]:.3f}"
    assert large[2] < 0.05, f"REINFORCE gradient relative error {large[2]:.3f}"
    assert large[3] < 0.02, f"Fisher estimate relative error {large[3]:.3f}"
    # Consistency: errors shrink like 1/sqrt(N); averaged over a few seeds at N = 300 they
    # are ~18x the N = 100000 level, so "smaller" holds with an enormous margin.
    small = np.mean([errors(300, seed) for seed in range(10, 15)], axis=0)
    assert np.all(np.asarray(large) < small)


# --------------------------------------------------------------------------- REINFORCE baseline


def test_reinforce_optimal_baseline_and_gradient_by_direct_computation(rng):
    n_trials, horizon, d = 25, 4, 3
    dlogpi, rewards = _random_problem(rng, n_trials, horizon, d)
    dlogpi[:, :, 2] = 0.0  # a component with no score: b = g = 0 by convention
    result = reinforce(dlogpi, rewards)
    R = rewards.sum(axis=1)
    for i in range(d):
        psi_i = dlogpi[:, :, i].sum(axis=1)
        if np.all(psi_i == 0):
            assert result.baseline[i] == 0.0 and result.gradient[i] == 0.0
            continue
        # eq. 24 as the minimiser of the sample second moment sum_n (psi_ni (R_n - b))^2
        b_i = np.linalg.lstsq(psi_i[:, None], psi_i * R, rcond=None)[0][0]
        # and as the explicit ratio, by loops
        num = sum(psi_i[n] ** 2 * R[n] for n in range(n_trials))
        den = sum(psi_i[n] ** 2 for n in range(n_trials))
        assert b_i == pytest.approx(num / den, rel=1e-12)
        assert result.baseline[i] == pytest.approx(b_i, rel=1e-12)
        # eq. 20: g_i = mean_n psi_ni (R_n - b_i)
        g_i = np.mean(psi_i * (R - b_i))
        assert result.gradient[i] == pytest.approx(g_i, rel=1e-10, abs=1e-14)


def test_reinforce_baseline_minimises_variance(rng):
    # Perturbing b_i away from eq. 24 can only increase the sample second moment of g_i.
    dlogpi, rewards = _random_problem(rng, 50, 2, 2)
    result = reinforce(dlogpi, rewards)
    psi = dlogpi.sum(axis=1)
    R = rewards.sum(axis=1)
    for i in range(2):
        def moment(b, i=i):
            return np.mean((psi[:, i] * (R - b)) ** 2)
        b = result.baseline[i]
        assert moment(b) < moment(b + 0.1) and moment(b) < moment(b - 0.1)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("estimator", [enac, reinforce])
def test_bad_shapes_and_values_are_rejected(estimator, rng):
    dlogpi = rng.normal(size=(5, 3, 2))
    rewards = rng.normal(size=(5, 3))
    with pytest.raises(ValueError, match="dlogpi"):
        estimator(dlogpi[:, :, 0], rewards)
    with pytest.raises(ValueError, match="rewards"):
        estimator(dlogpi, rewards[:, :2])
    with pytest.raises(ValueError, match="rewards"):
        estimator(dlogpi, rewards.reshape(-1))
    with pytest.raises(ValueError, match="trials"):
        estimator(dlogpi[:1], rewards[:1])
    bad = dlogpi.copy()
    bad[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match="dlogpi"):
        estimator(bad, rewards)
    bad_r = rewards.copy()
    bad_r[0, 0] = np.inf
    with pytest.raises(ValueError, match="rewards"):
        estimator(dlogpi, bad_r)


def test_enac_rejects_unknown_options(rng):
    dlogpi = rng.normal(size=(5, 3, 2))
    rewards = rng.normal(size=(5, 3))
    with pytest.raises(ValueError, match="baseline"):
        enac(dlogpi, rewards, baseline="per-step")
    with pytest.raises(ValueError, match="regulariser"):
        enac(dlogpi, rewards, regulariser="tikhonov")
    for alpha in (-0.1, np.nan, np.inf):
        with pytest.raises(ValueError, match="alpha"):
            enac(dlogpi, rewards, alpha=alpha)


def test_ridge_survives_a_numerically_singular_regularised_fisher():
    # Scores of size 1e6 make sigma_max(F) ~ 1e15, so F + 0.01 I is singular to working
    # precision; the estimate must still be the ridge solution, not the unregularised one.
    rng = np.random.default_rng(11)
    m, d = 29, 38
    dlogpi = 1e6 * rng.standard_normal((m, 1, d))
    rewards = rng.standard_normal((m, 1))
    lam = 0.01
    res = enac(dlogpi, rewards, alpha=lam, regulariser="fixed")
    assert res.method == "ridge-lstsq" and res.lam == lam
    # independent oracle: ridge on the centred design through its SVD
    psi = dlogpi[:, 0, :]
    C = psi - psi.mean(axis=0)
    t = rewards[:, 0] - rewards[:, 0].mean()
    U, s, Vt = np.linalg.svd(C, full_matrices=False)
    w = Vt.T @ ((s / (s**2 + lam)) * (U.T @ t))
    np.testing.assert_allclose(res.gradient, w, rtol=1e-6, atol=1e-18)
