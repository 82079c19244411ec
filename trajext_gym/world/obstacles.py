"""Obstacle layouts, their pymunk shapes, and a compiled copy of their geometry.

pymunk is the source of truth for the scene; :class:`Geometry` holds the same shapes as flat
numpy tables that compiled kernels (:mod:`trajext_gym.world._kernels`) query, so that lidar,
sweeps and line-of-sight tests cost one kernel call instead of one pymunk query per ray (tests
check both agree to 1e-6 m).

Geometry model (everything is a union of convex pieces, possibly rounded):
- a box is a convex polygon (radius 0): 4 edges with outward normals and 4 corner vertices;
- a wall of thickness w is a capsule (pymunk ``Segment`` of radius w/2): the two sides as edges of
  radius w/2 and the two end caps as discs of radius w/2;
- a circle is a disc.
A ray (a moving point) that starts outside every shape first enters the union inflated by R
through an edge offset outwards by (edge radius + R), front-facing, or through a disc of radius
(disc radius + R), corner vertices included as discs of radius R when R > 0. That is exactly what
Chipmunk's segment queries compute, so a thick-segment query of radius R is one ray cast against
the inflated primitives.

Speed: every kernel loops over the obstacles (a few dozen) and skips those whose bounding circle
cannot matter, an exact cull, so results are those of the full computation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk
from numpy.typing import NDArray

from trajext_gym.world import _kernels
from trajext_gym.world.config import OBSTACLE_KINDS, WorldConfig

__all__ = [
    "CAT_LEADER",
    "CAT_OBSTACLE",
    "CAT_ROBOT",
    "CAT_WALL",
    "Geometry",
    "Obstacle",
    "add_to_space",
    "generate_layout",
    "segment_shapes",
    "thick_segment_query",
]

FloatArray = NDArray[np.float64]

#: pymunk collision categories of the scene's shapes.
CAT_OBSTACLE = 0b0001
CAT_WALL = 0b0010
CAT_LEADER = 0b0100
CAT_ROBOT = 0b1000

#: obstacle index used for the arena boundary in query results.
ARENA = -1


@dataclass(frozen=True)
class Obstacle:
    """A static obstacle (for rendering and tests).

    Attributes:
        kind: ``"box"`` (rotated rectangle), ``"wall"`` (thick segment, round ends) or ``"circle"``.
        center: centre [m].
        angle: orientation of the box's width axis or the wall's direction [rad] (0 for circles).
        size: box ``(width, height)``, wall ``(length, thickness)``, circle ``(diameter, diameter)`` [m].
    """

    kind: str
    center: tuple[float, float]
    angle: float
    size: tuple[float, float]

    @property
    def radius(self) -> float:
        """Rounding radius [m]: wall half thickness, circle radius, 0 for a box."""
        if self.kind == "box":
            return 0.0
        if self.kind == "wall":
            return 0.5 * self.size[1]
        return 0.5 * self.size[0]

    @property
    def bounding_radius(self) -> float:
        """Radius of a circle about :attr:`center` containing the whole obstacle [m]."""
        if self.kind == "box":
            return 0.5 * math.hypot(*self.size)
        if self.kind == "wall":
            return 0.5 * self.size[0] + 0.5 * self.size[1]
        return 0.5 * self.size[0]

    @property
    def vertices(self) -> FloatArray:
        """Box corners ``(4, 2)`` counter-clockwise, wall end points ``(2, 2)``, circle centre ``(1, 2)`` [m]."""
        cx, cy = float(self.center[0]), float(self.center[1])
        if self.kind == "circle":
            return np.array([[cx, cy]])
        # plain floats: the same IEEE operations in the same order as the vector expressions
        # c -+ hw u -+ hh v (bit-identical), without the cost of small numpy arrays
        ux, uy = math.cos(self.angle), math.sin(self.angle)
        vx, vy = -uy, ux
        if self.kind == "wall":
            half = 0.5 * self.size[0]
            return np.array([[cx - half * ux, cy - half * uy], [cx + half * ux, cy + half * uy]])
        hw, hh = 0.5 * self.size[0], 0.5 * self.size[1]
        return np.array(
            [
                [cx - hw * ux - hh * vx, cy - hw * uy - hh * vy],
                [cx + hw * ux - hh * vx, cy + hw * uy - hh * vy],
                [cx + hw * ux + hh * vx, cy + hw * uy + hh * vy],
                [cx - hw * ux + hh * vx, cy - hw * uy + hh * vy],
            ]
        )


def generate_layout(config: WorldConfig, rng: np.random.Generator) -> list[Obstacle]:
    """Draw the obstacles of ``config.level`` from ``rng`` (rejection sampling, fixed draw order).

    One block of ``placement_attempts * num_obstacles`` candidates (6 uniforms each: kind, two
    sizes, angle, x, y) is drawn at once, then accepted greedily in order, so a seed always
    gives the same layout. A candidate is accepted when its bounding circle keeps
    ``config.gap`` from the arena walls and from every accepted obstacle's bounding circle: the
    free space stays connected with passages at least ``gap`` wide (wider than the leader), so
    the leader always has a way to walk.
    """
    wanted = config.obstacles_wanted
    if wanted == 0:
        return []
    u = rng.random((config.placement_attempts * wanted, 6))
    out = np.empty((wanted, 6))
    k = _kernels.layout_rows(
        u,
        np.cumsum(config.obstacle_kind_probs),
        *config.box_size,
        *config.wall_length,
        *config.wall_width,
        *config.circle_radius,
        config.gap,
        config.arena_width,
        config.arena_height,
        out,
    )
    return [
        Obstacle(OBSTACLE_KINDS[int(kind)], (x, y), angle, (a, b))
        for kind, x, y, angle, a, b in out[:k].tolist()
    ]


def add_to_space(
    space: pymunk.Space, obstacles: list[Obstacle], config: WorldConfig
) -> list[pymunk.Shape]:
    """Add the arena walls, then the obstacles in list order, to ``space``'s static body.

    Arena walls are thick segments lying outside the interior ``[0, W] x [0, H]``, their inner
    faces exactly on its boundary. Returns the shapes in insertion order (walls first).
    """
    body = space.static_body
    wall_filter = pymunk.ShapeFilter(categories=CAT_WALL)
    obstacle_filter = pymunk.ShapeFilter(categories=CAT_OBSTACLE)
    shapes: list[pymunk.Shape] = []
    for a, b, radius in _arena_walls(config):
        seg = pymunk.Segment(body, a, b, radius)
        seg.filter = wall_filter
        shapes.append(seg)
    for ob in obstacles:
        shape: pymunk.Shape
        if ob.kind == "box":
            shape = pymunk.Poly(body, [tuple(v) for v in ob.vertices.tolist()])
        elif ob.kind == "wall":
            a, b = ob.vertices.tolist()
            shape = pymunk.Segment(body, tuple(a), tuple(b), ob.radius)
        else:
            shape = pymunk.Circle(body, ob.radius, ob.center)
        shape.filter = obstacle_filter
        shapes.append(shape)
    space.add(*shapes)
    return shapes


def _arena_walls(
    config: WorldConfig,
) -> tuple[tuple[tuple[float, float], tuple[float, float], float], ...]:
    """The arena walls as pymunk segments ``(a, b, radius)``: thick segments lying outside the
    interior ``[0, W] x [0, H]``, their inner faces exactly on its boundary."""
    t = config.wall_thickness
    w, h = config.arena_width, config.arena_height
    return (
        ((-t, -0.5 * t), (w + t, -0.5 * t), 0.5 * t),
        ((w + 0.5 * t, -t), (w + 0.5 * t, h + t), 0.5 * t),
        ((w + t, h + 0.5 * t), (-t, h + 0.5 * t), 0.5 * t),
        ((-0.5 * t, h + t), (-0.5 * t, -t), 0.5 * t),
    )


def segment_shapes(obstacles: list[Obstacle], config: WorldConfig) -> FloatArray:
    """The pymunk ``Segment`` shapes :func:`add_to_space` makes, as rows ``[ax, ay, bx, by,
    radius]`` ``(K, 5)``: the arena walls, then the wall obstacles in list order (the same
    floats), for the compiled leg check
    (:func:`~trajext_gym.world._kernels.thick_segment_verdict`)."""
    rows = [(*a, *b, radius) for a, b, radius in _arena_walls(config)]
    for ob in obstacles:
        if ob.kind == "wall":
            (ax, ay), (bx, by) = ob.vertices.tolist()
            rows.append((ax, ay, bx, by, ob.radius))
    return np.array(rows, dtype=np.float64)


def thick_segment_query(
    space: pymunk.Space,
    a: tuple[float, float],
    b: tuple[float, float],
    radius: float,
    shape_filter: pymunk.ShapeFilter,
) -> pymunk.SegmentQueryInfo | None:
    """First contact of a disc of ``radius`` [m] moving from ``a`` to ``b``, like
    ``space.segment_query_first(a, b, radius, filter)`` but without its blind spot.

    Chipmunk's space-level segment query walks its bounding-box tree with the *thin* segment,
    so a shape whose bounding box the centre line does not cross is never tested, even when the
    thick segment touches it (e.g. a disc sliding along a wall; Chipmunk2D issue #138,
    "cpSpatialIndexSegmentQuery() doesn't take a radius param"). Here the candidates come from a
    ``bb_query`` of the segment's box grown by ``radius``, then each shape's own
    ``segment_query`` (exact, radius-aware) decides. Returns the hit with the smallest alpha.
    """
    bb = pymunk.BB(
        min(a[0], b[0]) - radius,
        min(a[1], b[1]) - radius,
        max(a[0], b[0]) + radius,
        max(a[1], b[1]) + radius,
    )
    best: pymunk.SegmentQueryInfo | None = None
    for shape in space.bb_query(bb, shape_filter):
        info = shape.segment_query(a, b, radius)
        if (
            info is not None
            and info.shape is not None
            and (best is None or info.alpha < best.alpha)
        ):
            best = info
    return best


# --------------------------------------------------------------------------------------------
# compiled geometry
# --------------------------------------------------------------------------------------------
#: padding [m] of the bounding circles used for culling (against rounding at exact tangency)
_BOUND_PAD = 1e-9
_KIND_CODE = {kind: float(i) for i, kind in enumerate(OBSTACLE_KINDS)}


class Geometry:
    """The obstacles as flat tables, and the compiled queries against them.

    Queries use the edge/disc primitives described in the module docstring, through the kernels
    of :mod:`trajext_gym.world._kernels` (table layouts documented there), one kernel call per
    query. The arena boundary ``[0, W] x [0, H]`` enters :meth:`lidar` as its four inner faces,
    :meth:`clearance` analytically and the sweep on its samples (convex arena).
    """

    def __init__(
        self,
        obstacles: list[Obstacle],
        width: float,
        height: float,
    ) -> None:
        self.width = float(width)
        self.height = float(height)
        self.kinds: tuple[str, ...] = tuple(ob.kind for ob in obstacles)
        rows = np.array(
            [
                (_KIND_CODE[ob.kind], ob.center[0], ob.center[1], ob.angle, ob.size[0], ob.size[1])
                for ob in obstacles
            ],
            dtype=np.float64,
        ).reshape(-1, 6)
        self._obs, self._edges, self._discs, self.bound_r = _kernels.geometry_tables(
            rows, _BOUND_PAD
        )
        self.bound_c = np.ascontiguousarray(rows[:, 1:3])

    @property
    def n_obstacles(self) -> int:
        return len(self.kinds)

    # -- queries (one kernel call each) -------------------------------------------------------
    def clearance(
        self, points: FloatArray, arena: bool = True
    ) -> tuple[FloatArray, NDArray[np.int64]]:
        """Signed distance [m] from each point ``(N, 2)`` to the nearest obstacle (negative inside).

        With ``arena`` the distance to the arena boundary counts too (negative outside). Returns
        ``(distance (N,), obstacle index (N,))`` with index ``-1`` for the arena and ``-2`` when
        there is nothing at all (distance ``inf``).
        """
        p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
        d, idx = _kernels.clearance(self._obs, p, self.width, self.height, bool(arena))
        return d, idx

    def point_clearance(self, x: float, y: float, arena: bool = True) -> tuple[float, int]:
        """:meth:`clearance` of the one point ``(x, y)`` [m], as ``(distance, index)``."""
        d, i = _kernels.point_clearance(self._obs, x, y, self.width, self.height, arena)
        return float(d), int(i)

    def lidar(
        self, ox: float, oy: float, c: float, s: float, units: FloatArray, length: float
    ) -> FloatArray:
        """Ranges [m] from ``(ox, oy)`` along the unit rays ``units (K, 2)`` rotated by the angle
        of cosine ``c`` and sine ``s``, to the arena's inner faces and the obstacles, clipped to
        ``length`` [m]. The origin must lie inside the arena and outside every obstacle
        (elsewhere the ranges are unspecified)."""
        out = np.empty(units.shape[0])
        _kernels.lidar(
            self._obs,
            self._edges,
            self._discs,
            ox,
            oy,
            c,
            s,
            units,
            length,
            self.width,
            self.height,
            out,
        )
        return out

    @property
    def _kernel_tables(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(obs, edges, discs)``: the tables the kernels read, for library code that calls
        a kernel of :mod:`trajext_gym.world._kernels` from another compiled function."""
        return self._obs, self._edges, self._discs

    def segment_clear(self, ax: float, ay: float, bx: float, by: float) -> bool:
        """True if the segment ``(ax, ay) -> (bx, by)`` [m] enters no obstacle and does not start
        inside one (touching blocks; the arena is ignored)."""
        return bool(_kernels.segment_clear(self._obs, self._edges, self._discs, ax, ay, bx, by))

    def sweep(
        self,
        coeffs: FloatArray,
        tau_a: float,
        tau_b: float,
        radius: float,
        tol: float,
        n_min: int,
        n_max: int,
    ) -> tuple[FloatArray, FloatArray, NDArray[np.int64]]:
        """Collision sweep of the discs of ``radius`` [m] moving along the polynomials ``coeffs
        (K, n+1, 2)`` over local times ``[tau_a, tau_b]``, on the chords of :func:`chords`.

        Returns per candidate ``(clear-until local time (inf = clear), point there (2,),
        obstacle index (-1 the arena, -2 none))`` as arrays ``(K,)``, ``(K, 2)``, ``(K,)``; see
        :func:`trajext_gym.world._kernels.sweep`.
        """
        t, p, what = _kernels.sweep(
            self._obs,
            self._edges,
            self._discs,
            coeffs,
            tau_a,
            tau_b,
            radius,
            tol,
            n_min,
            n_max,
            self.width,
            self.height,
        )
        return t, p, what

    @staticmethod
    def chords(
        coeffs: FloatArray,
        tau_a: float,
        tau_b: float,
        radius: float,
        tol: float,
        n_min: int,
        n_max: int,
    ) -> tuple[FloatArray, FloatArray, float]:
        """Sample times ``(N+1,)``, positions ``(K, N+1, 2)`` and inflated radius of the sweep of
        ``coeffs (K, n+1, 2)`` over ``[tau_a, tau_b]`` (those :meth:`sweep` uses, bit for bit);
        see :func:`trajext_gym.world._kernels.chords`."""
        taus, pts, rr = _kernels.chords(coeffs, tau_a, tau_b, radius, tol, n_min, n_max)
        return taus, pts, float(rr)
