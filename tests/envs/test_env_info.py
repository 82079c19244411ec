"""The info dict and the last-step record: reset and step give the same structure (Minari's
DataCollector checks it), and ``last_step`` is the one public record of what a step did."""

from __future__ import annotations

import inspect
from typing import Any

import gymnasium
import numpy as np
import pytest

from trajext_gym.envs import (
    REWARD_TERMS,
    VIOLATION_NAMES,
    LeaderFollowEnv,
    violation_mask,
    violation_names,
)
from trajext_gym.envs import render as render_module
from trajext_gym.envs.leader_follow import LastStep

CASES = [
    ("TrajExt/LeaderFollowOpen-v0", {}),
    ("TrajExt/LeaderFollow-v0", {}),
    ("TrajExt/LeaderFollowCluttered-v0", {}),
    ("TrajExt/LeaderFollow-v0", {"stop_action": True}),
    ("TrajExt/LeaderFollow-v0", {"m": 3, "n": 6}),
    ("TrajExt/LeaderFollowCluttered-v0", {"collision_check": False}),
]


def _structure(value: Any) -> Any:
    """The type tree of an info value (dict keys, tuple lengths aside, array dtype and shape)."""
    if isinstance(value, dict):
        return {k: _structure(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return ("ndarray", value.dtype, value.shape)
    if isinstance(value, tuple):
        return ("tuple", {_structure(v) for v in value} <= {"str"})
    return type(value).__name__


@pytest.mark.parametrize(("env_id", "kw"), CASES)
def test_reset_info_has_the_keys_and_value_types_of_step_info(
    env_id: str, kw: dict[str, Any]
) -> None:
    env = gymnasium.make(env_id, **kw)
    _, reset_info = env.reset(seed=0)
    rng = np.random.default_rng(0)
    dim = env.action_space.shape[0]
    for _ in range(30):
        *_, term, trunc, info = env.step(rng.uniform(-1, 1, dim).astype(np.float32))
        assert set(reset_info) == set(info)
        assert _structure(reset_info) == _structure(info)
        if term or trunc:
            break
    env.close()


def test_reset_info_values_are_neutral() -> None:
    env = gymnasium.make("TrajExt/LeaderFollow-v0")
    _, info = env.reset(seed=1)
    raw = env.unwrapped
    assert isinstance(raw, LeaderFollowEnv)
    assert info["t"] == 0.0 and info["state"] == "STOP" and info["stopped"]
    assert not any(
        info[k]
        for k in (
            "accepted",
            "restriction_failed",
            "voluntary_stop",
            "coasting",
            "collision",
            "leader_lost",
            "is_success",
        )
    )
    assert info["violation_mask"].dtype == np.bool_ and not info["violation_mask"].any()
    assert info["collision_with"] == ""
    assert info["cost"] == 0.0 and info["rewards"] == dict.fromkeys(REWARD_TERMS, 0.0)
    assert info["costs"] == {"contact": 0.0, "rejection": 0.0, "stop": 0.0}
    assert info["leader_visible"]
    d = float(np.hypot(*(raw.world.leader.position - raw.robot_position)))
    assert info["distance_to_leader"] == pytest.approx(d)
    assert info["distance_error"] == pytest.approx(abs(d - raw.config.follow_distance))
    np.testing.assert_array_equal(info["waypoint"], raw.anchor)
    env.close()


def test_last_step_is_a_frozen_record_of_what_info_reports(make_env: Any) -> None:
    env = make_env(seed=2)
    assert env.last_step.action.tolist() == [0.0, 0.0] and not env.last_step.accepted
    rng = np.random.default_rng(2)
    seen_rejected = seen_accepted = False
    for _ in range(40):
        a = rng.uniform(-1, 1, 2).astype(np.float32)
        _, reward, term, _, info = env.step(a)
        last = env.last_step
        assert isinstance(last, LastStep)
        np.testing.assert_array_equal(last.action, np.clip(a, -1, 1))
        np.testing.assert_array_equal(last.waypoint, info["waypoint"])
        assert last.accepted == info["accepted"] and last.rejected == info["restriction_failed"]
        assert last.failed_checks == violation_names(info["violation_mask"])
        np.testing.assert_array_equal(violation_mask(last.failed_checks), info["violation_mask"])
        assert last.collision_with == info["collision_with"]
        assert last.distance_to_leader == info["distance_to_leader"]
        assert last.leader_visible == info["leader_visible"]
        assert last.rewards == info["rewards"] and reward == sum(last.rewards.values())
        assert last.terminated == term
        assert (last.rejected_segment is not None) == last.rejected
        np.testing.assert_array_equal(last.lidar, env.world.lidar(env.robot_position, env.heading))
        seen_rejected |= last.rejected
        seen_accepted |= last.accepted
        if term:
            break
    assert seen_rejected and seen_accepted
    with pytest.raises(AttributeError):  # immutable
        env.last_step.accepted = True  # type: ignore[misc]
    # the info dict is the caller's: changing it does not change the record
    info["rewards"]["alive"] = 123.0
    assert env.last_step.rewards["alive"] != 123.0


def test_the_renderer_reads_only_public_state() -> None:
    source = inspect.getsource(render_module)
    assert "env._" not in source


def test_violation_mask_and_names_round_trip_and_refuse_bad_input() -> None:
    for names in [(), ("speed",), ("curvature", "collision"), VIOLATION_NAMES]:
        mask = violation_mask(names)
        assert mask.shape == (len(VIOLATION_NAMES),) and mask.dtype == np.bool_
        assert violation_names(mask) == tuple(n for n in VIOLATION_NAMES if n in names)
    with pytest.raises(ValueError, match="unknown violation 'speeding'"):
        violation_mask(("speeding",))
    with pytest.raises(ValueError, match="bool array of shape"):
        violation_names(np.zeros(len(VIOLATION_NAMES)))  # floats, not a mask
    with pytest.raises(ValueError, match="bool array of shape"):
        violation_names(np.zeros(3, dtype=bool))


def test_info_violation_mask_has_one_shape_on_every_step_and_reset() -> None:
    """Dataset recorders and vector envs stack every info entry: its shape must not vary."""
    env = gymnasium.make("TrajExt/LeaderFollow-v0")
    _, info = env.reset(seed=1)
    shapes = {info["violation_mask"].shape}
    rng = np.random.default_rng(1)
    rejected = 0
    for _ in range(60):
        _, _, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        shapes.add(info["violation_mask"].shape)
        assert info["violation_mask"].any() == info["restriction_failed"]
        rejected += info["restriction_failed"]
        if term or trunc:
            env.reset()
    assert shapes == {(len(VIOLATION_NAMES),)} and rejected > 0
    env.close()
