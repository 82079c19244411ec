"""PolarWaypoints: spaces and checkers, BRAKE vs GO, GO accepted whenever a probe is, the mapping."""

from __future__ import annotations

import math
import warnings
from typing import Any

import gymnasium
import numpy as np
import pytest

import trajext_gym  # noqa: F401  (registers the ids)
from trajext_gym.envs import PolarWaypoints

ENV_ID = "TrajExt/LeaderFollow-v0"


def _wrapped(stop_action: bool = False, **kw: Any) -> PolarWaypoints:
    return PolarWaypoints(gymnasium.make(ENV_ID, stop_action=stop_action), **kw)


def _go(rng: np.random.Generator, sigma: float = 0.6) -> np.ndarray:
    a = np.clip(rng.normal(0.0, sigma, 3), -1.0, 1.0).astype(np.float32)
    a[0] = -abs(a[0]) - 1e-3  # gate <= 0: GO
    return a


def test_spaces() -> None:
    env = _wrapped()
    assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (3,), np.float32)
    assert env.observation_space == env.env.observation_space
    assert env.grid_actions.shape == (1 + 16 * 4, 2)
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"n_directions": 1}, "n_directions"),
        ({"radii": (0.5, 1.5)}, "radii"),
        ({"radii": ()}, "radii"),
    ],
)
def test_bad_arguments_raise_naming_them(kwargs: dict[str, Any], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        _wrapped(**kwargs)


@pytest.mark.parametrize("bad", [[0.0, 0.0], [np.nan, 0.0, 0.0], [[0.0, 0.0, 0.0]] * 2])
def test_bad_action_raises(bad: Any) -> None:
    env = _wrapped()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.asarray(bad, dtype=np.float64))
    env.close()


@pytest.mark.parametrize("stop_action", [False, True])
def test_env_checkers(stop_action: bool) -> None:
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = _wrapped(stop_action)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
        sb3_check_env(env, warn=True)
    assert [str(w.message) for w in caught if "unwrapped" not in str(w.message)] == []
    env.close()


def test_brake_is_algorithm_1s_stop_as_the_discrete_grids_brake() -> None:
    """BRAKE designates the first rejected candidate (NONE first): a STOP, the same env action
    as DiscreteWaypoints' BRAKE index; at rest, where nothing is rejected, NONE."""
    from trajext_gym.envs import DiscreteWaypoints

    env = _wrapped()
    grid = DiscreteWaypoints(env.env, radii=env.radii, brake=True)
    env.reset(seed=1)
    at_rest = env.action(np.array([0.5, 0.3, -0.2], dtype=np.float32))
    assert env.last_brake
    if env.action_masks().all():
        np.testing.assert_array_equal(at_rest, env.grid_actions[0])
    rng = np.random.default_rng(0)
    for _ in range(60):
        a = env.action(np.array([0.9, 0.0, 0.0], dtype=np.float32))
        assert env.last_brake
        np.testing.assert_array_equal(a, grid.action_for(grid.brake_index, grid.action_masks()))
        _, _, term, trunc, _ = env.step(_go(rng))
        if term or trunc:
            env.reset(seed=2)
    env.close()


def test_a_brake_is_rejected_exactly_when_some_candidate_is() -> None:
    env = _wrapped()
    env.reset(seed=3)
    rng = np.random.default_rng(5)
    seen = set()
    for i in range(200):
        any_rejected = not env.action_masks().all()
        brake = i % 4 == 0
        a = np.array([1.0, 0.0, 0.0], dtype=np.float32) if brake else _go(rng)
        _, _, term, trunc, info = env.step(a)
        if brake:
            assert info["restriction_failed"] == any_rejected
            seen.add(any_rejected)
        if term or trunc:
            env.reset(seed=4 + i)
    assert True in seen
    env.close()


@pytest.mark.parametrize("mode", ["nearest", "scaled"])
def test_go_is_accepted_whenever_a_probe_is_and_braking_is_only_asked_for(mode: str) -> None:
    """The property the wrapper exists for: exploration noise never brakes. Over random GO
    actions, a step is rejected only when no probe point was accepted (then it brakes)."""
    env = _wrapped(mode=mode)
    rng = np.random.default_rng(2)
    env.reset(seed=11)
    steps = forced = fallbacks = 0
    while steps < 400:
        any_probe = bool(env.action_masks()[1:].any())
        _, _, term, trunc, info = env.step(_go(rng))
        steps += 1
        assert env.last_brake == (not any_probe)
        forced += int(env.last_brake)
        fallbacks += int(env.last_fallback)
        if any_probe:
            assert not info["restriction_failed"], (steps, info["violation_mask"])
        if term or trunc:
            env.reset(seed=11 + steps)
    assert forced < steps // 4
    if mode == "scaled":  # (random "nearest" waypoints are mostly outside the wedge: moved)
        assert fallbacks < steps // 4
    env.close()


def _open_state(seed: int = 5) -> tuple[PolarWaypoints, np.ndarray]:
    """A state where some probes are rejected and two neighbouring grid directions are open
    (mode "scaled", whose mapping the callers test)."""
    env = _wrapped(mode="scaled")
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(200):
        env.step(_go(rng, 0.2))
        mask = env.action_masks()[1:].reshape(4, 16)
        open_dirs = mask.any(axis=0)
        if not mask.all() and (open_dirs & np.roll(open_dirs, -1)).any():
            return env, mask
    raise AssertionError("no moving state with two adjacent open directions")


