"""Compiled kernels of the world's geometric queries (lidar, line of sight, sweep, clearance)
and of the layout generator's greedy scan.

One kernel call per query; the tables they read are built by
:class:`~trajext_gym.world.obstacles.Geometry` (layouts documented there):

* ``obs (N, 12)``, one row per obstacle: bounding circle ``[bcx, bcy, brad]``, ``kind`` (0 box,
  1 wall, 2 circle), six shape parameters for the signed distance (box ``[cx, cy, cos, sin,
  half width, half height]``, wall ``[ax, ay, dx, dy, radius, 1 / |d|^2]``, circle ``[cx, cy,
  radius, 0, 0, 0]``), then its edge rows ``[e0, e1)`` (as floats);
* ``edges (M, 12)``: ``[v0x, v0y, Ax, Ay, C, R0x, R0y, ux, uy, L, r, owner]`` with
  ``A = (ey, -ex) = |e| n``, ``C = dot(v0, A)``, ``R0 = (-v0y, v0x)``, ``u = e / |e|``,
  ``L = |e|``, ``r`` the edge's radius (an edge offset by ``s`` along ``n`` has ``C + s L`` and
  ``R0 + s u``); a box's edge ``j`` starts at its corner ``j``;
* ``discs (N, 6)``: per obstacle up to two discs ``[x0, y0, x1, y1, r, count]`` (a circle, or a
  wall's two end caps).

Every obstacle is tested only when its bounding circle can matter (an exact cull: a culled
obstacle cannot change the answer). No fastmath: the results are the same bit for bit in every
process.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from trajext_gym._jit import njit
from trajext_gym._pymath import py_hypot

__all__ = [
    "cast_obstacle",
    "chords",
    "clearance",
    "geometry_tables",
    "layout_rows",
    "lidar",
    "obstacle_distance",
    "point_clearance",
    "segment_clear",
    "sweep",
    "thick_segment_verdict",
]

_INF = math.inf

FloatArray = NDArray[np.float64]


@njit
def obstacle_distance(obs: np.ndarray, i: int, px: float, py: float) -> float:
    """Signed distance [m] from ``(px, py)`` to obstacle ``i`` (negative inside)."""
    kind = obs[i, 3]
    if kind == 0.0:  # box
        dx = px - obs[i, 4]
        dy = py - obs[i, 5]
        ca = obs[i, 6]
        sa = obs[i, 7]
        lx = abs(dx * ca + dy * sa) - obs[i, 8]
        ly = abs(-dx * sa + dy * ca) - obs[i, 9]
        inside = min(max(lx, ly), 0.0)
        return math.hypot(max(lx, 0.0), max(ly, 0.0)) + inside
    if kind == 1.0:  # wall: capsule
        wx = px - obs[i, 4]
        wy = py - obs[i, 5]
        dx = obs[i, 6]
        dy = obs[i, 7]
        s = min(max((wx * dx + wy * dy) * obs[i, 9], 0.0), 1.0)
        return math.hypot(wx - s * dx, wy - s * dy) - obs[i, 8]
    return math.hypot(px - obs[i, 4], py - obs[i, 5]) - obs[i, 6]


@njit
def _cast_disc(
    ox: float, oy: float, dx: float, dy: float, qa: float, cx: float, cy: float, rr: float
) -> float:
    """First entry alpha in [0, 1] of ``o + alpha d`` into the disc (inf if none; starting
    inside is not an entry)."""
    ax = ox - cx
    ay = oy - cy
    qb = ax * dx + ay * dy
    if qb >= 0.0:  # not moving towards the centre
        return _INF
    det = qb * qb - qa * (ax * ax + ay * ay - rr * rr)
    if det < 0.0:
        return _INF
    t = (-qb - math.sqrt(det)) / qa
    if t >= 0.0 and t <= 1.0:
        return t
    return _INF


@njit
def cast_obstacle(
    obs: np.ndarray,
    edges: np.ndarray,
    discs: np.ndarray,
    i: int,
    ox: float,
    oy: float,
    dx: float,
    dy: float,
    inflate: float,
) -> float:
    """First entry alpha in [0, 1] of the point ``o + alpha d`` into obstacle ``i`` inflated by
    ``inflate`` [m] (inf if none). A point starting inside does not "enter" (test starts with
    :func:`obstacle_distance`).

    Edges offset by ``r + inflate``, front-facing: entry at ``alpha = tn / cross(d, e)`` when
    ``cross(d, e) <= tn <= 0`` and ``cross(d, e) <= sn <= 0`` (``tn = cross(p0 - o, e)``, ``sn``
    the position along the edge); discs of radius ``r + inflate``; with ``inflate > 0`` a box's
    corners as discs of radius ``inflate``.
    """
    best = _INF
    cross_od = ox * dy - oy * dx
    e0 = int(obs[i, 10])
    e1 = int(obs[i, 11])
    for m in range(e0, e1):
        ax = edges[m, 2]
        ay = edges[m, 3]
        den = ax * dx + ay * dy  # cross(d, e) < 0: moving against n
        if den >= 0.0:
            continue
        off = edges[m, 10] + inflate
        tn = edges[m, 4] + off * edges[m, 9] - (ax * ox + ay * oy)
        if tn > 0.0 or tn < den:
            continue
        sn = (edges[m, 5] + off * edges[m, 7]) * dx + (edges[m, 6] + off * edges[m, 8]) * dy
        sn -= cross_od
        if sn > 0.0 or sn < den:
            continue
        alpha = tn / den
        if alpha < best:
            best = alpha
    qa = dx * dx + dy * dy
    nd = int(discs[i, 5])
    if nd:
        rr = discs[i, 4] + inflate
        for q in range(nd):
            t = _cast_disc(ox, oy, dx, dy, qa, discs[i, 2 * q], discs[i, 2 * q + 1], rr)
            if t < best:
                best = t
    if inflate > 0.0 and obs[i, 3] == 0.0:  # box corners, rounded by the inflation
        for m in range(e0, e1):
            t = _cast_disc(ox, oy, dx, dy, qa, edges[m, 0], edges[m, 1], inflate)
            if t < best:
                best = t
    return best


@njit
def point_clearance(
    obs: np.ndarray, px: float, py: float, width: float, height: float, arena: bool
) -> tuple[float, int]:
    """Signed distance from ``(px, py)`` to the nearest obstacle and its index (``-1`` the arena
    boundary when ``arena``, ``-2`` nothing: distance inf).

    An obstacle whose bounding circle is farther than the best distance so far is skipped (its
    distance is at least ``|p - c| - brad``).
    """
    b = _INF
    bi = -2
    for i in range(obs.shape[0]):
        lower = math.hypot(px - obs[i, 0], py - obs[i, 1]) - obs[i, 2]
        if lower > b:
            continue
        d = obstacle_distance(obs, i, px, py)
        if d < b:
            b = d
            bi = i
    if arena:
        d = min(min(px, width - px), min(py, height - py))
        if d < b:
            b = d
            bi = -1
    return b, bi


@njit
def clearance(
    obs: np.ndarray, points: np.ndarray, width: float, height: float, arena: bool
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`point_clearance` of each of ``points (N, 2)``: distances ``(N,)``, indices ``(N,)``."""
    n = points.shape[0]
    best = np.empty(n)
    idx = np.empty(n, dtype=np.int64)
    for k in range(n):
        best[k], idx[k] = point_clearance(obs, points[k, 0], points[k, 1], width, height, arena)
    return best, idx


