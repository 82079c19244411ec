"""Behaviour of LeaderFollowEnv: Algorithm 1's step semantics, actions, rewards, termination."""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence

from trajext_gym.core.extender import ExtenderState
from trajext_gym.envs import (
    REWARD_TERMS,
    VIOLATION_NAMES,
    LeaderFollowEnv,
    RewardWeights,
    violation_names,
)
from trajext_gym.envs._kernels import _acceleration

ID = "TrajExt/LeaderFollow-v0"


def _step_until_moving(env: LeaderFollowEnv, feasible: Any, rng: np.random.Generator) -> None:
    """Take accepted steps until the robot is in EXECUTE with a non-zero junction velocity."""
    for _ in range(20):
        a = feasible(env, rng)
        assert a is not None, "no feasible action found"
        _, _, term, _, info = env.step(a)
        assert not term
        assert info["accepted"]
        v = env._require().velocity(env._require().t)
        if env._require().state is ExtenderState.EXECUTE and np.hypot(*v) > 0.02:
            return
    raise AssertionError("robot never started moving")


# -- actions ---------------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [[np.nan, 0.0], [0.0, np.inf], [-np.inf, 1.0]])
def test_non_finite_action_raises_and_leaves_state_unchanged(
    make_env: Any, bad: list[float]
) -> None:
    a, b = make_env(seed=4), make_env(seed=4)
    good = np.array([0.3, 0.1], dtype=np.float32)
    a.step(good)
    b.step(good)
    with pytest.raises(ValueError, match="finite"):
        a.step(np.array(bad, dtype=np.float32))
    with pytest.raises(ValueError, match="finite"):
        a.check_waypoint(np.array(bad))
    with pytest.raises(ValueError, match="finite"):
        a.check_waypoints(np.array([good, bad]))
    with pytest.raises(ValueError, match="finite"):
        a.action_to_waypoint(np.array(bad))
    # the failed calls changed nothing: both envs continue identically
    for _ in range(3):
        ra, rb = a.step(good), b.step(good)
        assert data_equivalence(ra, rb, exact=True)


@pytest.mark.parametrize("shape", [(3,), (1,), (2, 2)])
def test_wrongly_shaped_action_raises(make_env: Any, shape: tuple[int, ...]) -> None:
    env = make_env()
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(shape, dtype=np.float32))


def test_every_action_container_gives_the_same_episode(make_env: Any) -> None:
    """float32 arrays, float64 arrays, lists, tuples and int arrays are the
    same action: the same floats reach the env, the same episode follows."""
    rng = np.random.default_rng(3)
    acts = rng.uniform(-1.3, 1.3, (12, 2)).astype(np.float32)
    acts[3] = [1.0, 0.0]  # one that int arrays represent exactly
    forms = (
        lambda x: x,
        lambda x: x.astype(np.float64),
        lambda x: x.tolist(),
        lambda x: tuple(x.tolist()),
    )
    runs = []
    for form in forms:
        env = make_env(seed=8)
        runs.append([env.step(form(a)) for a in acts])
    for other in runs[1:]:
        assert data_equivalence(runs[0], other, exact=True)
    a, b = make_env(seed=8), make_env(seed=8)
    assert data_equivalence(a.step(np.array([1, 0])), b.step(np.array([1.0, 0.0])), exact=True)


def test_out_of_range_actions_are_clipped(make_env: Any) -> None:
    a, b = make_env(seed=2), make_env(seed=2)
    big = np.array([3.0, -7.0], dtype=np.float32)
    edge = np.array([1.0, -1.0], dtype=np.float32)
    np.testing.assert_array_equal(a.action_to_waypoint(big), b.action_to_waypoint(edge))
    ra, rb = a.step(big), b.step(edge)
    assert data_equivalence(ra, rb, exact=True)
    np.testing.assert_array_equal(ra[0][a.obs_layout["prev_action"]], edge)


def test_zero_action_designates_the_anchor_and_mapping_round_trips(
    make_env: Any, feasible: Any
) -> None:
    env = make_env(seed=1)
    rng = np.random.default_rng(0)
    _step_until_moving(env, feasible, rng)
    np.testing.assert_allclose(env.action_to_waypoint(np.zeros(2)), env.anchor, atol=1e-12)
    for a in rng.uniform(-1, 1, size=(10, 2)):
        wp = env.action_to_waypoint(a)
        np.testing.assert_allclose(env.waypoint_to_action(wp), a, atol=1e-6)
    # the waypoint is anchor + R(heading) S a: x of the action is along the heading
    h = env.heading
    d = env.action_to_waypoint(np.array([1.0, 0.0])) - env.anchor
    np.testing.assert_allclose(d, env.config.action_scale * np.array([math.cos(h), math.sin(h)]))


