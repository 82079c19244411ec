"""WorldConfig validation: bad values raise ValueError naming the field; state stays intact."""

import numpy as np
import pytest

from trajext_gym.world import World, WorldConfig


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"level": 3}, "level"),
        ({"robot_radius": -0.1}, "robot_radius"),
        ({"robot_radius": float("nan")}, "robot_radius"),
        ({"leader_speed_max": 0.0}, "leader_speed_max"),
        ({"leader_speed_min": 0.5}, "leader_speed_min"),
        ({"leader_model_probs": (0.5, 0.5, 0.5)}, "leader_model_probs"),
        ({"leader_model_probs": (1.0, 0.0)}, "leader_model_probs"),
        ({"obstacle_kind_probs": (-0.5, 1.0, 0.5)}, "obstacle_kind_probs"),
        ({"leader_mix": "sometimes"}, "leader_mix"),
        ({"lidar_rays": 0}, "lidar_rays"),
        ({"lidar_rays": 2.5}, "lidar_rays"),
        ({"box_size": (1.0, 0.5)}, "box_size"),
        ({"num_obstacles": (0, 1)}, "num_obstacles"),
        ({"obstacle_gap": (1.5, 1.5, 0.4), "level": 2}, "obstacle_gap"),
        ({"arena_width": 2.0}, "arena_width"),
        ({"sweep_tolerance": 0.0}, "sweep_tolerance"),
    ],
)
def test_bad_value_names_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        WorldConfig(**kwargs)


def test_unknown_key_is_an_error() -> None:
    with pytest.raises(ValueError, match="bogus"):
        WorldConfig.from_kwargs(bogus=1)
    with pytest.raises(ValueError, match="bogus"):
        World(bogus=1)
    with pytest.raises(ValueError, match="bogus"):
        WorldConfig().replace(bogus=1)


def test_replace_validates_and_keeps_original() -> None:
    cfg = WorldConfig()
    with pytest.raises(ValueError, match="level"):
        cfg.replace(level=7)
    assert cfg.level == 1
    assert cfg.replace(level=2).level == 2


def test_reset_with_bad_robot_start_keeps_previous_scene() -> None:
    world = World(level=1)
    world.reset(np.random.default_rng(3))
    before = (world.obstacles, world.robot_position.tolist(), world.leader.position.tolist())
    with pytest.raises(ValueError, match="robot_start"):
        world.reset(np.random.default_rng(4), robot_start=(0.05, 0.05))  # touches the arena wall
    with pytest.raises(ValueError, match="robot_start"):
        world.reset(np.random.default_rng(4), robot_start=(np.nan, 1.0))
    assert (
        world.obstacles,
        world.robot_position.tolist(),
        world.leader.position.tolist(),
    ) == before


def test_queries_before_reset_raise() -> None:
    with pytest.raises(ValueError, match="reset"):
        World().lidar((1.0, 1.0), 0.0)
