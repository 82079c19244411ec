"""WorldConfig validation: bad values (wrong type, out of range, contradicting another field)
raise a one-line ValueError naming the field; state stays intact."""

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
        # an int field given a float or a bool; a level that is not an int
        ({"level": 1.0}, "level"),
        ({"level": True}, "level"),
        ({"level": "1"}, "level"),
        ({"num_obstacles": (0, 10.0, 26)}, "num_obstacles"),
        ({"placement_attempts": 60.0}, "placement_attempts"),
        ({"leader_history": True}, "leader_history"),
        # upper bounds (sizes that would take GBs or seconds per reset)
        ({"arena_width": 1e9}, "arena_width"),
        ({"arena_height": 3000.0}, "arena_height"),
        ({"arena_width": 10**400}, "arena_width"),
        ({"num_obstacles": (0, 10**9, 26)}, "num_obstacles"),
        ({"placement_attempts": 10**6}, "placement_attempts"),
        ({"lidar_rays": 10**7}, "lidar_rays"),
        ({"leader_history": 10**9}, "leader_history"),
        ({"sweep_max_chords": 10**9}, "sweep_max_chords"),
        ({"leader_substep": 1e-9}, "leader_substep"),
        ({"leader_turn_max": 7.0}, "leader_turn_max"),
        ({"leader_pause": (1.0, 1e9)}, "leader_pause"),
        ({"obstacle_gap": (-1.0, 1.5, 0.9)}, "obstacle_gap"),
        ({"box_size": (0.4, float("inf"))}, "box_size"),
        ({"circle_radius": "ab"}, "circle_radius"),
        ({"wall_length": (1.0, 2.0, 3.0)}, "wall_length"),
        ({"leader_mix": ["per_leg"]}, "leader_mix"),
    ],
)
def test_bad_value_names_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field) as info:
        WorldConfig(**kwargs)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "names"),
    [
        ({"robot_start_distance": 0.4}, ("robot_start_distance", "robot_radius", "leader_radius")),
        ({"lidar_range": 30.0}, ("lidar_range", "arena_width", "arena_height")),
        ({"leader_leg_length": (1e-9, 1e-9)}, ("leader_leg_length", "leader_substep")),
        (
            {"leader_reverse_length": (0.01, 1.0), "leader_speed_max": 0.3},
            ("leader_reverse_length", "leader_speed_max", "leader_substep"),
        ),
    ],
)
def test_contradicting_fields_name_both(kwargs: dict, names: tuple[str, ...]) -> None:
    with pytest.raises(ValueError) as info:
        WorldConfig(**kwargs)
    for name in names:
        assert name in str(info.value), (name, str(info.value))


def test_level_float_is_refused_by_the_world_too() -> None:
    with pytest.raises(ValueError, match="level"):
        World(level=1.0)


def test_numpy_scalars_are_stored_as_python_numbers() -> None:
    cfg = WorldConfig(
        level=np.int64(2),
        lidar_rays=np.int32(16),
        arena_width=np.float32(20.0),
        num_obstacles=np.array([0, 5, 7]),
    )
    assert type(cfg.level) is int and type(cfg.lidar_rays) is int
    assert type(cfg.arena_width) is float and cfg.arena_width == 20.0
    assert cfg.num_obstacles == (0, 5, 7) and all(type(x) is int for x in cfg.num_obstacles)


def test_the_largest_arena_is_accepted() -> None:
    cfg = WorldConfig(arena_width=100.0, arena_height=100.0, lidar_range=141.0)
    world = World(cfg)
    world.reset(np.random.default_rng(0))
    assert world.lidar(world.robot_position, 0.0).shape == (cfg.lidar_rays,)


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
