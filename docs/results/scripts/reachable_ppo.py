"""The reachable-region experiment of 2026-12-20 (docs/results/README.md): plain PPO whose
action is projected onto pursuit's reachable region before the env sees it.

The agent's action ``a`` designates ``anchor + action_scale · a`` as usual; the wrapper moves
that target into the region measured for the restrictions (``PursuitDesignator.shape_step``:
a disc at rest, a forward wedge while cruising) and executes the result. No pursuit decision is
inside: only the shape of what the limits accept. The PPO settings are ``ppo_plain``'s.

    python docs/results/scripts/reachable_ppo.py train SEED STEPS OUT_DIR [stop]
    python docs/results/scripts/reachable_ppo.py eval SEED EPISODES OUT_DIR [stop]

With ``stop`` the env has ``stop_action=True``: a third action component ``> 0`` is a NONE
(brake at the end of the current segment, no rejection), passed through unprojected.

``eval`` plays the validation episodes (``1,050,000 + i``, as ``evaluate.py --seed 5``) with
the deterministic policy and with pursuit, and prints the paired difference with a bootstrap
CI. A record of an experiment, not a supported entry point.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))

import trajext_gym  # noqa: F401  (registers the ids)
from agents import make_designator

ENV_ID = "TrajExt/LeaderFollow-v0"
VALIDATION_BASE = 1_050_000


class ReachableAction(gym.ActionWrapper):
    """The action's target moved into pursuit's reachable region (``shape_step``)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.pursuit: Any = make_designator("pursuit", env)
        self.scale = env.unwrapped.config.action_scale
        self._obs: Any = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        out = self.env.step(self.action(action))
        self._obs = out[0]
        return out

    def action(self, action: Any) -> Any:
        d = self.pursuit.decode(self._obs)
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        waypoint = self.pursuit.shape_step(d, d["anchor"] + self.scale * a[:2])
        stop = bool(a[2] > 0.0) if a.shape[0] == 3 else None
        return self.pursuit.codec.target_to_action(self._obs, waypoint, stop=stop)


def make_env(train: bool, stop: bool = False) -> gym.Env:
    kwargs: dict[str, Any] = {"reward": {"collision": 30.0, "leader_lost": 30.0}} if train else {}
    if stop:
        kwargs["stop_action"] = True
    return ReachableAction(gym.make(ENV_ID, **kwargs))


def episode_return(env: gym.Env, act: Any, seed: int) -> tuple[float, dict[str, Any]]:
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(act(obs))
        total += float(reward)
        if terminated or truncated:
            return total, info


def main() -> None:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    mode, seed, count, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), Path(sys.argv[4])
    stop = sys.argv[5:] == ["stop"]
    torch.set_num_threads(1)
    if mode == "train":
        venv = make_vec_env(
            lambda: make_env(True, stop), n_envs=8, seed=seed, vec_env_cls=DummyVecEnv
        )
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True)
        policy_kwargs = {
            "net_arch": [128, 128],
            "activation_fn": torch.nn.Tanh,
            "log_std_init": -0.5,
        }
        model = PPO(
            "MlpPolicy", venv, n_steps=256, batch_size=256, n_epochs=10, learning_rate=3e-4,
            gamma=0.99, gae_lambda=0.95, clip_range=0.2, ent_coef=0.0, seed=seed,
            device="cpu", policy_kwargs=policy_kwargs, verbose=0,
        )  # fmt: skip
        start = time.time()
        model.learn(count)
        print(f"trained {count} steps in {time.time() - start:.0f} s")
        out.mkdir(parents=True, exist_ok=True)
        model.save(out / "model.zip")
        venv.save(str(out / "vecnormalize.pkl"))
        return
    model = PPO.load(out / "model.zip", device="cpu")
    stats = VecNormalize.load(
        str(out / "vecnormalize.pkl"), DummyVecEnv([lambda: make_env(False, stop)])
    )
    env = make_env(False, stop)
    plain = gym.make(ENV_ID, stop_action=stop)
    pursuit = make_designator("pursuit", plain)
    ours, theirs, lost, collided = [], [], [], []
    for i in range(count):
        ret, info = episode_return(
            env, lambda o: model.predict(stats.normalize_obs(o), deterministic=True)[0], VALIDATION_BASE + i
        )  # fmt: skip
        ours.append(ret)
        lost.append(info["leader_lost"])
        collided.append(info["collision"])
        theirs.append(episode_return(plain, pursuit, VALIDATION_BASE + i)[0])
    diff = np.array(ours) - np.array(theirs)
    rng = np.random.default_rng(0)
    boot = [rng.choice(diff, diff.size).mean() for _ in range(2000)]
    lo, hi = np.quantile(boot, [0.025, 0.975])
    print(
        f"reachable PPO {np.mean(ours):.1f}  pursuit {np.mean(theirs):.1f}  "
        f"diff {diff.mean():+.1f} [{lo:+.1f}, {hi:+.1f}]  lost {np.mean(lost):.2f}  "
        f"collision {np.mean(collided):.2f}"
    )


if __name__ == "__main__":
    main()