def test_observation_only_target_to_action_matches_the_world_frame_mapping(
    make_env: Any, feasible: Any
) -> None:
    env = make_env(seed=6)
    rng = np.random.default_rng(1)
    _step_until_moving(env, feasible, rng)
    obs = env._observe()
    p, h = env.robot_position, env.heading
    target_rf = np.array([0.4, -0.2])  # robot frame [m]
    c, s = math.cos(h), math.sin(h)
    target_world = p + np.array(
        [c * target_rf[0] - s * target_rf[1], s * target_rf[0] + c * target_rf[1]]
    )
    act = env.codec.target_to_action(obs, target_rf)
    # float32 observation: the anchor is known to ~1e-7 of the reach
    np.testing.assert_allclose(env.action_to_waypoint(act), target_world, atol=1e-5)
    decoded = env.codec.decode(obs)
    np.testing.assert_allclose(
        np.hypot(*decoded["leader_position"]), np.hypot(*(env.world.leader.position - p)), atol=1e-5
    )


# -- config ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"bogus": 1}, "bogus"),
        ({"dt": -1.0}, "dt"),
        ({"m": 0}, "m"),
        ({"v_max": float("nan")}, "v_max"),
        ({"objective": "fastest"}, "objective"),
        ({"reward": {"alive": 0.0}}, "alive"),
        ({"reward": {"bogus": 1.0}}, "bogus"),
        ({"lidar_rays": 0}, "lidar_rays"),
        ({"stop_action": 1}, "stop_action"),
        ({"follow_distance": 0.3}, "follow_distance"),
        ({"leader_speed_max": 0.5, "leader_speed_min": 0.1}, "leader_speed_max"),
        ({"world": {"level": 2}}, "level"),
        ({"dt": 0.25}, "leader_substep"),
    ],
)
def test_bad_config_raises_a_value_error_naming_it(kwargs: dict[str, Any], needle: str) -> None:
    with pytest.raises(ValueError, match=needle):
        gymnasium.make(ID, **kwargs)


def test_config_is_applied_at_construction() -> None:
    env = gymnasium.make(ID, lidar_rays=8, stop_action=True, m=3, n=6, reward={"collision": 5.0})
    raw = env.unwrapped
    assert raw.action_space.shape == (3,)
    lid = raw.obs_layout["lidar"]
    assert lid.stop - lid.start == 8
    assert raw.obs_layout["waypoints"].stop - raw.obs_layout["waypoints"].start == 2
    assert raw.config.reward == RewardWeights(collision=5.0)
    obs, _ = env.reset(seed=0)
    assert obs.shape == raw.observation_space.shape
    assert raw.world.config.lidar_rays == 8


def test_a_ready_config_object_is_accepted_and_level_conflicts_are_reported() -> None:
    from trajext_gym.envs.config import LeaderFollowConfig

    cfg = LeaderFollowConfig(level=2, follow_distance=1.5)
    env = gymnasium.make("TrajExt/LeaderFollowCluttered-v0", config=cfg, lost_time=30.0)
    raw = env.unwrapped
    assert raw.config.follow_distance == 1.5 and raw.config.lost_time == 30.0
    assert raw.config.world_config.level == 2
    with pytest.raises(ValueError, match="conflicts"):
        gymnasium.make(ID, config=cfg)


def test_obs_layout_partitions_the_observation(make_env: Any) -> None:
    env = make_env(lidar_rays=16, m=3, n=6, stop_action=True)
    covered = np.zeros(env.observation_space.shape[0], dtype=int)
    for sl in env.obs_layout.values():
        covered[sl] += 1
    assert np.all(covered == 1)