def test_scaled_direction_and_reach_map_into_the_open_wedge() -> None:
    env, mask = _open_state()
    open_dirs = mask.any(axis=0)
    j = int(np.flatnonzero(open_dirs & np.roll(open_dirs, -1))[0])
    radii = np.asarray(env.radii)
    # halfway between directions j and j+1, reach -1 / +1: the interpolated lo / hi radius
    direction = (j + 0.5) * 2.0 / 16
    direction = direction - 2.0 if direction > 1.0 else direction
    lo = 0.5 * (radii[mask[:, j]].min() + radii[mask[:, (j + 1) % 16]].min())
    hi = 0.5 * (radii[mask[:, j]].max() + radii[mask[:, (j + 1) % 16]].max())
    for reach, radius in ((-1.0, lo), (1.0, hi)):
        wp = env.action(np.array([-1.0, direction, reach], dtype=np.float32))
        assert not env.last_brake
        if not env.last_fallback:
            assert math.hypot(*wp) == pytest.approx(min(radius, math.sqrt(2.0)), rel=1e-5)
            angle = math.atan2(wp[1], wp[0])
            assert angle == pytest.approx(math.pi * direction, abs=1e-5)
    env.close()


def test_scaled_closed_direction_snaps_to_the_nearest_open_one() -> None:
    env, mask = _open_state()
    open_dirs = mask.any(axis=0)
    if open_dirs.all():
        pytest.skip("every direction open in this state")
    closed = int(np.flatnonzero(~open_dirs)[0])
    direction = closed * 2.0 / 16
    direction = direction - 2.0 if direction > 1.0 else direction
    wp = env.action(np.array([-1.0, direction, 0.0], dtype=np.float32))
    angle = math.atan2(wp[1], wp[0]) % (2 * math.pi)
    steps = np.arange(16)
    dist = np.abs(((steps - closed) + 8) % 16 - 8)
    nearest = int(np.argmin(np.where(open_dirs, dist, 99)))
    if not env.last_fallback:
        assert angle == pytest.approx(2 * math.pi * nearest / 16 % (2 * math.pi), abs=1e-5)
    assert bool(env.unwrapped.check_waypoint(wp).ok)
    env.close()


@pytest.mark.parametrize("mode", ["nearest", "scaled"])
def test_same_seed_same_episode_bit_for_bit(mode: str) -> None:
    def rollout() -> list[bytes]:
        env = _wrapped(mode=mode)
        obs, _ = env.reset(seed=21)
        rng = np.random.default_rng(3)
        out = [obs.tobytes()]
        for _ in range(120):
            obs, reward, term, trunc, _ = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
            out.append(obs.tobytes() + np.float64(reward).tobytes())
            if term or trunc:
                break
        env.close()
        return out

    assert rollout() == rollout()


def test_ppo_trains_through_it() -> None:
    from stable_baselines3 import PPO

    env = _wrapped()
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, n_epochs=1, seed=0)
    model.learn(128)
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert env.action_space.contains(np.asarray(action, dtype=np.float32))
    env.close()


def test_nearest_mode_goes_to_the_waypoint_when_accepted_else_to_the_nearest_probe() -> None:
    env = _wrapped()  # mode "nearest", the default
    rng = np.random.default_rng(4)
    env.reset(seed=13)
    exact = snapped = 0
    for _ in range(150):
        a = _go(rng, 0.5)
        wp = env.action(a)
        if not env.last_fallback and not env.last_brake:
            np.testing.assert_array_equal(wp, a[1:])  # the env's own action
            exact += 1
        elif env.last_fallback:
            accepted = env.grid_actions[1:][env.action_masks()[1:]]
            d2 = ((accepted - a[1:]) ** 2).sum(axis=1)
            np.testing.assert_array_equal(wp, accepted[int(np.argmin(d2))])
            snapped += 1
        _, _, term, trunc, info = env.step(a)
        assert env.last_brake or not info["restriction_failed"]
        if term or trunc:
            env.reset(seed=14)
    assert exact > 0 and snapped > 0


def test_unknown_mode_is_refused() -> None:
    with pytest.raises(ValueError, match="mode"):
        _wrapped(mode="polar")


def test_the_gate_brakes_above_its_threshold_only() -> None:
    env = _wrapped(brake_threshold=0.5)
    env.reset(seed=6)
    env.action(np.array([0.4, 0.2, 0.1], dtype=np.float32))
    assert not env.last_brake
    env.action(np.array([0.6, 0.2, 0.1], dtype=np.float32))
    assert env.last_brake
    for bad in (1.0, -1.5, "0.5"):
        with pytest.raises(ValueError, match="brake_threshold"):
            _wrapped(brake_threshold=bad)


def test_gymnasium_remakes_it_from_its_spec() -> None:
    env = _wrapped(mode="scaled", brake_threshold=0.25, radii=(0.5, 1.0))
    remade = gymnasium.make(env.spec)
    assert isinstance(remade, PolarWaypoints)
    assert (remade.mode, remade.brake_threshold, remade.radii) == ("scaled", 0.25, (0.5, 1.0))
