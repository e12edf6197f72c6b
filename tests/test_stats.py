"""Oracle tests of pipeline.reporting.stats: the statistics every comparison in the report uses.

References: the normal-theory interval of a mean, the Wilson interval written out from its
closed form, the exact Mann-Whitney null distribution of two completely separated samples
(one arrangement of C(10, 5) = 252), pairwise counts of a > b, a per-point loop of
percentile bootstraps, and learning curves small enough to read the answer off by hand.
"""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import special, stats as sps

from pipeline.reporting import efficiency, stats

FEW = 999  # bootstrap resamples: enough for stable intervals, small enough for a fast suite


def _all_finite_or_none(obj) -> bool:
    """json.dumps refuses NaN/inf with allow_nan=False; also insist on plain Python types."""
    json.dumps(obj, allow_nan=False)
    if isinstance(obj, dict):
        return all(_all_finite_or_none(value) for value in obj.values())
    if isinstance(obj, list):
        return all(_all_finite_or_none(value) for value in obj)
    return obj is None or type(obj) in (int, float, str)


# ---------------------------------------------------------------------------------------
# summary
# ---------------------------------------------------------------------------------------


def test_summary_matches_numpy_for_the_point_statistics():
    x = np.array([3.0, -1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0])
    s = stats.summary(x, n_resamples=FEW)
    assert s["n"] == 8
    assert s["mean"] == pytest.approx(29.0 / 8)
    assert s["median"] == pytest.approx(3.5)
    # sorted: -1 1 2 3 4 5 6 9; trimming 2 from each end leaves 2 3 4 5
    assert s["iqm"] == pytest.approx(3.5)
    assert s["std"] == pytest.approx(np.sqrt(np.mean((x - x.mean()) ** 2)))
    assert (s["min"], s["max"]) == (-1.0, 9.0)


def test_summary_interval_contains_mean_and_shrinks_with_n():
    rng = np.random.default_rng(12)
    small = stats.summary(rng.normal(5.0, 2.0, size=20), n_resamples=FEW)
    large = stats.summary(rng.normal(5.0, 2.0, size=500), n_resamples=FEW)
    for s in (small, large):
        assert s["ci_low"] < s["mean"] < s["ci_high"]
    # widths scale like 1/sqrt(n): sqrt(500/20) = 5, so the large one is far narrower
    assert (large["ci_high"] - large["ci_low"]) < 0.4 * (small["ci_high"] - small["ci_low"])


def test_summary_interval_agrees_with_normal_theory_for_large_normal_samples():
    x = np.random.default_rng(3).normal(-60.0, 4.0, size=400)
    s = stats.summary(x, n_resamples=2000)
    half = 1.959964 * x.std(ddof=1) / np.sqrt(x.size)
    # bootstrap Monte Carlo error with 2000 resamples is a few percent of the half-width
    assert s["ci_low"] == pytest.approx(x.mean() - half, abs=0.1 * half)
    assert s["ci_high"] == pytest.approx(x.mean() + half, abs=0.1 * half)


@pytest.mark.parametrize("n", [1, 2, 7])
def test_summary_of_constant_data_is_a_point(n):
    s = stats.summary([0.1] * n, n_resamples=FEW)
    assert s == {"n": n, "mean": 0.1, "ci_low": 0.1, "ci_high": 0.1, "median": 0.1,
                 "iqm": 0.1, "std": 0.0, "min": 0.1, "max": 0.1}


def test_summary_same_seed_same_numbers_other_seed_other_interval():
    x = np.random.default_rng(5).exponential(size=30)
    first = stats.summary(x, n_resamples=FEW, seed=7)
    again = stats.summary(x, n_resamples=FEW, seed=7)
    other = stats.summary(x, n_resamples=FEW, seed=8)
    assert first == again
    assert (first["ci_low"], first["ci_high"]) != (other["ci_low"], other["ci_high"])
    assert first["mean"] == other["mean"]