# -- Algorithm 1 step semantics -------------------------------------------------------------
def test_accepted_step_keeps_position_and_velocity_continuous(make_env: Any, feasible: Any) -> None:
    env = make_env(seed=3)
    rng = np.random.default_rng(3)
    _step_until_moving(env, feasible, rng)
    ext = env._require()
    old = ext.current_segment
    t0 = ext.t
    a = feasible(env, rng)
    assert a is not None
    _, _, _, _, info = env.step(a)
    assert info["accepted"]
    new = ext.current_segment
    assert new is not old and new.t0 == pytest.approx(t0)
    np.testing.assert_allclose(new.position(t0), old.position(t0), atol=1e-9)
    np.testing.assert_allclose(new.velocity(t0), old.velocity(t0), atol=1e-9)
    assert np.hypot(*new.velocity(t0)) > 0.02  # a real (moving) junction
    # the carried-over waypoint (the old stop point) is kept at its time
    np.testing.assert_allclose(new.position(old.t_end), old.end_position, atol=1e-9)
    np.testing.assert_allclose(new.end_position, info["waypoint"], atol=1e-9)


def test_infeasible_waypoint_is_rejected_with_the_reason_and_the_penalty(make_env: Any) -> None:
    env = make_env(seed=0)
    # from rest, a restart to sqrt(2) * action_scale (1.13 m) in 4 s needs more than v_max
    a = np.array([1.0, 1.0], dtype=np.float32)
    chk = env.check_waypoint(a)
    assert not chk.ok and "speed" in chk.violations
    assert chk.check is not None and chk.check.max_speed > env.config.v_max
    _, reward, term, _, info = env.step(a)
    assert not term
    assert info["restriction_failed"] and not info["accepted"]
    assert violation_names(info["violation_mask"]) == chk.violations
    assert info["violation_mask"].shape == (len(VIOLATION_NAMES),)
    assert info["rewards"]["rejection"] == -env.config.reward.rejection
    assert info["cost"] == 1.0
    assert set(info["rewards"]) == set(REWARD_TERMS)
    assert reward == pytest.approx(sum(info["rewards"].values()))


def test_rejections_stop_the_robot_at_the_segment_end_and_a_later_waypoint_restarts(
    make_env: Any, feasible: Any
) -> None:
    env = make_env(seed=5)
    rng = np.random.default_rng(5)
    _step_until_moving(env, feasible, rng)
    ext = env._require()
    stop_point = ext.stop_position
    stop_time = ext.stop_time
    infeasible = np.array([-1.0, 1.0], dtype=np.float32)  # far behind and to the side
    assert not env.check_waypoint(infeasible).ok
    positions = []
    for _ in range(3):
        _, _, term, _, info = env.step(infeasible)
        assert not term
        assert info["restriction_failed"]
        assert info["state"] == "STOP"
        positions.append(env.robot_position)
    # m = 2: the current segment ends one Δt after the first rejection: standing from then on
    assert ext.t >= stop_time
    assert info["stopped"]
    for p in positions:
        np.testing.assert_allclose(p, stop_point, atol=1e-9)
    np.testing.assert_allclose(ext.velocity(ext.t), 0.0, atol=1e-12)
    np.testing.assert_allclose(ext.velocity(stop_time), 0.0, atol=1e-9)
    if not env.world.leader.is_standing:
        assert info["rewards"]["stop"] == -env.config.reward.stop
    # a later accepted waypoint restarts from rest at the stop point
    a = feasible(env, rng)
    assert a is not None
    t_restart = ext.t
    _, _, _, _, info = env.step(a)
    assert info["accepted"] and info["state"] == "EXECUTE"
    seg = ext.current_segment
    assert seg.t0 == pytest.approx(t_restart)
    np.testing.assert_allclose(seg.position(t_restart), stop_point, atol=1e-9)
    np.testing.assert_allclose(seg.velocity(t_restart), 0.0, atol=1e-9)


def test_with_m3_a_rejection_coasts_to_the_stop_point(make_env: Any, feasible: Any) -> None:
    env = make_env(seed=2, m=3, n=6)
    rng = np.random.default_rng(2)
    _step_until_moving(env, feasible, rng)
    ext = env._require()
    stop_point, stop_time = ext.stop_position, ext.stop_time
    infeasible = np.array([-1.0, -1.0], dtype=np.float32)
    _, _, _, _, info = env.step(infeasible)
    assert info["restriction_failed"] and not info["stopped"]  # still driving to the stop point
    assert env.check_waypoint(np.zeros(2)).violations == ("coasting",)
    _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    # coasting: no candidate exists, the action is ignored without a rejection penalty
    assert info["coasting"] and not info["accepted"] and not info["restriction_failed"]
    assert not info["violation_mask"].any() and info["rewards"]["rejection"] == 0.0
    assert ext.t >= stop_time - 1e-9 and info["stopped"]
    np.testing.assert_allclose(env.robot_position, stop_point, atol=1e-9)


