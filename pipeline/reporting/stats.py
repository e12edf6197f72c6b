"""Statistics behind every comparison in the report, defined once.

Each function takes plain arrays and returns plain Python ``float``/``int``/``list``/``dict``
values, ready for ``json.dumps(..., allow_nan=False)``: every number is finite, and a value
that does not exist is ``None`` (each docstring says when). The numerical work is scipy's
(:func:`scipy.stats.bootstrap`, :func:`scipy.stats.trim_mean`, :func:`scipy.stats.binomtest`,
:func:`scipy.stats.mannwhitneyu`); this module fixes the conventions around it.

Every function that resamples takes ``seed: int = 0`` and draws from
``np.random.default_rng(seed)`` only, so the same inputs and seed give identical numbers.

Learning curves follow :mod:`pipeline.reporting.metrics`: a curve holds one run's evaluation reward
per round ``k = 0..U``, round ``k`` measured after ``k`` updates, so column 0 is the start.
What a curve says about learning speed (trials to a threshold, to settle) is
:mod:`pipeline.reporting.efficiency`.

One module of about 480 lines on purpose: its job is one (the statistics of the comparisons, each
convention fixed once), and half of it is the docstrings that state those conventions.
"""

from __future__ import annotations

import math
import operator
import warnings

import numpy as np
from scipy import stats

__all__ = [
    "summary",
    "wilson",
    "mann_whitney",
    "curve_band",
    "format_ci",
]

# Bound on the number of float64 values one bootstrap batch of curve_band resamples at once
# (2**22 values = 32 MiB), so that long curves over many runs do not exhaust memory.
_MAX_BATCH_VALUES = 2**22


# ---------------------------------------------------------------------------------------
# validation helpers
# ---------------------------------------------------------------------------------------


def _finite_array(values, name: str, ndim: int) -> np.ndarray:
    """``values`` as a float array of ``ndim`` dimensions with only finite entries."""
    array = np.asarray(values, dtype=float)
    if array.ndim != ndim:
        expected = "a 1-D sequence" if ndim == 1 else f"a {ndim}-D array"
        raise ValueError(f"{name} must be {expected}, got an array of shape {array.shape}")
    n_bad = int(np.count_nonzero(~np.isfinite(array)))
    if n_bad:
        raise ValueError(f"{name} must contain only finite numbers, "
                         f"got {n_bad} non-finite of {array.size} entries")
    return array


def _confidence(confidence) -> float:
    confidence = float(confidence)
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie strictly between 0 and 1, got {confidence!r}")
    return confidence


def _positive_int(value, name: str) -> int:
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    try:
        value_int = operator.index(value)
    except TypeError:
        raise ValueError(f"{name} must be a positive integer, got {value!r}") from None
    if value_int < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return value_int


def _seed(seed) -> int:
    if isinstance(seed, bool):
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    try:
        seed_int = operator.index(seed)
    except TypeError:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}") from None
    if seed_int < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return seed_int