@pytest.mark.filterwarnings("ignore::scipy.stats.DegenerateDataWarning")
@pytest.mark.filterwarnings("ignore:Degrees of freedom <= 0:RuntimeWarning")
def test_summary_falls_back_to_percentile_when_bca_is_nan():
    # a single resample puts every bootstrap mean on one side of the sample mean: BCa's
    # bias correction is ndtri(0) or ndtri(1) = -inf/+inf and scipy returns NaN
    x = np.array([0.0, 1.0])
    with np.errstate(invalid="ignore", divide="ignore"):
        bca = sps.bootstrap((x,), np.mean, n_resamples=1, method="BCa",
                            rng=np.random.default_rng(0))
        percentile = sps.bootstrap((x,), np.mean, n_resamples=1, method="percentile",
                                   rng=np.random.default_rng(0))
    assert np.isnan(bca.confidence_interval.low)  # the case the fallback is for
    s = stats.summary(x, n_resamples=1, seed=0)
    assert (s["ci_low"], s["ci_high"]) == (percentile.confidence_interval.low,
                                           percentile.confidence_interval.high)


def test_summary_bca_matches_scipy_for_the_same_seed():
    x = np.random.default_rng(9).gamma(2.0, size=25)
    s = stats.summary(x, confidence=0.9, n_resamples=FEW, seed=4)
    ref = sps.bootstrap((x,), np.mean, n_resamples=FEW, confidence_level=0.9, method="BCa",
                        rng=np.random.default_rng(4)).confidence_interval
    assert (s["ci_low"], s["ci_high"]) == pytest.approx((ref.low, ref.high), rel=1e-12)


def test_summary_results_are_json_ready():
    for values in ([1.0], [2.0, 2.0], [0.0, 1.0], np.arange(10.0)):
        assert _all_finite_or_none(stats.summary(values, n_resamples=FEW))


@pytest.mark.parametrize("values, match", [
    ([], "at least one"),
    ([1.0, np.nan, np.inf, 2.0], "2 non-finite of 4"),
    ([[1.0, 2.0]], "1-D"),
])
def test_summary_rejects_bad_values(values, match):
    with pytest.raises(ValueError, match=match):
        stats.summary(values)


@pytest.mark.parametrize("kwargs, match", [
    ({"confidence": 1.0}, "confidence"),
    ({"n_resamples": 0}, "n_resamples"),
    ({"seed": -1}, "seed"),
])
def test_summary_rejects_bad_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        stats.summary([1.0, 2.0], **kwargs)


# ---------------------------------------------------------------------------------------
# wilson
# ---------------------------------------------------------------------------------------


def _wilson_by_hand(k, n, confidence):
    z = special.ndtri(0.5 + confidence / 2)
    centre = (k + z**2 / 2) / (n + z**2)
    half = z / (n + z**2) * math.sqrt(k * (n - k) / n + z**2 / 4)
    return centre - half, centre + half


@pytest.mark.parametrize("k, n, confidence", [(0, 20, 0.95), (10, 20, 0.95), (3, 7, 0.9), (50, 50, 0.99)])
def test_wilson_matches_closed_form(k, n, confidence):
    w = stats.wilson(k, n, confidence)
    low, high = _wilson_by_hand(k, n, confidence)
    assert (w["k"], w["n"], w["fraction"]) == (k, n, k / n)
    # the closed form and scipy differ only in float rounding
    assert w["ci_low"] == pytest.approx(max(low, 0.0), abs=1e-12)
    assert w["ci_high"] == pytest.approx(min(high, 1.0), abs=1e-12)
    assert _all_finite_or_none(w)


def test_wilson_reference_values():
    assert stats.wilson(0, 20)["ci_low"] == 0.0
    assert stats.wilson(0, 20)["ci_high"] == pytest.approx(0.161, abs=5e-4)
    w = stats.wilson(10, 20)
    assert (w["ci_low"], w["ci_high"]) == pytest.approx((0.299, 0.701), abs=5e-4)


