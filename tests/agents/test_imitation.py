"""Behaviour cloning: demonstrations from pursuit, pretraining PPO / MaskablePPO / SAC on them."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import trajext_gym  # noqa: F401  (registers the ids)
from agents import make_designator
from agents.imitation import (
    Demonstrations,
    collect_demonstrations,
    find_discrete_wrapper,
    imitation_error,
    pretrain,
)
from trajext_gym.envs import DiscreteWaypoints

ENV_ID = "TrajExt/LeaderFollow-v0"
SEED0 = 123


@pytest.fixture(autouse=True)
def _one_torch_thread() -> Iterator[None]:
    # tiny networks on 2 shared cores: a second intra-op thread only adds contention
    n = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(n)


def _env() -> gym.Env:
    return gym.make(ENV_ID, max_episode_steps=30)


@pytest.fixture(scope="module")
def demos() -> Demonstrations:
    env = _env()
    d = collect_demonstrations(env, make_designator("pursuit", env), 2, SEED0)
    env.close()
    return d


@pytest.fixture(scope="module")
def discrete_demos() -> Demonstrations:
    env = _env()
    d = collect_demonstrations(
        env, make_designator("pursuit", env), 2, SEED0, wrapper=DiscreteWaypoints
    )
    env.close()
    return d


class _Spy:
    """Wraps a designator, recording reset seeds and the env it is called with."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.seeds: list[int | None] = []
        self.envs: list[Any] = []

    def reset(self, seed: int | None = None) -> None:
        self.seeds.append(seed)
        self.inner.reset(seed=seed)

    def __call__(self, obs: Any, env: Any = None) -> Any:
        self.envs.append(env)
        return self.inner(obs, env)


# ---- collection -------------------------------------------------------------------------------


def test_collect_records_what_the_policy_sees_and_does(demos: Demonstrations) -> None:
    env = _env()
    pursuit = make_designator("pursuit", env)
    assert not demos.discrete and demos.action_masks is None
    assert demos.n_episodes == 2 and demos.seeds.tolist() == [SEED0, SEED0 + 1]
    assert demos.obs.dtype == np.float32 and demos.obs.shape == (demos.n_steps, 49)
    assert demos.actions.shape == (demos.n_steps, 2) and demos.actions.dtype == np.float32
    assert int(demos.lengths.sum()) == demos.n_steps and demos.lengths.max() <= 30
    starts = np.flatnonzero(demos.episode_starts)
    np.testing.assert_array_equal(starts, np.concatenate(([0], np.cumsum(demos.lengths)[:-1])))
    for e, s in enumerate(starts):
        obs0, _ = env.reset(seed=int(demos.seeds[e]))
        np.testing.assert_array_equal(demos.obs[s], obs0)
        np.testing.assert_allclose(
            demos.returns[e], demos.rewards[s : s + demos.lengths[e]].sum(), rtol=1e-5
        )
    # the recorded action is pursuit's on the recorded observation (pursuit is deterministic)
    replay = np.stack([pursuit(o, env) for o in demos.obs])
    np.testing.assert_array_equal(replay, demos.actions)
    env.close()


def test_collect_resets_designator_with_episode_seeds() -> None:
    env = _env()
    spy = _Spy(make_designator("pursuit", env))
    d = collect_demonstrations(env, spy, 3, 10)
    assert spy.seeds == [10, 11, 12]
    assert d.seeds.tolist() == [10, 11, 12]
    assert all(e is env for e in spy.envs)
    with pytest.raises(ValueError, match="episodes"):
        collect_demonstrations(env, spy, 0, 10)
    env.close()


def test_collect_on_discrete_wrapper(discrete_demos: Demonstrations) -> None:
    d = discrete_demos
    env = _env()
    pursuit = make_designator("pursuit", env)
    grid = DiscreteWaypoints(env)
    assert d.discrete and d.actions.dtype == np.int64 and d.actions.shape == (d.n_steps,)
    assert d.action_masks is not None and d.action_masks.shape == (d.n_steps, 49)
    assert d.action_masks.any(axis=1).all()
    # the executed index is the nearest grid point of pursuit's continuous action
    cont = np.stack([pursuit(o, env) for o in d.obs])
    np.testing.assert_array_equal(grid.to_discrete(cont), d.actions)
    # a pre-wrapped env gives the same episodes; the designator gets the inner env
    spy = _Spy(pursuit)
    wrapped = DiscreteWaypoints(_env())
    assert find_discrete_wrapper(wrapped) is wrapped
    d2 = collect_demonstrations(wrapped, spy, 2, SEED0)
    np.testing.assert_array_equal(d2.actions, d.actions)
    np.testing.assert_array_equal(d2.action_masks, d.action_masks)
    assert all(e is wrapped.env for e in spy.envs)
    env.close()


