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
        c = np.asarray(self.center, dtype=np.float64)
        if self.kind == "circle":
            return c.reshape(1, 2)
        ca, sa = math.cos(self.angle), math.sin(self.angle)
        u = np.array([ca, sa])
        v = np.array([-sa, ca])
        if self.kind == "wall":
            half = 0.5 * self.size[0]
            return np.stack([c - half * u, c + half * u])
        hw, hh = 0.5 * self.size[0], 0.5 * self.size[1]
        return np.stack([c - hw * u - hh * v, c + hw * u - hh * v, c + hw * u + hh * v, c - hw * u + hh * v])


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
    kind = np.minimum(np.searchsorted(np.cumsum(config.obstacle_kind_probs), u[:, 0], side="right"), 2)

    def lerp(bounds: tuple[float, float], x: FloatArray) -> FloatArray:
        return bounds[0] + (bounds[1] - bounds[0]) * x

    is_box, is_wall = kind == 0, kind == 1
    size_a = np.where(is_box, lerp(config.box_size, u[:, 1]),
                      np.where(is_wall, lerp(config.wall_length, u[:, 1]), 2.0 * lerp(config.circle_radius, u[:, 1])))
    size_b = np.where(is_box, lerp(config.box_size, u[:, 2]),
                      np.where(is_wall, lerp(config.wall_width, u[:, 2]), size_a))
    angle = np.where(kind == 2, 0.0, math.pi * u[:, 3])
    rb = np.where(is_box, 0.5 * np.hypot(size_a, size_b), np.where(is_wall, 0.5 * (size_a + size_b), 0.5 * size_a))
    gap = config.gap
    lo = rb + gap
    xs = lo + (config.arena_width - 2.0 * lo) * u[:, 4]
    ys = lo + (config.arena_height - 2.0 * lo) * u[:, 5]
    fits = (config.arena_width - lo >= lo) & (config.arena_height - lo >= lo)
    accepted: list[int] = []
    ax: list[float] = []
    ay: list[float] = []
    ar: list[float] = []
    hypot = math.hypot
    for j, x, y, r in zip(range(n), xs.tolist(), ys.tolist(), rb.tolist(), strict=True):
        if not fits[j]:
            continue
        rg = r + gap
        for cx, cy, cr in zip(ax, ay, ar, strict=True):
            if hypot(x - cx, y - cy) < rg + cr:
                break
        else:
            accepted.append(j)
            ax.append(x)
            ay.append(y)
            ar.append(r)
            if len(accepted) >= wanted:
                break
    return [
        Obstacle(OBSTACLE_KINDS[int(kind[j])], (float(xs[j]), float(ys[j])), float(angle[j]),
                 (float(size_a[j]), float(size_b[j])))
        for j in accepted
    ]