@njit
def lidar(
    obs: np.ndarray,
    edges: np.ndarray,
    discs: np.ndarray,
    ox: float,
    oy: float,
    c: float,
    s: float,
    units: np.ndarray,
    length: float,
    width: float,
    height: float,
    out: np.ndarray,
) -> None:
    """Ranges [m] ``(K,)`` into ``out`` from ``(ox, oy)`` (inside the arena, outside every
    obstacle) along the rays ``rot(c, s) units[k]`` (unit vectors ``(K, 2)``), clipped to
    ``length``.

    The arena's inner faces analytically, then per ray every obstacle whose bounding circle the
    ray (of ``length``) meets: :func:`cast_obstacle` with ``d = length * unit``.
    """
    nk = units.shape[0]
    no = obs.shape[0]
    # obstacles within reach of the origin: their bounding circle's centre relative to it
    near = np.empty(no, dtype=np.int64)
    rel = np.empty((no, 2))
    nn = 0
    for i in range(no):
        rx = obs[i, 0] - ox
        ry = obs[i, 1] - oy
        reach = obs[i, 2] + length
        if rx * rx + ry * ry <= reach * reach:
            near[nn] = i
            rel[nn, 0] = rx
            rel[nn, 1] = ry
            nn += 1
    for k in range(nk):
        ux = c * units[k, 0] - s * units[k, 1]
        uy = s * units[k, 0] + c * units[k, 1]
        r = length
        if ux > 0.0:
            r = min(r, (width - ox) / ux)
        elif ux < 0.0:
            r = min(r, -ox / ux)
        if uy > 0.0:
            r = min(r, (height - oy) / uy)
        elif uy < 0.0:
            r = min(r, -oy / uy)
        dx = length * ux
        dy = length * uy
        for j in range(nn):
            i = near[j]
            rx = rel[j, 0]
            ry = rel[j, 1]
            brad = obs[i, 2]
            along = rx * ux + ry * uy
            if along < -brad or along - brad > r:  # behind, or beyond the nearest hit so far
                continue
            if abs(rx * uy - ry * ux) > brad:  # the ray's line misses the bounding circle
                continue
            alpha = cast_obstacle(obs, edges, discs, i, ox, oy, dx, dy, 0.0)
            if alpha <= 1.0:
                r = min(r, alpha * length)
        out[k] = r