def test_returns_to_go(demos: Demonstrations) -> None:
    g = 0.9
    rtg = demos.returns_to_go(g)
    s, n = 0, int(demos.lengths[0])
    r = demos.rewards[s:n].astype(np.float64)
    expected = [sum(g**k * r[i + k] for k in range(n - i)) for i in range(n)]
    np.testing.assert_allclose(rtg[:n], expected, rtol=1e-10)
    last = demos.n_steps - 1
    assert rtg[last] == pytest.approx(float(demos.rewards[last]))
    np.testing.assert_allclose(demos.returns_to_go(1.0)[demos.episode_starts], demos.returns)


def test_save_load_round_trip(
    tmp_path: Path, demos: Demonstrations, discrete_demos: Demonstrations
) -> None:
    for d, name in ((demos, "box"), (discrete_demos, "grid.npz")):
        path = d.save(tmp_path / name)
        assert path.suffix == ".npz" and path.is_file()
        back = Demonstrations.load(path)
        for field in (
            "obs",
            "actions",
            "rewards",
            "episode_starts",
            "returns",
            "lengths",
            "seeds",
            "terminated",
        ):
            a, b = getattr(d, field), getattr(back, field)
            assert a.dtype == b.dtype
            np.testing.assert_array_equal(a, b)
        if d.action_masks is None:
            assert back.action_masks is None
        else:
            np.testing.assert_array_equal(back.action_masks, d.action_masks)
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ValueError, match="Demonstrations"):
        Demonstrations.load(tmp_path / "other.npz")


def test_demonstrations_validate_shapes(demos: Demonstrations) -> None:
    kw = {k: getattr(demos, k) for k in demos.__dataclass_fields__}
    with pytest.raises(ValueError, match="actions"):
        Demonstrations(**{**kw, "actions": demos.actions[:-1]})
    with pytest.raises(ValueError, match="lengths"):
        Demonstrations(**{**kw, "lengths": demos.lengths + 1})
    with pytest.raises(ValueError, match="action_masks"):
        Demonstrations(**{**kw, "action_masks": np.ones((demos.n_steps, 49), bool)})


# ---- pretraining ------------------------------------------------------------------------------


def _ppo(norm: bool = False) -> Any:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    venv = make_vec_env(ENV_ID, n_envs=1, seed=0)
    if norm:
        venv = VecNormalize(venv)
    return PPO(
        "MlpPolicy", venv, n_steps=64, policy_kwargs={"net_arch": [32, 32]}, seed=0, device="cpu"
    )


@pytest.mark.parametrize("norm", [False, True])
def test_pretrain_ppo_imitates_pursuit(demos: Demonstrations, norm: bool) -> None:
    model = _ppo(norm)
    log_std = model.policy.log_std.detach().clone()
    before = imitation_error(model, demos)
    hist = pretrain(model, demos, epochs=150, batch_size=64, lr=1e-3, seed=0)
    after = imitation_error(model, demos)
    assert set(hist) == {"loss", "policy_loss", "value_loss", "action_mae"}
    assert all(len(v) == 150 for v in hist.values())
    assert hist["loss"][-1] < 0.5 * hist["loss"][0]
    assert hist["policy_loss"][-1] < 0.5 * hist["policy_loss"][0]
    assert hist["value_loss"][-1] < hist["value_loss"][0]
    assert after["action_mae"] < 0.5 * before["action_mae"], (before, after)
    assert after["value_mse"] < before["value_mse"]
    # MSE on the mean leaves the exploration noise as it was
    th.testing.assert_close(model.policy.log_std.detach(), log_std)
    if norm:
        vn = model.get_env()
        assert vn.obs_rms.count > demos.n_steps  # the demos updated the running statistics
        assert vn.ret_rms.count > demos.n_steps
    model.learn(64)  # RL fine-tuning goes on from here


