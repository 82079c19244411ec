"""Fixtures for the environment tests."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium
import numpy as np
import pytest

import trajext_gym  # noqa: F401  (registers the ids)
from trajext_gym.envs import LeaderFollowEnv


@pytest.fixture
def make_env() -> Callable[..., LeaderFollowEnv]:
    """``make_env(env_id="TrajExt/LeaderFollow-v0", seed=0, **config)`` -> a reset raw env."""
    made: list[Any] = []

    def _make(env_id: str = "TrajExt/LeaderFollow-v0", seed: int = 0, **kw: Any) -> LeaderFollowEnv:
        env = gymnasium.make(env_id, **kw)
        made.append(env)
        env.reset(seed=seed)
        raw = env.unwrapped
        assert isinstance(raw, LeaderFollowEnv)
        return raw

    yield _make  # type: ignore[misc]
    for env in made:
        env.close()


def _feasible_action(
    env: LeaderFollowEnv, rng: np.random.Generator, k: int = 64
) -> np.ndarray | None:
    """A random action among ``k`` candidates that ``check_waypoints`` accepts (None if none)."""
    acts = rng.uniform(-0.8, 0.8, size=(k, env.config.action_dim)).astype(np.float32)
    if env.config.stop_action:
        acts[:, 2] = -1.0
    res = env.check_waypoints(acts)
    idx = np.flatnonzero(res.ok)
    if idx.size == 0:
        return None
    return acts[int(idx[0])]


@pytest.fixture
def feasible() -> Callable[..., np.ndarray | None]:
    """``feasible(env, rng, k=64)``: a random action that ``check_waypoints`` accepts, or None."""
    return _feasible_action
