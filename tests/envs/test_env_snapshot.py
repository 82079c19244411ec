"""LeaderFollowEnv.get_state / set_state: a restored env continues bit for bit."""

from __future__ import annotations

import copy
import pickle
from typing import Any

import gymnasium
import numpy as np
import pytest

import trajext_gym  # noqa: F401  (registers the ids)
from agents import make_designator
from trajext_gym.core.polynomial import PolySegment
from trajext_gym.envs import LeaderFollowEnv
from trajext_gym.envs.leader_follow import _EPISODE_ATTRS, EnvState

IDS = ["TrajExt/LeaderFollowOpen-v0", "TrajExt/LeaderFollow-v0", "TrajExt/LeaderFollowCluttered-v0"]
WARMUP, HORIZON = 40, 120

Step = tuple[np.ndarray, float, bool, bool, dict[str, Any]]


def _raw(env_id: str, seed: int | None, **kw: Any) -> LeaderFollowEnv:
    """The raw env (no wrappers: their state, e.g. TimeLimit's counter, is not the env's)."""
    raw = gymnasium.make(env_id, **kw).unwrapped
    assert isinstance(raw, LeaderFollowEnv)
    if seed is not None:
        raw.reset(seed=seed)
    return raw


def _pursuit_actions(env_id: str, seed: int) -> list[np.ndarray]:
    """Pursuit's actions over WARMUP + HORIZON steps of one episode: a fixed action sequence."""
    env = _raw(env_id, None)
    pursuit = make_designator("pursuit", env)
    obs, _ = env.reset(seed=seed)
    actions = []
    for _ in range(WARMUP + HORIZON):
        a = pursuit(obs, env)
        obs, _, term, _, _ = env.step(a)
        actions.append(a)
        if term:
            break
    return actions


def _play(env: gymnasium.Env, actions: list[np.ndarray]) -> list[Step]:
    out: list[Step] = []
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, float(r), term, trunc, info))
        if term:
            break
    return out


def _assert_same(a: list[Step], b: list[Step]) -> None:
    assert len(a) == len(b)
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        assert np.array_equal(x[0], y[0]), f"obs differs at step {k}"
        assert x[1] == y[1] and x[2] == y[2] and x[3] == y[3], f"reward/flags differ at {k}"
        assert x[4].keys() == y[4].keys()
        for key, v in x[4].items():
            w = y[4][key]
            if isinstance(v, np.ndarray):
                assert np.array_equal(v, w), f"info[{key!r}] differs at step {k}"
            else:
                assert v == w, f"info[{key!r}] differs at step {k}: {v!r} != {w!r}"


Episode = tuple[str, int, list[np.ndarray]]
_EPISODES: dict[str, Episode] = {}


def _episode(env_id: str) -> Episode:
    """(id, seed, pursuit's actions) of the first seed whose episode lasts past the warm-up."""
    if env_id not in _EPISODES:
        for seed in range(20):
            actions = _pursuit_actions(env_id, seed)
            if len(actions) > WARMUP + 10:
                _EPISODES[env_id] = (env_id, seed, actions)
                break
        else:  # pragma: no cover
            raise AssertionError("no episode lasted past the warm-up")
    return _EPISODES[env_id]


@pytest.fixture(params=IDS)
def episode(request: pytest.FixtureRequest) -> Episode:
    return _episode(request.param)


def _warm(ep: Episode) -> LeaderFollowEnv:
    env_id, seed, actions = ep
    env = _raw(env_id, seed)
    assert len(_play(env, actions[:WARMUP])) == WARMUP
    return env


def test_restore_continues_bit_for_bit(episode: Episode) -> None:
    actions = episode[2]
    env = _warm(episode)
    state = env.get_state()
    rest = actions[WARMUP:]
    first = _play(env, rest)
    env.set_state(state)
    _assert_same(first, _play(env, rest))
    # restoring twice from one snapshot gives the same continuation twice
    env.set_state(state)
    _assert_same(first, _play(env, rest))


