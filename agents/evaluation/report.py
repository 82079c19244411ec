"""The result table of an evaluation: one rich table per env, printed to stdout."""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["print_table"]

_COLUMNS = (
    "designator",
    "return (95% CI)",
    "success",
    "collision",
    "lost",
    "rejections/ep",
    "brakes/ep",
    "stops/ep",
    "dist. err [m]",
    "ms/decision",
    "Δ return vs baseline (95% CI)",
    "P(better)",
)
_METRIC_CELLS = (
    "success_rate",
    "collision_rate",
    "lost_rate",
    "restriction_failures_per_episode",
    "brakes_per_episode",
    "stops_per_episode",
    "mean_distance_error",
    "mean_decision_ms",
)
"""The metrics shown with two decimals, in column order after the return."""


def print_table(result: dict[str, Any]) -> None:
    """A rich table of one env's metrics (mean ± 95% CI half-width for the return)."""
    from rich.console import Console
    from rich.table import Table

    table = Table(
        title=f"{result['env_id']} — {result['episodes']} episodes, seed {result['seed']} "
        "(learned designators: all training seeds pooled)"
    )
    for col in _COLUMNS:
        table.add_column(col, justify="right" if col != "designator" else "left")
    comparisons = result.get("comparisons", {})
    for name, m in result["designators"].items():
        diff = comparisons.get(name, {}).get("paired_difference")
        delta = (
            f"{diff['mean']:+.1f} [{diff['ci'][0]:+.1f}, {diff['ci'][1]:+.1f}] {diff['verdict']}"
            if diff
            else "baseline"
            if comparisons
            else ""
        )
        poi = comparisons.get(name, {}).get("probability_of_improvement")
        table.add_row(*_cells(name, m), delta, f"{poi['probability']:.2f}" if poi else "")
        for k, seed in enumerate(m.get("seeds", [])):
            table.add_row(*_cells(f"  {name} model {k}", seed), "", "")
    console = Console() if sys.stdout.isatty() else Console(width=200)
    console.print(table)


def _cells(label: str, m: dict[str, Any]) -> list[str]:
    """A table row's label and metric cells (the comparison cells aside)."""
    lo, hi = m["ci95_return"]
    return [
        label,
        f"{m['mean_return']:.1f} [{lo:.1f}, {hi:.1f}]",
        *(f"{m[key]:.2f}" for key in _METRIC_CELLS),
    ]
