"""CPU time of one env step as SB3 PPO's default preset steps it: the native VecEnv with the
preset's wrappers, on actions like those of the initial policy.

    python benchmarks/bench_training_step.py [--env TrajExt/LeaderFollow-v0] [--num-envs 8]
                                             [--steps 2500] [--repeats 3] [--cartpole]

The VecEnv is ``agents.training.make_envs(env_id, N, 0, preset, "native")`` with
``agents/hyperparams/ppo.yml`` resolved for the id (its ``env_kwargs``, the residual on pursuit,
the rejection penalty, VecNormalize). It is stepped with ``--steps`` fixed policy outputs drawn
once from ``N(0, exp(log_std_init))`` (the initial policy's action noise), ``--repeats`` passes
from the same seeded reset; the figure is the best pass in µs of ``time.process_time()`` per
env step (the whole ``VecEnv.step``: the residual's pursuit call, the env cores, the adapter's
Monitor bookkeeping and the normalisation). Env steps dominate the gap between the PPO fps of
this env and CartPole-v1's (``bench_env.py --ppo``); ``--cartpole`` measures CartPole-v1's VecEnv
step as that benchmark trains it (DummyVecEnv, Monitor, the same VecNormalize) in the same run.
Compare figures only within one run or in alternating (or simultaneous) runs, e.g. of two
worktrees.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import trajext_gym
from agents.training import make_envs, preset_path, resolve_hyperparams, vecnormalize_kwargs


def step_cost(env_id: str, n: int, steps: int, repeats: int) -> list[float]:
    """µs of CPU per env step of each pass (see the module docstring)."""
    hp = resolve_hyperparams(preset_path("ppo"), env_id, "ppo")
    return _passes(make_envs(env_id, n, 0, hp, "native"), hp, n, steps, repeats)


def cartpole_step_cost(n: int, steps: int, repeats: int) -> list[float]:
    """The same figure for CartPole-v1 as ``bench_env.py --ppo`` trains it: SB3's
    ``make_vec_env`` with ``DummyVecEnv`` (Monitor) and the preset's VecNormalize."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    hp = resolve_hyperparams(preset_path("ppo"), "TrajExt/LeaderFollow-v0", "ppo")
    venv = make_vec_env("CartPole-v1", n_envs=n, seed=0, vec_env_cls=DummyVecEnv)
    vn = vecnormalize_kwargs(hp)
    return _passes(VecNormalize(venv, **vn) if vn is not None else venv, hp, n, steps, repeats)


def _passes(venv: Any, hp: dict[str, Any], n: int, steps: int, repeats: int) -> list[float]:
    std = math.exp(float(hp.get("policy_kwargs", {}).get("log_std_init", 0.0)))
    rng = np.random.default_rng(0)
    shape = venv.action_space.shape
    if shape:  # a Box: the initial policy's Gaussian outputs
        actions = rng.normal(0.0, std, (steps, n, *shape)).astype(np.float32)
    else:  # a Discrete space (CartPole): uniform actions, as an initial policy's
        actions = rng.integers(0, venv.action_space.n, (steps, n))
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
    parser.add_argument(
        "--cartpole",
        action="store_true",
        help="also CartPole-v1's step as bench_env --ppo trains it",
    )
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
    if args.cartpole:
        cart = cartpole_step_cost(args.num_envs, args.steps, args.repeats)
        print(
            f"CartPole-v1, DummyVecEnv + VecNormalize as bench_env.py --ppo trains it, N = "
            f"{args.num_envs}: {min(cart):.1f} µs of CPU per env step (best of {len(cart)}); "
            f"difference {min(passes) - min(cart):.1f} µs"
        )


if __name__ == "__main__":
    main()
