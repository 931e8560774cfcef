"""Small statistics for benchmark tables: intervals, and paired comparisons of two sets.

Every primitive set plans on the same seeded scenarios, so two sets are best
compared episode by episode: the paired difference removes the spread that
comes from some scenarios simply being harder than others.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import special, stats

from planner.fields import is_finite_real, is_int, seeded_generator

#: resamples of every bootstrap interval; its seed is fixed so that tables are reproducible
BOOTSTRAP_RESAMPLES = 4999


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate (well behaved near 0 % and 100 %)."""
    if not (is_int(successes) and is_int(trials)):  # 1.5 successes gave an interval, a NaN z gave [0, 1]
        raise ValueError(f"successes and trials must be integers, got {successes!r}, {trials!r}")
    if not (is_finite_real(z) and z > 0):
        raise ValueError(f"z must be a finite number > 0, got {z!r}")
    if trials <= 0:
        raise ValueError(f"trials must be > 0, got {trials}")
    if not 0 <= successes <= trials:
        raise ValueError(f"successes must be in [0, {trials}], got {successes}")
    p = successes / trials
    # With t = z**2 / trials, the interval is centre +- half for centre = (p + t / 2) / (1 + t) and
    # half = sqrt(t p (1 - p) + t**2 / 4) / (1 + t): written in a = t / (1 + t) and 1 - a, from log t,
    # so that neither a large z nor a large trials overflows (z = 1e200 was an OverflowError)
    a = float(special.expit(2 * math.log(z) - math.log(trials)))
    centre = (1 - a) * p + a / 2
    half = math.sqrt(a * ((1 - a) * p * (1 - p) + a / 4))
    # At 0 and 100 % the bound is the rate itself; rounding put it an ulp inside (44 of 44: high 0.9999999999999999)
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return low, high


def mean_interval(values: np.ndarray | list[float], seed: int = 0) -> list[float] | None:
    """95 % bootstrap (BCa) interval ``[low, high]`` of the mean of ``values`` (a list, as it
    goes into the JSON records); None for fewer than two values.

    Samples per episode are heavy-tailed (a few episodes take hundreds), so the
    interval is bootstrapped rather than taken from a normal approximation.
    """
    rng = seeded_generator(seed, "seed")  # first: refused whatever the values (-1 got numpy's unnamed message)
    x = np.asarray(values, dtype=float)
    if x.ndim != 1 or not np.isfinite(x).all():
        raise ValueError(f"values must be a 1-D array of finite numbers, got shape {x.shape}")
    if x.size < 2:
        return None
    if np.all(x == x[0]):  # no spread: the bootstrap is degenerate, the interval is the point
        return [float(x[0]), float(x[0])]
    # The interval scales with the values, so it is taken of them scaled by a power of two (exactly) to at most 1
    # in size: there BCa's sums of squares and cubes neither overflow ([1e200, -1e200, 1e200] gave [nan, nan])
    # nor underflow (distinct values differ by at least 2**-54 of the largest; [1e-160, 2e-160] gave NaN too)
    exponent = math.frexp(np.abs(x).max())[1]
    # batch bounds the resample matrix (batch x n) for runs of many episodes
    res = stats.bootstrap((np.ldexp(x, -exponent),), np.mean, n_resamples=BOOTSTRAP_RESAMPLES, batch=500,
                          method="BCa", rng=rng)
    return [float(np.ldexp(res.confidence_interval.low, exponent)),
            float(np.ldexp(res.confidence_interval.high, exponent))]


def paired_comparison(a: list[dict], b: list[dict]) -> dict:
    """Compare two sets' episode records on the same scenarios: success, then samples.

    Success: the episodes only one of them solved, and the exact McNemar p-value
    (a two-sided binomial test on those discordant episodes). Samples: on the
    episodes both solved, each set's mean, the mean of ``b - a`` with its 95 %
    bootstrap interval, and on how many episodes each needed fewer.
    """
    if [(r["episode"], r["scenario_seed"]) for r in a] != [(r["episode"], r["scenario_seed"]) for r in b]:
        raise ValueError("the two sets' records are not the same episodes in the same order")
    only_a = sum(ra["success"] and not rb["success"] for ra, rb in zip(a, b))
    only_b = sum(rb["success"] and not ra["success"] for ra, rb in zip(a, b))
    both = np.array([(ra["samples"], rb["samples"]) for ra, rb in zip(a, b) if ra["success"] and rb["success"]],
                    dtype=float).reshape(-1, 2)
    sa, sb = both.T
    diff = sb - sa
    return {
        "episodes": len(a),
        "only_a_solved": only_a,
        "only_b_solved": only_b,
        "success_p": float(stats.binomtest(only_a, only_a + only_b).pvalue) if only_a + only_b else 1.0,
        "both_solved": len(both),
        "mean_samples_a": float(sa.mean()) if len(both) else None,
        "mean_samples_b": float(sb.mean()) if len(both) else None,
        "mean_difference": float(diff.mean()) if len(both) else None,
        "difference_ci95": mean_interval(diff),
        "a_fewer": int((diff > 0).sum()),
        "b_fewer": int((diff < 0).sum()),
    }
