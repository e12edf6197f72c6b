"""Numerics of zpolicy.estimators: rank decisions against the data, overflow as an error.

Identical trials are a problem whose exact answer is known whatever the path: every
centred score row and every centred return is 0, so w = 0 and the baseline is the
common return (eq. 29-31) or the common reward of each step (eq. 40-43). A score
component that is the same in every trial likewise gets no gradient, and the rest
of w is the estimate without that component.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from zpolicy.estimators import enac, regularisation_weight, reinforce

EPS = np.finfo(float).eps
BASELINES = ["constant", "time-variant"]
# (n_trials, horizon, n_params, scale): the paper's 29 trials for 38 parameters; a small d with
# many rows, where the Schur complement's round-off exceeds d eps |m F|; large scores.
IDENTICAL_SHAPES = [(29, 50, 38, 1.0), (10, 20, 4, 1.0), (79, 43, 4, 1.0), (29, 50, 38, 1e3), (58, 30, 38, 10.0)]


def _identical_trials(rng, n_trials, horizon, d, scale):
    one = scale * rng.normal(size=(1, horizon, d))
    rewards = rng.normal(size=(1, horizon)) - 1.0
    return np.repeat(one, n_trials, axis=0), np.repeat(rewards, n_trials, axis=0)


def _exact_baseline(rewards, baseline):
    return np.atleast_1d(rewards[0].sum() if baseline == "constant" else rewards[0])


def _rows_targets(dlogpi, rewards, baseline):
    if baseline == "constant":
        return dlogpi.sum(axis=1), rewards.sum(axis=1)
    return np.cumsum(dlogpi, axis=1).reshape(-1, dlogpi.shape[2]), rewards.reshape(-1)


# --------------------------------------------------------------------------- identical trials


@pytest.mark.parametrize("baseline", BASELINES)
@pytest.mark.parametrize("alpha, regulariser", [(0.0, "paper"), (0.01, "pinv")])
@pytest.mark.parametrize("shape", IDENTICAL_SHAPES)
def test_identical_trials_unregularised_give_exactly_zero_gradient(shape, alpha, regulariser, baseline):
    # lam = 0: the centred design is round-off only (below the centring error bound), so
    # least squares keeps no direction and w = 0 exactly; the baseline is then the mean
    # return, equal to the common one up to the rounding of a mean (1e-12 relative).
    dlogpi, rewards = _identical_trials(np.random.default_rng(3), *shape)
    res = enac(dlogpi, rewards, baseline=baseline, alpha=alpha, regulariser=regulariser)
    assert res.lam == 0.0
    assert res.method == "lstsq"
    assert np.all(res.gradient == 0.0), f"|w| = {np.linalg.norm(res.gradient):.3g}, exact 0"
    b = _exact_baseline(rewards, baseline)
    np.testing.assert_allclose(np.atleast_1d(res.baseline), b, rtol=1e-12, atol=1e-12 * np.abs(b).max())
    assert res.fisher_quadratic == 0.0


@pytest.mark.parametrize("baseline", BASELINES)
@pytest.mark.parametrize("regulariser", ["paper", "fixed", "trace"])
@pytest.mark.parametrize("shape", [s for s in IDENTICAL_SHAPES if s[3] < 1e3])
def test_identical_trials_regularised_give_zero_gradient_to_rounding(shape, regulariser, baseline):
    # alpha > 0. The ridge problem is regular and the listing formulas lose ~eps kappa, with
    # kappa = |F| / lam + 1 the conditioning of the Schur complement m lam I they divide by, in
    # units of |targets| / |rows| for w and of the return for the baseline: at most 57 eps kappa
    # over 36 seeds, so 1000 eps kappa, and never more than 1e-3 (the largest error over those
    # seeds was 6e-5). For time-variant scores F has full rank and a huge determinant, so the
    # paper's lam is ~1e-20 or less and the Schur complement is round-off only: the least-squares
    # path drops it (w = 0, or below 2e-5 when a lam of 1e-20 still counts); before, the listing
    # divided by that round-off and returned |w| ~ 1. (Scores of 1e3 would put kappa at 1e13,
    # where the listing itself is good to ~eps kappa only.)
    dlogpi, rewards = _identical_trials(np.random.default_rng(4), *shape)
    alpha = 0.01
    res = enac(dlogpi, rewards, baseline=baseline, alpha=alpha, regulariser=regulariser)
    rows, targets = _rows_targets(dlogpi, rewards, baseline)
    F = rows.T @ rows
    assert res.lam == pytest.approx(regularisation_weight(F, alpha, regulariser), rel=1e-9)  # F summed in another order
    if res.lam == 0.0:
        assert np.all(res.gradient == 0.0), f"|w| = {np.linalg.norm(res.gradient):.3g}, exact 0"
        rounding = 1e-12
    else:
        rounding = min(1e3 * EPS * (np.linalg.norm(F, 2) / res.lam + 1.0), 1e-3)
    unit = np.linalg.norm(targets) / np.linalg.norm(rows)
    assert np.linalg.norm(res.gradient) <= rounding * unit
    b = _exact_baseline(rewards, baseline)
    np.testing.assert_allclose(np.atleast_1d(res.baseline), b, rtol=rounding, atol=rounding * np.abs(b).max())


@pytest.mark.parametrize("baseline", BASELINES)
@pytest.mark.parametrize("alpha, regulariser", [(0.0, "paper"), (0.01, "pinv")])
@pytest.mark.parametrize("shift", [1.0, 1e3, 1e6])
def test_a_score_component_equal_in_every_trial_gets_no_gradient(shift, alpha, regulariser, baseline):
    # The last 3 of 8 score components are the same in every trial (size `shift`): their
    # centred columns are 0, so the minimum-norm solution has w = 0 there and, on the first
    # 5, the estimate of the problem without them. The two computations share no round-off
    # in the dropped columns: 1e-12 relative to |w| for those, 1e-9 for the rest.
    rng = np.random.default_rng(5)
    n_trials, horizon, d, k = 29, 20, 8, 5
    dlogpi = rng.normal(size=(n_trials, horizon, d))
    dlogpi[:, :, k:] = shift * rng.normal(size=(1, horizon, d - k))
    rewards = rng.normal(size=(n_trials, horizon))
    res = enac(dlogpi, rewards, baseline=baseline, alpha=alpha, regulariser=regulariser)
    ref = enac(dlogpi[:, :, :k], rewards, baseline=baseline, alpha=alpha, regulariser=regulariser)
    scale = np.linalg.norm(ref.gradient)
    assert np.linalg.norm(res.gradient[k:]) <= 1e-12 * scale
    np.testing.assert_allclose(res.gradient[:k], ref.gradient, rtol=1e-9, atol=1e-9 * scale)


# --------------------------------------------------------------------------- overflow


def _problem(rng, n_trials=29, horizon=5, d=6):
    return rng.normal(size=(n_trials, horizon, d)), rng.normal(size=(n_trials, horizon))


def _scaled(case, dlogpi, rewards):
    """The finite inputs of an overflow case: every one is representable, a result of them is not."""
    if case == "rewards 1e300":  # the returns stay finite; g, w and w^T F w overflow
        return dlogpi, 1e300 * rewards
    if case == "scores 1e160":  # F = sum psi psi^T ~ 1e320 overflows
        return 1e160 * dlogpi, rewards
    # "scores 1e308": each step's score is finite, their sum over the horizon psi_n is not
    return 1e308 * np.sign(dlogpi[:, :1, :]) * np.ones_like(dlogpi), rewards


OVERFLOWS = ["rewards 1e300", "scores 1e160", "scores 1e308"]


@pytest.mark.parametrize("baseline", BASELINES)
@pytest.mark.parametrize("alpha, regulariser", [(0.01, "paper"), (0.0, "paper"), (0.01, "fixed"),
                                                (0.01, "trace"), (0.01, "pinv")])
@pytest.mark.parametrize("case", OVERFLOWS)
def test_enac_overflow_is_a_floating_point_error(case, alpha, regulariser, baseline, capfd):
    dlogpi, rewards = _scaled(case, *_problem(np.random.default_rng(6)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning on the way either
        with pytest.raises(FloatingPointError, match=r"eNAC overflowed: .* is not finite") as info:
            enac(dlogpi, rewards, baseline=baseline, alpha=alpha, regulariser=regulariser)
    message = str(info.value)
    assert "largest |score|" in message and "largest |return|" in message
    # LAPACK was not handed inf or NaN (OpenBLAS would print "DLASCL parameter number 4 had an illegal value")
    assert "DLASCL" not in capfd.readouterr().err


@pytest.mark.parametrize("case", OVERFLOWS)
def test_reinforce_overflow_is_a_floating_point_error(case):
    dlogpi, rewards = _scaled(case, *_problem(np.random.default_rng(7)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(FloatingPointError, match=r"REINFORCE overflowed: .* is not finite \(largest \|score\|"):
            reinforce(dlogpi, rewards)


def test_reinforce_scores_of_1e200_overflow_instead_of_returning_nan():
    # psi^2 ~ 1e400 is inf, and inf/inf made the baseline and the gradient NaN without a word.
    dlogpi, rewards = _problem(np.random.default_rng(8))
    with pytest.raises(FloatingPointError, match="psi_ni"):
        reinforce(1e200 * dlogpi, rewards)


@pytest.mark.parametrize("baseline", BASELINES)
def test_large_but_representable_scores_are_estimated(baseline):
    # Scores of 1e100: F ~ 1e200 is finite, so nothing overflows and the estimate must come out.
    # Scaling the scores by s scales the unregularised w by 1/s and leaves the baseline alone
    # (exactly, in exact arithmetic); 1e-9 relative covers rounding at cond(F) ~ 100.
    dlogpi, rewards = _problem(np.random.default_rng(9), n_trials=40)
    small = enac(dlogpi, rewards, baseline=baseline, alpha=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        big = enac(1e100 * dlogpi, rewards, baseline=baseline, alpha=0.0)
        rf_small, rf_big = reinforce(dlogpi, rewards), reinforce(1e100 * dlogpi, rewards)
    np.testing.assert_allclose(1e100 * big.gradient, small.gradient, rtol=1e-9)
    np.testing.assert_allclose(big.baseline, small.baseline, rtol=1e-9)
    np.testing.assert_allclose(rf_big.gradient, 1e100 * rf_small.gradient, rtol=1e-12)


def test_regularisation_weight_rejects_a_non_finite_F():
    F = np.eye(3)
    F[0, 1] = np.inf
    for regulariser in ("paper", "fixed", "trace", "pinv"):
        with pytest.raises(ValueError, match="F contains NaN or inf"):
            regularisation_weight(F, 0.01, regulariser)
