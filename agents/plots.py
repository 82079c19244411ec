"""Episode traces and the figures of ``evaluate.py --plots``.

Recording reads ``env.unwrapped`` (world, trajectory) *for plotting only*: the designators never
see it. matplotlib is imported inside the drawing functions (``pip install trajext-gym[render]``).

Figures (PNG, 70-75 dpi):

* ``<slug>_metrics.png`` — one panel per metric, a bar per designator with its 95% CI;
* ``<slug>_episodes.png`` — episode 0 of each designator over the map: obstacles, the leader's
  path, the robot's driven trajectory, accepted and rejected designated waypoints;
* ``<slug>_profiles.png`` — speed and curvature along each designator's episode 0 against
  ``v_max`` and ``c_max`` (curvature drawn only where the speed exceeds ``v_curv``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "EpisodeTrace",
    "finish_trace",
    "plot_episodes",
    "plot_metrics",
    "plot_profiles",
    "record_step",
    "start_trace",
    "write_all",
]


@dataclass
class EpisodeTrace:
    """What the plots need of one episode (world frame [m], times [s])."""

    robot: list[list[float]] = field(default_factory=list)
    leader: list[list[float]] = field(default_factory=list)
    rejected: list[list[float]] = field(default_factory=list)
    accepted: list[list[float]] = field(default_factory=list)
    obstacles: list[Any] = field(default_factory=list)
    arena: tuple[float, float] = (0.0, 0.0)
    times: list[float] = field(default_factory=list)
    speed: list[float] = field(default_factory=list)
    curvature: list[float] = field(default_factory=list)
    end_reason: str = ""


def _world(env: Any) -> Any:
    world = getattr(env.unwrapped, "world", None)
    if world is None:
        raise ValueError("plots need env.unwrapped.world (a TrajExt environment)")
    return world


def start_trace(env: Any, trace: EpisodeTrace) -> None:
    """Record the scene right after ``reset``."""
    world = _world(env)
    trace.obstacles = list(world.obstacles)
    trace.arena = tuple(float(v) for v in world.arena)  # type: ignore[assignment]
    trace.leader.append([float(v) for v in world.leader.position])
    trace.robot.append([float(v) for v in world.robot_position])


def record_step(env: Any, trace: EpisodeTrace, info: dict[str, Any]) -> None:
    """Record the leader's and the robot's positions after a step."""
    world = _world(env)
    trace.leader.append([float(v) for v in world.leader.position])
    trace.robot.append([float(v) for v in world.robot_position])
    if info["collision"]:
        trace.end_reason = f"collision ({info['collision_with']})"
    elif info["leader_lost"]:
        trace.end_reason = "leader lost"


def finish_trace(env: Any, trace: EpisodeTrace) -> None:
    """Sample the driven trajectory every 0.1 s for the map and the profiles."""
    base = env.unwrapped
    ext = base.extender
    traj = ext.trajectory
    t_end = float(ext.t)
    t = np.arange(0.0, t_end + 1e-9, 0.1)
    pos = np.asarray(traj.position(t))
    vel = np.asarray(traj.velocity(t))
    acc = np.asarray(traj.acceleration(t))
    speed = np.linalg.norm(vel, axis=1)
    cross = np.abs(vel[:, 0] * acc[:, 1] - vel[:, 1] * acc[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        curv = np.where(speed > base.config.v_curv, cross / np.maximum(speed, 1e-12) ** 3, np.nan)
    trace.robot = pos.tolist()
    trace.times = t.tolist()
    trace.speed = speed.tolist()
    trace.curvature = curv.tolist()


# -- drawing --------------------------------------------------------------------------------------


def _plt() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError("plots need matplotlib: pip install trajext-gym[render]") from exc
    return plt


_COLORS = {
    "random": "#9e9e9e",
    "pursuit": "#1f77b4",
    "feasible_search": "#2ca02c",
    "ppo": "#7b1fa2",
}


def _color(name: str, i: int) -> str:
    return _COLORS.get(name, f"C{i + 4}")


PANELS = (
    ("mean_return", "return per episode", "higher is better"),
    ("success_rate", "success rate", "higher is better"),
    ("restriction_failures_per_episode", "rejected waypoints / episode", "lower is better"),
    ("stops_per_episode", "stops / episode", "lower is better"),
    ("collision_rate", "collision rate", "lower is better"),
    ("lost_rate", "leader-lost rate", "lower is better"),
    ("mean_distance_error", "|distance - follow distance| [m]", "lower is better"),
    ("mean_decision_ms", "decision time [ms]", "lower is better"),
)


def plot_metrics(result: dict[str, Any], path: Path) -> None:
    """Bar chart, one panel per metric, bars per designator with 95% CI whiskers."""
    plt = _plt()
    names = list(result["designators"])
    fig, axes = plt.subplots(2, 4, figsize=(13, 5.6))
    for ax, (key, title, hint) in zip(axes.ravel(), PANELS, strict=True):
        means = [result["designators"][n][key] for n in names]
        cis = [result["designators"][n]["ci95"][key] for n in names]
        lo = [max(m - c[0], 0.0) for m, c in zip(means, cis, strict=True)]
        hi = [max(c[1] - m, 0.0) for m, c in zip(means, cis, strict=True)]
        x = np.arange(len(names))
        ax.bar(
            x, means, color=[_color(n, i) for i, n in enumerate(names)], yerr=[lo, hi], capsize=4
        )
        ax.set_xticks(x, [n.replace("_", "\n") for n in names], fontsize=8)
        ax.set_title(f"{title}\n({hint})", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
        for xi, m in zip(x, means, strict=True):
            ax.annotate(
                f"{m:.2f}",
                (xi, m),
                ha="center",
                va="bottom",
                fontsize=7,
                xytext=(0, 2),
                textcoords="offset points",
            )
    fig.suptitle(
        f"{result['env_id']}: {result['episodes']} episodes per designator (seed {result['seed']}); "
        "whiskers = 95% CI of the mean",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=75)
    plt.close(fig)


def _draw_obstacle(ax: Any, ob: Any) -> None:
    from matplotlib import patches

    cx, cy = ob.center
    style: dict[str, Any] = {
        "facecolor": "#8d6e63",
        "edgecolor": "#4e342e",
        "lw": 0.6,
        "alpha": 0.85,
    }
    if ob.kind == "circle":
        ax.add_patch(patches.Circle((cx, cy), 0.5 * ob.size[0], **style))
    elif ob.kind == "box":
        w, h = ob.size
        c, s = np.cos(ob.angle), np.sin(ob.angle)
        corner = np.array((cx, cy)) - 0.5 * (w * np.array((c, s)) + h * np.array((-s, c)))
        ax.add_patch(patches.Rectangle(tuple(corner), w, h, angle=np.degrees(ob.angle), **style))
    elif ob.kind == "wall":
        length, width = ob.size
        d = 0.5 * length * np.array((np.cos(ob.angle), np.sin(ob.angle)))
        a, b = np.array((cx, cy)) - d, np.array((cx, cy)) + d
        ax.plot(
            [a[0], b[0]], [a[1], b[1]], color="#4e342e", lw=1.0, solid_capstyle="round", zorder=1
        )
        ax.add_patch(
            patches.FancyBboxPatch(
                (cx - 0.5 * length, cy - 0.5 * width),
                length,
                width,
                boxstyle=f"round,pad=0,rounding_size={0.5 * width}",
                **style,
                transform=_rotation(ax, cx, cy, ob.angle),
            )
        )


def _rotation(ax: Any, cx: float, cy: float, angle: float) -> Any:
    from matplotlib import transforms

    return transforms.Affine2D().rotate_around(cx, cy, angle) + ax.transData


def plot_episodes(result: dict[str, Any], traces: dict[str, EpisodeTrace], path: Path) -> None:
    """Episode 0 of every designator over the map, one panel each, zoomed on the action."""
    plt = _plt()
    from matplotlib.lines import Line2D

    names = [n for n in result["designators"] if n in traces]
    fig, axes = plt.subplots(1, len(names), figsize=(4.0 * len(names), 4.6), squeeze=False)
    for i, (ax, name) in enumerate(zip(axes[0], names, strict=True)):
        tr = traces[name]
        col = _color(name, i)
        w, h = tr.arena
        ax.add_patch(plt.Rectangle((0, 0), w, h, fill=False, lw=2.0, edgecolor="black"))
        for ob in tr.obstacles:
            _draw_obstacle(ax, ob)
        leader = np.asarray(tr.leader)
        robot = np.asarray(tr.robot)
        ax.plot(leader[:, 0], leader[:, 1], color="#ff9800", lw=1.2)
        ax.plot(robot[:, 0], robot[:, 1], color=col, lw=1.6)
        ax.plot(*leader[0], "o", color="#ff9800", ms=6, mec="black")
        ax.plot(*leader[-1], "X", color="#ff9800", ms=8, mec="black")
        ax.plot(*robot[0], "o", color=col, ms=6, mec="black")
        ax.plot(*robot[-1], "X", color=col, ms=8, mec="black")
        if tr.rejected:
            rej = np.asarray(tr.rejected)
            ax.plot(rej[:, 0], rej[:, 1], "x", color="black", ms=4, mew=1.0)
        # zoom on what happened (paths + 1 m), square, inside the arena
        pts = np.concatenate((leader, robot), axis=0)
        lo, hi = pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0
        half = max(float(np.max(hi - lo)) / 2, 2.0)
        mid = (lo + hi) / 2
        ax.set_xlim(max(mid[0] - half, -0.3), min(mid[0] + half, w + 0.3))
        ax.set_ylim(max(mid[1] - half, -0.3), min(mid[1] + half, h + 0.3))
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        m = result["designators"][name]
        end = tr.end_reason or "time limit"
        ax.set_title(
            f"{name}\nreturn {m['returns'][0]:.1f}, {len(tr.accepted) + len(tr.rejected)} steps, "
            f"{len(tr.rejected)} rejected, end: {end}",
            fontsize=8,
        )
    handles = [
        Line2D([], [], color="#ff9800", lw=1.2, label="leader path"),
        Line2D([], [], color="gray", lw=1.6, label="robot trajectory (designator colour)"),
        Line2D([], [], marker="o", ls="", color="gray", mec="black", label="start"),
        Line2D([], [], marker="X", ls="", color="gray", mec="black", ms=8, label="end"),
        Line2D([], [], marker="x", ls="", color="black", label="rejected waypoint"),
        Line2D([], [], marker="s", ls="", color="#8d6e63", ms=8, label="obstacle"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=6, fontsize=8, frameon=False)
    fig.suptitle(
        f"{result['env_id']}: episode 0 (seed {result['seed']}) of each designator, same scene [m]",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.06, 1, 0.93))
    fig.savefig(path, dpi=70)
    plt.close(fig)


def plot_profiles(
    result: dict[str, Any], traces: dict[str, EpisodeTrace], path: Path, limits: dict[str, float]
) -> None:
    """Speed and curvature along every designator's episode 0 against the limits (one row each)."""
    plt = _plt()
    names = [n for n in result["designators"] if n in traces]
    fig, axes = plt.subplots(
        len(names), 2, figsize=(12, 1.7 * len(names) + 0.8), sharex=True, squeeze=False
    )
    for i, name in enumerate(names):
        tr = traces[name]
        col = _color(name, i)
        t = np.asarray(tr.times)
        ax_v, ax_c = axes[i]
        ax_v.plot(t, tr.speed, color=col, lw=0.9)
        ax_v.axhline(limits["v_max"], color="black", ls="--", lw=1)
        ax_v.set_ylim(0, 1.15 * limits["v_max"])
        ax_v.set_ylabel(f"{name}\nspeed [m/s]", fontsize=8)
        ax_c.plot(t, tr.curvature, color=col, lw=0.9)
        ax_c.axhline(limits["c_max"], color="black", ls="--", lw=1)
        ax_c.set_yscale("log")
        ax_c.set_ylim(1e-2, 3 * limits["c_max"])
        ax_c.set_ylabel("curvature [1/m]", fontsize=8)
        for ax in (ax_v, ax_c):
            ax.grid(alpha=0.3)
            ax.tick_params(labelsize=7)
    axes[0, 0].set_title(f"speed; dashed: v_max = {limits['v_max']} m/s", fontsize=9)
    axes[0, 1].set_title(
        f"curvature where speed > {limits['v_curv']} m/s; dashed: c_max = {limits['c_max']} 1/m",
        fontsize=9,
    )
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("time [s]")
    fig.suptitle(f"{result['env_id']}: driven trajectory of episode 0", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=70)
    plt.close(fig)


def slug(env_id: str) -> str:
    """``TrajExt/LeaderFollow-v0`` → ``LeaderFollow``."""
    name = env_id.split("/")[-1]
    return name.rsplit("-v", 1)[0]


def write_all(
    out_dir: Path, result: dict[str, Any], traces: dict[str, EpisodeTrace], env: Any
) -> list[Path]:
    """Write the three figures of one env into ``out_dir``; returns their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    s = slug(result["env_id"])
    cfg = env.unwrapped.config
    paths = [
        out_dir / f"{s}_metrics.png",
        out_dir / f"{s}_episodes.png",
        out_dir / f"{s}_profiles.png",
    ]
    plot_metrics(result, paths[0])
    plot_episodes(result, traces, paths[1])
    plot_profiles(
        result, traces, paths[2], {"v_max": cfg.v_max, "c_max": cfg.c_max, "v_curv": cfg.v_curv}
    )
    return paths
