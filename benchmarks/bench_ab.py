"""A/B speed of this working tree against a git revision, in one process: the same VecEnv
stepped by both codes in alternating blocks, so the machine's drift cancels out.

    python benchmarks/bench_ab.py [--base HEAD] [--stack training|vector] [--env ID]
                                  [--num-envs 8] [--rounds 40] [--block 60]
                                  [--allow-different-episodes]

``--base`` (a git revision, by default ``HEAD``: the uncommitted change against the last
commit)'s ``trajext_gym`` and ``agents`` are exported (``git archive``) into
``.cache/bench_ab/<commit>`` (kept: their numba cache compiles once) and imported under other
names (``trajext_gym_base``, ``agents_base``: their imports of each
other renamed), beside this tree's. Both build the same VecEnv:

- ``training`` (default): what SB3 PPO's ``ppo`` preset steps, as ``agents.training.make_envs``
  builds it for the native vector env (``agents/hyperparams/ppo.yml`` of this tree resolved for
  the id: its env kwargs, the residual on pursuit, the rejection penalty, the Monitor
  bookkeeping, VecNormalize), stepped with fixed Gaussian policy outputs of the initial ``log_std``;
- ``vector``: the native vector env alone (``SAME_STEP`` autoreset, the id's time limit), with
  uniform random actions.

After an untimed warm-up (compilation) both are reset with seed 0 and stepped through the same
actions, ``--rounds`` rounds of ``--block`` vector steps, the order of the two codes swapped
every round; each block's ``time.process_time()`` is recorded. The figure is the median of the
per-round ratios new/base with a 95% bootstrap interval (a median: a round the machine
disturbs does not move it), and each side's µs of CPU per env step. Unless ``--allow-different-episodes``, the two must give the same observations (and
rewards) bit for bit after every round (a refactor that should not change episodes is checked
on the way). Separate processes resolve a few percent only over many runs (the machine's speed
drifts by more than that within minutes); this resolves about one percent in a minute.
"""

from __future__ import annotations

import argparse
import importlib
import math
import re
import subprocess
import sys
import tarfile
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

_PACKAGES = ("trajext_gym", "agents")
_SUFFIX = "_base"


def export_revision(sha: str, dest: Path) -> None:
    """Commit ``sha``'s packages into the new folder ``dest`` as ``trajext_gym_base`` and
    ``agents_base``, their imports of each other renamed."""
    names = "|".join(_PACKAGES)
    pattern = re.compile(rf"\b({names})(?=[.\s:,)\]'\"]|$)", re.MULTILINE)
    with tempfile.TemporaryDirectory(dir=dest.parent) as tmp:
        blob = subprocess.run(
            ["git", "-C", str(ROOT), "archive", "--format=tar", sha, *_PACKAGES],
            check=True,
            capture_output=True,
        ).stdout
        (Path(tmp) / "rev.tar").write_bytes(blob)
        with tarfile.open(Path(tmp) / "rev.tar") as tar:
            tar.extractall(Path(tmp) / "src", filter="data")
        out = Path(tmp) / "out"
        for pkg in _PACKAGES:
            for path in sorted((Path(tmp) / "src" / pkg).rglob("*")):
                target = out / (pkg + _SUFFIX) / path.relative_to(Path(tmp) / "src" / pkg)
                if path.is_dir():
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                if path.suffix == ".py":
                    text = pattern.sub(lambda m: m.group(1) + _SUFFIX, path.read_text())
                    target.write_text(text)
                else:
                    target.write_bytes(path.read_bytes())
        try:
            out.rename(dest)  # (complete or absent)
        except OSError:
            if not dest.is_dir():  # (else another process exported it meanwhile)
                raise


