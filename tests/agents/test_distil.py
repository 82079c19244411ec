"""Distilling the planner into a masked discrete policy: train.py's imitation-only presets."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import trajext_gym  # noqa: F401  (registers the ids)

ENV_ID = "TrajExt/LeaderFollow-v0"
PRESET = """
default:
  policy: MlpPolicy
  n_timesteps: 0
  n_envs: 1
  n_steps: 64
  batch_size: 64
  normalize: {norm_obs: true, norm_reward: false}
  policy_kwargs: {net_arch: [32], activation_fn: tanh}
  discrete: {n_directions: 8, radii: [0.5, 1.0], include_none: true, brake: true}
  pretrain:
    method: dagger
    demonstrator: planner
    demonstrator_kwargs:
      params: {n_angles: 4, radii: [1.0], horizon: 1, samples: 1, snap: [8, [0.5, 1.0]]}
    episodes: 1
    iterations: 2
    beta_decay: 0.5
    epochs: 3
    batch_size: 64
    learning_rate: 1.0e-3
"""


def test_imitation_only_preset_writes_a_bundle_of_the_distilled_policy(tmp_path: Path) -> None:
    from agents import load_policy
    from agents.evaluation import run_episode
    from agents.training import TrainArgs, train

    preset = tmp_path / "maskable_ppo_distil.yml"
    preset.write_text(PRESET)
    out = tmp_path / "run"
    summary = train(
        TrainArgs(env=ENV_ID, hyperparams=str(preset), out=str(out), progress_bar=False)
    )
    assert summary["algo"] == "maskable_ppo" and summary["num_timesteps"] == 0
    assert summary["pretrain_wall_time_s"] > 0
    record = json.loads((out / "pretrain.json").read_text())
    assert record["demonstrator"] == "planner"
    assert [it["beta"] for it in record["iterations"]] == [1.0, 0.5]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["designator"] == "maskable_ppo_distil"
    env = gym.make(ENV_ID, max_episode_steps=40)
    policy = load_policy(out, env)
    grid = policy.grid
    assert grid.brake and grid.action_space.n == 1 + 16 + 1
    obs, _ = env.reset(seed=3)
    for _ in range(20):  # every action is a grid waypoint (BRAKE: a rejected one)
        a = policy(obs, env)
        assert np.min(np.abs(grid.grid_actions - a).max(axis=1)) == 0.0
        obs, _, term, trunc, _ = env.step(a)
        if term or trunc:
            break
    first, again = run_episode(env, policy, seed=11), run_episode(env, policy, seed=11)
    assert (first["return"], first["length"]) == (again["return"], again["length"])


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("demonstrator: planner", "demonstrator: nobody"), "'nobody' is not one of"),
        (("horizon: 1,", "horizn: 1,"), "PlannerParams fields"),
        (("samples: 1,", "samples: 0,"), "samples must be an int >= 1"),
        (("beta_decay: 0.5", "beta_decay: 2"), "beta_decay must be in"),
        (("    iterations: 2\n", "    iterations: 2\n    weird: 1\n"), "pretrain must be"),
    ],
)
def test_bad_distillation_settings_are_named(
    tmp_path: Path, edit: tuple[str, str], message: str
) -> None:
    from agents.training import resolve_hyperparams

    path = tmp_path / "p.yml"
    path.write_text(PRESET.replace(*edit))
    with pytest.raises(ValueError, match=message):
        resolve_hyperparams(path, ENV_ID, "maskable_ppo")


def test_zero_timesteps_needs_an_imitation_block(tmp_path: Path) -> None:
    from agents.training import resolve_hyperparams

    path = tmp_path / "p.yml"
    path.write_text(PRESET.split("  pretrain:")[0])
    with pytest.raises(ValueError, match="n_timesteps must be an int >= 1"):
        resolve_hyperparams(path, ENV_ID, "maskable_ppo")
