"""Repeated lidar and line-of-sight queries (a robot standing still asks the same thing every
step; an earlier version remembered the last answer, the compiled kernels made that pointless):
a repeat must give what a fresh world computes bit for bit, must follow the scene (a reset
builds a new one), and must not be corrupted through the returned array."""

import numpy as np

from trajext_gym.world import Obstacle, World

P = (3.0, 3.0)


def _scene(obstacles: list[Obstacle]) -> World:
    world = World(level=1)
    world.reset(np.random.default_rng(0), robot_start=(1.0, 1.0), obstacles=obstacles)
    return world


LAYOUT_A = [Obstacle("circle", (5.0, 3.0), 0.0, (1.0, 1.0))]
LAYOUT_B = [Obstacle("circle", (3.0, 5.5), 0.0, (1.0, 1.0))]


def test_repeated_lidar_equals_a_fresh_world_bit_for_bit() -> None:
    world = _scene(LAYOUT_A)
    first = world.lidar(P, 0.3)
    again = world.lidar(P, 0.3)
    fresh = _scene(LAYOUT_A).lidar(P, 0.3)
    assert again.tobytes() == fresh.tobytes() == first.tobytes()
    assert again is not first


def test_lidar_follows_a_reset_to_another_layout() -> None:
    world = _scene(LAYOUT_A)
    ranges_a = world.lidar(P, 0.0)
    world.reset(np.random.default_rng(0), robot_start=(1.0, 1.0), obstacles=LAYOUT_B)
    ranges_b = world.lidar(P, 0.0)
    assert ranges_b.tobytes() == _scene(LAYOUT_B).lidar(P, 0.0).tobytes()
    assert not np.array_equal(ranges_a, ranges_b)  # the obstacle moved: the rays see it elsewhere


def test_lidar_is_not_corrupted_through_the_returned_array() -> None:
    world = _scene(LAYOUT_A)
    out = world.lidar(P, 1.0)
    expected = out.copy()
    out[:] = -1.0
    assert world.lidar(P, 1.0).tobytes() == expected.tobytes()


def test_lidar_signed_zero_headings_agree_with_a_fresh_world() -> None:
    world = _scene(LAYOUT_A)
    pos = world.lidar(P, 0.0)
    neg = world.lidar(P, -0.0)
    assert neg.tobytes() == _scene(LAYOUT_A).lidar(P, -0.0).tobytes()
    np.testing.assert_allclose(neg, pos, rtol=0.0, atol=1e-12)


def test_line_of_sight_follows_the_scene() -> None:
    world = _scene(LAYOUT_A)
    a, b = (3.0, 3.0), (7.0, 3.0)  # through the disc of layout A, clear in layout B
    assert world.line_of_sight(a, b) is False
    assert world.line_of_sight(a, b) is False
    world.reset(np.random.default_rng(0), robot_start=(1.0, 1.0), obstacles=LAYOUT_B)
    assert world.line_of_sight(a, b) is True
    assert world.line_of_sight(a, b) == world.line_of_sight_pymunk(a, b)
