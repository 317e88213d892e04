"""Bootstrap confidence intervals of a mean over training seeds (the intervals of Tables 3-5), and the
Wilson interval of one seed's success rate over its test episodes.

Method: the **percentile** bootstrap of ``scipy.stats.bootstrap`` (9999 resamples, ``rng`` seeded, so a
table is reproducible bit for bit), not BCa. With the 2-5 seeds of this project, BCa's acceleration is
estimated from a jackknife over 2-5 points, which is unstable, and scipy returns NaN (with a
``DegenerateDataWarning``) whenever the seeds agree, e.g. three runs that all score a success rate of 0.0.
The percentile interval is always defined and always lies within [min, max] of the seeds, so it reads as
"the spread of the seeds, shrunk as more seeds are added". Caveat: with n <= 3 seeds it is essentially
[min, max] (the resample made only of the smallest seed has probability (1/n)^n >= 2.5 %), and with so
few seeds no bootstrap interval reaches its nominal 95 % coverage; read it as a spread, not a guarantee.

Degenerate inputs (documented choices):
- one value (one seed): ``(value, nan, nan)``: no interval can be estimated; ``paper_inside`` gives None;
- n >= 2 values, all equal: ``(value, value, value)``, which is what the percentile bootstrap yields;
- no finite value at all: ``(nan, nan, nan)``.
None and NaN entries (e.g. ``mean_steps_success`` of a seed with no success) are dropped first.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from scipy import stats

N_RESAMPLES = 9999
CI_METHOD = "percentile"
CONFIDENCE = 0.95


def finite_values(values: Iterable[float | None]) -> np.ndarray:
    """The entries of ``values`` that are neither None nor NaN, as a float array."""
    out = np.array([np.nan if v is None else float(v) for v in values], dtype=float)
    return out[np.isfinite(out)]


def seeds_phrase(count: int | str) -> str:
    """``"1 seed"``, ``"3 seeds"``, ``"2-3 seeds"``: how many seeds a mean is over (captions, legends)."""
    return f"{count} seed" if str(count) == "1" else f"{count} seeds"


def mean_ci(
    values: Iterable[float | None], confidence: float = CONFIDENCE, seed: int = 0
) -> tuple[float, float, float]:
    """``(mean, low, high)``: the mean over seeds and its percentile-bootstrap CI (Tables 3-5).

    None/NaN values are ignored; see the module docstring for one value, equal values and no value.
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence!r}")
    x = finite_values(values)
    if x.size == 0:
        return math.nan, math.nan, math.nan
    mean = float(x.mean())
    if x.size == 1:
        return mean, math.nan, math.nan
    if np.all(x == x[0]):
        return mean, mean, mean
    result = stats.bootstrap(
        (x,),
        np.mean,
        confidence_level=confidence,
        n_resamples=N_RESAMPLES,
        method=CI_METHOD,
        rng=np.random.default_rng(seed),
    )
    ci = result.confidence_interval
    return mean, float(ci.low), float(ci.high)


def wilson_interval(rate: float, episodes: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """``(low, high)``: the Wilson score interval of a success rate over ``episodes`` test episodes
    (``scipy.stats.binomtest(...).proportion_ci``): how far one seed's rate is from its policy's, given
    the finite test set. NaN for a NaN rate or no episode."""
    if not math.isfinite(rate) or episodes < 1:
        return math.nan, math.nan
    successes = round(rate * episodes)
    ci = stats.binomtest(successes, episodes).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def paper_inside(paper: float | None, low: float, high: float, rel_tol: float = 1e-9) -> bool | None:
    """Whether the paper's value lies in ``[low, high]``; None when there is no interval (one seed) or
    no paper value. A relative tolerance absorbs float round-off (e.g. a mean of three 0.045s)."""
    if paper is None or not all(math.isfinite(v) for v in (paper, low, high)):
        return None
    tol = rel_tol * max(1.0, abs(paper), abs(low), abs(high))
    return bool(low - tol <= paper <= high + tol)
