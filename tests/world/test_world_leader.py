"""The leader: obstacle-free, in the arena, below max speed; pauses and reversals happen."""

import itertools
import math

import numpy as np
import pymunk
import pytest

from trajext_gym.world import World
from trajext_gym.world.obstacles import CAT_OBSTACLE, CAT_WALL, thick_segment_query

SCENE = pymunk.ShapeFilter(mask=CAT_OBSTACLE | CAT_WALL)
ONE_HOT = {"walk": (1.0, 0.0, 0.0), "stop_and_go": (0.0, 1.0, 0.0), "reversal": (0.0, 0.0, 1.0)}


def _walk(
    model: str, level: int, seed: int, steps: int
) -> tuple[World, np.ndarray, np.ndarray, list[bool]]:
    world = World(level=level, leader_model_probs=ONE_HOT[model], leader_mix="per_episode")
    world.reset(np.random.default_rng(seed))
    times = [np.array([0.0])]
    pos = [world.leader.position[None, :]]
    standing = []
    for _ in range(steps):
        t, p = world.step_leader(2.0)
        times.append(t)
        pos.append(p)
        standing.append(world.leader.is_standing)
    return world, np.concatenate(times), np.concatenate(pos), standing


@pytest.mark.parametrize("model", ["walk", "stop_and_go", "reversal"])
@pytest.mark.parametrize("level", [1, 2])
def test_leader_never_overlaps_obstacles(model: str, level: int) -> None:
    for seed in range(2):
        world, times, pos, _ = _walk(model, level, seed, 150)
        cfg = world.config
        space = world.space
        w, h = world.arena
        r = cfg.leader_radius
        assert np.all(pos >= r) and np.all(pos[:, 0] <= w - r) and np.all(pos[:, 1] <= h - r)
        for a, b in itertools.pairwise(pos):
            # the leader moves straight between substeps (legs are straight): a thick segment
            # query at the leader's radius covers every intermediate position
            assert thick_segment_query(space, tuple(a), tuple(b), r, SCENE) is None
        speeds = np.linalg.norm(np.diff(pos, axis=0), axis=1) / np.diff(times)
        assert speeds.max() <= cfg.leader_speed_max * (1 + 1e-9)
        assert speeds.max() > 0.5 * cfg.leader_speed_min  # it actually walks


def test_leader_mixture_per_leg_stays_clear() -> None:
    world = World(level=2)
    world.reset(np.random.default_rng(5))
    space = world.space
    prev = world.leader.position
    models = set()
    for _ in range(300):
        _, p = world.step_leader(2.0)
        models.add(world.leader.model)
        for a, b in zip(np.vstack([prev, p[:-1]]), p, strict=True):
            assert (
                thick_segment_query(space, tuple(a), tuple(b), world.config.leader_radius, SCENE)
                is None
            )
        prev = p[-1]
    assert models == {"walk", "stop_and_go", "reversal"}


def test_stop_and_go_pauses_for_seconds() -> None:
    world, _, pos, standing = _walk("stop_and_go", 1, 3, 100)
    assert any(standing) and not all(standing)
    still = np.linalg.norm(np.diff(pos, axis=0), axis=1) < 1e-12
    # longest run of zero motion, in seconds
    best = run = 0
    for s in still:
        run = run + 1 if s else 0
        best = max(best, run)
    assert best * world.config.leader_substep >= world.config.leader_pause[0] - 1e-9
    _, _, _, walk_standing = _walk("walk", 1, 3, 100)
    assert not any(walk_standing)


def test_heading_follows_motion_and_holds_while_standing() -> None:
    world = World(level=1, leader_model_probs=ONE_HOT["stop_and_go"], leader_mix="per_episode")
    world.reset(np.random.default_rng(8))
    seen_standing = False
    for _ in range(100):
        world.step_leader(2.0)
        leader = world.leader
        if leader.is_standing:
            seen_standing = True
            np.testing.assert_array_equal(leader.velocity, [0.0, 0.0])
        else:
            assert leader.heading == pytest.approx(
                math.atan2(leader.velocity[1], leader.velocity[0])
            )
        moved = np.diff(leader.history[-21:], axis=0)
        moved = moved[np.linalg.norm(moved, axis=1) > 1e-9]
        if leader.is_standing and moved.shape[0]:
            # the heading kept while standing is that of the last displacement
            assert leader.heading == pytest.approx(math.atan2(moved[-1, 1], moved[-1, 0]))
    assert seen_standing


