"""CPU time of one env step as SB3 PPO's default preset steps it: the native VecEnv with the
preset's wrappers, on actions like those of the initial policy.

    python benchmarks/bench_training_step.py [--env TrajExt/LeaderFollow-v0] [--num-envs 8]
                                             [--steps 2500] [--repeats 3]

The VecEnv is ``train.make_envs(env_id, N, 0, preset, "native")`` with ``agents/hyperparams/
ppo.yml`` resolved for the id (its ``env_kwargs``, the residual on pursuit, the rejection
penalty, VecNormalize). It is stepped with ``--steps`` fixed policy outputs drawn once from
``N(0, exp(log_std_init))`` (the initial policy's action noise), ``--repeats`` passes from the
same seeded reset; the figure is the best pass in µs of ``time.process_time()`` per env step
(the whole ``VecEnv.step``: the residual's pursuit call, the env cores, the adapter's Monitor
bookkeeping and the normalisation). Env steps dominate the gap between the PPO fps of this env
and CartPole-v1's (``bench_env.py --ppo``); compare figures only within one run or in
alternating runs, e.g. of two worktrees.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import trajext_gym
from train import make_envs, preset_path, resolve_hyperparams


def step_cost(env_id: str, n: int, steps: int, repeats: int) -> list[float]:
    """µs of CPU per env step of each pass (see the module docstring)."""
    hp = resolve_hyperparams(preset_path("ppo"), env_id, "ppo")
    venv = make_envs(env_id, n, 0, hp, "native")
    std = math.exp(float(hp.get("policy_kwargs", {}).get("log_std_init", 0.0)))
    rng = np.random.default_rng(0)
    actions = rng.normal(0.0, std, (steps, n, *venv.action_space.shape)).astype(np.float32)
    venv.reset()
    for a in actions[:50]:  # warm-up: numba caches loaded, first episodes under way
        venv.step(a)
    passes = []
    for _ in range(repeats):
        venv.seed(0)
        venv.reset()
        t = time.process_time()
        for a in actions:
            venv.step(a)
        passes.append((time.process_time() - t) / (steps * n) * 1e6)
    venv.close()
    return passes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="TrajExt/LeaderFollow-v0", help="env id")
    parser.add_argument("--num-envs", type=int, default=8, help="envs of the VecEnv")
    parser.add_argument("--steps", type=int, default=2500, help="vector steps per pass")
    parser.add_argument("--repeats", type=int, default=3, help="passes (the best is reported)")
    args = parser.parse_args()
    for name in ("num_envs", "steps", "repeats"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1")
    if args.env not in trajext_gym.ENV_IDS:
        parser.error(f"--env must be one of {sorted(trajext_gym.ENV_IDS)}, got {args.env!r}")
    passes = step_cost(args.env, args.num_envs, args.steps, args.repeats)
    print(
        f"{args.env}, native VecEnv of the ppo.yml preset, N = {args.num_envs}: "
        f"{min(passes):.1f} µs of CPU per env step (best of {len(passes)} passes of "
        f"{args.steps} vector steps; all: {', '.join(f'{p:.1f}' for p in passes)})"
    )


if __name__ == "__main__":
    main()
