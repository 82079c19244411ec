"""Gymnasium's and SB3's env checkers, and seeded determinism across instances and vector envs."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

import trajext_gym

IDS = list(trajext_gym.ENV_IDS)


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("stop_action", [False, True])
def test_gymnasium_check_env_with_warnings_as_errors(env_id: str, stop_action: bool) -> None:
    env = gymnasium.make(env_id, render_mode="rgb_array", stop_action=stop_action)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env_emits_no_warning(env_id: str) -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gymnasium.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_check_env(env.unwrapped, warn=True)
    assert [str(w.message) for w in caught] == []
    env.close()


def _actions(n: int, dim: int, seed: int) -> np.ndarray:
    """Pre-sampled actions: small ones (mostly feasible) mixed with full-range ones."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(-1.0, 1.0, size=(n, dim)).astype(np.float32)
    small = rng.random(n) < 0.7
    a[small, :2] *= 0.35
    return a


def _rollout(env: gymnasium.Env, actions: np.ndarray, seed: int) -> list[Any]:
    out: list[Any] = []
    obs, info = env.reset(seed=seed)
    out.append((obs, info))
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc, info))
        if term or trunc:
            obs, info = env.reset()
            out.append((obs, info))
    return out


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_gives_identical_rollouts_in_two_instances(env_id: str) -> None:
    actions = _actions(200, 2, seed=11)
    a = _rollout(gymnasium.make(env_id), actions, seed=5)
    b = _rollout(gymnasium.make(env_id), actions, seed=5)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert data_equivalence(x, y, exact=True)
    # and the rollout is not trivial: the robot moved and something was accepted
    infos = [s[4] for s in a if len(s) == 5]
    assert any(i["accepted"] for i in infos)
    assert any(i["restriction_failed"] for i in infos)


def test_different_seeds_give_different_worlds() -> None:
    env = gymnasium.make("TrajExt/LeaderFollow-v0")
    o1, _ = env.reset(seed=1)
    o2, _ = env.reset(seed=2)
    assert not np.array_equal(o1, o2)


def _vec_rollout(vec: Any, actions: np.ndarray, seed: int) -> list[Any]:
    obs, info = vec.reset(seed=seed)
    out: list[Any] = [obs.copy()]
    for a in actions:
        obs, r, term, trunc, info = vec.step(a)
        out.append(
            (
                obs.copy(),
                r.copy(),
                term.copy(),
                trunc.copy(),
                # (keys present in both step and reset infos: after a step on which every
                # sub-env ended, the autoreset step only carries reset infos)
                info["distance_to_leader"].copy(),
                info["t"].copy(),
            )
        )
    return out


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec_is_deterministic_and_matches_single_envs(mode: str) -> None:
    n_envs, steps = 2, 120
    actions = np.stack([_actions(steps, 2, seed=20 + i) for i in range(n_envs)], axis=1)
    vec = gymnasium.make_vec("TrajExt/LeaderFollow-v0", num_envs=n_envs, vectorization_mode=mode)
    first = _vec_rollout(vec, actions, seed=7)
    second = _vec_rollout(vec, actions, seed=7)
    vec.close()
    for x, y in zip(first, second, strict=True):
        assert data_equivalence(x, y, exact=True)
    # sub-env i of a vector env reset with seed s is seeded s + i: it matches a single env
    # (up to the first episode end, after which the vector env autoresets differently)
    single = gymnasium.make("TrajExt/LeaderFollow-v0")
    for i in range(n_envs):
        obs, _ = single.reset(seed=7 + i)
        np.testing.assert_array_equal(obs, first[0][i])
        for t in range(steps):
            obs, r, term, trunc, _ = single.step(actions[t, i])
            np.testing.assert_array_equal(obs, first[t + 1][0][i])
            assert r == first[t + 1][1][i]
            if term or trunc:
                break


def test_sb3_subprocvecenv_matches_dummyvecenv() -> None:
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    n_envs, steps = 2, 100
    actions = np.stack([_actions(steps, 2, seed=40 + i) for i in range(n_envs)], axis=1)
    results = []
    for cls in (DummyVecEnv, SubprocVecEnv):
        kwargs: dict[str, Any] = {"start_method": "spawn"} if cls is SubprocVecEnv else {}
        # spawned workers import only the entry point's module: the "module:" prefix makes
        # gymnasium import trajext_gym (and so register the ids) inside each worker
        vec = make_vec_env(
            "trajext_gym:TrajExt/LeaderFollow-v0",
            n_envs=n_envs,
            seed=3,
            vec_env_cls=cls,
            vec_env_kwargs=kwargs,
        )
        obs = vec.reset()
        rec = [obs.copy()]
        for t in range(steps):
            obs, rew, done, infos = vec.step(actions[t])
            # DummyVecEnv buffers rewards as float32, SubprocVecEnv stacks the float64 ones
            rec.append(
                (
                    obs.copy(),
                    rew.astype(np.float32),
                    done.copy(),
                    [i["distance_to_leader"] for i in infos],
                )
            )
        vec.close()
        results.append(rec)
    for x, y in zip(*results, strict=True):
        assert data_equivalence(x, y, exact=True)
