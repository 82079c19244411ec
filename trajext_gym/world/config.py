"""Validated configuration of the 2D world (arena, obstacles, leader, robot, sensors).

All lengths in metres, times in seconds, speeds in m/s, angles in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

__all__ = ["LEADER_MODELS", "OBSTACLE_KINDS", "WorldConfig"]

#: Motion models of the leader, in the order of ``WorldConfig.leader_model_probs``.
LEADER_MODELS: tuple[str, ...] = ("walk", "stop_and_go", "reversal")
#: Obstacle kinds, in the order of ``WorldConfig.obstacle_kind_probs``.
OBSTACLE_KINDS: tuple[str, ...] = ("box", "wall", "circle")


@dataclass(frozen=True)
class WorldConfig:
    """Parameters of :class:`trajext_gym.world.World` (frozen, validated on construction).

    The default task: a 16 m x 16 m arena; the leader walks at <= 0.3 m/s, the robot drives at
    <= 0.4 m/s and decides every 2 s, so an episode of 100-150 decisions (200-300 s) covers
    60-90 m of leader walking, several crossings of the arena.

    Attributes (units in brackets):
        arena_width, arena_height: interior of the arena [m], origin at the lower-left corner.
        wall_thickness: thickness of the arena's boundary walls [m] (outside the interior).
        level: 0 open field (no obstacles), 1 some obstacles, 2 cluttered (narrow passages).
        num_obstacles: obstacles to place for levels 0, 1, 2 (fewer may fit; never more).
        obstacle_gap: minimum free gap between the bounding circles of two obstacles, and between
            an obstacle's bounding circle and the arena walls, for levels 0, 1, 2 [m]. It must let
            the leader pass (> 2 * (leader_radius + leader_margin)): the free space stays connected.
        obstacle_kind_probs: probabilities of ("box", "wall", "circle") obstacles.
        box_size: (min, max) side length of a (rotated) box [m].
        wall_length: (min, max) length of an interior wall segment [m].
        wall_width: (min, max) thickness of an interior wall [m].
        circle_radius: (min, max) radius of a circular obstacle [m].
        placement_attempts: rejection-sampling attempts per obstacle wanted.
        robot_radius: radius of the robot disc [m].
        robot_start_distance: the robot starts this far behind the leader [m].
        robot_start_clearance: free margin around the robot's start disc [m].
        leader_radius: radius of the leader (a person) [m].
        leader_margin: extra clearance the leader keeps from obstacles and walls [m].
        leader_speed_min, leader_speed_max: walking speed range [m/s].
        leader_turn_max: largest heading change between two walking legs [rad].
        leader_leg_length: (min, max) length of a walking leg [m].
        leader_pause: (min, max) pause duration in stop-and-go [s].
        leader_reverse_length: (min, max) length walked back in a reversal [m].
        leader_model_probs: probabilities of the motion models ("walk", "stop_and_go",
            "reversal"), see :data:`LEADER_MODELS`.
        leader_mix: "per_leg" draws a motion model for every leg pattern, "per_episode" draws one
            at reset and keeps it.
        leader_substep: time grid of the leader positions returned by ``step_leader`` [s].
        leader_history: number of recent leader positions kept in ``leader.history``.
        leader_yield_margin: when given the robot's path, the leader does not step closer to the
            robot than ``robot_radius + leader_radius + leader_yield_margin`` (centre to
            centre) [m]; it waits instead.
        leader_yield_patience: after waiting this long in a row for the robot, the leader replans
            a leg away from it [s].
        lidar_rays: number of lidar rays (ray i at heading + 2 pi i / n).
        lidar_range: lidar maximum range [m]; ranges are clipped to it.
        sweep_tolerance: the collision sweep inflates the robot radius by at most this much to
            cover the deviation of the curve from its sampled chords [m]; a contact may thus be
            reported when the true clearance is below this tolerance, never missed.
        sweep_min_chords: least number of chords per sweep (sets the time resolution of the
            reported contact time).
        sweep_max_chords: cap on the chords per sweep (beyond it the inflation grows instead).
    """

    arena_width: float = 16.0
    arena_height: float = 16.0
    wall_thickness: float = 0.2
    level: int = 1
    num_obstacles: tuple[int, int, int] = (0, 10, 26)
    obstacle_gap: tuple[float, float, float] = (1.5, 1.5, 0.9)
    obstacle_kind_probs: tuple[float, float, float] = (0.5, 0.25, 0.25)
    box_size: tuple[float, float] = (0.4, 1.6)
    wall_length: tuple[float, float] = (1.5, 4.0)
    wall_width: tuple[float, float] = (0.1, 0.3)
    circle_radius: tuple[float, float] = (0.2, 0.7)
    placement_attempts: int = 60
    robot_radius: float = 0.2
    robot_start_distance: float = 1.0
    robot_start_clearance: float = 0.3
    leader_radius: float = 0.25
    leader_margin: float = 0.1
    leader_speed_min: float = 0.15
    leader_speed_max: float = 0.3
    leader_turn_max: float = math.pi / 3
    leader_leg_length: tuple[float, float] = (1.0, 4.0)
    leader_pause: tuple[float, float] = (2.0, 6.0)
    leader_reverse_length: tuple[float, float] = (0.8, 2.5)
    leader_model_probs: tuple[float, float, float] = (0.5, 0.3, 0.2)
    leader_mix: str = "per_leg"
    leader_substep: float = 0.1
    leader_history: int = 50
    leader_yield_margin: float = 0.3
    leader_yield_patience: float = 4.0
    lidar_rays: int = 32
    lidar_range: float = 5.0
    sweep_tolerance: float = 0.005
    sweep_min_chords: int = 8
    sweep_max_chords: int = 64

    # -- construction --------------------------------------------------------------------------
    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> WorldConfig:
        """Build a config from keyword arguments; an unknown key raises ``ValueError`` naming it."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(kwargs) - known)
        if unknown:
            raise ValueError(f"unknown WorldConfig key(s): {', '.join(unknown)}")
        return cls(**kwargs)

    def replace(self, **kwargs: Any) -> WorldConfig:
        """A copy with some fields changed (validated; unknown key -> ``ValueError``)."""
        merged = {f.name: getattr(self, f.name) for f in fields(self)}
        known = set(merged)
        unknown = sorted(set(kwargs) - known)
        if unknown:
            raise ValueError(f"unknown WorldConfig key(s): {', '.join(unknown)}")
        merged.update(kwargs)
        return WorldConfig(**merged)

    # -- validation ----------------------------------------------------------------------------
    def __post_init__(self) -> None:
        # normalise sequences to tuples (the dataclass is frozen)
        for name in (
            "num_obstacles",
            "obstacle_gap",
            "obstacle_kind_probs",
            "box_size",
            "wall_length",
            "wall_width",
            "circle_radius",
            "leader_leg_length",
            "leader_pause",
            "leader_reverse_length",
            "leader_model_probs",
        ):
            value = getattr(self, name)
            try:
                tup = tuple(value)
            except TypeError:
                raise ValueError(f"WorldConfig.{name} must be a sequence, got {value!r}") from None
            object.__setattr__(self, name, tup)

        def positive(name: str) -> None:
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not math.isfinite(v)
                or v <= 0
            ):
                raise ValueError(f"WorldConfig.{name} must be a finite number > 0, got {v!r}")

        def nonneg(name: str) -> None:
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not math.isfinite(v)
                or v < 0
            ):
                raise ValueError(f"WorldConfig.{name} must be a finite number >= 0, got {v!r}")

        def integer(name: str, minimum: int) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
                raise ValueError(f"WorldConfig.{name} must be an integer >= {minimum}, got {v!r}")

        def interval(name: str, allow_zero: bool = False) -> None:
            v = getattr(self, name)
            if len(v) != 2 or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                for x in v
            ):
                raise ValueError(
                    f"WorldConfig.{name} must be a (min, max) pair of finite numbers, got {v!r}"
                )
            lo, hi = v
            if (lo < 0 if allow_zero else lo <= 0) or hi < lo:
                raise ValueError(f"WorldConfig.{name} must satisfy 0 < min <= max, got {v!r}")

        def probs(name: str, n: int) -> None:
            v = getattr(self, name)
            if len(v) != n or not all(
                isinstance(x, (int, float))
                and not isinstance(x, bool)
                and math.isfinite(x)
                and x >= 0
                for x in v
            ):
                raise ValueError(
                    f"WorldConfig.{name} must be {n} finite probabilities >= 0, got {v!r}"
                )
            if abs(sum(v) - 1.0) > 1e-9:
                raise ValueError(f"WorldConfig.{name} must sum to 1, got {v!r} (sum {sum(v)})")

        for name in (
            "arena_width",
            "arena_height",
            "wall_thickness",
            "robot_radius",
            "robot_start_distance",
            "leader_radius",
            "leader_speed_min",
            "leader_speed_max",
            "leader_turn_max",
            "leader_substep",
            "lidar_range",
            "sweep_tolerance",
        ):
            positive(name)
        for name in (
            "robot_start_clearance",
            "leader_margin",
            "leader_yield_margin",
            "leader_yield_patience",
        ):
            nonneg(name)
        if self.level not in (0, 1, 2) or isinstance(self.level, bool):
            raise ValueError(f"WorldConfig.level must be 0, 1 or 2, got {self.level!r}")
        if len(self.num_obstacles) != 3 or not all(
            isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in self.num_obstacles
        ):
            raise ValueError(
                f"WorldConfig.num_obstacles must be 3 integers >= 0, got {self.num_obstacles!r}"
            )
        if len(self.obstacle_gap) != 3 or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            for x in self.obstacle_gap
        ):
            raise ValueError(
                f"WorldConfig.obstacle_gap must be 3 finite numbers, got {self.obstacle_gap!r}"
            )
        passage = 2.0 * (self.leader_radius + self.leader_margin)
        if self.obstacle_gap[self.level] <= passage:
            raise ValueError(
                f"WorldConfig.obstacle_gap[{self.level}] = {self.obstacle_gap[self.level]} m must exceed "
                f"the leader's passage width 2*(leader_radius+leader_margin) = {passage} m"
            )
        probs("obstacle_kind_probs", 3)
        probs("leader_model_probs", 3)
        for name in (
            "box_size",
            "wall_length",
            "wall_width",
            "circle_radius",
            "leader_leg_length",
            "leader_pause",
            "leader_reverse_length",
        ):
            interval(name)
        integer("placement_attempts", 1)
        integer("leader_history", 1)
        integer("lidar_rays", 1)
        integer("sweep_min_chords", 1)
        integer("sweep_max_chords", 1)
        if self.sweep_min_chords > self.sweep_max_chords:
            raise ValueError(
                f"WorldConfig.sweep_min_chords ({self.sweep_min_chords}) must be <= sweep_max_chords ({self.sweep_max_chords})"
            )
        if self.leader_speed_min > self.leader_speed_max:
            raise ValueError(
                f"WorldConfig.leader_speed_min ({self.leader_speed_min}) must be <= leader_speed_max ({self.leader_speed_max})"
            )
        if self.leader_mix not in ("per_leg", "per_episode"):
            raise ValueError(
                f"WorldConfig.leader_mix must be 'per_leg' or 'per_episode', got {self.leader_mix!r}"
            )
        need = 2.0 * (
            self.leader_radius + self.leader_margin + self.robot_start_distance + self.robot_radius
        )
        if min(self.arena_width, self.arena_height) <= need:
            raise ValueError(
                f"WorldConfig.arena_width/arena_height must exceed {need} m to fit the leader and the robot start"
            )

    # -- derived ------------------------------------------------------------------------------
    @property
    def obstacles_wanted(self) -> int:
        """Number of obstacles to place at this level."""
        return self.num_obstacles[self.level]

    @property
    def gap(self) -> float:
        """Minimum bounding-circle gap at this level [m]."""
        return float(self.obstacle_gap[self.level])
