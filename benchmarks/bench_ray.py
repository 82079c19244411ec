"""RLlib vs SB3 on one machine, side by side in one process: Ray start-up, sampling and training
throughput of RLlib PPO with 1 and 2 env runners, and SB3 PPO on the same env and wrappers.

    .venv-ray/bin/python benchmarks/bench_ray.py [--steps 4096] [--env TrajExt/LeaderFollow-v0]
                                                 [--num-cpus 2] [--json FILE]

Needs the Ray venv (``make setup-ray``; without Ray it prints "skipped" and exits 0). Every learner uses one torch thread; the policies are
the same size (``agents/hyperparams/rllib/tiny.yml``: 64×64 tanh MLP, residual on pursuit,
batch 256, minibatch 64, 2 epochs; SB3: ``n_steps=256`` on one env, the same batch settings).
Figures (steps/s, median of ``--repeats``):

* ``env_only``: the wrapped env stepped in this process with zero residual actions (the bound);
* ``sb3_train``: ``PPO.learn`` (sampling + updates, one DummyVecEnv env);
* ``rllib_sample_<n>``: ``EnvRunner.sample`` on ``n`` remote env runners at once (sampling only);
* ``rllib_train_<n>``: ``Algorithm.train`` with ``n`` env runners (sampling + updates);
* ``ray_init_s``: a cold ``ray.init`` of a local node; ``build_<n>_s``: building the algorithm
  (starting ``n`` env-runner actors).

Both RLlib algorithms (1 + 2 env runners: 3 logical CPUs) live side by side and the figures are
measured in interleaved rounds, so a change of the machine's load hits them all alike.

The machine may be shared: compare the ratios of one run, not absolute figures across runs.
"""

from __future__ import annotations

import argparse
import functools
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _median(values: list[float]) -> float:
    return float(statistics.median(values))


def env_only(env_config: dict[str, Any], steps: int) -> float:
    from agents.rllib import make_env

    env = make_env(env_config)
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    t = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(zero)
        if term or trunc:
            env.reset()
    rate = steps / (time.perf_counter() - t)
    env.close()
    return rate


def sb3_train(env_config: dict[str, Any], hp: dict[str, Any], steps: int) -> float:
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv
    from torch import nn

    from agents.rllib import make_env

    venv = DummyVecEnv([lambda: make_env(env_config)])
    batch = int(hp["train_batch_size_per_learner"])
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=batch,
        batch_size=int(hp["minibatch_size"]),
        n_epochs=int(hp["num_epochs"]),
        learning_rate=float(hp["lr"]),
        policy_kwargs={"net_arch": list(hp["model"]["fcnet_hiddens"]), "activation_fn": nn.Tanh},
        seed=0,
        device="cpu",
    )
    t = time.perf_counter()
    model.learn(steps)
    rate = steps / (time.perf_counter() - t)
    venv.close()
    return rate


class RLlibBench:
    """An RLlib PPO algorithm with ``runners`` env-runner actors, measured on demand."""

    def __init__(self, env_id: str, hp: dict[str, Any], runners: int) -> None:
        from agents.rllib import build_config

        self.runners = runners
        t = time.perf_counter()
        config = build_config(env_id, hp, seed=0, num_env_runners=runners, envs_per_runner=1)
        config.env_runners(sample_timeout_s=1800)  # a loaded machine must not drop samples
        self.algo = config.build_algo()
        self.build_s = time.perf_counter() - t

    def sample(self, steps: int) -> float:
        """Sampling only: every remote env runner samples ``steps / runners`` steps at once."""
        per_runner = max(steps // self.runners, 1)

        def sample(runner: Any) -> int:
            episodes = runner.sample(num_timesteps=per_runner, random_actions=False)
            # drain the runner's metrics: else the next train() reports these steps as its own
            # (its env_runners/num_env_steps_sampled would count them)
            runner.get_metrics()
            return int(sum(len(e) for e in episodes))

        t = time.perf_counter()
        counts = self.algo.env_runner_group.foreach_env_runner(sample, local_env_runner=False)
        return sum(counts) / (time.perf_counter() - t)

    def train(self, steps: int) -> float:
        """``Algorithm.train`` iterations (sampling + update) until ``steps`` env steps."""
        done, t = 0, time.perf_counter()
        while done < steps:
            sampled = self.algo.train().get("env_runners", {}).get("num_env_steps_sampled")
            done += int(sampled) if sampled == sampled and sampled is not None else 0  # NaN: none
        return done / (time.perf_counter() - t)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="TrajExt/LeaderFollow-v0")
    parser.add_argument("--steps", type=int, default=4096, help="env steps per measurement")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--num-cpus", type=int, default=3, help="logical CPUs of the local Ray (3 env runners)"
    )
    parser.add_argument("--json", default=None, help="also write the figures here")
    args = parser.parse_args(argv)
    if args.steps <= 0 or args.repeats <= 0 or args.num_cpus <= 0:
        parser.error("--steps, --repeats and --num-cpus must be > 0")
    from agents.rllib import env_config, init_ray, preset_path, require_ray, resolve_preset

    try:
        require_ray()
    except ValueError as exc:  # `make bench` runs every script with .venv: skip, don't fail
        print(f"bench_ray: skipped ({exc})")
        return 0
    import torch

    torch.set_num_threads(1)
    hp = resolve_preset(preset_path("tiny"), args.env)
    config = env_config(args.env, hp)
    figures: dict[str, float] = {"ray_init_s": init_ray(None, args.num_cpus)}
    print(f"  ray_init_s {figures['ray_init_s']:.1f}", flush=True)
    import ray

    rounds: dict[str, list[float]] = {}
    try:
        benches = [RLlibBench(args.env, hp, n) for n in (1, 2)]
        for bench in benches:
            figures[f"build_{bench.runners}_s"] = bench.build_s
            bench.sample(args.steps // 4)  # warm-up
            bench.train(1)
        sb3_train(config, hp, 256)  # warm-up (imports, compilation)
        # interleaved rounds, so that a change of the machine's load hits every figure alike
        for _ in range(args.repeats):
            measures = {
                "env_only": lambda: env_only(config, args.steps),
                "sb3_train": lambda: sb3_train(config, hp, args.steps),
            }
            for bench in benches:
                n = bench.runners
                measures[f"rllib_sample_{n}"] = functools.partial(bench.sample, args.steps)
                measures[f"rllib_train_{n}"] = functools.partial(bench.train, args.steps)
            for key, measure in measures.items():
                rounds.setdefault(key, []).append(measure())
                print(f"  round {len(rounds[key])}: {key} {rounds[key][-1]:.1f}", flush=True)
        for bench in benches:
            bench.algo.stop()
    finally:
        ray.shutdown()
    figures.update({key: _median(values) for key, values in rounds.items()})
    print(f"{args.env}, {args.steps} steps per figure, median of {args.repeats}, 1 torch thread")
    for key, value in figures.items():
        unit = "s" if key.endswith("_s") else "steps/s"
        ratio = "" if unit == "s" else f"  ({value / figures['sb3_train']:.2f} x sb3_train)"
        print(f"  {key:16s} {value:10.1f} {unit}{ratio}")
    if args.json:
        Path(args.json).write_text(json.dumps({"args": vars(args), "figures": figures}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