def _sharp_turns(pos: np.ndarray) -> int:
    v = np.diff(pos, axis=0)
    moving = v[np.linalg.norm(v, axis=1) > 1e-9]
    u = moving / np.linalg.norm(moving, axis=1, keepdims=True)
    # heading change of more than ~143 degrees between successive substeps (a leg junction)
    return int(np.sum(np.einsum("ij,ij->i", u[:-1], u[1:]) < -0.8))


def test_reversal_walks_back() -> None:
    _, _, pos, _ = _walk("reversal", 0, 4, 100)
    _, _, walk_pos, _ = _walk("walk", 0, 4, 100)
    reversals = _sharp_turns(pos)
    # 200 s of walking, legs of 1-4 m at <= 0.3 m/s: a reversal every other leg
    assert reversals >= 5
    # steady walking turns by <= leader_turn_max unless a wall forces a wider search
    assert _sharp_turns(walk_pos) < reversals / 2


def test_open_field_walk_turns_are_bounded_away_from_walls() -> None:
    cfg_turn = World().config.leader_turn_max
    _, _, pos, _ = _walk("walk", 0, 7, 10)  # 20 s from the start point: far from the walls
    v = np.diff(pos, axis=0)
    u = v / np.linalg.norm(v, axis=1, keepdims=True)
    assert np.einsum("ij,ij->i", u[:-1], u[1:]).min() >= math.cos(cfg_turn) - 1e-9


def test_position_at_matches_returned_substeps() -> None:
    world = World(level=1)
    world.reset(np.random.default_rng(0))
    prev = world.leader.position.copy()
    half = 0.5 * world.config.leader_substep
    reach = world.config.leader_speed_max * half * (1 + 1e-9)
    for _ in range(20):
        t, p = world.step_leader(2.0)
        assert t.shape == (20,) and p.shape == (20, 2)
        np.testing.assert_allclose(world.leader.position_at(t), p, atol=1e-12)
        np.testing.assert_allclose(world.leader.position, p[-1])
        assert world.time == pytest.approx(t[-1])
        # half a substep before the first new substep: within half a substep's walk at the
        # maximum speed of both neighbouring substep positions
        mid = world.leader.position_at(t[0] - half)
        assert mid.shape == (2,)
        assert np.linalg.norm(mid - prev) <= reach and np.linalg.norm(mid - p[0]) <= reach
        prev = p[-1].copy()
    with pytest.raises(ValueError, match="last advance"):
        world.leader.position_at(world.time + 1.0)
    hist = world.leader.history
    assert hist.shape == (world.config.leader_history, 2)
    np.testing.assert_allclose(hist[-20:], p)


@pytest.mark.parametrize("duration", [0.0, -2.0, 0.05, float("nan")])
def test_bad_duration(duration: float) -> None:
    world = World(level=0)
    world.reset(np.random.default_rng(0))
    before = world.leader.position.copy()
    with pytest.raises(ValueError, match="duration"):
        world.step_leader(duration)
    assert world.time == 0.0
    np.testing.assert_array_equal(world.leader.position, before)


def test_leader_contact_and_distance() -> None:
    world = World(level=0)
    world.reset(np.random.default_rng(0))
    lp = world.leader.position
    dx = np.array([1.0, 0.0])
    reach = world.config.robot_radius + world.config.leader_radius
    assert world.leader_distance() == pytest.approx(world.config.robot_start_distance)
    assert world.leader_contact(lp + (reach - 1e-6) * dx)
    assert not world.leader_contact(lp + (reach + 1e-6) * dx)
    far = np.tile(lp + 3.0 * dx, (3, 1))
    near = far.copy()
    near[1] = lp
    leaders = np.tile(lp, (3, 1))
    assert not world.leader_contact(far, leaders)
    assert world.leader_contact(near, leaders)
