"""Plot the paper's Cases 1-4 (Kawabata 2016, Figs. 2-5) replayed by the extension solver.

Usage::

    python examples/paper_cases.py --out DIR [--cases case1 case2 ...] [--objective min-norm]

Writes ``DIR/<case>.png`` per case: the x-y path (resultant trajectory, every computed segment
over its whole span in a light dashed line, designated waypoints as circles, segment junctions as
crosses) and the time development of x, y (solid / dotted, as in the paper) and of vx, vy.
Needs matplotlib (``pip install trajext-gym[render]``); uses the Agg backend (no display).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from trajext_gym.core import CASES, OBJECTIVES, ExtensionSolver, run_case
from trajext_gym.core.cases import CaseResult


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "plotting the paper cases needs matplotlib: pip install trajext-gym[render]"
        ) from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_case(result: CaseResult, path: Path, samples: int = 1201) -> Path:
    """Draw one replayed case into the PNG file ``path`` and return it."""
    plt = _pyplot()
    case = result.case
    traj = result.trajectory
    ts = np.linspace(case.t_span[0], case.t_span[1], samples)
    pos = traj.position(ts)
    vel = traj.velocity(ts)

    fig = plt.figure(figsize=(11, 4.6), constrained_layout=True)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.15, 1.0])
    ax_xy = fig.add_subplot(grid[:, 0])
    ax_p = fig.add_subplot(grid[0, 1])
    ax_v = fig.add_subplot(grid[1, 1], sharex=ax_p)

    for seg in result.segments:
        _, p = seg.sample(80)
        ax_xy.plot(p[:, 0], p[:, 1], "--", color="0.7", lw=0.8)
    ax_xy.plot(pos[:, 0], pos[:, 1], "-", color="C0", lw=2.0, label="resultant trajectory")
    ax_xy.plot(
        result.waypoints[:, 0],
        result.waypoints[:, 1],
        "o",
        mfc="none",
        mec="C3",
        ms=9,
        label="designated waypoints",
    )
    junction_pos = traj.position(result.junctions) if len(result.junctions) else np.empty((0, 2))
    ax_xy.plot(junction_pos[:, 0], junction_pos[:, 1], "x", color="k", ms=6, label="junctions")
    start = traj.position(case.t_span[0])
    ax_xy.plot(*start, "s", color="C2", ms=6, label="start")
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_xlabel("x [m]")
    ax_xy.set_ylabel("y [m]")
    ax_xy.set_title(f"{case.title}, t in [{case.t_span[0]:g}, {case.t_span[1]:g}] s")
    ax_xy.grid(True, alpha=0.3)
    ax_xy.legend(loc="best", fontsize=8)

    ax_p.plot(ts, pos[:, 0], "-", color="k", label="x")
    ax_p.plot(ts, pos[:, 1], ":", color="k", label="y")
    ax_p.set_ylabel("position [m]")
    ax_v.plot(ts, vel[:, 0], "-", color="k", label="vx")
    ax_v.plot(ts, vel[:, 1], ":", color="k", label="vy")
    ax_v.set_ylabel("velocity [m/s]")
    ax_v.set_xlabel("t [s]")
    for ax in (ax_p, ax_v):
        for tj in result.junctions:
            ax.axvline(tj, color="0.8", lw=0.6)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="output directory for the PNGs")
    parser.add_argument(
        "--cases",
        nargs="+",
        default=["case1", "case2", "case3", "case4"],
        choices=sorted(CASES),
        help="which cases to plot (default: the paper's four)",
    )
    parser.add_argument(
        "--objective",
        default="min-norm",
        choices=OBJECTIVES,
        help="solver objective (min-norm = the paper's mode)",
    )
    parser.add_argument("--n", type=int, default=5, help="polynomial degree (paper: 5)")
    args = parser.parse_args(argv)
    solver = ExtensionSolver(n=args.n, m=2, dt=2.0, objective=args.objective)
    for name in args.cases:
        path = plot_case(run_case(name, solver), args.out / f"{name}.png")
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
