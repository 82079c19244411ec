"""Layouts per level: reproducible from the seed, obstacle counts, clear starts (pymunk checks)."""

import math

import numpy as np
import pymunk
import pytest

from trajext_gym.world import World
from trajext_gym.world.obstacles import CAT_OBSTACLE, CAT_WALL

SCENE = pymunk.ShapeFilter(mask=CAT_OBSTACLE | CAT_WALL)


def _scene_signature(world: World) -> tuple:
    shapes = []
    for s in world.space.shapes:
        if isinstance(s, pymunk.Poly):
            shapes.append(("poly", tuple(tuple(v) for v in s.get_vertices())))
        elif isinstance(s, pymunk.Segment):
            shapes.append(("seg", tuple(s.a), tuple(s.b), s.radius))
        else:
            shapes.append(("circle", tuple(s.offset), s.radius, tuple(s.body.position)))
    return tuple(shapes)


def _run(seed: int, level: int, steps: int = 30) -> tuple:
    world = World(level=level)
    world.reset(np.random.default_rng(seed))
    path = [world.step_leader(2.0)[1].copy() for _ in range(steps)]
    return _scene_signature(world), world.robot_position.tobytes(), np.concatenate(path).tobytes()


@pytest.mark.parametrize("level", [0, 1, 2])
def test_same_seed_same_world_bit_for_bit(level: int) -> None:
    assert _run(11, level) == _run(11, level)


@pytest.mark.parametrize("level", [1, 2])
def test_different_seeds_differ(level: int) -> None:
    a, b = _run(1, level, 5), _run(2, level, 5)
    assert a[0] != b[0]
    assert a[2] != b[2]


def test_obstacle_counts_by_level() -> None:
    for seed in range(6):
        counts = []
        for level in (0, 1, 2):
            world = World(level=level)
            world.reset(np.random.default_rng(seed))
            counts.append(len(world.obstacles))
        assert counts[0] == 0
        assert counts[1] > 0
        assert counts[2] > counts[1]


@pytest.mark.parametrize("level", [1, 2])
def test_obstacles_keep_the_gap(level: int) -> None:
    world = World(level=level)
    gap = world.config.obstacle_gap[level]
    w, h = world.arena
    for seed in range(5):
        world.reset(np.random.default_rng(seed))
        obs = world.obstacles
        for i, a in enumerate(obs):
            r = a.bounding_radius
            assert gap + r <= a.center[0] <= w - gap - r
            assert gap + r <= a.center[1] <= h - gap - r
            for b in obs[i + 1 :]:
                assert math.dist(a.center, b.center) >= r + b.bounding_radius + gap


@pytest.mark.parametrize("level", [0, 1, 2])
def test_robot_and_leader_start_clear(level: int) -> None:
    world = World(level=level)
    cfg = world.config
    for seed in range(8):
        world.reset(np.random.default_rng(seed))
        space = world.space
        r = world.robot_position
        lp = world.leader.position
        # pymunk as the judge: nothing within the robot radius + clearance
        assert (
            space.point_query_nearest(
                tuple(r), cfg.robot_radius + cfg.robot_start_clearance - 1e-9, SCENE
            )
            is None
        )
        assert (
            space.point_query_nearest(
                tuple(lp), cfg.leader_radius + cfg.leader_margin - 1e-9, SCENE
            )
            is None
        )
        assert math.dist(r, lp) == pytest.approx(cfg.robot_start_distance)
        assert world.line_of_sight(r, lp)
        assert not world.collides(r)


def test_robot_start_given_is_used() -> None:
    world = World(level=0)
    world.reset(np.random.default_rng(0), robot_start=(3.0, 4.0))
    assert world.robot_position.tolist() == [3.0, 4.0]
    assert math.dist(world.robot_position, world.leader.position) == pytest.approx(
        world.config.robot_start_distance
    )


def test_world_does_not_import_gymnasium_or_renderers() -> None:
    import subprocess
    import sys

    code = (
        "import sys, trajext_gym.world; "
        "print(','.join(m for m in ('gymnasium', 'torch', 'pygame', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