def build(stack: str, env_id: str, n: int, suffix: str) -> tuple[Any, Any]:
    """``(venv, step)`` of the chosen stack built from the packages ``trajext_gym{suffix}`` and
    ``agents{suffix}``; ``step(actions)`` returns ``(obs, rewards)``."""
    import gymnasium as gym
    from gymnasium.vector import AutoresetMode

    vector = importlib.import_module(f"trajext_gym{suffix}.envs.vector")
    spec = gym.spec(env_id)
    kwargs = dict(spec.kwargs)
    if stack == "vector":
        venv = vector.LeaderFollowVectorEnv(
            n,
            max_episode_steps=spec.max_episode_steps,
            autoreset_mode=AutoresetMode.SAME_STEP,
            **kwargs,
        )
        venv.reset(seed=0)

        def step_vector(actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            obs, rewards, *_ = venv.step(actions)
            return obs, rewards

        return venv, step_vector
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.training import preset_path, resolve_hyperparams, vecnormalize_kwargs

    vec_env = importlib.import_module(f"agents{suffix}.vec_env")
    hp = resolve_hyperparams(preset_path("ppo"), env_id, "ppo")
    kwargs.update(hp["env_kwargs"])
    native = vector.LeaderFollowVectorEnv(
        n,
        max_episode_steps=spec.max_episode_steps,
        autoreset_mode=AutoresetMode.SAME_STEP,
        **kwargs,
    )
    out = vec_env.NativeVecEnv(native, ("is_success",), float(hp.get("rejection_penalty") or 0.0))
    if hp.get("residual"):
        out = vec_env.ResidualVecWrapper(out, native.envs[0], **dict(hp["residual"]))
    out.seed(0)
    vn = vecnormalize_kwargs(hp)
    venv = VecNormalize(out, **vn) if vn is not None else out
    venv.reset()

    def step_training(actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        obs, rewards, _, _ = venv.step(actions)
        return obs, rewards

    return venv, step_training


def actions_for(stack: str, env_id: str, n: int, count: int) -> np.ndarray:
    """``count`` vector actions ``(count, n, action_dim)`` (float32), seeded."""
    import gymnasium as gym

    rng = np.random.default_rng(0)
    dim = gym.make(env_id).action_space.shape[0]
    if stack == "vector":
        return rng.uniform(-1.0, 1.0, (count, n, dim)).astype(np.float32)
    from agents.training import preset_path, resolve_hyperparams

    hp = resolve_hyperparams(preset_path("ppo"), env_id, "ppo")
    std = math.exp(float(hp.get("policy_kwargs", {}).get("log_std_init", 0.0)))
    return rng.normal(0.0, std, (count, n, dim)).astype(np.float32)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--base", default="HEAD", help="git revision to compare against (HEAD)")
    p.add_argument("--stack", choices=("training", "vector"), default="training")
    p.add_argument("--env", default="TrajExt/LeaderFollow-v0")
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--rounds", type=int, default=40)
    p.add_argument("--block", type=int, default=60, help="vector steps per block")
    p.add_argument("--allow-different-episodes", action="store_true")
    args = p.parse_args(argv)
    import trajext_gym

    if args.env not in trajext_gym.ENV_IDS:
        p.error(f"--env must be one of {sorted(trajext_gym.ENV_IDS)}, got {args.env!r}")
    for name in ("num_envs", "rounds", "block"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.rounds < 4:
        p.error(f"--rounds must be >= 4 for an interval, got {args.rounds}")
    try:
        sha = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--verify", f"{args.base}^{{commit}}"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    except subprocess.CalledProcessError:
        p.error(f"--base {args.base!r} is not a commit of this repository")
    dest = ROOT / ".cache" / "bench_ab" / sha  # kept: its numba cache is compiled once
    if not dest.is_dir():
        dest.parent.mkdir(parents=True, exist_ok=True)
        export_revision(sha, dest)
    sys.path.insert(0, str(dest))
    with warnings.catch_warnings():  # (the base package registers the same ids again)
        warnings.simplefilter("ignore")
        importlib.import_module("trajext_gym" + _SUFFIX)
    trajext_gym.register_envs()  # (this tree's entry points back in the registry)
    run(args)


def run(args: argparse.Namespace) -> None:
    import torch

    torch.set_num_threads(1)
    warm = 50
    acts = actions_for(args.stack, args.env, args.num_envs, warm + args.rounds * args.block)
    sides = {"base": _SUFFIX, "new": ""}
    steps = {}
    for side, suffix in sides.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _, step = build(args.stack, args.env, args.num_envs, suffix)  # warm-up: compiles
            for a in acts[:warm]:
                step(a)
            steps[side] = build(args.stack, args.env, args.num_envs, suffix)[1]
    total = dict.fromkeys(sides, 0.0)
    ratios = []
    last: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for r in range(args.rounds):
        block = acts[warm + r * args.block : warm + (r + 1) * args.block]
        took = {}
        for side in ("base", "new") if r % 2 == 0 else ("new", "base"):
            step = steps[side]
            t = time.process_time()
            for a in block:
                out = step(a)
            took[side] = time.process_time() - t
            total[side] += took[side]
            last[side] = out
        if not args.allow_different_episodes:
            (ob, rb), (on, rn) = last["base"], last["new"]
            if not (np.array_equal(ob, on) and np.array_equal(rb, rn)):
                sys.exit(
                    f"round {r}: the two codes' observations or rewards differ (episodes changed); "
                    "pass --allow-different-episodes to time them anyway"
                )
        ratios.append(took["new"] / took["base"])
    x = np.array(ratios)
    boot = np.median(np.random.default_rng(1).choice(x, (10_000, x.size)), axis=1)
    lo, hi = np.quantile(boot, [0.025, 0.975])
    per = args.rounds * args.block * args.num_envs
    us = {side: 1e6 * total[side] / per for side in sides}
    same = "different episodes allowed" if args.allow_different_episodes else "the same episodes"
    print(
        f"{args.env}, {args.stack} stack, N = {args.num_envs}, {args.rounds} rounds x "
        f"{args.block} vector steps ({same}): base {args.base} {us['base']:.1f} µs, this tree "
        f"{us['new']:.1f} µs of CPU per env step; this tree / base {np.median(x):.3f} "
        f"[{lo:.3f}, {hi:.3f}] (median of the per-round ratios, 95% bootstrap interval)"
    )


if __name__ == "__main__":
    main()
