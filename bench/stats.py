"""Statistics over seeds: mean, std, bootstrap CIs, IQM, gap closed, P(improvement)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats as sps

CONFIDENCE = 0.95
N_RESAMPLES = 10_000


@dataclass(frozen=True)
class Summary:
    """Mean, sample std (ddof=1), n, a percentile-bootstrap CI of the mean, and the IQM."""

    mean: float
    std: float
    n: int
    ci_low: float
    ci_high: float
    iqm: float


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


def summarize(values, seed: int = 0) -> Summary:
    """Summary statistics of one metric over seeds (non-finite values dropped)."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        nan = float("nan")
        return Summary(nan, nan, 0, nan, nan, nan)
    low, high = bootstrap_ci(x, seed=seed)
    std = float(np.std(x, ddof=1)) if x.size > 1 else float("nan")
    return Summary(float(np.mean(x)), std, int(x.size), low, high, iqm(x))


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


def cosine_similarity(a, b) -> float:
    """a.b / (|a| |b|) of the flattened vectors (1 when both are zero, 0 when one is)."""
    a, b = np.ravel(a).astype(float), np.ravel(b).astype(float)
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na == 0 and nb == 0:
        return 1.0
    if na == 0 or nb == 0:
        return 0.0
    return float(a @ b / (na * nb))


def manhattan_distance(a, b) -> float:
    """sum |a - b| of the flattened vectors."""
    return float(np.abs(np.ravel(a).astype(float) - np.ravel(b).astype(float)).sum())
