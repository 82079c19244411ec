"""Micro-benchmarks of trajext_gym.world: microseconds per call, compiled kernels vs pymunk in the
same run.

Usage: python benchmarks/bench_world.py [--repeat 2000] [--seed 0]

Prints, for each difficulty level: lidar (the compiled kernel vs one pymunk segment query per ray),
sweep of one committed segment over one decision step (2 s of a 4-s quintic), the same sweep
through pymunk thick-segment queries, a batched sweep of 16 candidate segments, line of sight
robot -> leader, step_leader(2.0), collides, reset, and the sum of the per-step calls (leader +
sweep + lidar + line of sight). The start position is often in the open, so "lidar rnd" and
"sweep rnd" average the lidar and the 2-s sweep over 50 random free positions (cluttered and
open, sweeps hitting or not). Timings are the best of 5 rounds (the least disturbed by other
load on the shared machine); still, run it more than once. A ``target`` row gives the per-call
budgets of the step's queries (lidar of 32 rays, one sweep, line of sight).

Before/after comparisons: ``PYTHONPATH=<checkout of the old tree> python benchmarks/bench_world.py``
runs this same script against the old code.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

# this checkout's package, not an installed one (so a worktree benchmarks its own code)
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from trajext_gym.core import PolySegment
from trajext_gym.world import World


def _us(fn: Callable[[], object], repeat: int, rounds: int = 5) -> float:
    samples = []
    for _ in range(rounds):
        t = time.perf_counter()
        for _ in range(repeat):
            fn()
        samples.append((time.perf_counter() - t) / repeat * 1e6)
    return min(samples)


def _segments(world: World, rng: np.random.Generator, k: int) -> np.ndarray:
    """k realistic candidates: quintics from the robot, speeds ~0.1-0.4 m/s, to a stop at 4 s."""
    p = world.robot_position
    out = np.zeros((k, 6, 2))
    for i in range(k):
        goal = p + rng.uniform(-0.8, 0.8, 2)
        # minimum-jerk-like rest-to-rest quintic over T = 4 s
        T = 4.0
        d = goal - p
        out[i, 0] = p
        out[i, 3] = 10 * d / T**3
        out[i, 4] = -15 * d / T**4
        out[i, 5] = 6 * d / T**5
    return out


def bench_level(level: int, seed: int, n: int) -> dict[str, float]:
    """Microseconds per call of each query at one level."""
    world = World(level=level)
    world.reset(np.random.default_rng(seed))
    coeffs = _segments(world, np.random.default_rng(seed + 1), 16)
    seg = PolySegment(0.0, 4.0, coeffs[0])
    p = world.robot_position
    lp = world.leader.position
    heading = 0.7
    rng = np.random.default_rng(seed + 2)
    free = []
    while len(free) < 50:
        q = rng.uniform([0.0, 0.0], world.arena)
        if world.clearance(q) > world.robot_radius + 0.05:
            free.append(q)
    rnd_segs = []
    for q in free:
        c = np.zeros((6, 2))
        c[0] = q
        c[1] = rng.uniform(-0.3, 0.3, 2)
        c[2] = rng.uniform(-0.05, 0.05, 2)
        rnd_segs.append(PolySegment(0.0, 4.0, c))
    m = len(free)

    def lidar_rnd() -> None:
        for q in free:
            world.lidar(q, heading)

    def sweep_rnd() -> None:
        for s in rnd_segs:
            world.sweep(s, 0.0, 2.0)

    # alternate two headings / targets (an older version remembered the last query, so that
    # every timed call computes when this script runs against it)
    heads = [heading, heading + 1e-3]
    lps = [lp, lp + 1e-3]
    flip = [0]

    def lidar_np() -> None:
        flip[0] ^= 1
        world.lidar(p, heads[flip[0]])

    def los_np() -> None:
        flip[0] ^= 1
        world.line_of_sight(p, lps[flip[0]])

    out = {
        "obstacles": float(len(world.obstacles)),
        "lidar rnd": _us(lidar_rnd, max(1, n // m)) / m,
        "sweep rnd": _us(sweep_rnd, max(1, n // m)) / m,
        "lidar": _us(lidar_np, n),
        "lidar pm": _us(lambda: world.lidar_pymunk(p, heading), max(1, n // 4)),
        "sweep": _us(lambda: world.sweep(seg, 0.0, 2.0), n),
        "sweep pm": _us(lambda: world.sweep_pymunk(seg, 0.0, 2.0), max(1, n // 4)),
        "batch16": _us(lambda: world.sweep_batch(coeffs, 0.0, 4.0), max(1, n // 4)),
        "los": _us(los_np, n),
        "collide": _us(lambda: world.collides(p), n),
        "leader": _us(lambda: world.step_leader(2.0), n),
        "reset": _us(lambda: world.reset(np.random.default_rng(seed)), max(1, n // 50)),
    }
    out["step sum"] = out["leader"] + out["sweep"] + out["lidar"] + out["los"]
    return out


#: per-call budgets [us] of the queries every env step makes
TARGETS = {"lidar": 5.0, "sweep": 4.0, "los": 2.0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2000, help="calls per timing round")
    ap.add_argument("--seed", type=int, default=0, help="world seed")
    args = ap.parse_args()
    cols = [
        "lidar",
        "lidar pm",
        "sweep",
        "sweep pm",
        "batch16",
        "los",
        "collide",
        "leader",
        "reset",
        "step sum",
        "lidar rnd",
        "sweep rnd",
    ]
    import trajext_gym.world as tw

    print(f"trajext_gym.world from {tw.__file__}")
    print("level obst " + " ".join(f"{c:>9}" for c in cols) + "   [us per call]")
    print("target     " + " ".join(f"{TARGETS[c]:9.1f}" if c in TARGETS else " " * 9 for c in cols))
    for level in (0, 1, 2):
        r = bench_level(level, args.seed, args.repeat)
        print(f"{level:>5} {int(r['obstacles']):>4} " + " ".join(f"{r[c]:9.1f}" for c in cols))


if __name__ == "__main__":
    main()