@pytest.mark.parametrize("k, n, match", [
    (21, 20, "successes"), (-1, 20, "successes"), (0, 0, "n must be at least 1"),
    (2.5, 5, "successes must be an integer"), (1, 5.0, "n must be an integer"),
])
def test_wilson_rejects_bad_counts(k, n, match):
    with pytest.raises(ValueError, match=match):
        stats.wilson(k, n)


# ---------------------------------------------------------------------------------------
# mann_whitney
# ---------------------------------------------------------------------------------------


def test_mann_whitney_completely_separated_samples():
    r = stats.mann_whitney([6, 7, 8, 9, 10], [1, 2, 3, 4, 5])
    # U = 25 is the single most extreme of C(10, 5) = 252 arrangements, two-sided doubles it
    assert r["u"] == 25.0
    assert r["p_value"] == pytest.approx(2 / 252, rel=1e-12)
    assert (r["effect_size"], r["rank_biserial"]) == (1.0, 1.0)
    assert (r["n_a"], r["n_b"], r["method"]) == (5, 5, "exact")
    reverse = stats.mann_whitney([1, 2, 3, 4, 5], [6, 7, 8, 9, 10])
    assert (reverse["u"], reverse["effect_size"], reverse["rank_biserial"]) == (0.0, 0.0, -1.0)
    assert reverse["p_value"] == pytest.approx(2 / 252, rel=1e-12)


def test_mann_whitney_effect_size_counts_pairs_with_ties_half():
    rng = np.random.default_rng(1)
    a = rng.integers(0, 6, size=12).astype(float)
    b = rng.integers(1, 7, size=15).astype(float)
    r = stats.mann_whitney(a, b)
    diff = a[:, None] - b[None, :]
    superiority = (np.sum(diff > 0) + 0.5 * np.sum(diff == 0)) / diff.size
    assert r["effect_size"] == pytest.approx(superiority, rel=1e-12)
    assert r["rank_biserial"] == pytest.approx(2 * superiority - 1, rel=1e-12)
    assert r["method"] == "asymptotic"  # integer draws tie


@pytest.mark.parametrize("a, b, expected", [
    ([1.0, 2.0, 3.0], [4.0, 5.0], "exact"),                     # small, no ties
    ([1.0, 2.0, 2.0], [4.0, 5.0], "asymptotic"),                # a tie
    (np.arange(9.0), np.arange(9.0) + 0.5, "asymptotic"),       # both larger than 8
    (np.arange(8.0), np.arange(20.0) + 0.5, "exact"),           # one sample of 8
])
def test_mann_whitney_reports_the_method_scipy_used(a, b, expected):
    r = stats.mann_whitney(a, b)
    assert r["method"] == expected
    # the p-value scipy gives when told that method explicitly is the one reported
    explicit = sps.mannwhitneyu(a, b, method=expected).pvalue
    assert r["p_value"] == pytest.approx(explicit, rel=1e-12)


def test_mann_whitney_all_identical_constants_gives_p_one():
    r = stats.mann_whitney([2.0, 2.0, 2.0], [2.0, 2.0])
    assert r["p_value"] == 1.0
    assert (r["u"], r["effect_size"], r["rank_biserial"]) == (3.0, 0.5, 0.0)
    assert _all_finite_or_none(r)
    single = stats.mann_whitney([4.0], [4.0])
    assert single["p_value"] == 1.0


def test_mann_whitney_replaces_a_nan_p_of_constant_samples_only(monkeypatch):
    # scipy versions differ: some return NaN for zero variance; simulate one that does
    def nan_p(x, y, **kwargs):
        return SimpleNamespace(statistic=len(x) * len(y) / 2, pvalue=np.nan)

    monkeypatch.setattr(sps, "mannwhitneyu", nan_p)
    assert stats.mann_whitney([2.0, 2.0], [2.0, 2.0, 2.0])["p_value"] == 1.0
    with pytest.raises(ValueError, match="non-constant"):
        stats.mann_whitney([1.0, 2.0], [2.0, 3.0])


@pytest.mark.parametrize("a, b, match", [
    ([], [1.0], "a must hold at least one"),
    ([1.0], [], "b must hold at least one"),
    ([1.0, np.nan], [1.0], "1 non-finite"),
])
def test_mann_whitney_rejects_bad_samples(a, b, match):
    with pytest.raises(ValueError, match=match):
        stats.mann_whitney(a, b)