def _finite_float(value, name: str) -> float:
    """``value`` as a Python float; raises if a finite input still gave a non-finite result."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} came out as {value!r} from finite input "
                         f"(values too large for float64?)")
    return value


def _bootstrap_quietly(**kwargs):
    """:func:`scipy.stats.bootstrap` without the warnings of a degenerate BCa interval.

    The callers detect a NaN interval themselves and fall back to the percentile method,
    so scipy's ``DegenerateDataWarning`` and numpy's invalid-value warnings are noise here.
    """
    with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
        warnings.simplefilter("ignore", stats.DegenerateDataWarning)
        warnings.filterwarnings("ignore", message="Degrees of freedom <= 0", category=RuntimeWarning)
        return stats.bootstrap(**kwargs)


# ---------------------------------------------------------------------------------------
# one sample
# ---------------------------------------------------------------------------------------


def summary(values, confidence: float = 0.95, n_resamples: int = 9999, seed: int = 0) -> dict:
    """Mean with a bootstrap confidence interval, and robust location and spread.

    Parameters
    ----------
    values : array_like, shape (n,)
        One number per run; all finite, at least one.
    confidence : float, default 0.95
        Confidence level of the interval, in (0, 1).
    n_resamples : int, default 9999
        Bootstrap resamples.
    seed : int, default 0
        Seed of ``np.random.default_rng``, the only source of randomness.

    Returns
    -------
    dict
        ``n`` (int); ``mean``, ``ci_low``, ``ci_high``, ``median``, ``iqm``, ``std``,
        ``min``, ``max`` (float, all finite, never None).

    Raises
    ------
    ValueError
        If ``values`` is empty, not 1-D, or holds non-finite entries (the message says how
        many); if ``confidence``, ``n_resamples`` or ``seed`` is out of range.

    Notes
    -----
    The interval is the bias-corrected and accelerated (BCa) bootstrap interval of the mean
    [1]_. BCa is undefined when its bias or acceleration term is (for instance when every
    bootstrap mean lies on one side of the sample mean, which happens with very few
    resamples); scipy then returns NaN and this function falls back to the percentile
    interval of the *same* bootstrap distribution. Degenerate samples bypass the bootstrap:
    when all values are equal (including ``n == 1``) the interval is ``[mean, mean]``,
    and mean, median, IQM, min and max are exactly that value with ``std == 0``.

    ``iqm`` is the interquartile mean, ``scipy.stats.trim_mean(values, 0.25)`` [2]_;
    ``std`` is the population standard deviation (``ddof=0``).

    References
    ----------
    .. [1] B. Efron and R. J. Tibshirani, *An Introduction to the Bootstrap*, 1993, ch. 14.
    .. [2] R. Agarwal et al., "Deep reinforcement learning at the edge of the statistical
       precipice", NeurIPS 2021.

    Examples
    --------
    >>> summary([2.0, 2.0, 2.0])["ci_low"]
    2.0
    """
    x = _finite_array(values, "values", ndim=1)
    if x.size == 0:
        raise ValueError("values must hold at least one number, got an empty sequence")
    confidence = _confidence(confidence)
    n_resamples = _positive_int(n_resamples, "n_resamples")
    seed = _seed(seed)

    if np.all(x == x[0]):
        c = float(x[0])
        return {"n": int(x.size), "mean": c, "ci_low": c, "ci_high": c, "median": c,
                "iqm": c, "std": 0.0, "min": c, "max": c}

    common = dict(data=(x,), statistic=np.mean, confidence_level=confidence, vectorized=True)
    result = _bootstrap_quietly(**common, n_resamples=n_resamples, method="BCa",
                                rng=np.random.default_rng(seed))
    low, high = result.confidence_interval
    if not (np.isfinite(low) and np.isfinite(high)):
        # reuse the BCa call's bootstrap distribution: no new draws, same numbers
        result = _bootstrap_quietly(**common, n_resamples=0, method="percentile",
                                    bootstrap_result=result, rng=np.random.default_rng(seed))
        low, high = result.confidence_interval

    return {
        "n": int(x.size),
        "mean": _finite_float(np.mean(x), "mean"),
        "ci_low": _finite_float(low, "ci_low"),
        "ci_high": _finite_float(high, "ci_high"),
        "median": _finite_float(np.median(x), "median"),
        "iqm": _finite_float(stats.trim_mean(x, 0.25), "iqm"),
        "std": _finite_float(np.std(x, ddof=0), "std"),
        "min": float(np.min(x)),
        "max": float(np.max(x)),
    }


def wilson(successes: int, n: int, confidence: float = 0.95) -> dict:
    """Fraction of successes with its Wilson score interval.

    Parameters
    ----------
    successes : int
        Number of successes ``k``, ``0 <= k <= n``.
    n : int
        Number of trials, ``n >= 1``.
    confidence : float, default 0.95
        Confidence level of the interval, in (0, 1).

    Returns
    -------
    dict
        ``k``, ``n`` (int); ``fraction`` = k / n, ``ci_low``, ``ci_high`` (float, finite).

    Raises
    ------
    ValueError
        If ``successes`` or ``n`` is not an integer, ``n < 1``, or ``k`` lies outside
        ``[0, n]``; if ``confidence`` is out of range.

    Notes
    -----
    The Wilson score interval [1]_ without continuity correction, as computed by
    ``scipy.stats.binomtest(k, n).proportion_ci(method="wilson")``: the set of p for which
    the score test does not reject,

    .. math:: \\frac{k + z^2/2}{n + z^2} \\pm \\frac{z}{n + z^2}
              \\sqrt{\\frac{k (n - k)}{n} + \\frac{z^2}{4}},

    with ``z`` the two-sided normal quantile of ``confidence``. Unlike the Wald interval it
    stays inside [0, 1] and has non-zero width at k = 0 and k = n.

    References
    ----------
    .. [1] E. B. Wilson, "Probable inference, the law of succession, and statistical
       inference", JASA 22 (1927) 209-212.

    Examples
    --------
    >>> round(wilson(0, 20)["ci_high"], 3)
    0.161
    """
    for value, name in ((successes, "successes"), (n, "n")):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ValueError(f"{name} must be an integer, got {value!r}")
    k, n = int(successes), int(n)
    if n < 1:
        raise ValueError(f"n must be at least 1, got {n}")
    if not 0 <= k <= n:
        raise ValueError(f"successes must lie in [0, n] = [0, {n}], got {k}")
    confidence = _confidence(confidence)
    interval = stats.binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    return {
        "k": k,
        "n": n,
        "fraction": k / n,
        "ci_low": _finite_float(interval.low, "ci_low"),
        "ci_high": _finite_float(interval.high, "ci_high"),
    }


# ---------------------------------------------------------------------------------------
# two samples
# ---------------------------------------------------------------------------------------


def _mann_whitney_method(a: np.ndarray, b: np.ndarray) -> str:
    """The p-value method ``scipy.stats.mannwhitneyu(method="auto")`` picks for a and b.

    scipy documents the rule (and does not report its choice): exact when one sample has
    at most 8 values and the pooled sample has no ties, asymptotic otherwise.
    """
    pooled = np.concatenate([a, b])
    has_ties = np.unique(pooled).size < pooled.size
    if (a.size > 8 and b.size > 8) or has_ties:
        return "asymptotic"
    return "exact"


def mann_whitney(a, b) -> dict:
    """Two-sided Mann-Whitney U test of ``a`` against ``b``, with effect sizes.

    Parameters
    ----------
    a, b : array_like, shape (n_a,) and (n_b,)
        The two samples; all finite, at least one value each.

    Returns
    -------
    dict
        ``u`` (float): U statistic of ``a``; ``p_value`` (float, two-sided);
        ``effect_size`` (float): probability of superiority U / (n_a n_b);
        ``rank_biserial`` (float): 2 U / (n_a n_b) - 1; ``n_a``, ``n_b`` (int);
        ``method`` (str): ``"exact"`` or ``"asymptotic"``, the p-value method scipy used.
        Nothing is None.

    Raises
    ------
    ValueError
        If either sample is empty, not 1-D, or holds non-finite entries.

    Notes
    -----
    With ranks taken over the pooled sample (ties get their average rank),

    .. math:: U_a = R_a - n_a (n_a + 1) / 2
              = \\sum_{i, j} [a_i > b_j] + \\tfrac12 [a_i = b_j],

    so ``effect_size`` is the probability that a random value of ``a`` exceeds a random
    value of ``b``, ties counting half (McGraw and Wong's common-language effect size [2]_),
    and ``rank_biserial`` in [-1, 1] is Kerby's simple difference formula [3]_: the fraction
    of pairs favouring ``a`` minus the fraction favouring ``b``.

    The p-value is ``scipy.stats.mannwhitneyu(a, b, method="auto")`` [1]_ (continuity
    correction on in the asymptotic case). When every value of both samples is the same
    constant, U = n_a n_b / 2 has zero variance and the normal approximation is undefined;
    ``p_value`` is then 1.0 (the data give no evidence of a difference) and ``method``
    stays ``"asymptotic"``. (scipy 1.17 already returns 1.0 there, through its continuity
    correction; a NaN from scipy in that case is replaced by 1.0, and a NaN for any other
    input raises ValueError rather than being passed on.)

    References
    ----------
    .. [1] H. B. Mann and D. R. Whitney, "On a test of whether one of two random variables
       is stochastically larger than the other", Ann. Math. Statist. 18 (1947) 50-60.
    .. [2] K. O. McGraw and S. P. Wong, "A common language effect size statistic",
       Psychological Bulletin 111 (1992) 361-365.
    .. [3] D. S. Kerby, "The simple difference formula: an approach to teaching
       nonparametric correlation", Comprehensive Psychology 3 (2014).

    Examples
    --------
    >>> mann_whitney([6, 7, 8, 9, 10], [1, 2, 3, 4, 5])["effect_size"]
    1.0
    """
    a = _finite_array(a, "a", ndim=1)
    b = _finite_array(b, "b", ndim=1)
    for sample, name in ((a, "a"), (b, "b")):
        if sample.size == 0:
            raise ValueError(f"{name} must hold at least one value, got an empty sequence")

    result = stats.mannwhitneyu(a, b, alternative="two-sided", method="auto")
    u = float(result.statistic)
    p_value = float(result.pvalue)
    if not math.isfinite(p_value):
        if np.all(np.concatenate([a, b]) == a[0]):
            p_value = 1.0
        else:
            raise ValueError(f"scipy.stats.mannwhitneyu returned p = {p_value!r} for "
                             f"non-constant samples a (n={a.size}) and b (n={b.size})")
    pairs = a.size * b.size
    return {
        "u": u,
        "p_value": p_value,
        "effect_size": u / pairs,
        "rank_biserial": 2.0 * u / pairs - 1.0,
        "n_a": int(a.size),
        "n_b": int(b.size),
        "method": _mann_whitney_method(a, b),
    }


# ---------------------------------------------------------------------------------------
# learning curves
# ---------------------------------------------------------------------------------------


def curve_band(curves, confidence: float = 0.95, n_resamples: int = 2000, seed: int = 0) -> dict:
    """Mean learning curve with a pointwise bootstrap band over runs.

    Parameters
    ----------
    curves : array_like, shape (runs, points)
        One curve per row; all finite, ``runs >= 2``, ``points >= 1``.
    confidence : float, default 0.95
        Confidence level of each pointwise interval, in (0, 1).
    n_resamples : int, default 2000
        Bootstrap resamples of the runs.
    seed : int, default 0
        Seed of ``np.random.default_rng``, the only source of randomness.

    Returns
    -------
    dict
        ``mean``, ``low``, ``high``: lists of ``points`` finite floats.

    Raises
    ------
    ValueError
        If ``curves`` is not 2-D, has fewer than 2 runs or no points, or holds non-finite
        entries; if ``confidence``, ``n_resamples`` or ``seed`` is out of range.

    Notes
    -----
    Per point, the percentile bootstrap interval of the mean over runs, from a single
    vectorised :func:`scipy.stats.bootstrap` call with ``axis=0``. Whole runs are resampled
    (the same run indices for every point), so the band describes run-to-run variation.
    The interval is pointwise, not a simultaneous band for the whole curve. A column where
    every run has the same value gets ``low == high == mean ==`` that value.
    """
    curves = _finite_array(curves, "curves", ndim=2)
    runs, points = curves.shape
    if runs < 2:
        raise ValueError(f"curves must hold at least 2 runs (rows) for a bootstrap band, "
                         f"got shape {curves.shape}")
    if points < 1:
        raise ValueError(f"curves must hold at least one point (column), got shape {curves.shape}")
    confidence = _confidence(confidence)
    n_resamples = _positive_int(n_resamples, "n_resamples")
    seed = _seed(seed)

    batch = max(1, min(n_resamples, _MAX_BATCH_VALUES // (runs * points)))
    result = _bootstrap_quietly(data=(curves,), statistic=np.mean, vectorized=True, axis=0,
                                n_resamples=n_resamples, batch=batch,
                                confidence_level=confidence, method="percentile",
                                rng=np.random.default_rng(seed))
    mean = curves.mean(axis=0)
    low = np.asarray(result.confidence_interval.low, dtype=float)
    high = np.asarray(result.confidence_interval.high, dtype=float)
    constant = np.all(curves == curves[0], axis=0)
    # exactly the shared value, not a mean that rounding moved by an ulp
    mean[constant] = low[constant] = high[constant] = curves[0, constant]
    for values, name in ((mean, "mean"), (low, "low"), (high, "high")):
        if not np.all(np.isfinite(values)):
            raise ValueError(f"curve_band {name} came out non-finite from finite input "
                             f"(values too large for float64?)")
    return {"mean": mean.tolist(), "low": low.tolist(), "high": high.tolist()}


def _fixed(value: float, digits: int) -> str:
    text = f"{value:.{digits}f}"
    # "-0.0" in a table reads as a sign that is not there
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def format_ci(summary_dict: dict, digits: int = 1) -> str:
    """A mean and its interval as table text, ``"mean [ci_low, ci_high]"``.

    Parameters
    ----------
    summary_dict : dict
        A :func:`summary` result, or any dict with finite ``mean``, ``ci_low``, ``ci_high``.
    digits : int, default 1
        Digits after the decimal point, ``>= 0``.

    Returns
    -------
    str
        For example ``"-63.4 [-65.0, -61.9]"``. A value that rounds to zero prints without
        a minus sign.

    Raises
    ------
    ValueError
        If a key is missing or its value is not a finite number, or ``digits`` is not a
        non-negative integer.

    Examples
    --------
    >>> format_ci({"mean": -63.44, "ci_low": -65.01, "ci_high": -61.9})
    '-63.4 [-65.0, -61.9]'
    """
    if isinstance(digits, bool) or not isinstance(digits, (int, np.integer)) or digits < 0:
        raise ValueError(f"digits must be a non-negative integer, got {digits!r}")
    missing = [key for key in ("mean", "ci_low", "ci_high") if key not in summary_dict]
    if missing:
        raise ValueError(f"summary_dict must have keys mean, ci_low, ci_high; missing {missing}")
    texts = []
    for key in ("mean", "ci_low", "ci_high"):
        value = summary_dict[key]
        if value is None or not math.isfinite(float(value)):
            raise ValueError(f"summary_dict[{key!r}] must be a finite number, got {value!r}")
        texts.append(_fixed(float(value), int(digits)))
    return f"{texts[0]} [{texts[1]}, {texts[2]}]"
