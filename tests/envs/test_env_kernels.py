"""The step's compiled stages (``trajext_gym.envs._kernels``) against the object path they
replace: the candidate's verdict against ``TrajectoryExtender.evaluate`` with the collision
validator, and the step's observation against ``_observe`` (``ObservationCodec.encode``)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import trajext_gym  # noqa: F401  (registers the ids)
from trajext_gym.core.extender import ExtenderState
from trajext_gym.envs._kernels import COLLISION, evaluate_candidate

CASES = [
    ("TrajExt/LeaderFollowOpen-v0", {}),
    ("TrajExt/LeaderFollowCluttered-v0", {}),
    ("TrajExt/LeaderFollowCluttered-v0", {"collision_check": False}),
    ("TrajExt/LeaderFollow-v0", {"m": 3, "stop_action": True}),
]


def _verdicts(env: object, rng: np.random.Generator, k: int) -> tuple[int, int]:
    """Compare ``k`` random waypoints around the anchor; returns (restarts, executes) seen.

    An accepted candidate's end point is the extender's rest point (bit for bit) and its
    acceleration jump that of the segments' own derivatives."""
    base = env.unwrapped  # type: ignore[attr-defined]
    ext = base.extender
    cur, t = ext.current_segment, ext.t
    if ext.state is ExtenderState.EXECUTE:
        restart, t0 = False, cur.t0 + base.solver.dt
    elif ext.at_rest:
        restart, t0 = True, t
    else:
        return 0, 0  # coasting: no candidate
    live = cur is not None and t < cur.t_end
    prev, prev_t0 = (base._no_prev, 0.0) if cur is None else (cur.coeffs, cur.t0)
    ax, ay = ext.stop_point
    for w in np.array([ax, ay]) + rng.uniform(-3.0, 3.0, (k, 2)):
        wx, wy = w.tolist()
        out = np.empty((base.config.n + 1, 2))
        args = base._scene_args()[0]
        verdict, jx, jy, ex, ey = evaluate_candidate(
            restart, prev, prev_t0, live, t, ax, ay, wx, wy, t0, out, *args
        )
        ev = ext.evaluate((wx, wy))
        assert ev.segment is not None
        assert out.tolist() == ev.segment.coeffs.tolist()
        assert (verdict == 0) == ev.ok
        if not ev.ok:
            names = ("collision",) if verdict == COLLISION else ev.check.violations
            assert tuple(ev.violations) == names
            assert (jx, jy, ex, ey) == (0.0, 0.0, 0.0, 0.0)
            continue
        assert [ex, ey] == ev.segment.end_position.tolist()
        was = cur.acceleration(t) if live else np.zeros(2)
        np.testing.assert_allclose([jx, jy], ev.segment.acceleration(t) - was, atol=1e-9)
    return (1, 0) if restart else (0, 1)


@pytest.mark.parametrize(("env_id", "kwargs"), CASES)
def test_compiled_candidate_verdicts_are_the_extenders(env_id: str, kwargs: dict) -> None:
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(3)
    seen = np.zeros(2, dtype=int)
    rejected = 0
    for ep in range(3):
        env.reset(seed=40 + ep)
        for _ in range(40):
            seen += _verdicts(env, rng, 6)
            _, _, te, tr, info = env.step(env.action_space.sample())
            rejected += bool(info["restriction_failed"])
            if te or tr:
                break
    assert seen.min() > 0 and rejected > 0  # restarts and extensions, rejections, all seen
    env.close()


@pytest.mark.parametrize(("env_id", "kwargs"), CASES)
def test_step_observation_is_the_codecs(env_id: str, kwargs: dict) -> None:
    """The observation ``step`` returns (compiled with the sensing) is, bit for bit, what
    ``_observe`` encodes from the state the step left."""
    env = gym.make(env_id, **kwargs)
    env.action_space.seed(1)
    visible = 0
    for ep in range(3):
        obs, _ = env.reset(seed=60 + ep)
        assert obs.tobytes() == env.unwrapped._observe().tobytes()
        for _ in range(60):
            obs, _, te, tr, info = env.step(env.action_space.sample())
            assert obs.tobytes() == env.unwrapped._observe().tobytes()
            visible += bool(info["leader_visible"])
            if te or tr:
                break
    assert visible > 0
    env.close()


def test_an_overflowing_candidate_raises_the_extenders_error_and_changes_nothing() -> None:
    """The compiled decision hands a non-finite candidate to the extender's own path, which
    names the problem; the step then leaves the state as it was."""
    from trajext_gym.core.polynomial import PolySegment

    env = gym.make("TrajExt/LeaderFollow-v0").unwrapped
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.array([0.3, 0.0], dtype=np.float32))
    ext = env.extender
    assert ext.state is ExtenderState.EXECUTE
    cur = ext.current_segment
    ext._current = PolySegment(cur.t0, cur.duration, np.full_like(cur.coeffs, 1e308))
    before = (ext.t, ext.state, ext.k, env.world.leader.time, env.robot_position.tolist())
    with pytest.raises(ValueError, match="overflowed"):
        env.step(np.array([0.3, 0.0], dtype=np.float32))
    after = (ext.t, ext.state, ext.k, env.world.leader.time, env.robot_position.tolist())
    assert after == before
