"""Aggregation of sweep results: means with Student-t 95 % confidence intervals, and the
ratio of two paired means with Fieller's interval."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from scipy import stats


@dataclass(frozen=True)
class Estimate:
    n: int
    mean: float
    low: float  # confidence interval; nan when n < 2
    high: float
    std: float

    @property
    def half_width(self) -> float:
        return (self.high - self.low) / 2 if math.isfinite(self.low) else math.nan


def mean_ci(values: Iterable[float], confidence: float = 0.95) -> Estimate:
    """Mean and the t-interval mean ± t_{(1+c)/2, n-1} s / sqrt(n) (s with ddof = 1)."""
    x = np.asarray([v for v in values if v is not None], dtype=float)
    n = len(x)
    if n == 0:
        return Estimate(0, math.nan, math.nan, math.nan, math.nan)
    mean = float(x.mean())
    if n == 1:
        return Estimate(1, mean, math.nan, math.nan, math.nan)
    s = float(x.std(ddof=1))
    half = float(stats.t.ppf((1 + confidence) / 2, n - 1)) * s / math.sqrt(n)
    return Estimate(n, mean, mean - half, mean + half, s)


def paired_ratio_ci(a: Iterable[float], b: Iterable[float], confidence: float = 0.95) -> Estimate:
    """The ratio of means mean(a) / mean(b) over paired samples, with Fieller's interval.

    The interval is every theta for which the paired Student-t test of a_i - theta b_i
    does not reject mean zero: (a_bar - theta b_bar)^2 <= t^2 (s_aa - 2 theta s_ab +
    theta^2 s_bb) / n, a quadratic in theta. Unlike the difference's interval divided by
    b_bar, it accounts for the noise in b_bar (exact for normal errors; it does not know a
    and b are non-negative). When b_bar itself is not significantly non-zero the set is
    unbounded; then low and high are nan. ``std`` is nan: a ratio has no t-interval.
    """
    x, y = np.asarray(list(a), dtype=float), np.asarray(list(b), dtype=float)
    if x.shape != y.shape:
        raise ValueError(f"paired samples differ in length: {len(x)} and {len(y)}")
    n = len(x)
    if n == 0:
        return Estimate(0, math.nan, math.nan, math.nan, math.nan)
    xm, ym = float(x.mean()), float(y.mean())
    if ym == 0:
        return Estimate(n, math.nan, math.nan, math.nan, math.nan)
    ratio = xm / ym
    if n == 1:
        return Estimate(1, ratio, math.nan, math.nan, math.nan)
    cov = np.cov(x, y, ddof=1)
    q = float(stats.t.ppf((1 + confidence) / 2, n - 1)) ** 2 / n
    qa = ym * ym - q * cov[1, 1]
    qb = xm * ym - q * cov[0, 1]  # half the linear coefficient
    qc = xm * xm - q * cov[0, 0]
    disc = qb * qb - qa * qc
    # qa <= 0: b_bar not clearly away from zero, no bounded interval; when qa > 0 the
    # quadratic is <= 0 at theta = ratio, so disc < 0 only from rounding
    if qa <= 0 or disc < 0:
        return Estimate(n, ratio, math.nan, math.nan, math.nan)
    root = math.sqrt(disc)
    return Estimate(n, ratio, (qb - root) / qa, (qb + root) / qa, math.nan)