@njit
def _bound_meets(
    obs: np.ndarray, i: int, ax: float, ay: float, dx: float, dy: float, pad: float
) -> bool:
    """True if the segment from ``(ax, ay)`` along ``(dx, dy)`` comes within ``pad`` [m] of
    obstacle ``i``'s bounding circle."""
    wx = obs[i, 0] - ax
    wy = obs[i, 1] - ay
    l2 = dx * dx + dy * dy
    t = 0.0
    if l2 > 0.0:
        t = min(max((wx * dx + wy * dy) * (1.0 / l2), 0.0), 1.0)
    ex = wx - t * dx
    ey = wy - t * dy
    reach = obs[i, 2] + pad
    return ex * ex + ey * ey <= reach * reach


@njit
def segment_clear(
    obs: np.ndarray,
    edges: np.ndarray,
    discs: np.ndarray,
    ax: float,
    ay: float,
    bx: float,
    by: float,
) -> bool:
    """True if the segment ``a -> b`` enters no obstacle and ``a`` lies in none (touching
    blocks); only obstacles whose bounding circle (padded by 1e-9 m) meets it are tested."""
    dx = bx - ax
    dy = by - ay
    for i in range(obs.shape[0]):
        if not _bound_meets(obs, i, ax, ay, dx, dy, 1e-9):
            continue
        if cast_obstacle(obs, edges, discs, i, ax, ay, dx, dy, 0.0) <= 1.0:
            return False
        if obstacle_distance(obs, i, ax, ay) <= 0.0:
            return False
    return True


#: ``thick_segment_verdict``'s answers: pymunk finds no contact / a contact / too close to tell
CLEAR, BLOCKED, UNSURE = 1, 0, -1