def test_voluntary_stop_action_stops_without_penalty(make_env: Any, feasible: Any) -> None:
    env = make_env(seed=8, stop_action=True)
    rng = np.random.default_rng(8)
    _step_until_moving(env, feasible, rng)
    stop_point = env.anchor
    assert env.check_waypoint(np.array([0.0, 0.0, 1.0])).stop
    _, _, _, _, info = env.step(np.array([0.5, 0.5, 1.0], dtype=np.float32))
    assert info["voluntary_stop"] and not info["restriction_failed"]
    assert info["rewards"]["rejection"] == 0.0 and info["cost"] == 0.0
    assert info["costs"] == {"contact": 0.0, "rejection": 0.0, "stop": 1.0}
    assert info["state"] == "STOP" and info["stopped"]
    np.testing.assert_allclose(env.robot_position, stop_point, atol=1e-9)


# -- what-if queries ---------------------------------------------------------------------------
def test_check_waypoint_predicts_step_and_changes_nothing(make_env: Any) -> None:
    a, b = make_env(seed=9), make_env(seed=9)
    rng = np.random.default_rng(9)
    seen_ok = seen_bad = False
    for _ in range(40):
        act = rng.uniform(-0.7, 0.7, 2).astype(np.float32)
        for probe in rng.uniform(-1, 1, size=(5, 2)):
            a.check_waypoint(probe)
        a.check_waypoints(rng.uniform(-1, 1, size=(16, 2)))
        chk = a.check_waypoint(act)
        ra, rb = a.step(act), b.step(act)
        assert data_equivalence(ra, rb, exact=True)
        info = ra[4]
        assert info["accepted"] == chk.ok
        assert violation_names(info["violation_mask"]) == chk.violations
        seen_ok |= chk.ok
        seen_bad |= not chk.ok
        if ra[2] or ra[3]:
            break
    assert seen_ok and seen_bad


@pytest.mark.parametrize("stop_action", [False, True])
def test_check_waypoints_matches_check_waypoint(
    make_env: Any, feasible: Any, stop_action: bool
) -> None:
    env = make_env(ID, seed=12, stop_action=stop_action)
    rng = np.random.default_rng(12)
    dim = env.config.action_dim
    for phase in range(2):  # at rest (restart candidates), then moving (extensions)
        if phase == 1:
            _step_until_moving(env, feasible, rng)
        acts = rng.uniform(-1.2, 1.2, size=(48, dim))
        batch = env.check_waypoints(acts)
        assert len(batch) == 48 and batch.violation_mask.shape == (48, len(VIOLATION_NAMES))
        for i, act in enumerate(acts):
            single = env.check_waypoint(act)
            assert batch.ok[i] == single.ok
            assert batch.violations(i) == single.violations
            assert batch.stop[i] == single.stop
            np.testing.assert_allclose(batch.waypoints[i], single.waypoint, atol=1e-12)
        assert batch.ok.any() and (~batch.ok).any()


def test_sweep_rejects_waypoints_into_obstacles(make_env: Any) -> None:
    """In the cluttered level some waypoints are rejected by the sweep alone."""
    env = make_env("TrajExt/LeaderFollowCluttered-v0", seed=0)
    rng = np.random.default_rng(0)
    found = False
    for _ in range(30):
        acts = rng.uniform(-0.8, 0.8, size=(128, 2))
        batch = env.check_waypoints(acts)
        col = VIOLATION_NAMES.index("collision")
        if batch.violation_mask[:, col].any():
            i = int(np.flatnonzero(batch.violation_mask[:, col])[0])
            single = env.check_waypoint(acts[i])
            assert single.violations == ("collision",)
            assert env.world.sweep(single.segment) is not None
            found = True
            break
        ok = np.flatnonzero(batch.ok)
        if ok.size == 0:
            env.step(np.zeros(2, dtype=np.float32))
        else:
            _, _, term, trunc, _ = env.step(acts[ok[0]].astype(np.float32))
            if term or trunc:
                env.reset(seed=int(rng.integers(1000)))
    assert found


