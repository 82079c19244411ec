"""The SB3 ``VecEnv`` adapter of the native vector env (agents/vec_env.py) against DummyVecEnv.

The reference is what ``train.py`` built before: SB3's ``make_vec_env`` with ``DummyVecEnv``,
``Monitor(info_keywords=("is_success",))`` and the training wrappers
(``agents.learned.TrainingWrapper``), seeds ``seed + rank``. The native stack must give the same
transitions bit for bit (``info["episode"]["t"]`` is wall-clock time and is left out).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import trajext_gym
from agents.learned import TrainingWrapper
from agents.vec_env import NativeVecEnv, ResidualVecWrapper, make_native_vec_env
from trajext_gym.envs.vector import LeaderFollowVectorEnv

#: short episodes ending often: collisions, a lost leader, the time limit
BUSY: dict[str, Any] = {"collision_check": False, "lost_time": 6.0, "max_episode_steps": 9}


def _dummy(env_id: str, n: int, seed: int, env_kwargs: dict[str, Any], **wrap: Any) -> Any:
    wrapper = TrainingWrapper(wrap.get("residual"), wrap.get("rejection_penalty", 0.0))
    return make_vec_env(
        env_id,
        n_envs=n,
        seed=seed,
        env_kwargs=dict(env_kwargs),
        vec_env_cls=DummyVecEnv,
        wrapper_class=wrapper if wrap else None,
        monitor_kwargs={"info_keywords": ("is_success",)},
    )


def _strip_time(info: dict[str, Any]) -> dict[str, Any]:
    out = dict(info)
    if "episode" in out:
        out["episode"] = {k: v for k, v in out["episode"].items() if k != "t"}
    return out


def _same_info(a: dict[str, Any], b: dict[str, Any], what: str) -> None:
    a, b = _strip_time(a), _strip_time(b)
    assert a.keys() == b.keys(), what
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), f"{what} {k}"
        else:
            assert x == y and type(x) is type(y), f"{what} {k}: {x!r} != {y!r}"


def _compare(native: Any, dummy: Any, steps: int, seed: int) -> dict[str, int]:
    rng = np.random.default_rng(seed)
    n = native.num_envs
    on, od = native.reset(), dummy.reset()
    assert on.dtype == od.dtype and on.tobytes() == od.tobytes()
    for i in range(n):
        _same_info(native.reset_infos[i], dummy.reset_infos[i], f"reset info {i}")
    counts = {"done": 0, "truncated": 0, "episode": 0}
    dim = native.action_space.shape[0]
    for k in range(steps):
        a = rng.uniform(-1, 1, (n, dim)).astype(np.float32)
        a[rng.random(n) < 0.6] *= 0.35
        on, rn, dn, infn = native.step(a)
        od, rd, dd, infd = dummy.step(a)
        assert on.dtype == od.dtype and on.tobytes() == od.tobytes(), f"step {k} obs"
        assert rn.dtype == rd.dtype and rn.tobytes() == rd.tobytes(), f"step {k} rewards"
        assert np.array_equal(dn, dd), f"step {k} dones"
        for i in range(n):
            _same_info(infn[i], infd[i], f"step {k} env {i}")
            if dn[i]:
                _same_info(native.reset_infos[i], dummy.reset_infos[i], f"reset {k} env {i}")
        counts["done"] += int(dn.sum())
        counts["truncated"] += sum(bool(x["TimeLimit.truncated"]) for x in infn)
        counts["episode"] += sum("episode" in x for x in infn)
    return counts


@pytest.mark.parametrize("env_id", list(trajext_gym.ENV_IDS))
def test_native_vec_env_matches_dummy_vec_env(env_id: str) -> None:
    native = make_native_vec_env(env_id, 3, 7, BUSY)
    dummy = _dummy(env_id, 3, 7, BUSY)
    counts = _compare(native, dummy, 40, seed=1)
    assert counts["done"] >= 3 and counts["truncated"] >= 1
    assert counts["episode"] == counts["done"]
    native.close()
    dummy.close()


def test_residual_and_rejection_penalty_match_the_per_env_wrappers() -> None:
    wrap = {"residual": {"base": "pursuit", "scale": 0.25}, "rejection_penalty": 0.4}
    kw = {**BUSY, "reward": {"alive": 0.7, "rejection": 0.5}}
    native = make_native_vec_env("TrajExt/LeaderFollow-v0", 4, 3, kw, **wrap)
    assert isinstance(native, ResidualVecWrapper)
    dummy = _dummy("TrajExt/LeaderFollow-v0", 4, 3, kw, **wrap)
    counts = _compare(native, dummy, 40, seed=2)
    assert counts["done"] >= 2


def test_default_time_limit_and_vecnormalize_match() -> None:
    native = VecNormalize(make_native_vec_env("TrajExt/LeaderFollowOpen-v0", 2, 0, {}))
    dummy = VecNormalize(_dummy("TrajExt/LeaderFollowOpen-v0", 2, 0, {}))
    _compare(native, dummy, 30, seed=3)
    assert np.array_equal(native.obs_rms.mean, dummy.obs_rms.mean)
    assert np.array_equal(native.ret_rms.var, dummy.ret_rms.var)


def test_ppo_training_on_native_gives_the_episodes_of_dummy() -> None:
    """agents.training.make_envs with vec_env native vs dummy, the default preset's wrappers: a
    short PPO run collects the same rollouts and ends with the same weights."""
    import torch
    from stable_baselines3 import PPO

    from agents.training import make_envs, resolve_vec_env

    hp: dict[str, Any] = {
        "env_kwargs": {"reward": {"alive": 0.7, "rejection": 0.5}},
        "residual": {"base": "pursuit", "scale": 0.25},
        "normalize": {"norm_obs": True, "norm_reward": True},
        "gamma": 0.99,
    }
    assert resolve_vec_env("TrajExt/LeaderFollow-v0", hp, "auto") == "native"
    assert resolve_vec_env("TrajExt/LeaderFollow-v0", {"discrete": {"radii": [1]}}, "auto") == (
        "dummy"
    )
    assert resolve_vec_env("CartPole-v1", {}, "auto") == "dummy"
    with pytest.raises(ValueError, match="discrete"):
        resolve_vec_env("TrajExt/LeaderFollow-v0", {"discrete": {"radii": [1]}}, "native")
    results = []
    for mode in ("native", "dummy"):
        torch.set_num_threads(1)
        venv = make_envs("TrajExt/LeaderFollow-v0", 4, 5, hp, mode)
        model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=2, seed=5, device="cpu")
        model.learn(total_timesteps=512)
        buf = model.rollout_buffer
        params = torch.nn.utils.parameters_to_vector(model.policy.parameters()).detach().numpy()
        results.append(
            (buf.observations.copy(), buf.rewards.copy(), buf.episode_starts.copy(), params)
        )
        venv.close()
    (on, rn, en, pn), (od, rd, ed, pd) = results
    assert np.array_equal(on, od) and np.array_equal(rn, rd) and np.array_equal(en, ed)
    assert np.array_equal(pn, pd)


def test_adapter_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="SAME_STEP"):
        NativeVecEnv(LeaderFollowVectorEnv(num_envs=2))
    with pytest.raises(ValueError, match="LeaderFollowVectorEnv"):
        NativeVecEnv(object())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="CartPole"):
        make_native_vec_env("CartPole-v1", 2, 0)
    with pytest.raises(ValueError, match="not_a_key"):
        make_native_vec_env("TrajExt/LeaderFollow-v0", 2, 0, {"not_a_key": 1})
    venv = make_native_vec_env("TrajExt/LeaderFollow-v0", 2, 0)
    venv.reset()
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 2), np.float32))
    assert venv.get_attr("render_mode") == [None, None]
    assert venv.env_method("waypoint_to_action", np.zeros(2), indices=[0])[0].shape == (2,)