@njit
def _segment_shape_verdict(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    radius: float,
    sax: float,
    say: float,
    sbx: float,
    sby: float,
    sr: float,
    eps: float,
) -> int:
    """Chipmunk's ``cpShapeSegmentQuery`` of a disc of ``radius`` moving ``a -> b`` against a
    pymunk ``Segment`` from ``(sax, say)`` to ``(sbx, sby)`` of radius ``sr``, decided with the
    margin ``eps`` (UNSURE where a quantity it compares lies within it of its threshold).

    As Chipmunk: a start within ``radius`` of the segment is a contact; otherwise, if the line
    through ``a, b`` passes between the segment's end points shifted towards ``a`` by
    ``sr + radius``, only the crossing of that shifted face counts (a disc starting beside the
    segment's extension and moving into its rounded end is not reported), else only the two
    rounded ends do.
    """
    ex = sbx - sax
    ey = sby - say
    l2 = ex * ex + ey * ey
    t = 0.0
    if l2 > 0.0:
        t = min(max(((ax - sax) * ex + (ay - say) * ey) / l2, 0.0), 1.0)
    gap = math.hypot(ax - (sax + t * ex), ay - (say + t * ey)) - sr
    if gap < radius - eps:
        return BLOCKED
    if gap <= radius + eps:
        return UNSURE
    inv = 1.0 / (math.sqrt(l2) + 2.2250738585072014e-308)
    nx = ey * inv  # cpvrperp(cpvnormalize(b - a))
    ny = -ex * inv
    d = (sax - ax) * nx + (say - ay) * ny
    if abs(d) <= eps:
        return UNSURE
    rr = sr + radius
    fx, fy = (-nx, -ny) if d > 0.0 else (nx, ny)
    dx = bx - ax
    dy = by - ay
    length = math.hypot(dx, dy)
    if length == 0.0:
        return CLEAR  # (Chipmunk: no crossing of the face, no entry into an end)
    c1 = dx * (say + fy * rr - ay) - dy * (sax + fx * rr - ax)
    c2 = dx * (sby + fy * rr - ay) - dy * (sbx + fx * rr - ax)
    if abs(c1) <= eps * length or abs(c2) <= eps * length:
        return UNSURE
    if c1 * c2 < 0.0:  # the face
        d_offset = d - rr if d > 0.0 else d + rr
        a_d = -d_offset
        b_d = dx * nx + dy * ny - d_offset
        if abs(a_d) <= eps or abs(b_d) <= eps:
            return UNSURE
        return BLOCKED if a_d * b_d < 0.0 else CLEAR
    qa = dx * dx + dy * dy
    verdict = CLEAR
    for cx, cy in ((sax, say), (sbx, sby)):  # the rounded ends
        if _cast_disc(ax, ay, dx, dy, qa, cx, cy, rr - eps) <= 1.0:
            return BLOCKED
        if _cast_disc(ax, ay, dx, dy, qa, cx, cy, rr + eps) <= 1.0:
            verdict = UNSURE
    return verdict


@njit
def thick_segment_verdict(
    obs: np.ndarray,
    edges: np.ndarray,
    discs: np.ndarray,
    segments: np.ndarray,
    ax: float,
    ay: float,
    bx: float,
    by: float,
    radius: float,
    eps: float,
) -> int:
    """What ``obstacles.thick_segment_query`` (pymunk: a disc of ``radius`` moving from ``a``
    to ``b`` against the obstacles and the arena walls) answers, wherever the geometry decides
    it with the margin ``eps`` [m]: :data:`CLEAR`, :data:`BLOCKED`, or :data:`UNSURE` (ask
    pymunk). BLOCKED as soon as one shape is; CLEAR if every shape is.

    ``segments (K, 5)``: the scene's pymunk ``Segment`` shapes ``[ax, ay, bx, by, radius]``
    (the arena walls and the wall obstacles), decided as Chipmunk does
    (:func:`_segment_shape_verdict`). Boxes and circles (rows of ``obs`` of kind 0 and 2,
    culled by their bounding circles): a start within ``radius`` of one is a contact (as
    Chipmunk's query reports it), else a contact is the centre's entry into the obstacle grown
    by ``radius`` (:func:`cast_obstacle`), which Chipmunk's polygon and circle queries report
    exactly; UNSURE within ``eps`` of either.
    """
    unsure = False
    for k in range(segments.shape[0]):
        v = _segment_shape_verdict(
            ax,
            ay,
            bx,
            by,
            radius,
            segments[k, 0],
            segments[k, 1],
            segments[k, 2],
            segments[k, 3],
            segments[k, 4],
            eps,
        )
        if v == BLOCKED:
            return BLOCKED
        if v == UNSURE:
            unsure = True
    dx = bx - ax
    dy = by - ay
    for i in range(obs.shape[0]):
        if obs[i, 3] == 1.0 or not _bound_meets(obs, i, ax, ay, dx, dy, radius + 2.0 * eps):
            continue  # (a wall is one of the segments)
        gap = obstacle_distance(obs, i, ax, ay)
        if gap < radius - eps:
            return BLOCKED
        if gap <= radius + eps:
            unsure = True
        elif cast_obstacle(obs, edges, discs, i, ax, ay, dx, dy, radius - eps) <= 1.0:
            return BLOCKED
        elif cast_obstacle(obs, edges, discs, i, ax, ay, dx, dy, radius + eps) <= 1.0:
            unsure = True
    return UNSURE if unsure else CLEAR


