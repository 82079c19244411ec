"""Validated configuration of the 2D world (arena, obstacles, leader, robot, sensors).

All lengths in metres, times in seconds, speeds in m/s, angles in radians. Every field has a
documented range (see :class:`WorldConfig`); the upper bounds lie well above realistic use and
keep the work of a reset and of a step bounded (the defaults reset in about 1 ms; with every
size at its bound at once, about 0.3 s and 75 MB at peak). A value of the wrong type, NaN, inf
or out of its range raises a one-line ``ValueError`` naming the field and the value; so does a
pair of fields that contradict each other (the message names both).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields
from typing import Any

__all__ = ["LEADER_MODELS", "MAX_ARENA_SIZE", "OBSTACLE_KINDS", "FieldChecker", "WorldConfig"]

#: Motion models of the leader, in the order of ``WorldConfig.leader_model_probs``.
LEADER_MODELS: tuple[str, ...] = ("walk", "stop_and_go", "reversal")
#: Obstacle kinds, in the order of ``WorldConfig.obstacle_kind_probs``.
OBSTACLE_KINDS: tuple[str, ...] = ("box", "wall", "circle")
#: Largest accepted arena side [m].
MAX_ARENA_SIZE = 100.0


def show(value: Any, limit: int = 60) -> str:
    """``repr(value)`` on one line, cut to about ``limit`` characters (for error messages)."""
    try:
        text = repr(value)
    except Exception:  # a hostile __repr__ must not hide the real error
        text = f"<{type(value).__name__}>"
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def interval_text(lo: float, hi: float, lo_open: bool = False) -> str:
    """``"(lo, hi]"`` or ``"[lo, hi]"`` with the numbers in short form."""
    return f"{'(' if lo_open else '['}{lo:.12g}, {hi:.12g}]"


def real_in(
    name: str, value: Any, lo: float, hi: float, unit: str = "", lo_open: bool = False
) -> float:
    """``value`` as a float if it is a real number (not a bool) within ``lo..hi``; otherwise a
    ``ValueError`` naming ``name`` (the full name, e.g. ``"WorldConfig.arena_width"``)."""
    v: float | None = None
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        try:
            v = float(value)
        except (OverflowError, ValueError, TypeError):
            v = None
    ok = v is not None and math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        where = interval_text(lo, hi, lo_open) + (f" {unit}" if unit else "")
        raise ValueError(f"{name} must be a finite real number in {where}, got {show(value)}")
    assert v is not None
    return v


def int_in(name: str, value: Any, lo: int, hi: int) -> int:
    """``value`` as an int if it is an integer (not a bool, not a float) within ``lo..hi``;
    otherwise a ``ValueError`` naming ``name``."""
    if (
        not isinstance(value, numbers.Integral)
        or isinstance(value, bool)
        or not lo <= int(value) <= hi
    ):
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {show(value)}")
    return int(value)


class FieldChecker:
    """Checks and normalises the fields of a frozen dataclass in place, from its
    ``__post_init__``: each method validates one field (a ``ValueError`` naming
    ``prefix + name``) and stores the normalised value (a float, an int, a tuple)."""

    def __init__(self, obj: Any, prefix: str = "") -> None:
        self.obj = obj
        self.prefix = prefix

    def put(self, name: str, value: Any) -> None:
        """Set field ``name`` (the dataclass is frozen)."""
        object.__setattr__(self.obj, name, value)

    def real(self, name: str, lo: float, hi: float, unit: str, lo_open: bool = False) -> float:
        """A real number in ``lo..hi`` (:func:`real_in`)."""
        value = real_in(self.prefix + name, getattr(self.obj, name), lo, hi, unit, lo_open)
        self.put(name, value)
        return value

    def integer(self, name: str, lo: int, hi: int) -> int:
        """An integer in ``[lo, hi]`` (:func:`int_in`)."""
        value = int_in(self.prefix + name, getattr(self.obj, name), lo, hi)
        self.put(name, value)
        return value

    def sequence(self, name: str, length: int) -> tuple[Any, ...]:
        """The field as a tuple of ``length`` items (not stored)."""
        value = getattr(self.obj, name)
        tup: tuple[Any, ...] | None = None
        if not isinstance(value, (str, bytes, dict)):
            try:
                tup = tuple(value)
            except TypeError:
                tup = None
        if tup is None or len(tup) != length:
            raise ValueError(
                f"{self.prefix}{name} must be a sequence of {length} numbers, got {show(value)}"
            )
        return tup

    def integers(self, name: str, length: int, lo: int, hi: int) -> tuple[int, ...]:
        """A tuple of ``length`` integers in ``[lo, hi]``."""
        items = self.sequence(name, length)
        out = tuple(int_in(f"{self.prefix}{name}[{i}]", x, lo, hi) for i, x in enumerate(items))
        self.put(name, out)
        return out

    def reals(
        self, name: str, length: int, lo: float, hi: float, unit: str, lo_open: bool = False
    ) -> tuple[float, ...]:
        """A tuple of ``length`` real numbers in ``lo..hi``."""
        items = self.sequence(name, length)
        out = tuple(
            real_in(f"{self.prefix}{name}[{i}]", x, lo, hi, unit, lo_open)
            for i, x in enumerate(items)
        )
        self.put(name, out)
        return out

    def pair(self, name: str, hi: float, unit: str) -> None:
        """A ``(min, max)`` pair in ``(0, hi]`` with ``min <= max``."""
        lo_v, hi_v = self.reals(name, 2, 0.0, hi, unit, lo_open=True)
        if lo_v > hi_v:
            raise ValueError(
                f"{self.prefix}{name} must be a (min, max) pair with min <= max, "
                f"got {show(getattr(self.obj, name))}"
            )

    def probs(self, name: str) -> None:
        """Three probabilities that sum to 1."""
        v = self.reals(name, 3, 0.0, 1.0, "")
        if abs(sum(v) - 1.0) > 1e-9:
            raise ValueError(f"{self.prefix}{name} must sum to 1, got {v!r} (sum {sum(v)})")


@dataclass(frozen=True)
class WorldConfig:
    """Parameters of :class:`trajext_gym.world.World` (frozen, validated on construction).

    The default task: a 16 m x 16 m arena; the leader walks at <= 0.3 m/s, the robot drives at
    <= 0.4 m/s and decides every 2 s, so an episode of 100-150 decisions (200-300 s) covers
    60-90 m of leader walking, several crossings of the arena.

    Attributes (units and accepted ranges in brackets; a pair ``(min, max)`` needs
    ``min <= max`` and both in the range; numpy scalars are accepted and stored as int/float):
        arena_width, arena_height: interior of the arena [m, <= 100], origin at the lower-left
            corner; each must exceed 2 * (leader_radius + leader_margin + robot_start_distance
            + robot_radius) to fit the leader and the robot start.
        wall_thickness: thickness of the arena's boundary walls [m, (0, 10]] (outside the interior).
        level: 0 open field (no obstacles), 1 some obstacles, 2 cluttered (narrow passages); an int.
        num_obstacles: obstacles to place for levels 0, 1, 2 [ints in [0, 200]] (fewer may fit;
            never more).
        obstacle_gap: minimum free gap between the bounding circles of two obstacles, and between
            an obstacle's bounding circle and the arena walls, for levels 0, 1, 2 [m, [0, 100]].
            The gap of ``level`` must let the leader pass (> 2 * (leader_radius +
            leader_margin)): the free space stays connected.
        obstacle_kind_probs: probabilities of ("box", "wall", "circle") obstacles (>= 0, sum 1).
        box_size: (min, max) side length of a (rotated) box [m, (0, 100]].
        wall_length: (min, max) length of an interior wall segment [m, (0, 100]].
        wall_width: (min, max) thickness of an interior wall [m, (0, 100]].
        circle_radius: (min, max) radius of a circular obstacle [m, (0, 100]].
        placement_attempts: rejection-sampling attempts per obstacle wanted [int, [1, 1000]]
            (with 200 obstacles: 200k candidates, about 0.15 s per reset at worst).
        robot_radius: radius of the robot disc [m, (0, 5]].
        robot_start_distance: the robot starts this far behind the leader, centre to centre
            [m, (0, 50]]; must exceed robot_radius + leader_radius (else the robot starts in
            contact with the leader).
        robot_start_clearance: free margin around the robot's start disc [m, [0, 10]].
        leader_radius: radius of the leader (a person) [m, (0, 5]].
        leader_margin: extra clearance the leader keeps from obstacles and walls [m, [0, 10]].
        leader_speed_min, leader_speed_max: walking speed range [m/s, (0, 10]], min <= max.
        leader_turn_max: largest heading change between two walking legs [rad, (0, pi]].
        leader_leg_length: (min, max) length of a walking leg [m, (0, 100]]; a leg must last at
            least one substep: min / leader_speed_max >= leader_substep (this bounds the legs
            planned per step).
        leader_pause: (min, max) pause duration in stop-and-go [s, (0, 1e6]].
        leader_reverse_length: (min, max) length walked back in a reversal [m, (0, 100]]; as
            for the legs, min / leader_speed_max >= leader_substep.
        leader_model_probs: probabilities of the motion models ("walk", "stop_and_go",
            "reversal"), see :data:`LEADER_MODELS` (>= 0, sum 1).
        leader_mix: "per_leg" draws a motion model for every leg pattern, "per_episode" draws one
            at reset and keeps it.
        leader_substep: time grid of the leader positions returned by ``step_leader``
            [s, [0.001, 10]] (the environment also caps the substeps per decision period).
        leader_history: number of recent leader positions kept in ``leader.history``
            [int, [1, 100000]].
        leader_yield_margin: when given the robot's path, the leader does not step closer to the
            robot than ``robot_radius + leader_radius + leader_yield_margin`` (centre to
            centre) [m, [0, 10]]; it waits instead.
        leader_yield_patience: after waiting this long in a row for the robot, the leader replans
            a leg away from it [s, [0, 1e6]] (1e6: in effect never).
        lidar_rays: number of lidar rays (ray i at heading + 2 pi i / n) [int, [1, 1024]].
        lidar_range: lidar maximum range [m, (0, arena diagonal]]; ranges are clipped to it.
        sweep_tolerance: the collision sweep inflates the robot radius by at most this much to
            cover the deviation of the curve from its sampled chords [m, (0, 0.1]]; a contact may
            thus be reported when the true clearance is below this tolerance, never missed.
        sweep_min_chords: least number of chords per sweep (sets the time resolution of the
            reported contact time) [int, [1, 1024]].
        sweep_max_chords: cap on the chords per sweep (beyond it the inflation grows instead)
            [int, [1, 1024]], >= sweep_min_chords.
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
        check = FieldChecker(self, "WorldConfig.")
        if (
            not isinstance(self.level, numbers.Integral)
            or isinstance(self.level, bool)
            or int(self.level) not in (0, 1, 2)
        ):
            raise ValueError(f"WorldConfig.level must be the int 0, 1 or 2, got {show(self.level)}")
        check.put("level", int(self.level))
        self._check_scene(check)
        self._check_leader(check)
        self._check_sensing(check)
        self._check_fields_agree()

    def _check_scene(self, check: FieldChecker) -> None:
        """The arena, the obstacles and the robot's start."""
        check.real("arena_width", 0.0, MAX_ARENA_SIZE, "m", lo_open=True)
        check.real("arena_height", 0.0, MAX_ARENA_SIZE, "m", lo_open=True)
        check.real("wall_thickness", 0.0, 10.0, "m", lo_open=True)
        check.integers("num_obstacles", 3, 0, 200)
        check.reals("obstacle_gap", 3, 0.0, 100.0, "m")
        check.probs("obstacle_kind_probs")
        check.probs("leader_model_probs")
        for name in ("box_size", "wall_length", "wall_width", "circle_radius"):
            check.pair(name, 100.0, "m")
        check.integer("placement_attempts", 1, 1000)
        check.real("robot_radius", 0.0, 5.0, "m", lo_open=True)
        check.real("robot_start_distance", 0.0, 50.0, "m", lo_open=True)
        check.real("robot_start_clearance", 0.0, 10.0, "m")

    def _check_leader(self, check: FieldChecker) -> None:
        """The leader's body, motion models and yielding."""
        check.real("leader_radius", 0.0, 5.0, "m", lo_open=True)
        check.real("leader_margin", 0.0, 10.0, "m")
        check.real("leader_speed_min", 0.0, 10.0, "m/s", lo_open=True)
        check.real("leader_speed_max", 0.0, 10.0, "m/s", lo_open=True)
        check.real("leader_turn_max", 0.0, math.pi, "rad", lo_open=True)
        check.pair("leader_leg_length", 100.0, "m")
        check.pair("leader_pause", 1e6, "s")
        check.pair("leader_reverse_length", 100.0, "m")
        if not isinstance(self.leader_mix, str) or self.leader_mix not in (
            "per_leg",
            "per_episode",
        ):
            raise ValueError(
                f"WorldConfig.leader_mix must be 'per_leg' or 'per_episode', got {show(self.leader_mix)}"
            )
        check.real("leader_substep", 0.001, 10.0, "s")
        check.integer("leader_history", 1, 100_000)
        check.real("leader_yield_margin", 0.0, 10.0, "m")
        check.real("leader_yield_patience", 0.0, 1e6, "s")

    def _check_sensing(self, check: FieldChecker) -> None:
        """The lidar and the collision sweep."""
        check.integer("lidar_rays", 1, 1024)
        diagonal = math.hypot(MAX_ARENA_SIZE, MAX_ARENA_SIZE)
        check.real("lidar_range", 0.0, diagonal, "m", lo_open=True)
        check.real("sweep_tolerance", 0.0, 0.1, "m", lo_open=True)
        check.integer("sweep_min_chords", 1, 1024)
        check.integer("sweep_max_chords", 1, 1024)

    def _check_fields_agree(self) -> None:
        """Cross-field checks; each message names the fields and their values."""
        passage = 2.0 * (self.leader_radius + self.leader_margin)
        if self.obstacle_gap[self.level] <= passage:
            raise ValueError(
                f"WorldConfig.obstacle_gap[{self.level}] = {self.obstacle_gap[self.level]} m must exceed "
                f"the leader's passage width 2*(leader_radius+leader_margin) = {passage} m"
            )
        if self.sweep_min_chords > self.sweep_max_chords:
            raise ValueError(
                f"WorldConfig.sweep_min_chords ({self.sweep_min_chords}) must be <= sweep_max_chords ({self.sweep_max_chords})"
            )
        if self.leader_speed_min > self.leader_speed_max:
            raise ValueError(
                f"WorldConfig.leader_speed_min ({self.leader_speed_min}) must be <= leader_speed_max ({self.leader_speed_max})"
            )
        contact = self.robot_radius + self.leader_radius
        if self.robot_start_distance <= contact:
            raise ValueError(
                f"WorldConfig.robot_start_distance ({self.robot_start_distance} m) must exceed "
                f"robot_radius + leader_radius ({contact} m), or the robot starts in contact "
                "with the leader"
            )
        need = 2.0 * (
            self.leader_radius + self.leader_margin + self.robot_start_distance + self.robot_radius
        )
        if min(self.arena_width, self.arena_height) <= need:
            raise ValueError(
                f"WorldConfig.arena_width/arena_height ({self.arena_width} m x {self.arena_height} m) "
                f"must exceed {need} m to fit the leader and the robot start"
            )
        diagonal = math.hypot(self.arena_width, self.arena_height)
        if self.lidar_range > diagonal:
            raise ValueError(
                f"WorldConfig.lidar_range ({self.lidar_range} m) must be <= the arena diagonal "
                f"hypot(arena_width, arena_height) = {diagonal:.6g} m (no ray is longer)"
            )
        for name in ("leader_leg_length", "leader_reverse_length"):
            shortest = getattr(self, name)[0]
            if shortest / self.leader_speed_max < self.leader_substep:
                raise ValueError(
                    f"WorldConfig.{name}[0] ({shortest} m) / leader_speed_max "
                    f"({self.leader_speed_max} m/s) must be >= leader_substep "
                    f"({self.leader_substep} s): a leg must last at least one substep"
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