def test_pickled_state_restores_into_another_env(episode: Episode) -> None:
    env_id, _, actions = episode
    env = _warm(episode)
    state = env.get_state()
    blob = pickle.dumps(state)
    rest = actions[WARMUP:]
    first = _play(env, rest)
    other = _raw(env_id, 12345)  # the same id, reset with another seed
    other.set_state(pickle.loads(blob))
    _assert_same(first, _play(other, rest))
    fresh = _raw(env_id, None)  # never reset
    fresh.set_state(pickle.loads(blob))
    _assert_same(first, _play(fresh, rest))
    # the restored env's own snapshots work as well (its scene came from the pickle)
    fresh.set_state(pickle.loads(blob))
    again = fresh.get_state()
    _assert_same(first, _play(fresh, rest))
    env.set_state(again)
    _assert_same(first, _play(env, rest))


def test_restore_into_a_fresh_made_env_reset_through_its_wrappers(episode: Episode) -> None:
    """``gymnasium.make``'s wrappers start an episode only in their own ``reset``: reset the
    made env (any seed), then restore; it continues bit for bit, stepped through them."""
    env_id, seed, actions = episode
    made = gymnasium.make(env_id)
    made.reset(seed=seed)
    assert len(_play(made, actions[:WARMUP])) == WARMUP
    state = made.unwrapped.get_state()
    rest = actions[WARMUP:]
    first = _play(made, rest)
    assert WARMUP + len(first) < 200  # (the time limits, counted from each reset, stay silent)
    fresh = gymnasium.make(env_id)
    fresh.reset()
    fresh.unwrapped.set_state(state)
    _assert_same(first, _play(fresh, rest))


def test_restore_into_a_never_reset_made_env_needs_its_reset_first() -> None:
    """The bare env restores without a reset (the planners' scratch envs); its gymnasium.make
    wrappers still refuse to step, and a reset then a restore recovers."""
    env_id, _, actions = ep = _episode("TrajExt/LeaderFollow-v0")
    state = _warm(ep).get_state()
    rest = actions[WARMUP:]
    bare = _raw(env_id, None)
    bare.set_state(state)
    first = _play(bare, rest)
    fresh = gymnasium.make(env_id)
    fresh.unwrapped.set_state(state)
    with pytest.raises(gymnasium.error.ResetNeeded, match="reset"):
        fresh.step(rest[0])
    fresh.reset()
    fresh.unwrapped.set_state(state)
    _assert_same(first, _play(fresh, rest))


def test_snapshot_does_not_alias_the_live_env() -> None:
    env_id, _, actions = ep = _episode("TrajExt/LeaderFollow-v0")
    env = _warm(ep)
    state = env.get_state()
    frozen = pickle.dumps(state)
    rest = actions[WARMUP:]
    first = _play(env, rest)  # stepping after get_state ...
    assert pickle.dumps(state) == frozen  # ... does not change the snapshot
    other = _raw(env_id, 3)
    other.set_state(state)
    _play(other, rest[:30])  # nor does stepping an env restored from it
    assert pickle.dumps(state) == frozen
    env.set_state(state)
    _assert_same(first, _play(env, rest))
    # nothing mutable is shared between two envs restored from one snapshot
    a, b = _raw(env_id, None), _raw(env_id, None)
    a.set_state(state)
    b.set_state(state)
    for x, y in ((a.world, b.world), (a.world.leader, b.world.leader), (a.extender, b.extender)):
        assert x is not y
    assert a.np_random is not b.np_random and a.world.space is not b.world.space
    assert a.world.leader._rng is a.np_random  # the leader's generator is the env's


def test_get_state_mid_episode_changes_nothing() -> None:
    env_id, seed, actions = _episode("TrajExt/LeaderFollowCluttered-v0")
    plain = _raw(env_id, seed)
    probed = _raw(env_id, seed)
    a = _play(plain, actions)
    b: list[Step] = []
    for k, act in enumerate(actions):
        if k % 7 == 0:
            probed.get_state()
        if k % 11 == 0:
            probed.set_state(probed.get_state())
        b.extend(_play(probed, [act]))
        if b[-1][2]:
            break
    _assert_same(a, b)


