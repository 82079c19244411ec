"""The metrics of an evaluation: per-episode quantities aggregated with 95% intervals, and the
paired comparisons with the baseline.

* :data:`PER_EPISODE` — what :func:`agents.evaluation.run_episode` measures per episode;
  :data:`METRIC_OF` names each one's mean in the result.
* :func:`aggregate` — one designator's metrics: the means, a ``ci95`` per metric (Student-t,
  :func:`mean_ci95`, clipped at 0 for the non-negative counts; Wilson, :func:`wilson_ci95`, for
  the rates) and its per-episode returns.
* :func:`compare` — every designator against the baseline on the same episodes
  (``agents.stats``: paired difference, probability of improvement and, across training seeds,
  the seed aggregates).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "METRIC_OF",
    "NON_NEGATIVE",
    "PER_EPISODE",
    "RATES",
    "aggregate",
    "compare",
    "mean_ci95",
    "wilson_ci95",
]

PER_EPISODE = (
    "return",
    "length",
    "success",
    "collision",
    "lost",
    "restriction_failures",
    "brakes",
    "stops",
    "distance_error",
    "decision_ms",
)
"""Per-episode quantities; aggregated as below."""
METRIC_OF = {
    "return": "mean_return",
    "length": "mean_length",
    "success": "success_rate",
    "collision": "collision_rate",
    "lost": "lost_rate",
    "restriction_failures": "restriction_failures_per_episode",
    "brakes": "brakes_per_episode",
    "stops": "stops_per_episode",
    "distance_error": "mean_distance_error",
    "decision_ms": "mean_decision_ms",
}
"""The result key of each per-episode quantity's mean."""
RATES = frozenset({"success", "collision", "lost"})
"""Per-episode indicators: their CI is Wilson's; other non-negative counts clip the CI at 0."""
NON_NEGATIVE = frozenset(
    {"length", "restriction_failures", "brakes", "stops", "distance_error", "decision_ms"}
)

_Z975 = 1.959963984540054
"""0.975 quantile of the standard normal."""


def mean_ci95(values: Sequence[float]) -> tuple[float, float, float, float]:
    """``(mean, std, ci_low, ci_high)``: sample std (ddof=1) and the t-interval of the mean
    (``agents.stats.t_quantile``).

    With one value the interval degenerates to the value itself.
    """
    from agents.stats import t_quantile

    x = np.asarray(values, dtype=np.float64)
    mean = float(np.mean(x))
    if x.size < 2:
        return mean, 0.0, mean, mean
    std = float(np.std(x, ddof=1))
    half = t_quantile(x.size - 1) * std / math.sqrt(x.size)
    return mean, std, mean - half, mean + half


def wilson_ci95(successes: float, n: int) -> tuple[float, float]:
    """Wilson score 95% interval of a binomial proportion (stays inside [0, 1])."""
    if n <= 0:
        raise ValueError(f"n must be > 0, got {n}")
    z = _Z975
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def aggregate(per_episode: dict[str, list[float]]) -> dict[str, Any]:
    """Metrics of one designator from its per-episode quantities (keys :data:`PER_EPISODE`).

    ``ci95`` holds a 95% interval per metric: Student-t for means (clipped at 0 for
    non-negative quantities), Wilson for the rates.
    """
    metrics: dict[str, Any] = {}
    ci: dict[str, list[float]] = {}
    for key in PER_EPISODE:
        mean, std, lo, hi = mean_ci95(per_episode[key])
        if key in RATES:
            lo, hi = wilson_ci95(sum(per_episode[key]), len(per_episode[key]))
        elif key in NON_NEGATIVE:
            lo = max(lo, 0.0)
        lo, hi = min(lo, mean), max(hi, mean)  # guard against rounding at p = 0 or 1
        metrics[METRIC_OF[key]] = mean
        ci[METRIC_OF[key]] = [lo, hi]
        if key == "return":
            metrics["std_return"] = std
            metrics["ci95_return"] = [lo, hi]
    metrics["ci95"] = ci
    metrics["returns"] = [float(v) for v in per_episode["return"]]
    return metrics


def _returns_matrix(metrics: dict[str, Any]) -> np.ndarray:
    """A designator's returns as (seeds, episodes): one row for a single run."""
    rows = [s["returns"] for s in metrics["seeds"]] if "seeds" in metrics else [metrics["returns"]]
    return np.asarray(rows, dtype=np.float64)


def compare(designators: dict[str, Any], baseline: str | None) -> dict[str, Any]:
    """Each designator against ``baseline`` on the same episodes (``agents.stats``); ``{}``
    without a baseline."""
    from agents import stats

    if baseline is None:
        return {}
    base = _returns_matrix(designators[baseline])[0]
    out: dict[str, Any] = {}
    for name, metrics in designators.items():
        if name == baseline:
            continue
        x = _returns_matrix(metrics)
        entry = {
            "baseline": baseline,
            "paired_difference": stats.paired_difference(x, base).to_dict(),
            "probability_of_improvement": stats.probability_of_improvement(
                x, base[None, :]
            ).to_dict(),
        }
        if x.shape[0] > 1:
            entry["over_seeds"] = stats.aggregate_over_seeds(x)
        out[name] = entry
    return out
