"""When is a learned policy's collision with the leader decided? For each collision in the
validation episodes (``evaluate.py --seed 5``), restore the env snapshot taken k decisions before
the contact (k = 0: the decision of the colliding step), brake there (the grid's BRAKE index),
let the policy act for k + 3 more decisions and report whether the contact was avoided; also
whether the policy itself braked at the last decisions.

    .venv/bin/python docs/results/scripts/brake_timing.py \\
        --model models/LeaderFollow-v0/maskable_ppo_brake_seed0 --episodes 100
"""

from __future__ import annotations

import argparse
from collections import Counter

import gymnasium as gym
import torch as th

import trajext_gym  # noqa: F401
from agents.cli import eval_seed
from agents.learned import load_policy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True)
    parser.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args()
    th.set_num_threads(1)
    env = gym.make("TrajExt/LeaderFollow-v0")
    u = env.unwrapped
    policy = load_policy(args.model, env)
    grid = policy.grid
    if grid is None or grid.brake_index is None:
        raise SystemExit(f"{args.model}: not a grid policy with a BRAKE index")
    rows = []
    for i in range(args.episodes):
        seed = eval_seed(5, i)
        obs, info = env.reset(seed=seed)
        policy.reset(seed=seed)
        states, observations, brakes = [], [], []
        while True:
            states.append(u.get_state())
            observations.append(obs)
            action = policy(obs, env)
            brakes.append(policy.last_brake)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        if not info["collision"]:
            continue
        h = len(states) - 1
        row = {"braked_last": brakes[h], "braked_one_before": h > 0 and brakes[h - 1]}
        for k in range(4):
            if h - k < 0:
                continue
            u.set_state(states[h - k])
            o, avoided = observations[h - k], True
            for t in range(k + 4):
                if t == 0:
                    grid.observe(o)
                    a = grid.action_for(grid.brake_index, grid.masks_for(env))
                else:
                    a = policy(o, env)
                o, _, terminated, truncated, step_info = env.step(a)
                if step_info["collision"]:
                    avoided = False
                    break
                if terminated or truncated:
                    break
            row[f"avoided_braking_{k}_before"] = avoided
        rows.append(row)
    print(f"{len(rows)} collisions in {args.episodes} episodes")
    for key in rows[0] if rows else ():
        print(key, dict(Counter(r.get(key) for r in rows)))


if __name__ == "__main__":
    main()