# -- safety and termination ------------------------------------------------------------------
def test_accepted_segments_never_pass_through_obstacles(make_env: Any, feasible: Any) -> None:
    """Dense pymunk point queries along every accepted segment of a random rollout."""
    env = make_env("TrajExt/LeaderFollowCluttered-v0", seed=21)
    rng = np.random.default_rng(21)
    r = env.world.robot_radius
    checked = 0
    for _ in range(80):
        a = feasible(env, rng)
        if a is None:
            a = rng.uniform(-1, 1, 2).astype(np.float32)
        _, _, term, trunc, info = env.step(a)
        if info["accepted"]:
            seg = env._require().current_segment
            for p in seg.position(np.linspace(seg.t0, seg.t_end, 120)):
                assert not env.world.collides_pymunk(p, r)
            checked += 1
        assert info["collision_with"] in ("", "leader")
        if term or trunc:
            env.reset(seed=int(rng.integers(10_000)))
    assert checked > 20


def _pursue_leader(env: LeaderFollowEnv, steps: int) -> dict[str, Any]:
    """Designate the leader's position itself (projected into the feasible part if needed)."""
    info: dict[str, Any] = {}
    for _ in range(steps):
        target = env.world.leader.position
        a = env.waypoint_to_action(target)
        for shrink in (1.0, 0.8, 0.6, 0.4, 0.2):
            if env.check_waypoint(a * shrink).ok:
                a = a * shrink
                break
        _, _, term, trunc, info = env.step(a)
        if term or trunc:
            return {"terminated": term, **info}
    return {"terminated": False, **info}


def test_driving_into_the_leader_terminates_with_a_collision(make_env: Any) -> None:
    env = make_env("TrajExt/LeaderFollowOpen-v0", seed=1)
    for seed in range(2, 8):  # aiming at the leader itself ends in contact (a few seeds suffice)
        out = _pursue_leader(env, 100)
        if out["terminated"]:
            break
        env.reset(seed=seed)
    assert out["terminated"] and out["collision"] and out["collision_with"] == "leader"
    # the contact is real: centres closer than the two radii somewhere in the last step
    w = env.world
    ext = env._require()
    times = np.linspace(ext.t - env.config.dt, ext.t, 21)
    gap = np.hypot(*(env._positions(times) - w.leader.position_at(times)).T).min()
    assert gap < w.config.robot_radius + w.config.leader_radius
    assert out["rewards"]["collision"] == -env.config.reward.collision
    assert out["rewards"]["alive"] == 0.0 and out["cost"] == 1.0
    assert not out["is_success"]


def test_without_the_sweep_driving_into_a_wall_terminates(make_env: Any) -> None:
    """collision_check=False: only the restrictions are checked; the wall contact ends it."""
    kw = {"level": 2}
    with_sweep = make_env("TrajExt/LeaderFollowCluttered-v0", seed=4, **kw)
    without = make_env("TrajExt/LeaderFollowCluttered-v0", seed=4, collision_check=False, **kw)
    forward = np.array([0.55, 0.0], dtype=np.float32)  # feasible by the restrictions when cruising
    hit: dict[str, Any] | None = None
    swept_rejects = 0
    for _ in range(150):
        _, _, term, _, info = without.step(forward)
        _, _, t2, _, i2 = with_sweep.step(forward)
        swept_rejects += "collision" in violation_names(i2["violation_mask"])
        assert i2["collision_with"] in ("", "leader")
        if t2:
            with_sweep.reset(seed=4)
        if term:
            hit = info
            break
    assert hit is not None and hit["collision"]
    assert hit["collision_with"] in ("box", "wall", "circle", "arena")
    assert hit["rewards"]["collision"] == -without.config.reward.collision
    assert swept_rejects > 0


def test_losing_the_leader_terminates(make_env: Any) -> None:
    env = make_env("TrajExt/LeaderFollowOpen-v0", seed=3, lost_distance=2.0)
    stay = np.array([-1.0, 1.0], dtype=np.float32)  # always infeasible: the robot stays put
    for _ in range(200):
        _, _, term, _, info = env.step(stay)
        if term:
            break
    assert term and info["leader_lost"] and not info["collision"]
    assert info["distance_to_leader"] > 2.0
    assert info["rewards"]["leader_lost"] == -env.config.reward.leader_lost