@njit
def chords(
    coeffs: np.ndarray,
    tau_a: float,
    tau_b: float,
    radius: float,
    tol: float,
    n_min: int,
    n_max: int,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Sample times ``(N+1,)``, positions ``(K, N+1, 2)`` and the inflated radius of a sweep of
    the K polynomials ``coeffs (K, n+1, 2)`` (powers of local time) over ``[tau_a, tau_b]``.

    ``A`` bounds ``|f''|`` on the interval for every candidate (per axis
    ``sum_i i (i-1) |c_i| T^(i-2)``, ``T = max(|tau_a|, |tau_b|)``; ``A`` the largest norm of
    the two); the curve stays within ``A h^2 / 8`` of each chord of time step ``h``. ``N`` makes
    that at most ``tol``, within ``[n_min, n_max]``; the radius is inflated by it.
    """
    nc = coeffs.shape[0]
    n1 = coeffs.shape[1]
    length = tau_b - tau_a
    tmax = max(abs(tau_a), abs(tau_b))
    acc2 = 0.0
    for k in range(nc):
        bx = 0.0
        by = 0.0
        pw = 1.0
        for i in range(2, n1):
            w = i * (i - 1.0) * pw
            bx += w * abs(coeffs[k, i, 0])
            by += w * abs(coeffs[k, i, 1])
            pw *= tmax
        acc2 = max(acc2, bx * bx + by * by)
    acc = math.sqrt(acc2)
    n = n_min
    if acc > 0.0:
        x = length * math.sqrt(acc / (8.0 * tol)) - 1e-12
        if not x < n_max:
            n = n_max
        elif x > n_min:
            n = math.ceil(x)
    h = length / n
    inflated = radius + acc * h * h / 8.0
    taus = np.empty(n + 1)
    for j in range(n):
        taus[j] = tau_a + j * h
    taus[n] = tau_b
    pts = np.empty((nc, n + 1, 2))
    for k in range(nc):
        for j in range(n + 1):
            tau = taus[j]
            x = coeffs[k, n1 - 1, 0]
            y = coeffs[k, n1 - 1, 1]
            for i in range(n1 - 2, -1, -1):
                x = x * tau + coeffs[k, i, 0]
                y = y * tau + coeffs[k, i, 1]
            pts[k, j, 0] = x
            pts[k, j, 1] = y
    return taus, pts, inflated


@njit
def sweep(
    obs: np.ndarray,
    edges: np.ndarray,
    discs: np.ndarray,
    coeffs: np.ndarray,
    tau_a: float,
    tau_b: float,
    radius: float,
    tol: float,
    n_min: int,
    n_max: int,
    width: float,
    height: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The collision sweep of K candidates on the chords of :func:`chords`.

    Returns ``(t (K,), points (K, 2), what (K,))``: per candidate the local sample time up to
    which the inflated disc is provably clear (inf when clear), the position there and what it
    meets first (obstacle index, ``-1`` the arena, ``-2`` nothing). Contacts, in order of
    precedence: the first sample in contact with the arena boundary (the chord before it is the
    first one in contact: the arena is convex), a start inside an inflated obstacle (chord 0),
    then the first chord entering an inflated obstacle (the earliest entry along it decides
    which), counted only before the arena's chord. Only the obstacles whose bounding circle
    comes within the inflated radius of the candidate's samples' bounding box are tested.
    """
    taus, pts, rr = chords(coeffs, tau_a, tau_b, radius, tol, n_min, n_max)
    nc = pts.shape[0]
    n = pts.shape[1] - 1
    no = obs.shape[0]
    t_out = np.empty(nc)
    p_out = np.empty((nc, 2))
    what = np.empty(nc, dtype=np.int64)
    near = np.empty(no, dtype=np.int64)
    for k in range(nc):
        hit = n + 1
        w = -2
        x0 = x1 = pts[k, 0, 0]
        y0 = y1 = pts[k, 0, 1]
        for j in range(n + 1):
            x = pts[k, j, 0]
            y = pts[k, j, 1]
            x0 = min(x0, x)
            x1 = max(x1, x)
            y0 = min(y0, y)
            y1 = max(y1, y)
            if hit > n and (x < rr or x > width - rr or y < rr or y > height - rr):
                hit = max(j - 1, 0)
                w = -1
        nn = 0
        for i in range(no):
            gx = max(max(x0 - obs[i, 0], obs[i, 0] - x1), 0.0)
            gy = max(max(y0 - obs[i, 1], obs[i, 1] - y1), 0.0)
            reach = obs[i, 2] + rr
            if gx * gx + gy * gy <= reach * reach:
                near[nn] = i
                nn += 1
        if nn:
            sx = pts[k, 0, 0]
            sy = pts[k, 0, 1]
            best = _INF
            bi = -2
            for q in range(nn):
                i = near[q]
                d = obstacle_distance(obs, i, sx, sy)
                if d < best:
                    best = d
                    bi = i
            if best <= rr:
                hit = 0
                w = bi
            for j in range(min(hit, n)):
                ox = pts[k, j, 0]
                oy = pts[k, j, 1]
                dx = pts[k, j + 1, 0] - ox
                dy = pts[k, j + 1, 1] - oy
                best = _INF
                for q in range(nn):
                    i = near[q]
                    a = cast_obstacle(obs, edges, discs, i, ox, oy, dx, dy, rr)
                    if a < best:
                        best = a
                        bi = i
                if best <= 1.0:
                    hit = j
                    w = bi
                    break
        if hit <= n:
            t_out[k] = taus[hit]
            p_out[k, 0] = pts[k, hit, 0]
            p_out[k, 1] = pts[k, hit, 1]
        else:
            t_out[k] = _INF
            p_out[k, 0] = pts[k, n, 0]
            p_out[k, 1] = pts[k, n, 1]
        what[k] = w
    return t_out, p_out, what


@njit
def layout_rows(
    u: FloatArray,
    cum: FloatArray,
    box_lo: float,
    box_hi: float,
    wall_lo: float,
    wall_hi: float,
    width_lo: float,
    width_hi: float,
    circle_lo: float,
    circle_hi: float,
    gap: float,
    arena_w: float,
    arena_h: float,
    out: FloatArray,
) -> int:
    """The layout generator's candidates and greedy scan: rows ``[kind, x, y, angle, size0,
    size1]`` of the accepted obstacles into ``out (wanted, 6)``; returns how many.

    Candidate j takes its 6 uniforms ``u[j]``: the kind (0 box, 1 wall, 2 circle) where
    ``u[j, 0]`` falls among the cumulative probabilities ``cum`` (``np.searchsorted(...,
    side="right")``, at most 2), its sizes (a box's width and height, a wall's length and
    thickness, a circle's diameter twice), angle (0 for a circle), bounding radius ``rb``
    (a box's ``0.5 * np.hypot`` of its sizes) and centre, ``gap + rb`` inside the arena
    (``rb + gap + (W - 2 (rb + gap)) * u``). In order, a candidate that fits in the arena
    is accepted when its distance to every accepted one, ``math.hypot`` as CPython computes
    it (:func:`~trajext_gym._pymath.py_hypot`), is >= ``(rb_j + gap) + rb_i``, until ``out``
    is full. The floats of the numpy formulation, element by element."""
    wanted = out.shape[0]
    rbs = np.empty(wanted)
    k = 0
    for j in range(u.shape[0]):
        if k >= wanted:
            break
        kind = 0
        for c in range(cum.shape[0]):
            if cum[c] <= u[j, 0]:
                kind = c + 1
        kind = min(kind, 2)
        if kind == 0:
            a = box_lo + (box_hi - box_lo) * u[j, 1]
            b = box_lo + (box_hi - box_lo) * u[j, 2]
            rb = 0.5 * np.hypot(a, b)  # (numpy's, libm's: not py_hypot)
        elif kind == 1:
            a = wall_lo + (wall_hi - wall_lo) * u[j, 1]
            b = width_lo + (width_hi - width_lo) * u[j, 2]
            rb = 0.5 * (a + b)
        else:
            a = 2.0 * (circle_lo + (circle_hi - circle_lo) * u[j, 1])
            b = a
            rb = 0.5 * a
        lo = rb + gap
        if not (arena_w - lo >= lo and arena_h - lo >= lo):
            continue
        x = lo + (arena_w - 2.0 * lo) * u[j, 4]
        y = lo + (arena_h - 2.0 * lo) * u[j, 5]
        clear = True
        for i in range(k):
            if py_hypot(x - out[i, 1], y - out[i, 2]) < lo + rbs[i]:
                clear = False
                break
        if clear:
            row = out[k]
            row[0], row[1], row[2] = float(kind), x, y
            row[3] = 0.0 if kind == 2 else math.pi * u[j, 3]
            row[4], row[5] = a, b
            rbs[k] = rb
            k += 1
    return k


@njit
def _edge_row_into(
    edges: np.ndarray, e: int, a0: float, a1: float, b0: float, b1: float, r: float, idx: int
) -> None:
    """Row ``e`` of the edge table: ``[v0x, v0y, Ax, Ay, C, R0x, R0y, ux, uy, L, r, owner]`` of
    the edge ``(a0, a1) -> (b0, b1)`` of radius ``r`` of obstacle ``idx``."""
    e0, e1 = b0 - a0, b1 - a1
    length = py_hypot(e0, e1)
    ax, ay = e1, -e0
    row = edges[e]
    row[0], row[1], row[2], row[3] = a0, a1, ax, ay
    row[4], row[5], row[6] = a0 * ax + a1 * ay, -a1, a0
    row[7], row[8], row[9], row[10], row[11] = e0 / length, e1 / length, length, r, float(idx)


@njit
def geometry_tables(
    rows: np.ndarray, pad: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(obs (n, 12), edges (E, 12), discs (n, 6), bounding radii (n,))`` of the obstacles
    ``rows (n, 6)`` = ``[kind (0 box, 1 wall, 2 circle), cx, cy, angle, size0, size1]``, in the
    layouts of the module docstring; ``pad`` is added to each bounding radius in ``obs``.

    The floats of ``Obstacle.vertices``, ``.radius`` and ``.bounding_radius`` (``math.hypot`` as
    CPython computes it, :func:`~trajext_gym._pymath.py_hypot`): a box's 4 edges counter-
    clockwise, a wall's 2 sides (radius half its thickness) and its end caps as a disc row."""
    n = rows.shape[0]
    ne = 0
    for i in range(n):
        k = rows[i, 0]
        ne += 4 if k == 0.0 else (2 if k == 1.0 else 0)
    obs = np.zeros((n, 12))
    edges = np.empty((ne, 12))
    discs = np.zeros((n, 6))
    bound = np.empty(n)
    e = 0
    for i in range(n):
        k, cx, cy, angle, s0, s1 = (
            rows[i, 0],
            rows[i, 1],
            rows[i, 2],
            rows[i, 3],
            rows[i, 4],
            rows[i, 5],
        )
        e0 = e
        o = obs[i]
        if k == 2.0:  # circle
            r = 0.5 * s0
            bound[i] = r
            o[3], o[4], o[5], o[6] = 2.0, cx, cy, r
            d = discs[i]
            d[0], d[1], d[4], d[5] = cx, cy, r, 1.0
        else:
            ux, uy = math.cos(angle), math.sin(angle)
            vx, vy = -uy, ux
            if k == 1.0:  # wall
                half, r = 0.5 * s0, 0.5 * s1
                ax, ay = cx - half * ux, cy - half * uy
                bx, by = cx + half * ux, cy + half * uy
                _edge_row_into(edges, e, ax, ay, bx, by, r, i)
                _edge_row_into(edges, e + 1, bx, by, ax, ay, r, i)
                e += 2
                dx, dy = bx - ax, by - ay
                bound[i] = 0.5 * s0 + 0.5 * s1
                o[3], o[4], o[5], o[6], o[7], o[8] = 1.0, ax, ay, dx, dy, r
                o[9] = 1.0 / (dx * dx + dy * dy)
                d = discs[i]
                d[0], d[1], d[2], d[3], d[4], d[5] = ax, ay, bx, by, r, 2.0
            else:  # box
                hw, hh = 0.5 * s0, 0.5 * s1
                xs = (
                    cx - hw * ux - hh * vx,
                    cx + hw * ux - hh * vx,
                    cx + hw * ux + hh * vx,
                    cx - hw * ux + hh * vx,
                )
                ys = (
                    cy - hw * uy - hh * vy,
                    cy + hw * uy - hh * vy,
                    cy + hw * uy + hh * vy,
                    cy - hw * uy + hh * vy,
                )
                for j in range(4):
                    jn = (j + 1) % 4
                    _edge_row_into(edges, e + j, xs[j], ys[j], xs[jn], ys[jn], 0.0, i)
                e += 4
                bound[i] = 0.5 * py_hypot(s0, s1)
                o[3], o[4], o[5], o[6], o[7], o[8], o[9] = 0.0, cx, cy, ux, uy, hw, hh
        o[0], o[1], o[2] = cx, cy, bound[i] + pad
        o[10], o[11] = float(e0), float(e)
    return obs, edges, discs, bound