# ---------------------------------------------------------------------------------------
# curve_band
# ---------------------------------------------------------------------------------------


def test_curve_band_shape_and_constant_columns():
    rng = np.random.default_rng(2)
    curves = rng.normal(size=(6, 5))
    curves[:, 0] = -200.0   # every run starts from the same imitation
    curves[:, 3] = 0.1      # a value whose mean over runs rounds off 0.1
    band = stats.curve_band(curves, n_resamples=FEW)
    assert set(band) == {"mean", "low", "high"}
    assert all(len(band[key]) == 5 for key in band)
    for j in (0, 3):
        assert band["low"][j] == band["mean"][j] == band["high"][j] == curves[0, j]
    for j in (1, 2, 4):
        assert band["low"][j] < band["mean"][j] < band["high"][j]
        assert band["mean"][j] == pytest.approx(curves[:, j].mean(), rel=1e-12)
    assert _all_finite_or_none(band)


def test_curve_band_matches_a_percentile_bootstrap_of_each_point():
    curves = np.random.default_rng(4).normal(size=(8, 3)) + np.array([0.0, 5.0, 10.0])
    band = stats.curve_band(curves, n_resamples=FEW, seed=3)
    for j in range(3):
        ref = sps.bootstrap((curves[:, j],), np.mean, n_resamples=FEW, method="percentile",
                            rng=np.random.default_rng(j + 100)).confidence_interval
        # independent draws: the endpoints agree to within Monte Carlo error and the
        # spread of 8 runs (standard error of a mean of 8 unit-variance runs is ~0.35)
        assert band["low"][j] == pytest.approx(ref.low, abs=0.2)
        assert band["high"][j] == pytest.approx(ref.high, abs=0.2)


def test_curve_band_same_seed_same_band_other_seed_other_band():
    curves = np.random.default_rng(6).normal(size=(5, 4))
    assert stats.curve_band(curves, n_resamples=FEW, seed=1) == stats.curve_band(curves, n_resamples=FEW, seed=1)
    assert stats.curve_band(curves, n_resamples=FEW, seed=1) != stats.curve_band(curves, n_resamples=FEW, seed=2)


@pytest.mark.parametrize("curves, match", [
    ([1.0, 2.0, 3.0], "2-D"),
    ([[1.0, 2.0, 3.0]], "at least 2 runs"),
    ([[1.0, np.inf], [1.0, 2.0]], "1 non-finite"),
])
def test_curve_band_rejects_bad_curves(curves, match):
    with pytest.raises(ValueError, match=match):
        stats.curve_band(curves)


# ---------------------------------------------------------------------------------------
# trials_to_reach, trials_to_settle, efficiency
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("curve, threshold, expected", [
    ([-100.0, -80.0, -50.0, -60.0, -40.0], -50.0, 20),   # round 2, boundary counts as reached
    ([-100.0, -80.0, -50.0, -60.0, -40.0], -45.0, 40),
    ([-100.0, -80.0, -50.0, -60.0, -40.0], -100.0, 0),   # the start already reaches it
    ([-100.0, -80.0, -50.0, -60.0, -40.0], -10.0, None),
])
def test_trials_to_reach(curve, threshold, expected):
    assert efficiency.trials_to_reach(curve, threshold, trials_per_update=10) == expected


@pytest.mark.parametrize("curve, tolerance, expected", [
    # final -50, band 5: -56 at round 2 is the last value outside
    ([-100.0, -60.0, -56.0, -54.0, -52.0, -50.0], 0.10, 3 * 7),
    # boundary included: -55 is exactly 5 away
    ([-100.0, -60.0, -55.0, -54.0, -52.0, -50.0], 0.10, 2 * 7),
    # entering the band and leaving it again does not count
    ([-100.0, -50.0, -50.0, -70.0, -50.0, -50.0], 0.10, 4 * 7),
    # never outside: settled from the start
    ([-50.0, -51.0, -50.0], 0.10, 0),
    # final 0: absolute band of 0.1
    ([1.0, 0.2, 0.05, -0.1, 0.0], 0.10, 2 * 7),
    # only the last round is in the band
    ([0.0, 10.0, 20.0], 0.10, 2 * 7),
])
def test_trials_to_settle(curve, tolerance, expected):
    result = efficiency.trials_to_settle(curve, trials_per_update=7, tolerance=tolerance)
    assert result == expected
    assert type(result) is int


