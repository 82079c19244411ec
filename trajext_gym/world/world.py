"""The 2D world: a pymunk space with a walled arena, static obstacles, the leader and the robot.

The scene (:class:`~trajext_gym.world.obstacles.Obstacle` list, arena, leader, robot) is a
pymunk space (``world.space``, built on first use). The per-step queries (sweep, lidar, line of
sight, collides, the leader's clear-path check) run on a compiled copy of the same geometry
(:class:`~trajext_gym.world.obstacles.Geometry`); ``*_pymunk`` twins answer the same questions
with pymunk queries, and the tests check that both agree. The leader's clear-path check gives
pymunk's own verdicts, Chipmunk's blind spot included (a disc moving along a thick segment's
extension into its rounded end is not a contact for Chipmunk), and asks pymunk itself about the
legs within 1e-7 m of a contact.

Kinematic bodies do not collide with static shapes in Chipmunk, so nothing here relies on
contact callbacks: collisions are found with queries.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pymunk
from numpy.typing import ArrayLike, NDArray

from trajext_gym._portable import unit_vectors
from trajext_gym.core.polynomial import PolySegment
from trajext_gym.world._kernels import CLEAR, UNSURE, thick_segment_verdict
from trajext_gym.world.config import WorldConfig
from trajext_gym.world.leader import Leader
from trajext_gym.world.obstacles import (
    ARENA,
    CAT_LEADER,
    CAT_OBSTACLE,
    CAT_ROBOT,
    CAT_WALL,
    Geometry,
    Obstacle,
    add_to_space,
    generate_layout,
    segment_shapes,
    thick_segment_query,
)

__all__ = ["SweepHit", "World"]

FloatArray = NDArray[np.float64]

_SCENE_FILTER = pymunk.ShapeFilter(mask=CAT_OBSTACLE | CAT_WALL)
_OBSTACLE_FILTER = pymunk.ShapeFilter(mask=CAT_OBSTACLE)
_START_TRIES = 2000
#: the compiled leg check's margin [m]: legs decided closer than this to a contact go to pymunk
_LEG_MARGIN = 1e-7


@dataclass(frozen=True)
class SweepHit:
    """The first contact found by :meth:`World.sweep`.

    Attributes:
        t: absolute time [s] up to which the disc is provably clear; the contact lies within
            one sampling chord after it (a conservative, earliest estimate).
        point: robot centre on the curve at ``t`` [m], shape ``(2,)``.
        what: ``"box"``, ``"wall"``, ``"circle"`` or ``"arena"``.
        obstacle: index into :attr:`World.obstacles`, ``-1`` for the arena boundary.
    """

    t: float
    point: FloatArray
    what: str
    obstacle: int


def _as_point(value: ArrayLike, name: str) -> FloatArray:
    p = np.asarray(value, dtype=np.float64)
    if p.shape != (2,):
        raise ValueError(f"{name} must have shape (2,), got {p.shape}")
    if not (math.isfinite(p[0]) and math.isfinite(p[1])):
        raise ValueError(f"{name} must be finite, got {p.tolist()}")
    return p


class World:
    """The scene: arena, obstacles, leader and robot, with collision and sensor queries.

    Args:
        config: a :class:`WorldConfig` (default one if None).
        **overrides: fields to change in ``config`` (unknown key -> ``ValueError``).

    Call :meth:`reset` before anything else. Time starts at 0 at reset and advances with
    :meth:`step_leader`. Randomness: the generator given to :meth:`reset` builds the layout, places
    leader and robot, and is stored for the leader's later legs (``step_leader`` may pass another,
    which replaces it).
    """

    def __init__(self, config: WorldConfig | None = None, **overrides: Any) -> None:
        cfg = config if config is not None else WorldConfig()
        if not isinstance(cfg, WorldConfig):
            raise ValueError(f"config must be a WorldConfig, got {type(cfg).__name__}")
        if overrides:
            cfg = cfg.replace(**overrides)
        self.config = cfg
        n = cfg.lidar_rays
        self._ray_angles = 2.0 * math.pi * np.arange(n, dtype=np.float64) / n
        self._ray_units = unit_vectors(self._ray_angles)
        self._ray_deltas = cfg.lidar_range * self._ray_units
        self._space: pymunk.Space | None = None
        self._shape_index_map: dict[pymunk.Shape, int] = {}
        self._leader_body: pymunk.Body | None = None
        self._leader_shape: pymunk.Circle | None = None
        self._robot_body: pymunk.Body | None = None
        self._robot_shape: pymunk.Circle | None = None
        self._geometry: Geometry | None = None
        self._obstacles: list[Obstacle] = []
        self._segments = np.zeros((0, 5))  # the scene's pymunk Segment shapes (segment_shapes)
        self._robot_position = np.zeros(2)
        self._dirty = True
        self._leader: Leader | None = None

    # -- building -------------------------------------------------------------------------------
    def reset(
        self,
        rng: np.random.Generator,
        robot_start: ArrayLike | None = None,
        obstacles: list[Obstacle] | None = None,
    ) -> None:
        """Build a new layout from ``rng`` and place the leader and the robot.

        Insertion order into the pymunk space is fixed (arena walls, obstacles in generation
        order, leader, robot), so a seed reproduces the scene bit for bit (pymunk issue #181).
        Without ``robot_start`` the leader is placed at a random free point facing a random
        heading and the robot ``robot_start_distance`` behind it; with ``robot_start`` the robot
        is put there (``ValueError`` if it lacks ``robot_start_clearance``; the previous scene
        is then kept) and the leader ahead of it. The robot always sees the leader at start.
        ``obstacles`` replaces the generated layout by a given one (scripted scenes, tests); it
        must lie inside the arena.
        """
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        cfg = self.config
        start = None if robot_start is None else _as_point(robot_start, "robot_start")
        if obstacles is None:
            obstacles = generate_layout(cfg, rng)
        else:
            obstacles = list(obstacles)
            for i, ob in enumerate(obstacles):
                if not isinstance(ob, Obstacle) or ob.kind not in ("box", "wall", "circle"):
                    raise ValueError(
                        f"obstacles[{i}] must be an Obstacle of kind box/wall/circle, got {ob!r}"
                    )
                c = np.asarray(ob.center, dtype=np.float64)
                if not (np.all(np.isfinite(c)) and min(ob.size) > 0 and math.isfinite(ob.angle)):
                    raise ValueError(
                        f"obstacles[{i}] has a non-finite centre/angle or a size <= 0: {ob!r}"
                    )
        geometry = Geometry(obstacles, cfg.arena_width, cfg.arena_height)
        need_robot = cfg.robot_radius + cfg.robot_start_clearance
        need_leader = cfg.leader_radius + cfg.leader_margin + 1e-6
        if start is not None:
            d, _ = geometry.clearance(start[None, :])
            if d[0] < need_robot:
                raise ValueError(
                    f"robot_start {start.tolist()} has clearance {d[0]:.3f} m, needs robot_radius + "
                    f"robot_start_clearance = {need_robot:.3f} m"
                )
        leader_pos, heading, robot_pos = self._place(rng, geometry, start, need_robot, need_leader)

        self._drop_space()  # the new scene's pymunk space is built on first use (space)
        self._geometry = geometry
        self._obstacles = obstacles
        self._segments = segment_shapes(obstacles, cfg)
        self._robot_position = robot_pos.copy()
        leg_check = (*geometry._kernel_tables, self._segments, _LEG_MARGIN)
        leader = Leader(cfg, self._leader_clear, leg_check)
        leader.reset(leader_pos, heading, rng, time=0.0)
        self._leader = leader
        self._dirty = True

    def _place(
        self,
        rng: np.random.Generator,
        geometry: Geometry,
        start: FloatArray | None,
        need_robot: float,
        need_leader: float,
    ) -> tuple[FloatArray, float, FloatArray]:
        cfg = self.config
        w, h = cfg.arena_width, cfg.arena_height
        dist = cfg.robot_start_distance
        for _ in range(_START_TRIES):
            u = rng.random(3)
            heading = 2.0 * math.pi * float(u[2])
            direction = np.array([math.cos(heading), math.sin(heading)])
            if start is None:
                leader = np.array(
                    [
                        need_leader + (w - 2 * need_leader) * float(u[0]),
                        need_leader + (h - 2 * need_leader) * float(u[1]),
                    ]
                )
                robot = leader - dist * direction
            else:
                robot = start
                leader = start + dist * direction
            pts = np.stack([leader, robot])
            d, _ = geometry.clearance(pts)
            if d[0] < need_leader or d[1] < need_robot:
                continue
            if not self._los(geometry, robot, leader):
                continue
            return leader, heading, robot
        raise ValueError(
            "could not place the leader and the robot with the required clearance; "
            "lower robot_start_clearance/robot_start_distance or the obstacle count"
        )

    def _leader_clear(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        """True if the leader's disc grown by its margin moves from ``a`` to ``b`` [m] touching
        nothing, as pymunk's thick-segment query answers it.

        One compiled call decides it (:func:`~trajext_gym.world._kernels.thick_segment_verdict`:
        Chipmunk's query semantics on the same shapes, with a margin of 1e-7 m); the pymunk
        query itself answers only the legs within that margin of a contact, so the leader's
        paths are those of the pymunk query bit for bit.
        """
        geom = self._geometry
        assert geom is not None
        r = self.config.leader_radius + self.config.leader_margin
        ax, ay = a
        bx, by = b
        verdict = thick_segment_verdict(
            *geom._kernel_tables, self._segments, ax, ay, bx, by, r, _LEG_MARGIN
        )
        if verdict != UNSURE:
            return verdict == CLEAR
        space = self._scene_space()  # (the leader's first legs are planned at reset)
        return thick_segment_query(space, (ax, ay), (bx, by), r, _SCENE_FILTER) is None

    # -- accessors --------------------------------------------------------------------------------
    def _require(self) -> Geometry:
        if self._geometry is None:
            raise ValueError("World.reset(rng) must be called first")
        return self._geometry

    @property
    def space(self) -> pymunk.Space:
        """The pymunk space, with the leader and robot bodies moved to their current positions.

        Built on first use after each :meth:`reset` (the arena walls, the obstacles in list
        order, the leader, the robot: a fixed insertion order, so a scene is the same space
        whenever it is built; pymunk issue #181); nothing in a step needs it.
        """
        self._require()
        space = self._scene_space()
        assert self._leader is not None
        assert self._leader_body is not None and self._robot_body is not None
        if self._dirty:
            lp = self._leader.position
            self._leader_body.position = (float(lp[0]), float(lp[1]))
            self._leader_body.velocity = (
                float(self._leader.velocity[0]),
                float(self._leader.velocity[1]),
            )
            rp = self._robot_position
            self._robot_body.position = (float(rp[0]), float(rp[1]))
            space.reindex_shapes_for_body(self._leader_body)
            space.reindex_shapes_for_body(self._robot_body)
            self._dirty = False
        return space

    def _scene_space(self) -> pymunk.Space:
        """The pymunk space for queries of the static scene (built if needed; the two bodies
        are not moved: usable while the leader is being placed)."""
        if self._space is None:
            self._build_space()
        assert self._space is not None
        return self._space

    def _build_space(self) -> None:
        """Build the pymunk space of the current scene (see :attr:`space`)."""
        cfg = self.config
        space = pymunk.Space()
        shapes = add_to_space(space, self._obstacles, cfg)
        leader_body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        leader_shape = pymunk.Circle(leader_body, cfg.leader_radius)
        leader_shape.filter = pymunk.ShapeFilter(categories=CAT_LEADER)
        robot_body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        robot_shape = pymunk.Circle(robot_body, cfg.robot_radius)
        robot_shape.filter = pymunk.ShapeFilter(categories=CAT_ROBOT)
        space.add(leader_body, leader_shape)
        space.add(robot_body, robot_shape)
        self._space = space
        # keyed by the shape objects (identity hash), not id(): a deep copy or a pickle of the
        # world maps its copied shapes consistently
        self._shape_index_map = {sh: i - 4 if i >= 4 else ARENA for i, sh in enumerate(shapes)}
        self._leader_body, self._leader_shape = leader_body, leader_shape
        self._robot_body, self._robot_shape = robot_body, robot_shape
        self._dirty = True  # (the bodies are moved to the leader and the robot by space)

    def _drop_space(self) -> None:
        """Forget the pymunk space (a new scene's is built on first use)."""
        self._space = None
        self._shape_index_map = {}
        self._leader_body = self._leader_shape = self._robot_body = self._robot_shape = None

    @property
    def geometry(self) -> Geometry:
        """The compiled-kernel copy of the obstacle geometry."""
        return self._require()

    @property
    def obstacles(self) -> list[Obstacle]:
        """Obstacle descriptions (kind, centre, angle, size) in insertion order."""
        self._require()
        return list(self._obstacles)

    @property
    def arena(self) -> tuple[float, float]:
        """``(width, height)`` of the arena interior [m], origin at the lower-left corner."""
        return (self.config.arena_width, self.config.arena_height)

    @property
    def leader(self) -> Leader:
        self._require()
        assert self._leader is not None
        return self._leader

    @property
    def time(self) -> float:
        """Current time [s] (the leader's clock; 0 at reset)."""
        return self.leader.time

    @property
    def robot_position(self) -> FloatArray:
        """Robot centre [m] (a copy)."""
        return self._robot_position.copy()

    @property
    def robot_radius(self) -> float:
        return float(self.config.robot_radius)

    # -- moving things ----------------------------------------------------------------------------
    def set_robot(self, position: ArrayLike) -> None:
        """Put the robot at ``position`` [m] (it drives the committed trajectory exactly)."""
        self._put_robot(_as_point(position, "robot position"))

    def _put_robot(self, position: FloatArray) -> None:
        """:meth:`set_robot` for a finite float64 ``(2,)`` array (not copied)."""
        self._robot_position = position
        self._dirty = True

    def leader_times(self, duration: float) -> FloatArray:
        """The substep times ``(n,)`` [s] the next :meth:`step_leader` of ``duration`` s returns.

        Compute the robot's positions at these times and pass them as ``robot_path``.
        """
        return self.leader.substep_times(duration)

    def step_leader(
        self,
        duration: float,
        rng: np.random.Generator | None = None,
        robot_path: ArrayLike | None = None,
    ) -> tuple[FloatArray, FloatArray]:
        """Advance the leader by ``duration`` s (a multiple of ``leader_substep``).

        Returns ``(times (n,), positions (n, 2))`` at the substep times of the advance, the last
        being the new :attr:`time`; ``world.leader.position_at(t)`` answers any time in it.
        ``rng`` (optional) replaces the generator stored at reset for the leader's next legs.
        ``robot_path`` (optional, ``(n, 2)`` [m]): the robot's positions at those substep times
        (:meth:`leader_times`); the leader then yields to the robot: it does not step closer than
        ``robot_radius + leader_radius + leader_yield_margin`` to it, waits (counted as
        standing), and after ``leader_yield_patience`` s replans a leg away from it. Without it
        the leader walks its plan unchanged.
        """
        out = self.leader.advance(duration, rng, robot_path=robot_path)
        self._dirty = True
        return out

    def _leader_walked(
        self,
        rng: np.random.Generator | None,
        t_prev: float,
        positions: FloatArray,
        k_end: int,
        drop: int,
    ) -> None:
        """:meth:`step_leader` for a caller that walked the leader itself
        (:meth:`Leader._walk_ahead`, then :meth:`Leader._walked`)."""
        self.leader._walked(rng, t_prev, positions, k_end, drop)
        self._dirty = True

    def resample_leader(
        self,
        position: ArrayLike,
        velocity: ArrayLike,
        rng: np.random.Generator,
        heading: float | None = None,
    ) -> None:
        """Redraw the leader's hidden state from an observed ``position`` [m] and ``velocity``
        [m/s], with ``rng`` for all its later draws (:meth:`Leader.resample`; for planning)."""
        self.leader.resample(position, velocity, rng, heading)
        self._dirty = True

    def leader_distance(self, position: ArrayLike | None = None) -> float:
        """Centre-to-centre distance [m] from ``position`` (default the robot) to the leader now."""
        p = self._robot_position if position is None else _as_point(position, "position")
        px, py = p.tolist()
        lx, ly = self.leader.position.tolist()
        return math.hypot(px - lx, py - ly)

    def leader_contact(
        self, robot_positions: ArrayLike, leader_positions: ArrayLike | None = None
    ) -> bool:
        """True if the robot disc touches the leader disc at any of the paired positions.

        ``robot_positions`` ``(N, 2)`` (or ``(2,)``); ``leader_positions`` the same shape, default
        the leader's current position for every row. Contact is a centre distance
        ``<= robot_radius + leader_radius`` (one compiled pass, :meth:`Leader.touches`).
        """
        r = robot_positions
        if not (
            type(r) is np.ndarray and r.dtype == np.float64 and r.ndim == 2 and r.shape[1] == 2
        ):
            r = np.asarray(robot_positions, dtype=np.float64).reshape(-1, 2)
        lp = leader_positions
        if lp is not None:
            if not (
                type(lp) is np.ndarray
                and lp.dtype == np.float64
                and lp.ndim == 2
                and lp.shape[1] == 2
            ):
                lp = np.asarray(leader_positions, dtype=np.float64).reshape(-1, 2)
            if lp.shape != r.shape:
                raise ValueError(
                    f"leader_positions shape {lp.shape} must match robot_positions {r.shape}"
                )
        reach = self.config.robot_radius + self.config.leader_radius
        return self.leader.touches(r, reach * reach, lp)

    # -- point queries ------------------------------------------------------------------------------
    def clearance(self, position: ArrayLike) -> float:
        """Distance [m] from ``position`` to the nearest obstacle or arena wall (negative inside)."""
        x, y = _as_point(position, "position").tolist()
        return self._require().point_clearance(x, y)[0]

    def collides(self, position: ArrayLike, radius: float | None = None) -> bool:
        """True if a disc of ``radius`` (default the robot's) at ``position`` touches an obstacle or wall."""
        r = self._radius(radius)
        p = _as_point(position, "position")
        geom = self._require()
        x, y = p.tolist()
        if x <= r or y <= r or x >= geom.width - r or y >= geom.height - r:
            return True
        return geom.point_clearance(x, y, False)[0] <= r

    def collides_pymunk(self, position: ArrayLike, radius: float | None = None) -> bool:
        """:meth:`collides` answered by a pymunk point query (reference implementation)."""
        p = _as_point(position, "position")
        r = self._radius(radius)
        info = self.space.point_query_nearest((float(p[0]), float(p[1])), r, _SCENE_FILTER)
        return info is not None

    def _radius(self, radius: float | None) -> float:
        if radius is None:
            return float(self.config.robot_radius)
        r = float(radius)
        if not (math.isfinite(r) and r >= 0.0):
            raise ValueError(f"radius must be finite and >= 0, got {radius}")
        return r

    # -- line of sight ------------------------------------------------------------------------------
    @staticmethod
    def _los(geometry: Geometry, a: FloatArray, b: FloatArray) -> bool:
        """The segment ``a -> b`` enters no obstacle and does not start inside one (one kernel
        call, :meth:`Geometry.segment_clear`)."""
        ax, ay = a.tolist()
        bx, by = b.tolist()
        return geometry.segment_clear(ax, ay, bx, by)

    def line_of_sight(self, a: ArrayLike, b: ArrayLike) -> bool:
        """True if the straight segment from ``a`` to ``b`` [m] crosses no obstacle (walls ignored).

        Touching an obstacle, or starting inside one, blocks the sight line (as pymunk's query).
        """
        geom = self._require()
        return self._los(geom, _as_point(a, "a"), _as_point(b, "b"))

    def line_of_sight_pymunk(self, a: ArrayLike, b: ArrayLike) -> bool:
        """:meth:`line_of_sight` answered by a pymunk segment query (reference implementation)."""
        pa = _as_point(a, "a")
        pb = _as_point(b, "b")
        info = self.space.segment_query_first(
            (float(pa[0]), float(pa[1])), (float(pb[0]), float(pb[1])), 0.0, _OBSTACLE_FILTER
        )
        return info is None

    # -- lidar ----------------------------------------------------------------------------------------
    def _lidar_deltas(self, heading: float) -> FloatArray:
        """Ray vectors ``(n_rays, 2)`` [m]: ``lidar_range`` along ``heading + 2 pi i / n``."""
        c, s = math.cos(heading), math.sin(heading)
        return self._ray_deltas @ np.array([[c, s], [-s, c]])

    def lidar(self, position: ArrayLike, heading: float) -> FloatArray:
        """Ranges [m] ``(lidar_rays,)`` to obstacles and arena walls, clipped to ``lidar_range``.

        Ray i points at ``heading + 2 pi i / lidar_rays`` [rad]. The leader and the robot are not
        seen (the leader is observed separately). ``position`` must lie inside the arena and
        outside every obstacle (the robot always does); elsewhere the ranges are unspecified.
        One kernel call (:meth:`Geometry.lidar`); a new array every call.
        """
        p = _as_point(position, "position")
        heading = float(heading)
        if not math.isfinite(heading):
            raise ValueError(f"heading must be finite, got {heading}")
        self._require()
        x, y = p.tolist()
        return self._lidar(x, y, heading)

    def _lidar(self, x: float, y: float, heading: float) -> FloatArray:
        """:meth:`lidar` at ``(x, y)`` for a finite ``heading`` (arguments already checked)."""
        geom = self._geometry
        assert geom is not None
        return geom.lidar(
            x, y, math.cos(heading), math.sin(heading), self._ray_units, self.config.lidar_range
        )

    def lidar_pymunk(self, position: ArrayLike, heading: float) -> FloatArray:
        """:meth:`lidar` answered by one pymunk ``segment_query_first`` per ray (reference)."""
        p = _as_point(position, "position")
        rng_max = self.config.lidar_range
        deltas = self._lidar_deltas(float(heading))
        space = self.space
        out = np.full(deltas.shape[0], rng_max)
        a = (float(p[0]), float(p[1]))
        for i, (dx, dy) in enumerate(deltas.tolist()):
            info = space.segment_query_first(a, (a[0] + dx, a[1] + dy), 0.0, _SCENE_FILTER)
            if info is not None:
                out[i] = rng_max * info.alpha
        return out

    # -- collision sweep ------------------------------------------------------------------------------
    def _chords(
        self, coeffs: FloatArray, tau_a: float, tau_b: float, radius: float
    ) -> tuple[FloatArray, FloatArray, float]:
        """Sample times ``(N+1,)``, positions ``(K, N+1, 2)`` and the inflated radius for a sweep.

        The curve stays within ``A h^2 / 8`` of each chord of time step ``h``, where ``A`` bounds
        ``|f''|`` on the interval (coefficient bound ``sum_i i (i-1) |c_i| T^(i-2)`` per axis,
        with ``T = max(|tau_a|, |tau_b|)``). The number of chords makes that deviation at most
        ``sweep_tolerance`` (within ``[sweep_min_chords, sweep_max_chords]``) and the radius is
        inflated by it. The same kernel as :meth:`_sweep_local`'s, so the same chords bit for bit.
        """
        cfg = self.config
        return Geometry.chords(
            coeffs,
            tau_a,
            tau_b,
            radius,
            cfg.sweep_tolerance,
            cfg.sweep_min_chords,
            cfg.sweep_max_chords,
        )

    def _sweep_local(
        self, coeffs: FloatArray, tau_a: float, tau_b: float, radius: float
    ) -> tuple[FloatArray, FloatArray, NDArray[np.int64]]:
        """Per candidate: first clear-until local time (inf = clear), point there, obstacle index
        (one kernel call on the chords of :meth:`_chords`, see :meth:`Geometry.sweep`)."""
        geom = self._require()
        cfg = self.config
        return geom.sweep(
            coeffs,
            tau_a,
            tau_b,
            radius,
            cfg.sweep_tolerance,
            cfg.sweep_min_chords,
            cfg.sweep_max_chords,
        )

    def sweep(
        self,
        segment: PolySegment,
        t_start: float | None = None,
        t_end: float | None = None,
        radius: float | None = None,
    ) -> SweepHit | None:
        """First contact of a disc (default the robot's radius) moving along ``segment`` over
        ``[t_start, t_end]`` (default the whole segment) with an obstacle or the arena boundary.

        Conservative: it never misses a contact; it may report one where the true clearance is
        below ``sweep_tolerance`` (the radius inflation covering the chord deviation). The leader is
        not part of the sweep (see :meth:`leader_contact`). Returns None when clear.
        """
        a, b = self._interval(segment, t_start, t_end)
        r = self._radius(radius)
        t0 = segment.t0
        t_clear, points, what = self._sweep_local(segment.coeffs[None, :, :], a - t0, b - t0, r)
        tc = float(t_clear[0])
        if tc == math.inf:
            return None
        return self._hit(t0 + tc, points[0], int(what[0]))

    def _hit(self, t: float, point: FloatArray, index: int) -> SweepHit:
        what = "arena" if index == ARENA else self._obstacles[index].kind
        return SweepHit(t=t, point=point.copy(), what=what, obstacle=index)

    @staticmethod
    def _interval(
        segment: PolySegment, t_start: float | None, t_end: float | None
    ) -> tuple[float, float]:
        if not isinstance(segment, PolySegment):
            raise ValueError(f"segment must be a PolySegment, got {type(segment).__name__}")
        a = segment.t0 if t_start is None else float(t_start)
        b = segment.t_end if t_end is None else float(t_end)
        eps = 1e-9 * max(1.0, abs(segment.t_end))
        if (
            not (math.isfinite(a) and math.isfinite(b))
            or a < segment.t0 - eps
            or b > segment.t_end + eps
            or not b > a
        ):
            raise ValueError(
                f"sweep interval [{a}, {b}] must satisfy t0={segment.t0} <= t_start < t_end <= t_end={segment.t_end}"
            )
        return a, b

    def sweep_pymunk(
        self,
        segment: PolySegment,
        t_start: float | None = None,
        t_end: float | None = None,
        radius: float | None = None,
    ) -> SweepHit | None:
        """:meth:`sweep` answered by pymunk thick-segment queries, one per chord (reference).

        Same chords and inflated radius as :meth:`sweep`; each chord is a thick-segment query
        (:func:`~trajext_gym.world.obstacles.thick_segment_query`), which reports a disc that
        overlaps at the chord's start with alpha 0, so every chord is fully covered.
        """
        a, b = self._interval(segment, t_start, t_end)
        r = self._radius(radius)
        taus, pts, rr = self._chords(segment.coeffs[None, :, :], a - segment.t0, b - segment.t0, r)
        space = self.space
        p = pts[0].tolist()
        for j in range(len(p) - 1):
            info = thick_segment_query(space, tuple(p[j]), tuple(p[j + 1]), rr, _SCENE_FILTER)
            if info is not None:
                shape = info.shape
                index = ARENA if shape is None else self._shape_index(shape)
                return self._hit(segment.t0 + float(taus[j]), pts[0, j], index)
        return None

    def _shape_index(self, shape: pymunk.Shape) -> int:
        return self._shape_index_map.get(shape, ARENA)

    def sweep_batch(
        self, coeffs: ArrayLike, t0: float, duration: float, radius: float | None = None
    ) -> FloatArray:
        """Batched :meth:`sweep` of K candidate segments ``coeffs (K, n+1, 2)`` (local time from
        ``t0``) over ``[t0, t0 + duration]``.

        Returns ``(K,)`` absolute clear-until times (see :attr:`SweepHit.t`), ``inf`` when clear.
        The chord count is the one needed by the most curved candidate.
        """
        c = np.asarray(coeffs, dtype=np.float64)
        if c.ndim != 3 or c.shape[-1] != 2 or c.shape[1] < 1:
            raise ValueError(f"coeffs must have shape (K, n+1, 2), got {c.shape}")
        if not np.all(np.isfinite(c)):
            raise ValueError("coeffs must be finite")
        t0 = float(t0)
        duration = float(duration)
        if not (math.isfinite(t0) and math.isfinite(duration) and duration > 0.0):
            raise ValueError(
                f"t0 must be finite and duration finite and > 0, got t0={t0}, duration={duration}"
            )
        if c.shape[0] == 0:
            return np.zeros(0)
        return t0 + self._sweep_local(c, 0.0, duration, self._radius(radius))[0]

    def validator(self, segment: PolySegment) -> tuple[str, ...]:
        """``TrajectoryExtender`` validator: ``("collision",)`` if the robot would hit something
        over the whole segment, ``()`` otherwise."""
        if not isinstance(segment, PolySegment):
            raise ValueError(f"segment must be a PolySegment, got {type(segment).__name__}")
        return ("collision",) if self._hits_along(segment) else ()

    def _hits_along(self, segment: PolySegment) -> bool:
        """:meth:`sweep` of the robot over the whole ``segment`` is not None (the same kernel
        call on the same floats, without the interval checks and the hit record)."""
        t0 = segment.t0
        t_clear = self._sweep_local(
            segment.coeffs[None, :, :], 0.0, segment.t_end - t0, float(self.config.robot_radius)
        )[0]
        return bool(t_clear[0] != math.inf)

    def validate_batch(
        self, coeffs: ArrayLike, t0: float, duration: float
    ) -> list[tuple[str, ...]]:
        """Batched :meth:`validator` over candidate coefficients ``(K, n+1, 2)``."""
        t = self.sweep_batch(coeffs, t0, duration)
        return [("collision",) if math.isfinite(x) else () for x in t.tolist()]
