"""Designators acting in the registered TrajExt environments."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import agents
import trajext_gym  # noqa: F401  (registers the ids)

ENV_IDS = [
    "TrajExt/LeaderFollow-v0",
    "TrajExt/LeaderFollowOpen-v0",
    "TrajExt/LeaderFollowCluttered-v0",
]
HEURISTICS = ["random", "pursuit", "feasible_search"]


def _rollout(env: gym.Env, designator: Any, seed: int, steps: int) -> list[np.ndarray]:
    obs, _ = env.reset(seed=seed)
    designator.reset(seed=seed)
    actions = []
    for _ in range(steps):
        action = designator(obs, env)
        actions.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
    return actions


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("name", HEURISTICS)
@pytest.mark.parametrize("stop_action", [False, True])
def test_heuristic_actions_are_valid(env_id: str, name: str, stop_action: bool) -> None:
    env = gym.make(env_id, stop_action=stop_action)
    designator = agents.make_designator(name, env, seed=0)
    for action in _rollout(env, designator, seed=11, steps=40):
        assert action.dtype == np.float32
        assert action.shape == env.action_space.shape
        assert np.all(np.isfinite(action))
        assert env.action_space.contains(action)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pursuit_reads_the_observation_only(env_id: str) -> None:
    env = gym.make(env_id)
    pursuit = agents.make_designator("pursuit", env)
    obs, _ = env.reset(seed=5)
    for _ in range(15):
        a = pursuit(obs)  # no env: the observation is all it gets
        np.testing.assert_array_equal(a, pursuit(obs.copy(), env))
        obs, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            break


class _RecordingChecks:
    """Wraps ``check_waypoints`` to keep the last batch verdicts the designator saw."""

    def __init__(self, base: Any) -> None:
        self.base = base
        self.original = base.check_waypoints
        self.last_ok: np.ndarray | None = None
        self.last_actions: np.ndarray | None = None

    def __call__(self, actions: np.ndarray) -> Any:
        result = self.original(actions)
        self.last_actions = np.array(actions, copy=True)
        self.last_ok = np.asarray(result.ok, dtype=bool).copy()
        return result


@pytest.mark.parametrize("env_id", ["TrajExt/LeaderFollow-v0", "TrajExt/LeaderFollowCluttered-v0"])
@pytest.mark.parametrize("stop_action", [False, True])
def test_feasible_search_takes_an_accepted_waypoint_when_one_was_in_budget(
    env_id: str, stop_action: bool
) -> None:
    env = gym.make(env_id, stop_action=stop_action)
    base = env.unwrapped
    recorder = _RecordingChecks(base)
    base.check_waypoints = recorder  # instance attribute shadows the method
    search = agents.make_designator("feasible_search", env)
    obs, _ = env.reset(seed=3)
    search.reset(seed=3)
    checked_with_accept = rejected_all = 0
    for _ in range(80):
        recorder.last_ok = None
        action = search(obs, env)
        if recorder.last_ok is not None and recorder.last_ok.any():
            checked_with_accept += 1
            assert recorder.last_actions.shape[0] <= search.search.budget
            # a voluntary stop (NONE, stop_action only) or one of the checked candidates the
            # env accepted ...
            same = np.all(recorder.last_actions == action[None, :], axis=1)
            is_stop = stop_action and action[2] > 0
            assert is_stop or (same.any() and recorder.last_ok[same].all())
            # ... and the env agrees when asked alone
            assert base.check_waypoint(action).ok
        elif recorder.last_ok is not None:
            rejected_all += 1
        obs, _, terminated, truncated, info = env.step(action)
        if recorder.last_ok is not None and recorder.last_ok.any():
            assert not info["restriction_failed"]
        if terminated or truncated:
            obs, _ = env.reset()
    assert checked_with_accept > 40 and checked_with_accept > 4 * rejected_all


def test_feasible_search_stops_voluntarily_when_nothing_qualifies() -> None:
    env = gym.make("TrajExt/LeaderFollow-v0", stop_action=True)
    base = env.unwrapped
    search = agents.make_designator("feasible_search", env)
    obs, _ = env.reset(seed=4)
    original = base.check_waypoints

    def reject_all(actions: np.ndarray) -> Any:
        result = original(actions)
        result.ok[...] = False
        return result

    base.check_waypoints = reject_all
    action = search(obs, env)
    assert action[2] > 0  # NONE: the stop component
    assert search.last_choice == -1


def test_feasible_search_needs_the_env() -> None:
    env = gym.make("TrajExt/LeaderFollow-v0")
    search = agents.make_designator("feasible_search", env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="needs env="):
        search(obs)


def _mean_return(env: gym.Env, designator: Any, seeds: range) -> tuple[float, float]:
    totals, failures = [], []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        designator.reset(seed=seed)
        total, fails, done = 0.0, 0, False
        while not done:
            obs, r, terminated, truncated, info = env.step(designator(obs, env))
            total += float(r)
            fails += int(info["restriction_failed"])
            done = terminated or truncated
        totals.append(total)
        failures.append(fails)
    return float(np.mean(totals)), float(np.mean(failures))


def test_heuristics_beat_random() -> None:
    env = gym.make("TrajExt/LeaderFollow-v0")
    seeds = range(1000, 1003)
    rand_ret, _ = _mean_return(env, agents.make_designator("random", env, seed=0), seeds)
    pur_ret, pur_fail = _mean_return(env, agents.make_designator("pursuit", env), seeds)
    fs_ret, fs_fail = _mean_return(env, agents.make_designator("feasible_search", env), seeds)
    assert pur_ret > rand_ret
    assert fs_ret > rand_ret
    assert fs_fail <= pur_fail


# -- ppo ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    out = tmp_path_factory.mktemp("ppo")
    venv = VecNormalize(make_vec_env("TrajExt/LeaderFollow-v0", n_envs=1, seed=0))
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=32,
        batch_size=32,
        n_epochs=1,
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [8]},
    )
    model.learn(32)
    model.save(out / "model.zip")
    venv.save(str(out / "vecnormalize.pkl"))
    return out / "model.zip"


def test_ppo_designator_loads_with_statistics(tiny_model: Path) -> None:
    env = gym.make("TrajExt/LeaderFollow-v0")
    assert agents.find_vecnormalize(tiny_model) == tiny_model.with_name("vecnormalize.pkl")
    ppo = agents.make_designator("ppo", env, model_path=tiny_model)
    assert ppo.vecnormalize is not None and not ppo.vecnormalize.training
    for action in _rollout(env, ppo, seed=2, steps=10):
        assert env.action_space.contains(action)
    obs, _ = env.reset(seed=2)
    np.testing.assert_array_equal(ppo(obs), ppo(obs))  # deterministic


def test_ppo_designator_rejects_missing_file_and_wrong_space(
    tiny_model: Path, tmp_path: Path
) -> None:
    env = gym.make("TrajExt/LeaderFollow-v0")
    with pytest.raises(ValueError, match="model file not found"):
        agents.make_designator("ppo", env, model_path=tmp_path / "none.zip")
    other = gym.make("TrajExt/LeaderFollow-v0", lidar_rays=8)
    with pytest.raises(ValueError, match="observation shape"):
        agents.load_ppo(tiny_model, other, vecnormalize_path=None)


def test_residual_wrapper_with_zero_correction_is_pursuit() -> None:
    from agents.learned import ResidualActionWrapper

    plain = gym.make("TrajExt/LeaderFollow-v0")
    wrapped = ResidualActionWrapper(gym.make("TrajExt/LeaderFollow-v0"), base="pursuit", scale=0.5)
    pursuit = agents.make_designator("pursuit", plain)
    obs_p, _ = plain.reset(seed=21)
    obs_w, _ = wrapped.reset(seed=21)
    zero = np.zeros(2, dtype=np.float32)
    for _ in range(20):
        np.testing.assert_array_equal(obs_p, obs_w)
        obs_p, r_p, term, trunc, _ = plain.step(pursuit(obs_p))
        obs_w, r_w, _, _, _ = wrapped.step(zero)
        assert r_p == r_w
        if term or trunc:
            break


def test_residual_wrapper_rejects_search_base_and_bad_scale() -> None:
    from agents.learned import ResidualActionWrapper

    env = gym.make("TrajExt/LeaderFollow-v0")
    with pytest.raises(ValueError, match="obs-only"):
        ResidualActionWrapper(env, base="feasible_search")
    with pytest.raises(ValueError, match="scale"):
        ResidualActionWrapper(env, scale=0.0)


def test_ppo_designator_applies_the_residual_of_its_run(tiny_model: Path, tmp_path: Path) -> None:
    import shutil

    run = tmp_path / "run"
    run.mkdir()
    for name in ("model.zip", "vecnormalize.pkl"):
        shutil.copy(tiny_model.with_name(name), run / name)
    (run / "config.yml").write_text("hyperparams:\n  residual: {base: pursuit, scale: 0.25}\n")
    env = gym.make("TrajExt/LeaderFollow-v0")
    residual = agents.make_designator("ppo", env, model_path=run / "model.zip")
    plain = agents.make_designator("ppo", env, model_path=tiny_model)
    pursuit = agents.make_designator("pursuit", env)
    obs, _ = env.reset(seed=8)
    expected = np.clip(pursuit(obs) + 0.25 * plain(obs), -1, 1)
    np.testing.assert_allclose(residual(obs), expected, atol=1e-6)