# -- rewards -------------------------------------------------------------------------------------
def test_reward_terms_sum_to_the_reward_and_carrying_on_never_costs(
    make_env: Any, feasible: Any
) -> None:
    env = make_env(seed=14)
    rng = np.random.default_rng(14)
    n = 0
    for _ in range(150):
        a = feasible(env, rng) if rng.random() < 0.6 else None
        if a is None:
            a = rng.uniform(-1, 1, 2).astype(np.float32)
        obs, reward, term, _, info = env.step(a)
        assert env.observation_space.contains(obs)
        assert set(info["rewards"]) == set(REWARD_TERMS)
        assert reward == pytest.approx(sum(info["rewards"].values()), abs=1e-12)
        assert 0.0 <= info["rewards"]["tracking"] <= env.config.reward.tracking
        if term:
            assert reward < 0.0
            env.reset(seed=int(rng.integers(1000)))
        else:
            assert reward >= 0.0
        n += 1
    assert n == 150


def test_reward_weights_must_make_carrying_on_worth_it() -> None:
    with pytest.raises(ValueError, match="alive"):
        RewardWeights(alive=0.1, rejection=0.1, stop=0.1, smoothness=0.0)
    with pytest.raises(ValueError, match="collision"):
        RewardWeights(collision=-1.0)


def test_fast_kinematics_agree_with_the_extenders_trajectory(make_env: Any, feasible: Any) -> None:
    """The env reads positions from the last segment; the extender's piecewise trajectory agrees."""
    env = make_env(seed=17)
    rng = np.random.default_rng(17)
    for i in range(60):
        ext = env._require()  # a new extender after every reset
        a = feasible(env, rng) if i % 3 else rng.uniform(-1, 1, 2).astype(np.float32)
        if a is None:
            a = np.zeros(2, dtype=np.float32)
        t0 = ext.t
        _, _, term, trunc, _ = env.step(a)
        times = np.linspace(t0, ext.t, 7)
        np.testing.assert_allclose(env._positions(times), ext.position(times), atol=1e-12)
        np.testing.assert_allclose(env._vel, ext.velocity(ext.t), atol=1e-12)
        np.testing.assert_allclose(env.robot_position, ext.position(ext.t), atol=1e-12)
        assert env.world.time == pytest.approx(ext.t)  # the leader's clock and the robot's
        np.testing.assert_allclose(env.world.robot_position, env.robot_position, atol=1e-12)
        if term or trunc:
            env.reset(seed=i)


def test_the_docstring_observation_table_matches_obs_layout(make_env: Any) -> None:
    """The class docstring documents the default layout: keep the two in sync."""
    import re

    env = make_env()
    rows = re.findall(
        r"^\s*\|\s*(\d+)(?:-(\d+))?\s*\|\s*(\w+)\s*\|", LeaderFollowEnv.__doc__ or "", re.M
    )
    documented = {name: slice(int(a), int(b or a) + 1) for a, b, name in rows}
    assert documented == env.obs_layout
    assert sum(sl.stop - sl.start for sl in documented.values()) == env.observation_space.shape[0]


def test_config_round_trips_through_its_json_dict() -> None:
    import json

    from trajext_gym.envs.config import LeaderFollowConfig

    cfg = LeaderFollowConfig.from_kwargs(lidar_rays=16, m=3, n=6, reward={"stop": 0.05})
    data = json.loads(json.dumps(cfg.to_dict()))
    assert LeaderFollowConfig.from_kwargs(**data) == cfg


def test_huge_finite_actions_are_clipped_not_rejected(make_env: Any) -> None:
    env = make_env(seed=0)
    np.testing.assert_array_equal(
        env.action_to_waypoint(np.array([1e308, 1e308])), env.action_to_waypoint(np.ones(2))
    )


def test_compiled_acceleration_matches_the_segment(make_env: Any, feasible: Any) -> None:
    env = make_env(seed=7)
    rng = np.random.default_rng(7)
    _step_until_moving(env, feasible, rng)
    seg = env.extender.current_segment
    for t in np.linspace(seg.t0, seg.t_end, 5):
        np.testing.assert_allclose(
            _acceleration(seg.coeffs, float(t) - seg.t0), seg.acceleration(t), atol=1e-12
        )
