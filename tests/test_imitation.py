"""Oracle tests of zpolicy.imitation.fit_zpolicy (teacher forcing, eq. 55-58).

Noise-free data made by a known policy must be recovered exactly; noisy data must
give the least-squares solution of a regression matrix built here by hand (eq. 57).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import eq57_rows, stable_ba
from scipy import signal

from zpolicy.imitation import UnstableImitationWarning, fit_zpolicy
from zpolicy.policy import ba_to_theta

# Noise-free recovery: X is well conditioned (white input, poles <= 0.8, a few hundred
# rows), so lstsq is accurate to ~1e-14; 1e-9 leaves room while any wrong delay or
# sign gives O(1) errors.
EXACT = 1e-9


def _demo(rng, degree, horizon=400):
    b, a, _ = stable_ba(rng, degree, max_radius=0.8)
    e = rng.normal(size=horizon)
    return ba_to_theta(b, a), e, signal.lfilter(b, a, e)


@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5, 6])
def test_noise_free_data_is_recovered_exactly(degree, rng):
    theta, e, y = _demo(rng, degree)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnstableImitationWarning)  # a stable truth must not warn
        result = fit_zpolicy(e, y, degree, ridge=0.0)
    np.testing.assert_allclose(result.policy.theta, theta, rtol=0, atol=EXACT)
    assert result.policy.degree == degree
    assert result.rank == 2 * degree - 1
    assert result.n_rows == e.size
    assert result.rms_teacher_forced < EXACT
    assert result.rms_free_run < EXACT
    assert result.stable is True
    assert result.spectral_radius == pytest.approx(result.policy.spectral_radius(), abs=0)
    assert result.spectral_radius < 0.8 + 1e-9


@pytest.mark.parametrize("degree", [1, 3, 5])
def test_noise_free_segments_are_recovered_exactly(degree, rng):
    # Each segment starts from the policy's zero state, as the fit assumes.
    b, a, _ = stable_ba(rng, degree, max_radius=0.8)
    lengths = [30, 57, 3, 120]
    es = [rng.normal(size=n) for n in lengths]
    ys = [signal.lfilter(b, a, ek) for ek in es]
    result = fit_zpolicy(es, ys, degree)
    np.testing.assert_allclose(result.policy.theta, ba_to_theta(b, a), rtol=0, atol=EXACT)
    assert result.n_rows == sum(lengths)
    assert result.rms_free_run < EXACT
    # Concatenating the segments into one would be wrong (state carried over); the fit
    # must therefore differ from the single-array fit on the concatenation.
    joined = fit_zpolicy(np.concatenate(es), np.concatenate(ys), degree)
    if degree > 1:
        assert joined.rms_teacher_forced > 1e-6


@pytest.mark.parametrize("degree", [2, 4])
@pytest.mark.parametrize("ridge", [0.0, 0.5])
def test_noisy_data_gives_hand_built_least_squares(degree, ridge, rng):
    theta, e, y = _demo(rng, degree, horizon=2000)
    noise_std = 1e-3
    y_noisy = y + noise_std * rng.normal(size=y.size)
    result = fit_zpolicy(e, y_noisy, degree, ridge=ridge)

    X = eq57_rows(e, y_noisy, degree)
    if ridge == 0.0:
        expected = np.linalg.lstsq(X, y_noisy, rcond=None)[0]
    else:
        expected = np.linalg.solve(X.T @ X + ridge * np.eye(X.shape[1]), X.T @ y_noisy)
    # same normal equations solved two ways; cond(X) ~ 10, so 1e-10 is rounding only
    np.testing.assert_allclose(result.policy.theta, expected, rtol=0, atol=1e-10)
    assert result.rms_teacher_forced == pytest.approx(np.sqrt(np.mean((y_noisy - X @ expected) ** 2)), rel=1e-8)

    if ridge == 0.0:
        # Against the truth, in units of the least-squares standard error
        # se_i = rms_residual * sqrt([(X^T X)^-1]_ii): the noise-driven error is a few se
        # (at most 2.5 se over 22 seeds tried) and the errors-in-variables bias is
        # O(noise_std^2) ~ 1e-6, far below se ~ 1e-5..1e-3. Six se is a wide margin; a wrong
        # regressor misses by orders of magnitude.
        se = result.rms_teacher_forced * np.sqrt(np.diag(np.linalg.inv(X.T @ X)))
        assert np.all(np.abs(result.policy.theta - theta) < 6 * se)
        assert np.max(se) < 5e-3  # the check above is not vacuous
        # the one-step residual is the measurement noise filtered by A(z): a few times noise_std
        assert result.rms_teacher_forced < 10 * noise_std


def test_unstable_fit_warns_and_reports_unstable(rng):
    # Noise-free data of an unstable filter (pole at 1.5) over a few steps: the fit
    # recovers the unstable policy, which must be flagged.
    b, a = np.array([1.0, 0.3]), np.array([1.0, -1.5])
    e = rng.normal(size=12)
    y = signal.lfilter(b, a, e)
    with pytest.warns(UnstableImitationWarning, match="unstable"):
        result = fit_zpolicy(e, y, 2)
    assert result.stable is False
    assert result.spectral_radius == pytest.approx(1.5, rel=1e-9)  # recovery is exact, as above
    np.testing.assert_allclose(result.policy.theta, ba_to_theta(b, a), rtol=0, atol=EXACT)
    assert np.isfinite(result.rms_free_run)


def test_rank_deficient_fit_is_minimum_norm_and_reproduces_data(rng):
    # Degree-10 fit (19 parameters) of data from a degree-2 FIR: the lags of a are
    # combinations of 11 input lags, so X has rank 11.
    e = rng.normal(size=200)
    y = signal.lfilter([0.7, -0.3], [1.0], e)
    with warnings.catch_warnings():
        # whether the minimum-norm solution is stable is not what this test is about
        warnings.simplefilter("ignore", UnstableImitationWarning)
        result = fit_zpolicy(e, y, 10)
    X = eq57_rows(e, y, 10)
    assert result.rank == np.linalg.matrix_rank(X) == 11
    assert result.rank < 19
    # minimum-norm: the same as the pseudo-inverse solution (rounding only, cond of range ~ 10)
    np.testing.assert_allclose(result.policy.theta, np.linalg.pinv(X) @ y, rtol=0, atol=1e-10)
    assert result.rms_teacher_forced < 1e-10
    assert result.rms_free_run < 1e-8


# --------------------------------------------------------------------------- bad input


def test_too_few_rows_is_rejected(rng):
    with pytest.raises(ValueError, match="at least 5"):
        fit_zpolicy(rng.normal(size=4), rng.normal(size=4), 3)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
@pytest.mark.parametrize("where", ["e", "a"])
def test_non_finite_data_is_rejected(bad, where, rng):
    e, a = rng.normal(size=50), rng.normal(size=50)
    (e if where == "e" else a)[7] = bad
    with pytest.raises(ValueError, match=rf"\b{where} contains NaN or inf"):
        fit_zpolicy(e, a, 2)


def test_non_finite_segment_is_rejected_with_its_index(rng):
    es = [rng.normal(size=20), rng.normal(size=20)]
    ys = [rng.normal(size=20), rng.normal(size=20)]
    ys[1][3] = np.nan
    with pytest.raises(ValueError, match="segment 1"):
        fit_zpolicy(es, ys, 2)


def test_mismatched_lengths_are_rejected(rng):
    with pytest.raises(ValueError, match="length"):
        fit_zpolicy(rng.normal(size=30), rng.normal(size=29), 2)
    with pytest.raises(ValueError, match="segments"):
        fit_zpolicy([rng.normal(size=30)] * 2, [rng.normal(size=30)], 2)
    with pytest.raises(ValueError, match="both"):
        fit_zpolicy([rng.normal(size=30)], rng.normal(size=30), 2)


@pytest.mark.parametrize("degree", [0, -1, 1.5, True])
def test_bad_degree_is_rejected(degree, rng):
    with pytest.raises(ValueError, match="degree"):
        fit_zpolicy(rng.normal(size=30), rng.normal(size=30), degree)


@pytest.mark.parametrize("ridge", [-1.0, np.nan, np.inf])
def test_bad_ridge_is_rejected(ridge, rng):
    with pytest.raises(ValueError, match="ridge"):
        fit_zpolicy(rng.normal(size=30), rng.normal(size=30), 2, ridge=ridge)