def test_pretrain_nll_and_without_value(demos: Demonstrations) -> None:
    model = _ppo()
    before = imitation_error(model, demos)
    v0 = [p.detach().clone() for p in model.policy.value_net.parameters()]
    pretrain(model, demos, epochs=100, batch_size=64, seed=0, action_loss="nll", value=False)
    after = imitation_error(model, demos)
    assert after["action_mae"] < 0.5 * before["action_mae"]
    for p, q in zip(model.policy.value_net.parameters(), v0, strict=True):
        th.testing.assert_close(p.detach(), q)  # value=False leaves the critic alone


def test_pretrain_is_seeded(demos: Demonstrations) -> None:
    h = [pretrain(_ppo(), demos, epochs=5, batch_size=16, seed=3)["loss"] for _ in range(2)]
    assert h[0] == h[1]


def test_pretrain_maskable_ppo_on_the_grid(discrete_demos: Demonstrations) -> None:
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.env_util import make_vec_env

    d = discrete_demos
    venv = make_vec_env(ENV_ID, n_envs=1, seed=0, wrapper_class=DiscreteWaypoints)
    model = MaskablePPO(
        "MlpPolicy", venv, n_steps=64, policy_kwargs={"net_arch": [32, 32]}, seed=0, device="cpu"
    )
    before = imitation_error(model, d)
    hist = pretrain(model, d, epochs=300, batch_size=64, lr=1e-3, seed=0)
    after = imitation_error(model, d)
    assert "accuracy" in hist and hist["policy_loss"][-1] < 0.5 * hist["policy_loss"][0]
    assert after["accuracy"] > max(0.6, 4 * after["chance"]), (before, after)
    assert after["accuracy"] > before["accuracy"] + 0.3
    # masked predictions on the demo states are allowed indices
    pred, _ = model.predict(d.obs, deterministic=True, action_masks=d.action_masks)
    assert d.action_masks is not None and d.action_masks[np.arange(d.n_steps), pred].all()
    model.learn(64)


def test_pretrain_sac(demos: Demonstrations) -> None:
    from stable_baselines3 import SAC
    from stable_baselines3.common.env_util import make_vec_env

    model = SAC(
        "MlpPolicy",
        make_vec_env(ENV_ID, n_envs=1, seed=0),
        buffer_size=1_000,
        policy_kwargs={"net_arch": [32, 32]},
        seed=0,
        device="cpu",
    )
    before = imitation_error(model, demos)
    hist = pretrain(model, demos, epochs=150, batch_size=64, seed=0)
    after = imitation_error(model, demos)
    assert after["action_mae"] < 0.5 * before["action_mae"]
    assert hist["value_loss"][-1] < hist["value_loss"][0]
    for p, q in zip(
        model.policy.critic.parameters(), model.policy.critic_target.parameters(), strict=True
    ):
        th.testing.assert_close(p, q)
    with pytest.raises(ValueError, match="nll"):
        pretrain(model, demos, epochs=1, action_loss="nll")


def test_pretrain_rejects_mismatches(demos: Demonstrations, discrete_demos: Demonstrations) -> None:
    model = _ppo()
    with pytest.raises(ValueError, match="demo actions"):
        pretrain(model, discrete_demos, epochs=1)
    with pytest.raises(ValueError, match="epochs"):
        pretrain(model, demos, epochs=0)
    with pytest.raises(ValueError, match="lr"):
        pretrain(model, demos, epochs=1, lr=0.0)
    with pytest.raises(ValueError, match="action_loss"):
        pretrain(model, demos, epochs=1, action_loss="l1")  # type: ignore[arg-type]


def test_dagger_labels_the_policys_own_states_and_fits_them() -> None:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    from agents.imitation import collect_demonstrations, dagger, imitation_error

    env = gym.make("TrajExt/LeaderFollow-v0", max_episode_steps=25)
    expert = make_designator("pursuit", env)
    model = PPO(
        "MlpPolicy",
        make_vec_env("TrajExt/LeaderFollow-v0", n_envs=1, seed=0),
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [32, 32]},
    )
    held_out = collect_demonstrations(env, expert, 2, 9_000)
    before = imitation_error(model, held_out)["action_mae"]
    log = dagger(model, env, expert, iterations=3, episodes=2, seed0=8_000, epochs=30, seed=0)
    betas = [it["beta"] for it in log["iterations"]]
    assert betas == [1.0, 0.5, 0.25]
    steps = [it["steps"] for it in log["iterations"]]
    assert steps[0] < steps[1] < steps[2]  # the data set aggregates
    assert imitation_error(model, held_out)["action_mae"] < 0.6 * before
