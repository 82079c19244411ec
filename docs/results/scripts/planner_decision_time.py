"""CPU time of the planner's decisions on one episode (the A/B figure of 2026-12-20, the step's stages compiled).

    python docs/results/scripts/planner_decision_time.py [--decisions 25]

Runs ``planner`` (``agents.make_designator("planner", env)``) on ``TrajExt/LeaderFollow-v0``
reset with seed 3 (designator seed 0), one warm-up decision, then ``--decisions`` decisions,
and prints the mean ``time.process_time()`` per decision. Its rollouts step env snapshots, so
the figure follows the env step's cost; compare it only in alternating runs (e.g. of two
worktrees), the machine's speed drifts.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))

import gymnasium as gym

import trajext_gym  # noqa: F401  (registers the ids)
from agents import make_designator


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--decisions", type=int, default=25, help="timed decisions")
    args = parser.parse_args()
    if args.decisions < 1:
        parser.error("--decisions must be >= 1")
    env = gym.make("TrajExt/LeaderFollow-v0")
    planner = make_designator("planner", env)
    obs, _ = env.reset(seed=3)
    planner.reset(seed=0)
    obs, *_ = env.step(planner.act(obs, env))  # warm-up: numba caches, first snapshots
    t = time.process_time()
    for _ in range(args.decisions):
        obs, _, terminated, truncated, _ = env.step(planner.act(obs, env))
        if terminated or truncated:
            obs, _ = env.reset()
    ms = (time.process_time() - t) / args.decisions * 1e3
    print(f"{ms:.1f} ms of CPU per planner decision ({args.decisions} decisions)")


if __name__ == "__main__":
    main()
