"""Statistics over seeds: mean, std, Student-t and bootstrap CIs, IQM, gap closed with its
bootstrap interval, and the pairwise comparisons a claim "A beats B" rests on (wins k/n on
shared seeds, the probability of improvement with its interval, Welch's t-test)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy import stats as sps

from bench.core.distances import cosine_similarity, manhattan_distance  # noqa: F401 - re-export

SHAPES_RESULTS = False
"""Statistics over seeds only: out of every stage key
(:func:`bench.core.registry.shapes_results`)."""

CONFIDENCE = 0.95
N_RESAMPLES = 10_000
IQM_MIN_N = 8
"""The IQM averages the middle half: below 8 values it is a mean of 2-3 of them."""


@dataclass(frozen=True)
class SeedStats:
    """Mean, sample std (ddof=1), n, the Student-t CI of the mean (a percentile bootstrap
    over 3-5 seeds is about their range and looks too sure), and the IQM (NaN below
    :data:`IQM_MIN_N` values)."""

    mean: float
    std: float
    n: int
    ci_low: float
    ci_high: float
    iqm: float


def t_interval(values, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Student-t CI of the mean: mean -/+ t_{n-1} s / sqrt(n) (``nan`` below two values)."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size < 2:
        return float("nan"), float("nan")
    mean, sem = float(np.mean(x)), float(np.std(x, ddof=1) / np.sqrt(x.size))
    half = float(sps.t.ppf(0.5 + confidence / 2, x.size - 1)) * sem
    return mean - half, mean + half


def bootstrap_ci(values, confidence: float = CONFIDENCE, n_resamples: int = N_RESAMPLES,
                 seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap CI of the mean (``nan`` for fewer than two values)."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size < 2:
        return float("nan"), float("nan")
    if np.all(x == x[0]):
        return float(x[0]), float(x[0])
    res = sps.bootstrap((x,), np.mean, confidence_level=confidence, n_resamples=n_resamples,
                        method="percentile", rng=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def iqm(values) -> float:
    """Interquartile mean: the mean of the middle 50% of the values."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    return float(sps.trim_mean(x, 0.25)) if x.size else float("nan")


def summarize(values, seed: int = 0) -> SeedStats:
    """Summary statistics of one metric over seeds (non-finite values dropped)."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        nan = float("nan")
        return SeedStats(nan, nan, 0, nan, nan, nan)
    low, high = t_interval(x)
    std = float(np.std(x, ddof=1)) if x.size > 1 else float("nan")
    middle = iqm(x) if x.size >= IQM_MIN_N else float("nan")
    return SeedStats(float(np.mean(x)), std, int(x.size), low, high, middle)


def gap_closed(learned: float, original: float, oracle: float) -> float:
    """(learned - original) / (oracle - original): the share of the gap to the oracle closed."""
    denom = oracle - original
    if denom == 0 or not np.isfinite(denom):
        return float("nan")
    return float((learned - original) / denom)


def probability_of_improvement(x, y) -> float:
    """P(X > Y) + P(X = Y) / 2 for independent draws, from the Mann-Whitney U statistic."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if x.size == 0 or y.size == 0:
        return float("nan")
    u = sps.mannwhitneyu(x, y, alternative="two-sided").statistic
    return float(u / (x.size * y.size))


def _finite(x, y) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    return x[np.isfinite(x)], y[np.isfinite(y)]


def probability_of_improvement_ci(x, y, confidence: float = CONFIDENCE,
                                  n_resamples: int = 2000, seed: int = 0
                                  ) -> tuple[float, float]:
    """Percentile-bootstrap CI of P(X > Y), resampling the seeds of X and of Y."""
    x, y = _finite(x, y)
    if x.size < 2 or y.size < 2:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    xs = rng.choice(x, size=(n_resamples, x.size))
    ys = rng.choice(y, size=(n_resamples, y.size))
    diff = xs[:, :, None] - ys[:, None, :]
    draws = ((diff > 0) + 0.5 * (diff == 0)).mean(axis=(1, 2))
    alpha = (1 - confidence) / 2
    return float(np.quantile(draws, alpha)), float(np.quantile(draws, 1 - alpha))


def relative_difference(x, y) -> float:
    """(mean X - mean Y) / |mean Y|: the relative improvement of X over Y."""
    x, y = _finite(x, y)
    if not x.size or not y.size or np.mean(y) == 0:
        return float("nan")
    return float((np.mean(x) - np.mean(y)) / abs(np.mean(y)))


def relative_difference_ci(x, y, confidence: float = CONFIDENCE, n_resamples: int = 2000,
                           seed: int = 0) -> tuple[float, float]:
    """Percentile-bootstrap CI of :func:`relative_difference`, resampling the seeds of X
    and of Y."""
    x, y = _finite(x, y)
    if x.size < 2 or y.size < 2:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    mx = rng.choice(x, size=(n_resamples, x.size)).mean(axis=1)
    my = rng.choice(y, size=(n_resamples, y.size)).mean(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        draws = (mx - my) / np.abs(my)
    draws = draws[np.isfinite(draws)]
    if draws.size < 0.95 * n_resamples:
        return float("nan"), float("nan")
    alpha = (1 - confidence) / 2
    return float(np.quantile(draws, alpha)), float(np.quantile(draws, 1 - alpha))


def welch_p(x, y) -> float:
    """Two-sided p-value of Welch's t-test of equal means (unequal variances)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if x.size < 2 or y.size < 2:
        return float("nan")
    if np.all(x == x[0]) and np.all(y == y[0]):
        return 1.0 if x[0] == y[0] else 0.0
    with warnings.catch_warnings():  # nearly equal samples: scipy warns, the p is still right
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(sps.ttest_ind(x, y, equal_var=False).pvalue)


def wins(a: dict, b: dict, higher: bool = True) -> tuple[int, int]:
    """(k, n): on how many of the n seeds both have, A beats B (``a``, ``b``: seed ->
    value; ``higher``: whether higher is better)."""
    shared = [s for s in a if s in b and np.isfinite(a[s]) and np.isfinite(b[s])]
    k = sum(1 for s in shared if (a[s] > b[s] if higher else a[s] < b[s]))
    return k, len(shared)


def gap_closed_ci(learned: dict, original: dict, oracle: dict,
                  confidence: float = CONFIDENCE, n_resamples: int = 5000,
                  seed: int = 0) -> tuple[float, float]:
    """Percentile-bootstrap CI of the gap closed, resampling the seeds the three share (each
    draw: the gap closed of the resampled means); NaN when over 5% of the draws have no gap
    closed (oracle and original equal)."""
    shared = [s for s in learned if s in original and s in oracle]
    if len(shared) < 2:
        return float("nan"), float("nan")
    values = np.array([[learned[s], original[s], oracle[s]] for s in shared], dtype=float)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(shared), size=(n_resamples, len(shared)))
    means = values[idx].mean(axis=1)
    denom = means[:, 2] - means[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        draws = (means[:, 0] - means[:, 1]) / denom
    finite = draws[np.isfinite(draws)]
    if finite.size < 0.95 * draws.size:  # the oracle and the original tie too often
        return float("nan"), float("nan")
    draws = finite
    alpha = (1 - confidence) / 2
    return float(np.quantile(draws, alpha)), float(np.quantile(draws, 1 - alpha))