def test_trials_to_settle_of_a_single_round_is_zero():
    assert efficiency.trials_to_settle([-3.0], trials_per_update=5) == 0


@pytest.mark.parametrize("call, match", [
    (lambda: efficiency.trials_to_reach([], 0.0, 1), "curve must hold at least one"),
    (lambda: efficiency.trials_to_reach([0.0, np.nan], 0.0, 1), "1 non-finite"),
    (lambda: efficiency.trials_to_reach([0.0], np.nan, 1), "threshold"),
    (lambda: efficiency.trials_to_reach([0.0], 0.0, 0), "trials_per_update"),
    (lambda: efficiency.trials_to_settle([0.0], 1.5), "trials_per_update"),
    (lambda: efficiency.trials_to_settle([0.0], 1, tolerance=-0.1), "tolerance"),
])
def test_trials_reject_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_efficiency_over_runs():
    curves = np.array([
        [-100.0, -60.0, -50.0, -50.0],   # reaches -55 at round 2, settles at round 2 (-60 is 10 off)
        [-100.0, -90.0, -80.0, -54.0],   # reaches at round 3, settles at round 3
        [-100.0, -90.0, -80.0, -80.0],   # never reaches, settles at round 2
    ])
    e = efficiency.efficiency(curves, threshold=-55.0, trials_per_update=10)
    assert e["reach"] == {"per_run": [20, 30, None], "n_reached": 2, "median": 25.0, "min": 20, "max": 30}
    assert e["settle"] == {"per_run": [20, 30, 20], "median": 20.0, "min": 20, "max": 30}
    assert _all_finite_or_none(e)


def test_efficiency_when_no_run_reaches():
    e = efficiency.efficiency([[-100.0, -90.0], [-100.0, -95.0]], threshold=0.0, trials_per_update=4)
    assert e["reach"] == {"per_run": [None, None], "n_reached": 0, "median": None, "min": None, "max": None}
    assert _all_finite_or_none(e)


def test_efficiency_rejects_one_dimensional_curves():
    with pytest.raises(ValueError, match="curves must be a 2-D"):
        efficiency.efficiency([-100.0, -50.0], threshold=-60.0, trials_per_update=1)


# ---------------------------------------------------------------------------------------
# format_ci
# ---------------------------------------------------------------------------------------


def test_format_ci():
    assert stats.format_ci({"mean": -63.44, "ci_low": -65.01, "ci_high": -61.93}) == "-63.4 [-65.0, -61.9]"
    assert stats.format_ci({"mean": 0.5, "ci_low": 0.299, "ci_high": 0.701}, digits=2) == "0.50 [0.30, 0.70]"
    assert stats.format_ci({"mean": -0.04, "ci_low": -1.0, "ci_high": 0.9}) == "0.0 [-1.0, 0.9]"
    s = stats.summary([1.0, 2.0, 3.0, 4.0], n_resamples=FEW)
    assert stats.format_ci(s, digits=0).startswith("2 [")  # 2.5 rounds half to even


@pytest.mark.parametrize("summary_dict, digits, match", [
    ({"mean": 1.0, "ci_low": 0.0}, 1, "missing"),
    ({"mean": 1.0, "ci_low": None, "ci_high": 2.0}, 1, "ci_low"),
    ({"mean": 1.0, "ci_low": 0.0, "ci_high": 2.0}, -1, "digits"),
])
def test_format_ci_rejects_bad_input(summary_dict, digits, match):
    with pytest.raises(ValueError, match=match):
        stats.format_ci(summary_dict, digits)
