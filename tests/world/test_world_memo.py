"""The lidar and line-of-sight answers are remembered for a repeated query (a robot standing
still asks the same thing every step): the remembered answer must be the one a fresh world
computes, must follow the scene (a reset builds a new one) and must not be corrupted through
the returned array."""

from typing import Any

import numpy as np
import pytest

from trajext_gym.world import Obstacle, World
from trajext_gym.world.obstacles import Geometry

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


def test_lidar_memo_follows_a_reset_to_another_layout() -> None:
    world = _scene(LAYOUT_A)
    ranges_a = world.lidar(P, 0.0)
    world.reset(np.random.default_rng(0), robot_start=(1.0, 1.0), obstacles=LAYOUT_B)
    ranges_b = world.lidar(P, 0.0)
    assert ranges_b.tobytes() == _scene(LAYOUT_B).lidar(P, 0.0).tobytes()
    assert not np.array_equal(ranges_a, ranges_b)  # the obstacle moved: the rays see it elsewhere


def test_lidar_memo_is_not_corrupted_through_the_returned_array() -> None:
    world = _scene(LAYOUT_A)
    out = world.lidar(P, 1.0)
    expected = out.copy()
    out[:] = -1.0
    assert world.lidar(P, 1.0).tobytes() == expected.tobytes()


def test_lidar_memo_tells_signed_zero_headings_apart(monkeypatch: pytest.MonkeyPatch) -> None:
    # the ranges at 0.0 and -0.0 come out the same here, so comparing them cannot tell whether
    # the memo keys on the exact float: count the ray casts instead (a memo hit casts nothing)
    casts: list[float] = []
    original = Geometry.cast_fan_t

    def counting(self: Geometry, *args: Any, **kw: Any) -> Any:
        casts.append(1.0)
        return original(self, *args, **kw)

    monkeypatch.setattr(Geometry, "cast_fan_t", counting)
    world = _scene(LAYOUT_A)
    world.lidar(P, 0.0)
    world.lidar(P, 0.0)
    assert len(casts) == 1  # the repeat was answered from the memo
    neg = world.lidar(P, -0.0)
    assert len(casts) == 2  # -0.0 is another heading: cast afresh
    assert neg.tobytes() == _scene(LAYOUT_A).lidar(P, -0.0).tobytes()


def test_line_of_sight_memo_follows_the_scene() -> None:
    world = _scene(LAYOUT_A)
    a, b = (3.0, 3.0), (7.0, 3.0)  # through the disc of layout A, clear in layout B
    assert world.line_of_sight(a, b) is False
    assert world.line_of_sight(a, b) is False
    world.reset(np.random.default_rng(0), robot_start=(1.0, 1.0), obstacles=LAYOUT_B)
    assert world.line_of_sight(a, b) is True
    assert world.line_of_sight(a, b) == world.line_of_sight_pymunk(a, b)