def test_snapshot_covers_every_episode_attribute() -> None:
    """Every attribute the env has is either snapshotted or fixed at construction: an attribute
    added later to the env must be added to one of the two lists."""
    env = _raw("TrajExt/LeaderFollow-v0", 0)
    static = {
        "_action_shape",
        "_scene_cache",  # keyed by the scene's geometry object: rebuilt for another scene
        "_codec_tables",
        "_contact2",
        "_no_coeffs",
        "_no_prev",
        "_no_wps",
        "_no_violations",
        "_renderer",
        "action_space",
        "codec",
        "config",
        "obs_layout",
        "observation_space",
        "render_mode",
        "restrictions",
        "solver",
        "spec",
        "_weights",  # the reward weights of the config
        "world",
    }
    covered = {*_EPISODE_ATTRS, "_ext", "_np_random", "_np_random_seed"}
    assert set(vars(env)) <= static | covered, set(vars(env)) - static - covered
    assert not static & covered


def test_restored_world_pymunk_queries_agree() -> None:
    env_id, _, _ = ep = _episode("TrajExt/LeaderFollowCluttered-v0")
    env = _warm(ep)
    other = _raw(env_id, None)
    other.set_state(pickle.loads(pickle.dumps(env.get_state())))
    w0, w1 = env.world, other.world
    assert np.array_equal(w0.leader.position, w1.leader.position)
    seg = env.extender.current_segment
    assert seg is not None
    rng = np.random.default_rng(0)
    hits = 0
    for _ in range(200):
        p = rng.uniform(0.3, 9.7, size=2)
        assert w0.collides_pymunk(p) == w1.collides_pymunk(p)
        q = rng.uniform(0.3, 9.7, size=2)
        assert w0.line_of_sight_pymunk(p, q) == w1.line_of_sight_pymunk(p, q)
        line = PolySegment(0.0, 1.0, np.stack([p, q - p]))
        h0, h1 = w0.sweep_pymunk(line), w1.sweep_pymunk(line)
        assert (h0 is None) == (h1 is None)
        if h0 is not None and h1 is not None:
            hits += 1
            assert (h0.what, h0.obstacle, h0.t) == (h1.what, h1.obstacle, h1.t)
    assert hits > 10
    # the bodies are re-synced from the restored leader and robot
    assert w0.space is not w1.space
    assert tuple(w1._leader_body.position) == tuple(w1.leader.position)
    assert tuple(w1._robot_body.position) == tuple(w1.robot_position)


def test_config_mismatch_is_refused_with_the_field_names() -> None:
    env = _raw("TrajExt/LeaderFollow-v0", 0)
    state = env.get_state()
    with pytest.raises(ValueError, match="level"):
        _raw("TrajExt/LeaderFollowOpen-v0", 0).set_state(state)
    with pytest.raises(ValueError, match=r"v_max"):
        _raw("TrajExt/LeaderFollow-v0", 0, v_max=0.5).set_state(state)
    with pytest.raises(ValueError, match=r"world\.lidar_rays"):
        _raw("TrajExt/LeaderFollow-v0", 0, lidar_rays=16).set_state(state)
    with pytest.raises(ValueError, match=r"reward\.alive"):
        _raw("TrajExt/LeaderFollow-v0", 0, reward={"alive": 0.4}).set_state(state)


def test_bad_arguments() -> None:
    fresh = _raw("TrajExt/LeaderFollow-v0", None)
    with pytest.raises(gymnasium.error.ResetNeeded):
        fresh.get_state()  # no snapshot of an env that was never reset
    env = _raw("TrajExt/LeaderFollow-v0", 0)
    state = env.get_state()
    for bad in (None, {"config": env.config}, state._payload, copy.copy(state.__dict__)):
        with pytest.raises(ValueError, match="EnvState"):
            env.set_state(bad)  # type: ignore[arg-type]
    assert isinstance(state, EnvState) and state.steps == 0 and state.t == 0.0
    assert "payload" not in repr(state)
    with pytest.raises(AttributeError):
        state.t = 1.0  # type: ignore[misc]


def test_state_reports_time_and_steps() -> None:
    env = _warm(_episode("TrajExt/LeaderFollow-v0"))
    state = env.get_state()
    assert state.steps == WARMUP and state.t == WARMUP * env.config.dt
    assert state.config == env.config
