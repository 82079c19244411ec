"""Decision time of the observation-only designators, one observation at a time and batched.

    python benchmarks/bench_designators.py [--env TrajExt/LeaderFollow-v0] [--decisions 2000]
                                           [--repeats 3]

The observations are recorded from one pursuit rollout (with 30% random actions, so that
rests, turns, reversals and obstacle avoidance all occur), then every figure times the same
observations: ``pursuit(obs)`` one by one (what ``evaluate.py`` and the planner's rollouts call),
``pursuit.act_batch`` on blocks of N = 8 and 64 (what the residual's vector wrapper calls for N
envs), and ``random`` one by one as the floor of a designator call. Figures are µs per decision,
median [min, max] of ``--repeats`` interleaved rounds, with the ratio to pursuit's single call
measured in the same round.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import trajext_gym
from agents import make_designator


def record(env_id: str, n: int, seed: int = 0) -> np.ndarray:
    """``n`` observations of a pursuit rollout with 30% random actions."""
    env = gym.make(env_id)
    pursuit = make_designator("pursuit", env)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    rows = []
    while len(rows) < n:
        rows.append(obs)
        a = pursuit(obs) if rng.random() < 0.7 else env.action_space.sample()
        obs, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            obs, _ = env.reset()
    env.close()
    return np.stack(rows)


def per_decision_us(fn: Callable[[], object], decisions: int) -> float:
    t = time.perf_counter()
    fn()
    return 1e6 * (time.perf_counter() - t) / decisions


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="TrajExt/LeaderFollow-v0")
    parser.add_argument("--decisions", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    if args.decisions < 64 or args.repeats < 1:
        parser.error("--decisions must be >= 64 and --repeats >= 1")
    if args.env not in trajext_gym.ENV_IDS:
        parser.error(f"--env must be one of {sorted(trajext_gym.ENV_IDS)}, got {args.env!r}")
    obs = record(args.env, args.decisions)
    env = gym.make(args.env)
    pursuit = make_designator("pursuit", env)
    random = make_designator("random", env, seed=0)
    n = len(obs)

    def blocks(size: int) -> Callable[[], object]:
        return lambda: [pursuit.act_batch(obs[i : i + size]) for i in range(0, n, size)]

    measures: dict[str, Callable[[], object]] = {
        "pursuit, one observation per call": lambda: [pursuit(o) for o in obs],
        "pursuit.act_batch, N = 8": blocks(8),
        "pursuit.act_batch, N = 64": blocks(64),
        "random, one observation per call": lambda: [random(o) for o in obs],
    }
    for fn in measures.values():  # warm-up: compilation, caches
        fn()
    rounds: dict[str, list[float]] = {name: [] for name in measures}
    ratios: dict[str, list[float]] = {name: [] for name in measures}
    for _ in range(args.repeats):
        base = None
        for name, fn in measures.items():
            us = per_decision_us(fn, n)
            base = us if base is None else base
            rounds[name].append(us)
            ratios[name].append(base / us)
    print(
        f"{args.env}: µs per decision over {n} recorded observations, median [min, max] of "
        f"{args.repeats} rounds; speed-up = pursuit's single call / this (same round)"
    )
    for name, values in rounds.items():
        print(
            f"  {name:36s} {statistics.median(values):8.1f} µs [{min(values):.1f}, "
            f"{max(values):.1f}]  speed-up {statistics.median(ratios[name]):5.2f}x"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
