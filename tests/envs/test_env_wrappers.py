"""DiscreteWaypoints: the env checkers, mask semantics, caching, MaskablePPO and to_discrete."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium
import numpy as np
import pytest

import trajext_gym  # noqa: F401  (registers the ids)
from trajext_gym.envs import DiscreteWaypoints, violation_names

ENV_ID = "TrajExt/LeaderFollow-v0"


def _wrapped(stop_action: bool = False, **kw: Any) -> DiscreteWaypoints:
    return DiscreteWaypoints(gymnasium.make(ENV_ID, stop_action=stop_action), **kw)


def _masked_sample(env: DiscreteWaypoints, rng: np.random.Generator) -> int:
    return int(rng.choice(np.flatnonzero(env.action_masks())))


# ---- spaces, grid, arguments ------------------------------------------------------------------


@pytest.mark.parametrize("stop_action", [False, True])
def test_spaces_and_grid(stop_action: bool) -> None:
    env = _wrapped(stop_action, n_directions=8, radii=(0.5, 1.0))
    dim = 3 if stop_action else 2
    assert env.action_space == gymnasium.spaces.Discrete(1 + 8 * 2)
    assert env.observation_space == env.env.observation_space
    g = env.grid_actions
    assert g.shape == (17, dim) and g.dtype == np.float32
    assert not g.flags.writeable
    assert np.all(g >= -1.0) and np.all(g <= 1.0)
    np.testing.assert_array_equal(g[0, :2], [0.0, 0.0])
    # ring-major: index 1 + i * n_directions + j is radii[i] at angle 2*pi*j/n_directions
    np.testing.assert_allclose(np.linalg.norm(g[1:9, :2], axis=1), 0.5, rtol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(g[9:, :2], axis=1), 1.0, rtol=1e-6)
    np.testing.assert_allclose(g[1 + 8 + 2, :2], [0.0, 1.0], atol=1e-7)  # ring 1, 90 degrees
    if stop_action:
        assert g[0, 2] > 0 and np.all(g[1:, 2] < 0)  # NONE = voluntary stop, others go
    env.reset(seed=0)
    np.testing.assert_array_equal(env.action(np.int64(3)), g[3])
    assert env.none_index == 0
    env.close()


def test_without_none() -> None:
    env = _wrapped(n_directions=4, radii=(0.3,), include_none=False)
    assert env.action_space == gymnasium.spaces.Discrete(4)
    assert env.none_index is None
    np.testing.assert_allclose(env.grid_actions[0], [0.3, 0.0])
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"n_directions": 0}, "n_directions"),
        ({"n_directions": 2.5}, "n_directions"),
        ({"n_directions": True}, "n_directions"),
        ({"radii": ()}, "radii"),
        ({"radii": (0.0, 0.5)}, "radii"),
        ({"radii": (0.5, 1.5)}, "radii"),
        ({"radii": (0.5, 0.5)}, "radii"),
        ({"radii": (float("nan"),)}, "radii"),
        ({"radii": "abc"}, "radii"),
        ({"include_none": 1}, "include_none"),
    ],
)
def test_bad_arguments_raise_naming_them(kwargs: dict[str, Any], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        _wrapped(**kwargs)


def test_rejects_non_trajext_and_action_wrapped_envs() -> None:
    with pytest.raises(ValueError, match="TrajExt"):
        DiscreteWaypoints(gymnasium.make("CartPole-v1"))
    with pytest.raises(ValueError, match="action wrapper"):
        DiscreteWaypoints(gymnasium.wrappers.ClipAction(gymnasium.make(ENV_ID)))
    with pytest.raises(ValueError, match="action"):
        DiscreteWaypoints(_wrapped())


def test_bad_index_raises() -> None:
    env = _wrapped()
    env.reset(seed=0)
    for bad in (-1, 49, 1.0, np.array([1, 2]), "1"):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    env.close()


# ---- checkers ---------------------------------------------------------------------------------


@pytest.mark.parametrize("stop_action", [False, True])
def test_gymnasium_check_env(stop_action: bool) -> None:
    from gymnasium.utils.env_checker import check_env

    env = _wrapped(stop_action)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    # the only warning allowed is gymnasium's note that a wrapped env is being checked
    other = [str(w.message) for w in caught if "unwrapped" not in str(w.message)]
    assert other == []
    env.close()


@pytest.mark.parametrize("stop_action", [False, True])
def test_sb3_check_env(stop_action: bool) -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = _wrapped(stop_action)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_check_env(env, warn=True)
    assert [str(w.message) for w in caught] == []
    env.close()


# ---- mask semantics ---------------------------------------------------------------------------


@pytest.mark.parametrize("stop_action", [False, True])
def test_masked_actions_are_never_rejected(stop_action: bool) -> None:
    env = _wrapped(stop_action)
    rng = np.random.default_rng(0)
    env.reset(seed=7)
    base = env.unwrapped
    steps = fallbacks = 0
    while steps < 300:
        mask = env.action_masks()
        a = _masked_sample(env, rng)
        # fallback: nothing accepted, NONE unmasked although the check rejects it
        fallback = not bool(base.check_waypoint(env.grid_actions[a]).ok)
        fallbacks += int(fallback)
        if fallback:
            assert a == 0 and mask.sum() == 1
        _, _, term, trunc, info = env.step(a)
        steps += 1
        assert info["restriction_failed"] == fallback, (steps, a, info["violation_mask"])
        if term or trunc:
            env.reset(seed=7 + steps)
    if stop_action:
        assert fallbacks == 0  # the voluntary stop is always accepted
    assert fallbacks < 30
    env.close()


def test_unmasked_invalid_action_is_rejected() -> None:
    env = _wrapped()
    rng = np.random.default_rng(1)
    env.reset(seed=3)
    base = env.unwrapped
    rejected = 0
    for _ in range(200):
        mask = env.action_masks()
        invalid = np.flatnonzero(~mask)
        if invalid.size and rng.random() < 0.3:
            a = int(rng.choice(invalid))
            expected = base.check_waypoint(env.grid_actions[a])
            assert not expected.ok
            _, _, term, trunc, info = env.step(a)
            assert info["restriction_failed"]
            assert set(violation_names(info["violation_mask"])) == set(expected.violations)
            rejected += 1
        else:
            _, _, term, trunc, info = env.step(_masked_sample(env, rng))
        if term or trunc:
            env.reset(seed=int(rng.integers(1 << 30)))
    assert rejected >= 10
    env.close()


@pytest.mark.parametrize("stop_action", [False, True])
def test_mask_equals_per_action_check(stop_action: bool) -> None:
    env = _wrapped(stop_action)
    rng = np.random.default_rng(2)
    env.reset(seed=11)
    base = env.unwrapped
    seen_partial = 0
    for _ in range(60):
        mask = env.action_masks()
        ok = np.array([base.check_waypoint(a).ok for a in env.grid_actions])
        if ok.any():
            np.testing.assert_array_equal(mask, ok)
            seen_partial += int(not ok.all())
        else:
            np.testing.assert_array_equal(mask, np.arange(mask.size) == 0)
        _, _, term, trunc, _ = env.step(_masked_sample(env, rng))
        if term or trunc:
            env.reset(seed=int(rng.integers(1 << 30)))
    assert seen_partial > 10  # the mask is not trivially all-True
    env.close()


def test_no_valid_candidate_unmasks_none_or_everything(monkeypatch: pytest.MonkeyPatch) -> None:
    for include_none in (True, False):
        env = _wrapped(include_none=include_none)
        env.reset(seed=0)
        base = env.unwrapped
        real = base.check_waypoints

        def nothing_ok(actions: Any, real: Any = real) -> Any:
            res = real(actions)
            res.ok[:] = False
            return res

        monkeypatch.setattr(base, "check_waypoints", nothing_ok)
        mask = env.action_masks()
        expected = np.arange(mask.size) == 0 if include_none else np.ones(mask.size, bool)
        np.testing.assert_array_equal(mask, expected)
        monkeypatch.undo()
        env.close()


def test_mask_is_one_batched_call_per_decision(monkeypatch: pytest.MonkeyPatch) -> None:
    env = _wrapped()
    base = env.unwrapped
    calls: list[int] = []
    real = base.check_waypoints

    def counting(actions: Any) -> Any:
        calls.append(np.asarray(actions).shape[0])
        return real(actions)

    monkeypatch.setattr(base, "check_waypoints", counting)
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.action_masks()
    env.reset(seed=0)
    m1 = env.action_masks()
    m1[:] = False  # a copy: the cache is not modified through it
    m2 = env.action_masks()
    assert calls == [49] and m2.any()
    env.step(int(np.flatnonzero(m2)[0]))
    env.action_masks()
    env.action_masks()
    assert calls == [49, 49]
    env.reset(seed=1)
    env.action_masks()
    assert calls == [49, 49, 49]
    # stepping the inner env directly (bypassing the wrapper) is detected too
    env.env.step(env.grid_actions[0])
    env.action_masks()
    assert len(calls) == 4


# ---- SB3 / sb3-contrib ------------------------------------------------------------------------


def test_masks_reach_through_monitor_and_vec_envs() -> None:
    from sb3_contrib.common.maskable.utils import get_action_masks, is_masking_supported
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    mon = Monitor(_wrapped())
    mon.reset(seed=0)
    assert is_masking_supported(mon)
    np.testing.assert_array_equal(get_action_masks(mon), mon.env.action_masks())

    dummy = DummyVecEnv([lambda: Monitor(_wrapped())])
    venv = make_vec_env(ENV_ID, n_envs=2, seed=0, wrapper_class=DiscreteWaypoints)
    for v in (dummy, venv, VecNormalize(venv)):
        v.reset()
        assert is_masking_supported(v)
        masks = get_action_masks(v)
        assert masks.shape == (v.num_envs, 49) and masks.dtype == bool
    dummy.close()
    venv.close()


def test_maskable_ppo_learns_and_predicts_only_valid_actions() -> None:
    from sb3_contrib import MaskablePPO
    from sb3_contrib.common.maskable.utils import get_action_masks
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env(ENV_ID, n_envs=1, seed=0, wrapper_class=DiscreteWaypoints)
    model = MaskablePPO(
        "MlpPolicy",
        venv,
        n_steps=64,
        batch_size=64,
        n_epochs=2,
        policy_kwargs={"net_arch": [32, 32]},
        seed=0,
        device="cpu",
    )
    model.learn(256)
    assert model.num_timesteps == 256

    env = _wrapped()
    obs, _ = env.reset(seed=5)
    base = env.unwrapped
    for i in range(80):
        masks = env.action_masks()
        action, _ = model.predict(obs, action_masks=masks, deterministic=i % 2 == 0)
        a = int(action)
        assert masks[a]
        ok = bool(base.check_waypoint(env.grid_actions[a]).ok)
        assert ok or masks.sum() == 1  # valid, unless it is the no-valid-candidate fallback
        obs, _, term, trunc, info = env.step(a)
        assert info["restriction_failed"] == (not ok)
        if term or trunc:
            obs, _ = env.reset(seed=100 + i)
    venv.close()

    # through a VecEnv, as MaskablePPO's own evaluation does
    venv = make_vec_env(ENV_ID, n_envs=2, seed=1, wrapper_class=DiscreteWaypoints)
    vobs = venv.reset()
    for _ in range(10):
        masks = get_action_masks(venv)
        actions, _ = model.predict(vobs, action_masks=masks)
        assert all(masks[k, a] for k, a in enumerate(actions))
        vobs, _, _, _ = venv.step(actions)
    venv.close()


# ---- to_discrete ------------------------------------------------------------------------------


@pytest.mark.parametrize("stop_action", [False, True])
@pytest.mark.parametrize("include_none", [True, False])
def test_to_discrete_maps_grid_actions_to_their_index(
    stop_action: bool, include_none: bool
) -> None:
    env = _wrapped(stop_action, include_none=include_none)
    n = env.action_space.n
    for i, a in enumerate(env.grid_actions):
        assert env.to_discrete(a) == i
    np.testing.assert_array_equal(env.to_discrete(env.grid_actions), np.arange(n))
    # a small perturbation does not change the nearest index
    rng = np.random.default_rng(0)
    noisy = env.grid_actions + rng.uniform(-0.02, 0.02, env.grid_actions.shape)
    if stop_action:
        noisy[:, 2] = env.grid_actions[:, 2]
    np.testing.assert_array_equal(env.to_discrete(noisy), np.arange(n))
    env.close()


def test_to_discrete_nearest_and_errors() -> None:
    env = _wrapped()
    assert env.to_discrete([0.05, -0.02]) == 0  # near the anchor: NONE (the zero action)
    assert env.to_discrete([0.9, 0.05]) == 1 + 2 * 16  # outer ring, direction 0
    assert env.to_discrete([5.0, 0.0]) == 1 + 2 * 16  # clipped to the box first
    with pytest.raises(ValueError, match="shape"):
        env.to_discrete([0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="finite"):
        env.to_discrete([np.nan, 0.0])
    stop_env = _wrapped(True)
    assert stop_env.to_discrete([0.9, 0.0, 0.5]) == 0  # a stop request is NONE
    assert stop_env.to_discrete([0.02, 0.0, -1.0]) == 0  # "rest at the anchor" too
    with pytest.raises(ValueError, match="include_none"):
        _wrapped(True, include_none=False).to_discrete([0.0, 0.0, 1.0])


def test_masks_for_another_env() -> None:
    grid = _wrapped()
    other = gymnasium.make(ENV_ID)
    grid.reset(seed=4)
    other.reset(seed=4)
    rng = np.random.default_rng(4)
    for _ in range(20):
        m = grid.action_masks()
        np.testing.assert_array_equal(grid.masks_for(other), m)
        np.testing.assert_array_equal(grid.masks_for(grid), m)
        a = _masked_sample(grid, rng)
        _, _, term, trunc, _ = grid.step(a)
        other.step(grid.grid_actions[a])
        if term or trunc:
            break
    with pytest.raises(ValueError, match="action space"):
        grid.masks_for(gymnasium.make(ENV_ID, stop_action=True))


# ---- BRAKE: the first rejected candidate, Algorithm 1's STOP -----------------------------------


def test_brake_index_space_and_arguments() -> None:
    env = _wrapped(n_directions=7, radii=(0.4, 0.8), brake=True)
    assert env.action_space.n == 1 + 14 + 1 and env.brake_index == 15
    assert env.grid_actions.shape == (15, 2)
    assert _wrapped().brake_index is None
    with pytest.raises(ValueError, match="brake needs stop_action=False"):
        _wrapped(stop_action=True, brake=True)
    with pytest.raises(ValueError, match="brake must be a bool"):
        _wrapped(brake="yes")


def test_brake_is_unmasked_exactly_when_a_candidate_is_rejected_and_is_rejected() -> None:
    env = _wrapped(n_directions=7, radii=(0.4, 0.8), brake=True)
    rng = np.random.default_rng(2)
    env.reset(seed=11)
    base = env.unwrapped
    brakes = steps = 0
    while steps < 250:
        mask = env.action_masks()
        ok = np.array(base.check_waypoints(env.grid_actions).ok, dtype=bool)
        assert mask[-1] == (not ok.all())
        np.testing.assert_array_equal(mask[:-1], ok)
        a = _masked_sample(env, rng)
        executed = env.action(a)
        if a == env.brake_index:
            first = int(np.flatnonzero(~ok)[0])
            np.testing.assert_array_equal(executed, env.grid_actions[first])
            brakes += 1
        _, _, term, trunc, info = env.step(a)
        steps += 1
        assert info["restriction_failed"] == (a == env.brake_index), (steps, a)
        if term or trunc:
            env.reset(seed=11 + steps)
    assert brakes > 0
    env.close()


def test_label_is_brake_for_a_rejected_waypoint_else_the_nearest_accepted_index() -> None:
    env = _wrapped(n_directions=7, radii=(0.4, 0.8), brake=True)
    env.reset(seed=0)
    base = env.unwrapped
    for _ in range(40):  # drive until some candidate is rejected
        mask = env.action_masks()
        if not mask[:-1].all():
            break
        env.step(int(np.flatnonzero(mask[:-1])[-1]))
    grid = env.grid_actions
    rejected = int(np.flatnonzero(~mask[:-1])[0])
    accepted = int(np.flatnonzero(mask[:-1])[0])
    assert env.label(grid[rejected]) == env.brake_index
    assert env.label(grid[accepted]) == accepted
    # an accepted off-grid waypoint maps to an accepted index, and the closest such one
    rng = np.random.default_rng(0)
    for a in rng.uniform(-1.0, 1.0, size=(30, 2)).astype(np.float32):
        k = env.label(a)
        if not base.check_waypoint(a).ok:
            assert k == env.brake_index
            continue
        assert mask[k]
        d = np.linalg.norm(grid[mask[:-1]] - a, axis=1).min()
        assert np.linalg.norm(grid[k] - a) == pytest.approx(d)
    assert env.to_discrete(grid[rejected]) == rejected  # (the nearest index, whatever it does)
    with pytest.raises(ValueError, match="label needs a grid with brake=True"):
        _wrapped().label(grid[0])


def test_brake_grid_passes_the_env_checkers() -> None:
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(_wrapped(brake=True, n_directions=7, radii=(0.4, 0.8)), skip_render_check=True)
        sb3_check_env(_wrapped(brake=True, n_directions=7, radii=(0.4, 0.8)), warn=False)
