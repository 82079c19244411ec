"""Obstacle layouts, their pymunk shapes, and a vectorised numpy copy of their geometry.

pymunk is the source of truth for the scene; :class:`Geometry` holds the same shapes as numpy
arrays so that lidar, sweeps and line-of-sight tests cost a few array operations instead of one
pymunk query per ray (tests check both agree to 1e-6 m).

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

Speed (the per-step queries cost a few dozen numpy calls on tiny arrays, ~0.5-1 us each, so
the call count is what matters): an occupancy grid of the obstacles' bounding circles (a summed
area table in plain Python lists, :meth:`Geometry.clear_box`) answers "nothing near this box" in
O(1) before any array is built (clear sweeps, short sight lines, point tests, open leader legs);
the lidar (:meth:`Geometry.cast_fan_t`) culls its edges and discs with one matrix product against
precomputed rows and rotates a precomputed ray table. Every shortcut only skips work whose
answer is known, so results are the same as the full computation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk
from numpy.typing import NDArray

from trajext_gym.world.config import OBSTACLE_KINDS, WorldConfig

__all__ = [
    "CAT_LEADER",
    "CAT_OBSTACLE",
    "CAT_ROBOT",
    "CAT_WALL",
    "Geometry",
    "Obstacle",
    "Primitives",
    "add_to_space",
    "generate_layout",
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
    n = config.placement_attempts * wanted
    u = rng.random((n, 6))
    kind = np.minimum(
        np.searchsorted(np.cumsum(config.obstacle_kind_probs), u[:, 0], side="right"), 2
    )

    def lerp(bounds: tuple[float, float], x: FloatArray) -> FloatArray:
        return bounds[0] + (bounds[1] - bounds[0]) * x

    is_box, is_wall = kind == 0, kind == 1
    size_a = np.where(
        is_box,
        lerp(config.box_size, u[:, 1]),
        np.where(
            is_wall, lerp(config.wall_length, u[:, 1]), 2.0 * lerp(config.circle_radius, u[:, 1])
        ),
    )
    size_b = np.where(
        is_box,
        lerp(config.box_size, u[:, 2]),
        np.where(is_wall, lerp(config.wall_width, u[:, 2]), size_a),
    )
    angle = np.where(kind == 2, 0.0, math.pi * u[:, 3])
    rb = np.where(
        is_box,
        0.5 * np.hypot(size_a, size_b),
        np.where(is_wall, 0.5 * (size_a + size_b), 0.5 * size_a),
    )
    gap = config.gap
    lo = rb + gap
    xs = lo + (config.arena_width - 2.0 * lo) * u[:, 4]
    ys = lo + (config.arena_height - 2.0 * lo) * u[:, 5]
    fits = (config.arena_width - lo >= lo) & (config.arena_height - lo >= lo)
    accepted = _accept_greedy(xs, ys, rb, fits, gap, wanted)
    return [
        Obstacle(
            OBSTACLE_KINDS[int(kind[j])],
            (float(xs[j]), float(ys[j])),
            float(angle[j]),
            (float(size_a[j]), float(size_b[j])),
        )
        for j in accepted
    ]


_CHUNK = 128
_SURE = 1e-9  # relative margin on squared distances: outside it numpy decides, inside math.hypot


def _accept_greedy(
    xs: FloatArray, ys: FloatArray, rb: FloatArray, fits: NDArray[np.bool_], gap: float, wanted: int
) -> list[int]:
    """Indices accepted by the greedy scan of :func:`generate_layout`, in order.

    The scan accepts candidate j (if it ``fits``) when ``math.hypot(x_j - x_i, y_j - y_i) >=
    (rb_j + gap) + rb_i`` for every accepted i, until ``wanted`` are accepted. Vectorised by
    chunks of candidates against the obstacles accepted before the chunk: squared distances
    settle every pair farther than a relative margin from the threshold; the few pairs within it,
    and the pairs with obstacles accepted inside the chunk, are decided by ``math.hypot`` exactly
    as the scan does, so the layout is the same bit for bit.
    """
    rg = rb + gap
    cand = np.flatnonzero(fits)
    acc: list[int] = []
    ax = np.empty(wanted)
    ay = np.empty(wanted)
    ar = np.empty(wanted)
    hypot = math.hypot
    start, size = 0, 8
    while start < cand.shape[0]:
        # small chunks first (most obstacles are accepted early, pairs inside a chunk are scalar)
        ch = cand[start : start + size]
        start += size
        size = min(2 * size, _CHUNK)
        m0 = len(acc)
        cx, cy, crg = xs[ch], ys[ch], rg[ch]
        maybe: np.ndarray
        unsure: list[bool]
        if m0:
            dx = cx[:, None] - ax[:m0]
            dy = cy[:, None] - ay[:m0]
            d2 = dx * dx + dy * dy
            lim = crg[:, None] + ar[:m0]
            lim2 = lim * lim
            sure = d2 < lim2 * (1.0 - _SURE)
            maybe = (d2 <= lim2 * (1.0 + _SURE)) & ~sure
            survivors = np.flatnonzero(~sure.any(axis=1)).tolist()
            unsure = np.asarray(maybe.any(axis=1)).tolist()
        else:
            survivors = list(range(ch.shape[0]))
            unsure = [False] * ch.shape[0]
        for i in survivors:
            j, x, y, rgj = int(ch[i]), float(cx[i]), float(cy[i]), float(crg[i])
            clash = False
            if unsure[i]:
                for c in np.flatnonzero(maybe[i]).tolist():
                    if hypot(x - float(ax[c]), y - float(ay[c])) < rgj + float(ar[c]):
                        clash = True
                        break
            if not clash:
                for c in range(m0, len(acc)):
                    if hypot(x - float(ax[c]), y - float(ay[c])) < rgj + float(ar[c]):
                        clash = True
                        break
            if clash:
                continue
            k = len(acc)
            acc.append(j)
            ax[k], ay[k], ar[k] = x, y, float(rb[j])
            if k + 1 >= wanted:
                return acc
    return acc


def add_to_space(
    space: pymunk.Space, obstacles: list[Obstacle], config: WorldConfig
) -> list[pymunk.Shape]:
    """Add the arena walls, then the obstacles in list order, to ``space``'s static body.

    Arena walls are thick segments lying outside the interior ``[0, W] x [0, H]``, their inner
    faces exactly on its boundary. Returns the shapes in insertion order (walls first).
    """
    body = space.static_body
    t = config.wall_thickness
    w, h = config.arena_width, config.arena_height
    wall_filter = pymunk.ShapeFilter(categories=CAT_WALL)
    obstacle_filter = pymunk.ShapeFilter(categories=CAT_OBSTACLE)
    shapes: list[pymunk.Shape] = []
    for a, b in (
        ((-t, -0.5 * t), (w + t, -0.5 * t)),
        ((w + 0.5 * t, -t), (w + 0.5 * t, h + t)),
        ((w + t, h + 0.5 * t), (-t, h + 0.5 * t)),
        ((-0.5 * t, h + t), (-0.5 * t, -t)),
    ):
        seg = pymunk.Segment(body, a, b, 0.5 * t)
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
# numpy geometry
# --------------------------------------------------------------------------------------------
# edge rows:  [v0x, v0y, ex, ey, nx, ny, r, obstacle, bcx, bcy, brad,
#              Ax, Ay, C, R0x, R0y, ux, uy, L]
#   with A = (ey, -ex) = |e| n, C = dot(v0, A), R0 = (-v0y, v0x), u = e / |e|, L = |e|;
#   an edge offset by s along n has C + s L and R0 + s u.
# disc rows:  [cx, cy, r, obstacle]            (circles and capsule caps, r > 0)
# vertex rows:[x, y, obstacle]                 (box corners; discs of radius R when inflating)
_E_COLS = 19
_A = slice(11, 13)
_C = 13
_R0 = slice(14, 16)
_U = slice(16, 18)
_L = 18


class Geometry:
    """The obstacles as numpy arrays, and vectorised queries against them.

    Obstacle queries use the edge/disc primitives described in the module docstring. The
    arena boundary ``[0, W] x [0, H]`` enters :meth:`cast_fan` (the lidar) as four inner faces
    and :meth:`clearance` analytically; the sweep checks it on its samples (convex arena).
    """

    def __init__(
        self,
        obstacles: list[Obstacle],
        width: float,
        height: float,
        grid_margin: float = 0.5,
        grid_cell: float = 0.5,
    ) -> None:
        self.width = float(width)
        self.height = float(height)
        if not (
            math.isfinite(grid_margin)
            and grid_margin >= 0.0
            and math.isfinite(grid_cell)
            and grid_cell > 0.0
        ):
            raise ValueError(
                f"grid_margin must be finite >= 0 and grid_cell finite > 0, got {grid_margin}, {grid_cell}"
            )
        self.kinds: tuple[str, ...] = tuple(ob.kind for ob in obstacles)
        edges: list[list[float]] = []
        discs: list[list[float]] = []
        verts: list[list[float]] = []
        boxes: list[list[float]] = []
        caps: list[list[float]] = []
        for i, ob in enumerate(obstacles):
            cx, cy = ob.center
            if ob.kind == "box":
                vs = ob.vertices
                for j in range(4):
                    a, b = vs[j], vs[(j + 1) % 4]
                    edges.append(self._edge_row(a, b, 0.0, i))
                    verts.append([float(a[0]), float(a[1]), float(i)])
                ca, sa = math.cos(ob.angle), math.sin(ob.angle)
                boxes.append([cx, cy, ca, sa, 0.5 * ob.size[0], 0.5 * ob.size[1], float(i)])
            elif ob.kind == "wall":
                a, b = ob.vertices
                r = ob.radius
                edges.append(self._edge_row(a, b, r, i))
                edges.append(self._edge_row(b, a, r, i))
                discs.append([float(a[0]), float(a[1]), r, float(i)])
                discs.append([float(b[0]), float(b[1]), r, float(i)])
                d = b - a
                caps.append(
                    [
                        float(a[0]),
                        float(a[1]),
                        float(d[0]),
                        float(d[1]),
                        r,
                        float(i),
                        1.0 / float(d @ d),
                    ]
                )
            else:
                discs.append([cx, cy, ob.radius, float(i)])
        self.edges = np.asarray(edges, dtype=np.float64).reshape(-1, _E_COLS)
        self.discs = np.asarray(discs, dtype=np.float64).reshape(-1, 4)
        self.verts = np.asarray(verts, dtype=np.float64).reshape(-1, 3)
        self.boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
        self.caps = np.asarray(caps, dtype=np.float64).reshape(-1, 7)
        # circles (for point clearance): the discs that are not capsule caps
        circ = [
            row for row, ob in ((d, obstacles[int(d[3])]) for d in discs) if ob.kind == "circle"
        ]
        self.circles = np.asarray(circ, dtype=np.float64).reshape(-1, 4)
        self._finish(obstacles)
        # lidar table: the arena's inner faces (normals into the arena, extended beyond the
        # corners) then the obstacle edges offset by their radius, rows
        # [Ax, Ay, R0x, R0y, C, bounding-circle x, y, radius]
        w, h, x = self.width, self.height, 1.0
        arena = [
            ((w + x, 0.0), (-(w + 2 * x), 0.0)),
            ((w, h + x), (0.0, -(h + 2 * x))),
            ((-x, h), (w + 2 * x, 0.0)),
            ((0.0, -x), (0.0, h + 2 * x)),
        ]
        fan = []
        for (px, py), (ex, ey) in arena:
            fan.append(
                [
                    ey,
                    -ex,
                    -py,
                    px,
                    px * ey - py * ex,
                    px + 0.5 * ex,
                    py + 0.5 * ey,
                    0.5 * math.hypot(ex, ey),
                ]
            )
        e = self.edges
        for row in e:
            off = row[6]
            fan.append(
                [
                    row[11],
                    row[12],
                    row[14] + off * row[16],
                    row[15] + off * row[17],
                    row[13] + off * row[18],
                    row[8],
                    row[9],
                    row[10],
                ]
            )
        self._fan = np.asarray(fan, dtype=np.float64)
        self._fan_a = np.ascontiguousarray(self._fan[:, 0:2])
        self._fan_ar = np.concatenate([self._fan[:, 0:2], self._fan[:, 2:4]])
        self._fan_c = np.ascontiguousarray(self._fan[:, 4])
        self._disc_c = np.ascontiguousarray(self.discs[:, 0:2])
        self._disc_r = np.ascontiguousarray(self.discs[:, 2])
        self._disc_r2 = self.discs[:, 2] * self.discs[:, 2]
        self._ones2 = np.ones(2)
        # discs and box corners together (corners have radius 0; they matter when inflated)
        self._round_c = np.concatenate([self.discs[:, 0:2], self.verts[:, 0:2]])
        self._round_r = np.concatenate([self.discs[:, 2], np.zeros(self.verts.shape[0])])
        self._round_id = np.concatenate([self.discs[:, 3], self.verts[:, 2]])
        self._fan_owner = np.concatenate([np.full(4, -1, dtype=np.int64), e[:, 7].astype(np.int64)])
        self._fan_cache: dict[
            float, tuple[FloatArray, FloatArray, FloatArray, FloatArray, int]
        ] = {}
        self._build_grid(obstacles, float(grid_margin), float(grid_cell))

    @staticmethod
    def _edge_row(a: FloatArray, b: FloatArray, r: float, idx: int) -> list[float]:
        a0, a1 = float(a[0]), float(a[1])
        b0, b1 = float(b[0]), float(b[1])
        e0, e1 = b0 - a0, b1 - a1
        length = math.hypot(e0, e1)
        n = (e1 / length, -e0 / length)
        mid0, mid1 = 0.5 * (a0 + b0), 0.5 * (a1 + b1)
        ax, ay = e1, -e0
        return [
            a0,
            a1,
            e0,
            e1,
            n[0],
            n[1],
            r,
            float(idx),
            mid0,
            mid1,
            0.5 * length + r,
            ax,
            ay,
            a0 * ax + a1 * ay,
            -a1,
            a0,
            e0 / length,
            e1 / length,
            length,
        ]

    @property
    def n_obstacles(self) -> int:
        return len(self.kinds)

    def _finish(self, obstacles: list[Obstacle]) -> None:
        """Per-obstacle bounding circles and primitive owners, for culling."""
        self.bound_c = np.asarray([ob.center for ob in obstacles], dtype=np.float64).reshape(-1, 2)
        self.bound_r = np.asarray([ob.bounding_radius for ob in obstacles], dtype=np.float64)
        self._owners = {
            "edges": self.edges[:, 7].astype(np.int64),
            "discs": self.discs[:, 3].astype(np.int64),
            "verts": self.verts[:, 2].astype(np.int64),
            "boxes": self.boxes[:, 6].astype(np.int64),
            "caps": self.caps[:, 5].astype(np.int64),
            "circles": self.circles[:, 3].astype(np.int64),
        }
        self._all = Primitives(
            self.edges, self.discs, self.verts, self.boxes, self.caps, self.circles
        )
        self._bound_r2 = (self.bound_r + 1e-9) ** 2
        self._empty = {
            name: np.zeros((0, arr.shape[1]))
            for name, arr in (
                ("verts", self.verts),
                ("boxes", self.boxes),
                ("caps", self.caps),
                ("circles", self.circles),
            )
        }

    def _build_grid(self, obstacles: list[Obstacle], margin: float, cell: float) -> None:
        """Occupancy grid of the obstacles' bounding circles grown by ``margin`` [m], as a summed
        area table (nested lists), for :meth:`clear_box`.

        Cell ``(i, j)`` covers ``[i cell, (i+1) cell) x [j cell, (j+1) cell)``, the border cells
        extended to infinity (a query beyond the arena lands in them, its coordinates clamped);
        it counts the grown circles that meet it (exact circle-rectangle test, each rectangle
        padded by 1e-9 m against rounding in the query's cell index).
        """
        self._grid_margin = margin
        self._grid_inv = 1.0 / cell
        nx = max(1, math.ceil(self.width / cell))
        ny = max(1, math.ceil(self.height / cell))
        self._grid_n = (nx, ny)
        self._grid_last = (nx - 1, ny - 1)
        table = np.zeros((nx + 1, ny + 1), dtype=np.int64)
        if obstacles:
            pad = 1e-9 * (1.0 + max(self.width, self.height))
            c = self.bound_c
            reach = self.bound_r + margin + pad
            edges = []
            for n in (nx, ny):
                lo = np.arange(n, dtype=np.float64) * cell - pad
                hi = lo + cell + 2.0 * pad
                lo[0], hi[-1] = -np.inf, np.inf
                edges.append((lo, hi))
            (xlo, xhi), (ylo, yhi) = edges
            gx = np.maximum(
                np.maximum(xlo[None, :] - c[:, 0:1], c[:, 0:1] - xhi[None, :]), 0.0
            )  # (n_obs, nx)
            gy = np.maximum(
                np.maximum(ylo[None, :] - c[:, 1:2], c[:, 1:2] - yhi[None, :]), 0.0
            )  # (n_obs, ny)
            meets = gx[:, :, None] ** 2 + gy[:, None, :] ** 2 <= (reach * reach)[:, None, None]
            counts = meets.sum(axis=0)
            table[1:, 1:] = counts.cumsum(axis=0).cumsum(axis=1)
        self._grid_sat: list[list[int]] = table.tolist()

    def clear_box(self, x0: float, y0: float, x1: float, y1: float, margin: float) -> bool:
        """True when provably no obstacle's bounding circle comes within ``margin`` [m] of the box
        ``[x0, x1] x [y0, y1]`` (then :meth:`near` returns None); False means "maybe".

        Pure Python, O(1): four look-ups in the summed-area table of the occupancy grid. Always
        False when ``margin`` exceeds the grid's margin or a bound is not finite.
        """
        if margin > self._grid_margin or not math.isfinite(x0 + y0 + x1 + y1):
            return False
        # cell indices clamped to the grid (coordinates beyond the arena land in the border cells)
        inv = self._grid_inv
        nxm, nym = self._grid_last
        i0 = min(int(x0 * inv), nxm) if x0 > 0.0 else 0
        i1 = min(int(x1 * inv), nxm) + 1 if x1 > 0.0 else 1
        j0 = min(int(y0 * inv), nym) if y0 > 0.0 else 0
        j1 = min(int(y1 * inv), nym) + 1 if y1 > 0.0 else 1
        t = self._grid_sat
        r0, r1 = t[i0], t[i1]
        return r1[j1] - r0[j1] - r1[j0] + r0[j0] == 0

    def segment_near(self, ax: float, ay: float, bx: float, by: float) -> NDArray[np.bool_] | None:
        """Obstacles whose bounding circle (padded by 1e-9 m against rounding) meets the segment
        ``(ax, ay) -> (bx, by)`` [m]; None when there are none (then it touches no obstacle)."""
        if not self.kinds:
            return None
        dx, dy = bx - ax, by - ay
        l2 = dx * dx + dy * dy
        w = self.bound_c - np.array([ax, ay])
        if l2 > 0.0:
            t = np.minimum(np.maximum((w @ np.array([dx, dy])) * (1.0 / l2), 0.0), 1.0)
            ex = w[:, 0] - t * dx
            ey = w[:, 1] - t * dy
        else:
            ex, ey = w[:, 0], w[:, 1]
        near = ex * ex + ey * ey <= self._bound_r2
        return near if np.count_nonzero(near) else None

    def edges_and_discs(self, near: NDArray[np.bool_]) -> Primitives:
        """The edges and discs of the ``near`` obstacles (all :meth:`cast` uses when not inflated)."""
        o = self._owners
        e = self._empty
        return Primitives(
            self.edges[near[o["edges"]]],
            self.discs[near[o["discs"]]],
            e["verts"],
            e["boxes"],
            e["caps"],
            e["circles"],
        )

    def select(self, lo: FloatArray, hi: FloatArray, margin: float) -> Primitives | None:
        """Primitives of the obstacles whose bounding circle comes within ``margin`` [m] of the
        axis-aligned box ``[lo, hi]``; None when there are none."""
        if not self.kinds:
            return None
        c = self.bound_c
        gap = np.maximum(np.maximum(lo - c, c - hi), 0.0)
        reach = self.bound_r + margin
        near = np.einsum("ij,ij->i", gap, gap) <= reach * reach
        if near.all():
            return self._all
        if not near.any():
            return None
        o = self._owners
        return Primitives(
            self.edges[near[o["edges"]]],
            self.discs[near[o["discs"]]],
            self.verts[near[o["verts"]]],
            self.boxes[near[o["boxes"]]],
            self.caps[near[o["caps"]]],
            self.circles[near[o["circles"]]],
        )

    @property
    def primitives(self) -> Primitives:
        """All primitives."""
        return self._all

    # -- point clearance -------------------------------------------------------------------
    def clearance(
        self, points: FloatArray, arena: bool = True, prims: Primitives | None = None
    ) -> tuple[FloatArray, NDArray[np.int64]]:
        """Signed distance [m] from each point ``(N, 2)`` to the nearest obstacle (negative inside).

        With ``arena`` the distance to the arena boundary counts too (negative outside). Returns
        ``(distance (N,), obstacle index (N,))`` with index ``-1`` for the arena and ``-2`` when
        there is nothing at all (distance ``inf``). ``prims`` restricts the obstacles considered.
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        pr = self._all if prims is None else prims
        n = p.shape[0]
        best = np.full(n, np.inf)
        idx = np.full(n, -2, dtype=np.int64)
        px = p[:, 0:1]
        py = p[:, 1:2]
        if pr.boxes.shape[0]:
            b = pr.boxes
            dx = px - b[:, 0]
            dy = py - b[:, 1]
            lx = np.abs(dx * b[:, 2] + dy * b[:, 3]) - b[:, 4]
            ly = np.abs(-dx * b[:, 3] + dy * b[:, 2]) - b[:, 5]
            outside = np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))
            d = outside + np.minimum(np.maximum(lx, ly), 0.0)
            self._take_min(d, b[:, 6], best, idx)
        if pr.caps.shape[0]:
            c = pr.caps
            wx = px - c[:, 0]
            wy = py - c[:, 1]
            s = np.clip((wx * c[:, 2] + wy * c[:, 3]) * c[:, 6], 0.0, 1.0)
            d = np.hypot(wx - s * c[:, 2], wy - s * c[:, 3]) - c[:, 4]
            self._take_min(d, c[:, 5], best, idx)
        if pr.circles.shape[0]:
            c = pr.circles
            d = np.hypot(px - c[:, 0], py - c[:, 1]) - c[:, 2]
            self._take_min(d, c[:, 3], best, idx)
        if arena:
            d = np.minimum(
                np.minimum(p[:, 0], self.width - p[:, 0]),
                np.minimum(p[:, 1], self.height - p[:, 1]),
            )
            closer = d < best
            best = np.where(closer, d, best)
            idx = np.where(closer, ARENA, idx)
        return best, idx

    @staticmethod
    def _take_min(d: FloatArray, ids: FloatArray, best: FloatArray, idx: NDArray[np.int64]) -> None:
        j = np.argmin(d, axis=1)
        dj = d[np.arange(d.shape[0]), j]
        closer = dj < best
        best[closer] = dj[closer]
        idx[closer] = ids[j[closer]].astype(np.int64)

    # -- ray casting -------------------------------------------------------------------------
    def cast(
        self,
        origins: FloatArray,
        deltas: FloatArray,
        inflate: float = 0.0,
        prims: Primitives | None = None,
    ) -> tuple[FloatArray, NDArray[np.int64]]:
        """First entry of the points ``origins + alpha * deltas`` (``(K, 2)`` each, alpha in
        [0, 1]) into the obstacles inflated by ``inflate`` [m] (arena excluded).

        Returns ``(alpha (K,), obstacle index (K,))``: ``inf`` / ``-2`` where there is no entry.
        A point that starts inside an (inflated) obstacle does not "enter" it: test starts with
        :meth:`clearance`. ``prims`` restricts the obstacles considered (see :meth:`select`).
        """
        pr = self._all if prims is None else prims
        k = deltas.shape[0]
        best = np.full(k, np.inf)
        idx = np.full(k, -2, dtype=np.int64)
        ot = origins.T
        dt = deltas.T
        e = pr.edges
        if e.shape[0]:
            # row layout: see module comment; A = (ey, -ex) = |e| n, so dot(d, A) = |e| dot(d, n)
            a = e[:, _A]
            off = e[:, 6] + inflate
            c = e[:, _C] + off * e[:, _L]  # dot(p0 + off n, A)
            r0 = e[:, _R0] + off[:, None] * e[:, _U]  # rot90(p0 + off n) = (-py, px)
            tn = c[:, None] - a @ ot  # (M, K) = cross(p0 - o, e)
            den = a @ dt  # cross(d, e) < 0: moving against n
            sn = r0 @ dt - (origins[:, 0] * deltas[:, 1] - origins[:, 1] * deltas[:, 0])
            ok = (den < 0.0) & (tn <= 0.0) & (tn >= den) & (sn <= 0.0) & (sn >= den)
            if ok.any():
                alpha = np.where(ok, tn / np.minimum(den, -1e-300), np.inf)
                j = np.argmin(alpha, axis=0)
                aj = alpha[j, np.arange(k)]
                closer = aj < best
                best = np.where(closer, aj, best)
                idx = np.where(closer, e[j, 7].astype(np.int64), idx)
        if prims is None:
            if self._round_c.shape[0] and inflate > 0.0:
                self._cast_discs(
                    origins,
                    deltas,
                    self._round_c,
                    self._round_r + inflate,
                    self._round_id,
                    best,
                    idx,
                )
            elif pr.discs.shape[0]:
                dd = pr.discs
                self._cast_discs(
                    origins, deltas, dd[:, 0:2], dd[:, 2] + inflate, dd[:, 3], best, idx
                )
            return best, idx
        if pr.discs.shape[0]:
            dd = pr.discs
            self._cast_discs(origins, deltas, dd[:, 0:2], dd[:, 2] + inflate, dd[:, 3], best, idx)
        if inflate > 0.0 and pr.verts.shape[0]:
            v = pr.verts
            self._cast_discs(
                origins, deltas, v[:, 0:2], np.full(v.shape[0], inflate), v[:, 2], best, idx
            )
        return best, idx

    @staticmethod
    def _cast_discs(
        origins: FloatArray,
        deltas: FloatArray,
        centers: FloatArray,
        rr: FloatArray,
        ids: FloatArray,
        best: FloatArray,
        idx: NDArray[np.int64],
    ) -> None:
        dt = deltas.T
        qa = np.einsum("ij,ij->i", deltas, deltas)  # (K,)
        ox = origins[:, 0]
        oy = origins[:, 1]
        ax = ox[None, :] - centers[:, 0:1]  # (P, K)
        ay = oy[None, :] - centers[:, 1:2]
        qb = ax * dt[0] + ay * dt[1]
        det = qb * qb - qa * (ax * ax + ay * ay - (rr * rr)[:, None])
        ok = (det >= 0.0) & (qb < 0.0)  # a real root, moving towards the centre
        if not ok.any():
            return
        t = (np.where(ok, -qb, np.inf) - np.sqrt(np.maximum(det, 0.0))) / np.maximum(qa, 1e-300)
        t = np.where(t >= 0.0, t, np.inf)  # starting inside is not an entry
        j = np.argmin(t, axis=0)
        tj = t[j, np.arange(t.shape[1])]
        closer = tj <= 1.0
        closer &= tj < best
        best[closer] = tj[closer]
        idx[closer] = ids[j[closer]].astype(np.int64)

    def _fan_tables(
        self, length: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, int]:
        """Culling and casting tables of :meth:`cast_fan_t` for rays of ``length`` [m] (cached).

        ``lin (2M + P, 4)``: rows dotted with ``(ox, oy, 1, |o|^2)`` give, for the M fan edges,
        ``length * tn`` with ``tn = C - A.o`` (the origin faces the edge when < 0), then one
        culling value per edge that is <= 0 when the edge may lie within ``length``: for the
        arena faces ``-tn - length |e|`` (their line is within reach), for obstacle edges
        ``|o - b|^2 - (b_r + length)^2`` (their bounding circle is within reach), then for the P
        discs ``|o - c|^2 - (r + length)^2``. ``etab (M, 2, 3)``: per edge ``[A, -1e-300; R0, 0]``
        (the tiny constant keeps ``cross(d, e)`` negative where it is 0, so the division needs no
        guard); ``dtab (P, 2, 2)``: per disc ``[c; rot90(c)]``; ``rl2 (P, 1)``: ``(r * length)^2``.
        """
        cached = self._fan_cache.get(length)
        if cached is not None:
            return cached
        fan = self._fan
        a, r0, c = fan[:, 0:2], fan[:, 2:4], fan[:, 4]
        bc, br = fan[:, 5:7], fan[:, 7]
        elen = np.hypot(a[:, 0], a[:, 1])
        m = fan.shape[0]
        zero, one = np.zeros(m), np.ones(m)
        tn_rows = length * np.stack([-a[:, 0], -a[:, 1], c, zero], axis=1)
        line_rows = np.stack([a[:, 0], a[:, 1], -c - length * elen, zero], axis=1)
        circ_rows = np.stack(
            [-2.0 * bc[:, 0], -2.0 * bc[:, 1], (bc * bc).sum(axis=1) - (br + length) ** 2, one],
            axis=1,
        )
        cull_rows = np.concatenate([line_rows[:4], circ_rows[4:]])  # rows 0-3: the arena's faces
        dc, dr = self._disc_c, self._disc_r
        disc_rows = np.stack(
            [
                -2.0 * dc[:, 0],
                -2.0 * dc[:, 1],
                (dc * dc).sum(axis=1) - (dr + length) ** 2,
                np.ones(dc.shape[0]),
            ],
            axis=1,
        )
        lin = np.ascontiguousarray(np.concatenate([tn_rows, cull_rows, disc_rows]))
        etab = np.zeros((m, 2, 3))
        etab[:, 0, 0:2] = a
        etab[:, 0, 2] = -1e-300
        etab[:, 1, 0:2] = r0
        dtab = np.ascontiguousarray(np.stack([dc, np.stack([-dc[:, 1], dc[:, 0]], axis=1)], axis=1))
        rl2 = ((dr * length) ** 2)[:, None]
        out = (lin, etab, dtab, rl2, m)
        self._fan_cache[length] = out
        return out

    def cast_fan(self, origin: FloatArray, deltas: FloatArray) -> FloatArray:
        """Fast cast of K rays of equal length from one ``origin`` (2,) inside the arena and
        outside every obstacle (the lidar), against the arena's inner faces and all obstacles.

        ``deltas`` is ``(K, 2)``. Returns alpha ``(K,)`` of the first entry; values above 1 (or
        inf) mean no entry within the ray. Same geometry as :meth:`cast` with ``inflate = 0``.
        See :meth:`cast_fan_t` (the same in metres, for ``(3, K)`` rays of known length).
        """
        d = np.asarray(deltas, dtype=np.float64)
        dirs = np.ones((3, d.shape[0]))
        dirs[0:2] = d.T
        length = math.hypot(float(d[0, 0]), float(d[0, 1]))
        return self.cast_fan_t(float(origin[0]), float(origin[1]), dirs, length) / length

    def cast_fan_t(self, ox: float, oy: float, dirs: FloatArray, length: float) -> FloatArray:
        """Distance [m] along each ray from ``(ox, oy)`` to its first entry (values above
        ``length``, or inf, mean no entry within the ray); the lidar's ranges before clipping.

        ``dirs (3, K)``: the ray vectors ``d`` [m] in rows 0-1, each of ``length`` [m] (the
        caller guarantees it; culling relies on it), and ones in row 2. Same geometry as
        :meth:`cast_fan`. Culling first, in one product with ``(ox, oy, 1, |o|^2)`` (see
        :meth:`_fan_tables`): an edge counts only when the origin is on its outer side
        (``tn < 0``, then the entry is ahead) and it may lie within reach; a disc only when
        within reach (a culled primitive could only give an entry beyond ``length``). Then
        edges: ray k enters edge m at ``alpha = tn / cross(d, e)`` when
        ``cross(d, e) <= sn <= 0`` (``sn`` the position along the edge); discs (origin outside):
        the smaller root of ``|rel + alpha d| = r``, real when ``|cross(rel, d)| <= r |d|``, ahead
        when moving towards the centre.
        """
        lin, etab, dtab, rl2, m = self._fan_tables(length)
        v = lin @ np.array([ox, oy, 1.0, ox * ox + oy * oy])
        tn = v[:m]  # length * tn
        keep = (tn < 0.0) & (v[m : 2 * m] <= 0.0)
        tn = tn[keep]
        if tn.shape[0]:
            # rows [A, -1e-300; R0 - rot90(o), 0]: den = cross(d, e) (< 0), sn = dot(R0 - rot90(o), d)
            x = (etab[keep] - np.array([[0.0, 0.0, 0.0], [-oy, ox, 0.0]])).reshape(-1, 3) @ dirs
            den = x[0::2]
            sn = x[1::2]
            ok = (sn <= 0.0) & (sn >= den)
            out = np.minimum.reduce(np.where(ok, tn[:, None] / den, np.inf), axis=0)
        else:
            out = np.full(dirs.shape[1], np.inf)
        keep_d = v[2 * m :] <= 0.0
        if np.count_nonzero(keep_d):
            # rows [c - o; rot90(c - o)]: nqb = -dot(rel, d) (> 0 moving towards), cr = cross
            x = (dtab[keep_d] - np.array([[ox, oy], [-oy, ox]])).reshape(-1, 2) @ dirs[0:2]
            nqb = x[0::2]
            cr = x[1::2]
            det = rl2[keep_d] - cr * cr
            ok = (det >= 0.0) & (nqb > 0.0)
            t = np.where(ok, nqb - np.sqrt(np.abs(det)), np.inf)
            out = np.minimum(out, np.minimum.reduce(t, axis=0) * (1.0 / length))
        return out

    def near(self, lo: FloatArray, hi: FloatArray, margin: float) -> NDArray[np.bool_] | None:
        """Obstacles whose bounding circle comes within ``margin`` of ``[lo, hi]``; None if none.

        The occupancy grid (:meth:`clear_box`) answers None first when it can.
        """
        if not self.kinds:
            return None
        x0, y0 = lo.tolist()
        x1, y1 = hi.tolist()
        if self.clear_box(x0, y0, x1, y1, margin):
            return None
        c = self.bound_c
        gap = np.maximum(np.maximum(lo - c, c - hi), 0.0)
        reach = self.bound_r + margin
        near = (gap * gap) @ self._ones2 <= reach * reach
        return near if near.any() else None


@dataclass(frozen=True)
class Primitives:
    """A subset of :class:`Geometry`'s primitive arrays (rows as described there)."""

    edges: FloatArray
    discs: FloatArray
    verts: FloatArray
    boxes: FloatArray
    caps: FloatArray
    circles: FloatArray