def add_to_space(space: pymunk.Space, obstacles: list[Obstacle], config: WorldConfig) -> list[pymunk.Shape]:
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
    bb = pymunk.BB(min(a[0], b[0]) - radius, min(a[1], b[1]) - radius,
                   max(a[0], b[0]) + radius, max(a[1], b[1]) + radius)
    best: pymunk.SegmentQueryInfo | None = None
    for shape in space.bb_query(bb, shape_filter):
        info = shape.segment_query(a, b, radius)
        if info is not None and info.shape is not None and (best is None or info.alpha < best.alpha):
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

    def __init__(self, obstacles: list[Obstacle], width: float, height: float) -> None:
        self.width = float(width)
        self.height = float(height)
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
                caps.append([float(a[0]), float(a[1]), float(d[0]), float(d[1]), r, float(i), 1.0 / float(d @ d)])
            else:
                discs.append([cx, cy, ob.radius, float(i)])
        self.edges = np.asarray(edges, dtype=np.float64).reshape(-1, _E_COLS)
        self.discs = np.asarray(discs, dtype=np.float64).reshape(-1, 4)
        self.verts = np.asarray(verts, dtype=np.float64).reshape(-1, 3)
        self.boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
        self.caps = np.asarray(caps, dtype=np.float64).reshape(-1, 7)
        # circles (for point clearance): the discs that are not capsule caps
        circ = [row for row, ob in ((d, obstacles[int(d[3])]) for d in discs) if ob.kind == "circle"]
        self.circles = np.asarray(circ, dtype=np.float64).reshape(-1, 4)
        self._finish(obstacles)
        # lidar table: the arena's inner faces (normals into the arena, extended beyond the
        # corners) then the obstacle edges offset by their radius, rows
        # [Ax, Ay, R0x, R0y, C, bounding-circle x, y, radius]
        w, h, x = self.width, self.height, 1.0
        arena = [((w + x, 0.0), (-(w + 2 * x), 0.0)), ((w, h + x), (0.0, -(h + 2 * x))),
                 ((-x, h), (w + 2 * x, 0.0)), ((0.0, -x), (0.0, h + 2 * x))]
        fan = []
        for (px, py), (ex, ey) in arena:
            fan.append([ey, -ex, -py, px, px * ey - py * ex, px + 0.5 * ex, py + 0.5 * ey,
                        0.5 * math.hypot(ex, ey)])
        e = self.edges
        for row in e:
            off = row[6]
            fan.append([row[11], row[12], row[14] + off * row[16], row[15] + off * row[17], row[13] + off * row[18],
                        row[8], row[9], row[10]])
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

    @staticmethod
    def _edge_row(a: FloatArray, b: FloatArray, r: float, idx: int) -> list[float]:
        e = b - a
        length = math.hypot(float(e[0]), float(e[1]))
        n = (float(e[1]) / length, -float(e[0]) / length)
        mid = 0.5 * (a + b)
        ax, ay = float(e[1]), -float(e[0])
        return [float(a[0]), float(a[1]), float(e[0]), float(e[1]), n[0], n[1], r, float(idx),
                float(mid[0]), float(mid[1]), 0.5 * length + r,
                ax, ay, float(a[0]) * ax + float(a[1]) * ay, -float(a[1]), float(a[0]),
                float(e[0]) / length, float(e[1]) / length, length]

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
        self._all = Primitives(self.edges, self.discs, self.verts, self.boxes, self.caps, self.circles)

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
    def clearance(self, points: FloatArray, arena: bool = True, prims: Primitives | None = None) -> tuple[FloatArray, NDArray[np.int64]]:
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
            d = np.minimum(np.minimum(p[:, 0], self.width - p[:, 0]), np.minimum(p[:, 1], self.height - p[:, 1]))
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
            c = e[:, _C] + off * e[:, _L]            # dot(p0 + off n, A)
            r0 = e[:, _R0] + off[:, None] * e[:, _U]  # rot90(p0 + off n) = (-py, px)
            tn = c[:, None] - a @ ot                  # (M, K) = cross(p0 - o, e)
            den = a @ dt                              # cross(d, e) < 0: moving against n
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
                self._cast_discs(origins, deltas, self._round_c, self._round_r + inflate, self._round_id, best, idx)
            elif pr.discs.shape[0]:
                dd = pr.discs
                self._cast_discs(origins, deltas, dd[:, 0:2], dd[:, 2] + inflate, dd[:, 3], best, idx)
            return best, idx
        if pr.discs.shape[0]:
            dd = pr.discs
            self._cast_discs(origins, deltas, dd[:, 0:2], dd[:, 2] + inflate, dd[:, 3], best, idx)
        if inflate > 0.0 and pr.verts.shape[0]:
            v = pr.verts
            self._cast_discs(origins, deltas, v[:, 0:2], np.full(v.shape[0], inflate), v[:, 2], best, idx)
        return best, idx

    @staticmethod
    def _cast_discs(
        origins: FloatArray, deltas: FloatArray, centers: FloatArray, rr: FloatArray, ids: FloatArray,
        best: FloatArray, idx: NDArray[np.int64],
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

    def cast_fan(self, origin: FloatArray, deltas: FloatArray) -> FloatArray:
        """Fast cast of K rays of equal length from one ``origin`` (2,) inside the arena and
        outside every obstacle (the lidar), against the arena's inner faces and all obstacles.

        Returns alpha ``(K,)`` of the first entry; values above 1 (or inf) mean no entry within
        the ray. Same geometry as :meth:`cast` with ``inflate = 0``; single-origin shortcuts: an
        edge can only be entered when the origin is on its outer side (``tn < 0``), then
        ``alpha > 0``; a disc (origin outside) is entered at the smaller, positive root. No
        culling: with a few dozen obstacles, whole-array operations beat selecting rows.
        """
        ox, oy = float(origin[0]), float(origin[1])
        dt = deltas.T  # (2, K)
        fan = self._fan
        tn = fan[:, 4] - fan[:, 0:2] @ origin
        rel = fan[:, 5:7] - origin
        reach = fan[:, 7] + math.sqrt(float(deltas[0] @ deltas[0]))
        # keep edges the origin faces (tn < 0) and that lie within the rays' length
        keep = (tn < 0.0) & ((rel * rel) @ self._ones2 <= reach * reach)
        fan = fan[keep]
        tn = tn[keep]
        if tn.shape[0]:
            den = fan[:, 0:2] @ dt  # (M, K) = cross(d, e)
            sn = fan[:, 2:4] @ dt - (ox * dt[1] - oy * dt[0])
            ok = (sn <= 0.0) & (sn >= den)
            out = np.where(ok, tn[:, None] / np.minimum(den, -1e-300), np.inf).min(axis=0)
        else:
            out = np.full(deltas.shape[0], np.inf)
        if self._disc_c.shape[0]:
            a = origin - self._disc_c
            d2 = (a * a) @ self._ones2
            qa = float(deltas[0] @ deltas[0])
            inr = d2 <= (self._disc_r + math.sqrt(qa)) ** 2
            if inr.any():
                a = a[inr]
                cc = d2[inr] - self._disc_r2[inr]
                qb = a @ dt  # (P, K)
                det = qb * qb - qa * cc[:, None]
                ok = (det >= 0.0) & (qb < 0.0)
                t = np.where(ok, -qb - np.sqrt(np.maximum(det, 0.0)), np.inf)
                out = np.minimum(out, t.min(axis=0) * (1.0 / qa))
        return out

    def near(self, lo: FloatArray, hi: FloatArray, margin: float) -> NDArray[np.bool_] | None:
        """Obstacles whose bounding circle comes within ``margin`` of ``[lo, hi]``; None if none."""
        if not self.kinds:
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
