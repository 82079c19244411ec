"""Compiled kernels of the hand-written designators (``agents.heuristic``).

:func:`pursuit_rows` is ``PursuitDesignator.designate`` for N decoded observations in one call:
per row the pursuit target (:func:`pursuit_target`), its step clipped to the reachable region
(:func:`shape_step`) and the obstacle avoidance (:func:`avoid`, whose scan is
:func:`avoid_scan`: lidar ranges to points, the anchor's own clearance, then the candidate
directions at step scales 1.0, 0.6, 0.3 for the first whose segment from the anchor keeps the
needed distance to every point). The single-observation methods call the same kernels with one
row, so a batch's row i is the single decision bit for bit. :func:`pursuit_actions` is
``PursuitDesignator.act`` / ``act_batch`` in one call: the observation's decoding, the same
rows and the waypoint's action.

The kernels perform the same IEEE operations in the same order as the numpy formulation they
replaced (``np.linalg.norm`` of a 2-vector as ``sqrt(x² + y²)``, a 2-vector dot product as
``x₁x₂ + y₁y₂``, ``np.angle(np.exp(1j·x))`` as ``atan2(sin x, cos x)``, Python's ``min``/``max``
with their tie rules), so they return the same waypoints bit for bit (tested against that numpy
reference and against actions recorded before the change in ``tests/agents/``).

Compiled with the project's settings (``trajext_gym._jit.njit``: no fastmath, so no FMA
contraction and no reassociation).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from trajext_gym._jit import njit

__all__ = [
    "avoid",
    "avoid_scan",
    "pursuit_actions",
    "pursuit_rows",
    "pursuit_target",
    "residual_clip",
    "shape_step",
]

_SCALES = (1.0, 0.6, 0.3)


@njit
def avoid_scan(
    ranges: NDArray[np.float64],
    ray_dirs: NDArray[np.float64],
    hit_range: float,
    ax: float,
    ay: float,
    length: float,
    cos_ang: NDArray[np.float64],
    sin_ang: NDArray[np.float64],
    clearance: float,
) -> tuple[int, float, float]:
    """The avoidance scan of ``PursuitDesignator.avoid`` (robot frame, metres).

    Args:
        ranges: lidar ranges ``(R,)``; rays with ``range < hit_range`` are obstacle points
            ``range · ray_dirs[i]``.
        ray_dirs: unit ray directions ``(R, 2)``.
        hit_range: range below which a ray is a return [m].
        ax, ay: the anchor ``A``.
        length: the step length ``|W - A|`` [m].
        cos_ang, sin_ang: cos and sin of the candidate directions ``(K,)``, in preference order.
        clearance: clearance wanted from every point [m] (capped at the anchor's own
            clearance minus 1 mm).

    Returns:
        ``(status, x, y)``: status 0 when there is no obstacle point (keep the step), 1 when
        ``(x, y)`` is the first clear candidate end ``A + scale·length·(cos, sin)``, 2 when
        none is clear (hold at the anchor).
    """
    n_rays = ranges.shape[0]
    px = np.empty(n_rays)
    py = np.empty(n_rays)
    n = 0
    for i in range(n_rays):
        r = ranges[i]
        if r < hit_range:
            px[n] = r * ray_dirs[i, 0]
            py[n] = r * ray_dirs[i, 1]
            n += 1
    if n == 0:
        return 0, 0.0, 0.0
    # the anchor's own clearance: min over points of sqrt(dx² + dy²) (np.min propagates NaN)
    here = np.inf
    for p in range(n):
        dx = px[p] - ax
        dy = py[p] - ay
        dist = math.sqrt(dx * dx + dy * dy)
        if dist < here or math.isnan(dist):
            here = dist
            if math.isnan(dist):
                break
    lowered = here - 1e-3
    need = lowered if lowered < clearance else clearance  # Python's min(clearance, lowered)
    n_dirs = cos_ang.shape[0]
    for scale in _SCALES:
        reach = scale * length
        for k in range(n_dirs):
            ex = ax + reach * cos_ang[k]
            ey = ay + reach * sin_ang[k]
            sx = ex - ax
            sy = ey - ay
            dd = sx * sx + sy * sy
            den = dd if not (dd < 1e-12) else 1e-12  # np.maximum(dd, 1e-12)
            clear = True
            for p in range(n):
                rx = px[p] - ax
                ry = py[p] - ay
                u = (rx * sx + ry * sy) / den
                if u < 0.0:  # np.clip(u, 0, 1) (NaN stays NaN)
                    u = 0.0
                elif u > 1.0:
                    u = 1.0
                cx = px[p] - (ax + u * sx)
                cy = py[p] - (ay + u * sy)
                if not (math.sqrt(cx * cx + cy * cy) >= need):
                    clear = False
                    break
            if clear:
                return 1, ex, ey
    return 2, ax, ay


@njit
def pursuit_target(
    ax: float,
    ay: float,
    lpx: float,
    lpy: float,
    lvx: float,
    lvy: float,
    age: float,
    horizon: float,
    horizon_max: float,
    dist: float,
    offset_angle: float,
) -> tuple[float, float]:
    """The pursuit target ``W*`` (robot frame [m]): ``dist`` from the leader predicted
    ``min(horizon + age, horizon_max)`` s ahead, behind it and ``offset_angle`` off its track
    (beside it when the robot is ahead); the anchor when a standing leader is on the anchor."""
    h = horizon + age
    if horizon_max < h:  # Python's min(horizon + age, horizon_max)
        h = horizon_max
    lx = lpx + lvx * h
    ly = lpy + lvy * h
    speed = math.sqrt(lvx * lvx + lvy * lvy)
    if speed > 0.05:
        tx = lvx / speed
        ty = lvy / speed
    else:  # a standing leader: the line of sight from the anchor as its track
        ox = lx - ax
        oy = ly - ay
        n = math.sqrt(ox * ox + oy * oy)
        if n < 1e-9:
            return ax, ay
        tx = ox / n
        ty = oy / n
    rx = ax - lx
    ry = ay - ly
    bearing = math.atan2(tx * ry - ty * rx, tx * rx + ty * ry)
    side = 1.0 if bearing >= 0.0 else -1.0
    if abs(bearing) >= math.pi / 2:
        want = side * (math.pi - offset_angle)  # behind: off the track
    else:
        want = side * math.pi / 2  # ahead: step aside, never cross its path
    c = math.cos(want)
    s = math.sin(want)
    return lx + dist * (c * tx - s * ty), ly + dist * (s * tx + c * ty)


@njit
def shape_step(
    ax: float,
    ay: float,
    vx: float,
    vy: float,
    wx: float,
    wy: float,
    max_step: float,
    rest_speed: float,
    back_max: float,
    max_turn: float,
    turn_len_per_speed: float,
    slow_max: float,
) -> tuple[float, float]:
    """The target ``(wx, wy)`` with its step from the anchor clipped to the reachable region:
    a disc of ``max_step`` at rest; moving, a forward wedge of half-angle ``max_turn`` (a
    turning step at least ``turn_len_per_speed · speed · turn/max_turn`` long, at most
    ``max_step``; a target behind but off the line: ``slow_max`` straight on) plus a backward
    cone of 0.25 rad (at most ``back_max`` straight back)."""
    sx = wx - ax
    sy = wy - ay
    length = math.sqrt(sx * sx + sy * sy)
    if length < 1e-9:
        return ax, ay
    speed = math.sqrt(vx * vx + vy * vy)
    if math.sqrt(ax * ax + ay * ay) > 1e-6:
        mx, my = ax, ay  # the direction of motion: towards the anchor, else the velocity
    else:
        mx, my = vx, vy
    if speed < rest_speed or math.sqrt(mx * mx + my * my) < 1e-9:
        f = max_step / length
        if not (f < 1.0):  # Python's min(1.0, f)
            f = 1.0
        return ax + sx * f, ay + sy * f
    heading = math.atan2(my, mx)
    x = math.atan2(sy, sx) - heading
    turn = math.atan2(math.sin(x), math.cos(x))  # wrapped to [-pi, pi]
    if abs(turn) > math.pi - 0.25:
        a = heading + math.pi  # reverse straight back along the line of motion
        if back_max < length:
            length = back_max
    else:
        a = heading + min(max(turn, -max_turn), max_turn)
        if max_step < length:
            length = max_step
        bent = abs(turn)
        if max_turn < bent:
            bent = max_turn
        need = turn_len_per_speed * speed * (bent / max_turn)
        if max_step < need:
            need = max_step
        if need > length:  # Python's max(length, need)
            length = need
        if abs(turn) > math.pi / 2:  # behind but off the line: slow down, turn later
            if slow_max < length:
                length = slow_max
            a = heading
    return ax + length * math.cos(a), ay + length * math.sin(a)


@njit
def avoid(
    ranges: NDArray[np.float64],
    ray_dirs: NDArray[np.float64],
    hit_range: float,
    ax: float,
    ay: float,
    wx: float,
    wy: float,
    offsets: NDArray[np.float64],
    clearance: float,
) -> tuple[float, float]:
    """The waypoint ``(wx, wy)`` rotated about the anchor by the first of ``offsets`` [rad]
    (then shortened) whose swept segment is clear (:func:`avoid_scan`): itself when the step
    is shorter than 1e-9 m or no ray returns, the anchor when no candidate is clear."""
    sx = wx - ax
    sy = wy - ay
    length = math.sqrt(sx * sx + sy * sy)
    if length < 1e-9:
        return wx, wy
    base = math.atan2(sy, sx)
    k = offsets.shape[0]
    cos_ang = np.empty(k)
    sin_ang = np.empty(k)
    for j in range(k):
        ang = base + offsets[j]
        cos_ang[j] = math.cos(ang)
        sin_ang[j] = math.sin(ang)
    status, x, y = avoid_scan(
        ranges, ray_dirs, hit_range, ax, ay, length, cos_ang, sin_ang, clearance
    )
    if status == 0:
        return wx, wy
    return x, y


@njit
def _pursuit_row(
    stages: int,
    ax: float,
    ay: float,
    vx: float,
    vy: float,
    lx: float,
    ly: float,
    lvx: float,
    lvy: float,
    age: float,
    ranges: NDArray[np.float64],
    tx: float,
    ty: float,
    tp: NDArray[np.float64],
    sp: NDArray[np.float64],
    ray_dirs: NDArray[np.float64],
    hit_range: float,
    offsets: NDArray[np.float64],
    clearance: float,
) -> tuple[float, float]:
    """Pursuit's ``stages`` (see :func:`pursuit_rows`) for one decoded observation; ``(tx,
    ty)`` is the given target of stages 1 and 2."""
    wx, wy = tx, ty
    if stages == 0 or stages == 3:
        wx, wy = pursuit_target(ax, ay, lx, ly, lvx, lvy, age, tp[0], tp[1], tp[2], tp[3])
    if stages == 1 or stages == 3:
        wx, wy = shape_step(ax, ay, vx, vy, wx, wy, sp[0], sp[1], sp[2], sp[3], sp[4], sp[5])
    if stages == 2 or stages == 3:
        wx, wy = avoid(ranges, ray_dirs, hit_range, ax, ay, wx, wy, offsets, clearance)
    return wx, wy


@njit
def pursuit_rows(
    stages: int,
    anchors: NDArray[np.float64],
    velocities: NDArray[np.float64],
    leader_positions: NDArray[np.float64],
    leader_velocities: NDArray[np.float64],
    leader_ages: NDArray[np.float64],
    ranges: NDArray[np.float64],
    targets: NDArray[np.float64],
    target_params: NDArray[np.float64],
    step_params: NDArray[np.float64],
    ray_dirs: NDArray[np.float64],
    hit_range: float,
    offsets: NDArray[np.float64],
    clearance: float,
) -> NDArray[np.float64]:
    """Pursuit's stages for ``N`` observations, one row each, into ``(N, 2)`` waypoints.

    ``stages``: 0 = the pursuit target only; 1 = shape the given ``targets``; 2 = avoid from
    the given ``targets``; 3 = all three from the observation (``designate``). Rows of the
    decoded observation: ``anchors``, ``velocities``, ``leader_positions``,
    ``leader_velocities`` ``(N, 2)``, ``leader_ages`` ``(N,)``, lidar ``ranges`` ``(N, R)``;
    ``target_params`` = (horizon, horizon_max, dist, offset_angle), ``step_params`` =
    (max_step, rest_speed, back_max, max_turn, turn_len_per_speed, slow_max).
    """
    n = anchors.shape[0]
    out = np.empty((n, 2))
    given = stages == 1 or stages == 2
    for i in range(n):
        out[i, 0], out[i, 1] = _pursuit_row(
            stages,
            anchors[i, 0],
            anchors[i, 1],
            velocities[i, 0],
            velocities[i, 1],
            leader_positions[i, 0],
            leader_positions[i, 1],
            leader_velocities[i, 0],
            leader_velocities[i, 1],
            leader_ages[i],
            ranges[i],
            targets[i, 0] if given else 0.0,
            targets[i, 1] if given else 0.0,
            target_params,
            step_params,
            ray_dirs,
            hit_range,
            offsets,
            clearance,
        )
    return out


@njit
def pursuit_actions(
    obs: NDArray[np.floating],
    scale: NDArray[np.float64],
    cols: NDArray[np.intp],
    target_params: NDArray[np.float64],
    step_params: NDArray[np.float64],
    ray_dirs: NDArray[np.float64],
    hit_range: float,
    offsets: NDArray[np.float64],
    clearance: float,
    action_scale: float,
    stop: float,
    low: NDArray[np.float32],
    high: NDArray[np.float32],
    out: NDArray[np.float32],
) -> bool:
    """Pursuit's actions for raw observations ``obs (N, obs_dim)`` into ``out (N, dim)``
    (float32); True if every action lies in ``[low, high]`` (else the caller names the bad row).

    Per row: the observation decoded (each entry times its ``scale``, as
    ``ObservationCodec.decode``; ``cols`` = the first column of the anchor, velocity, leader
    position, leader velocity, leader age and lidar blocks, then the number of rays), the
    waypoint of :func:`pursuit_rows`' stage 3, and the action of
    ``observation.target_to_action``: ``clip((waypoint - anchor) / action_scale, -1, 1)``,
    plus ``stop`` as a third entry when it is not 0.
    """
    n = obs.shape[0]
    c_a, c_v, c_l, c_lv, c_age, c_lid, rays = (
        cols[0],
        cols[1],
        cols[2],
        cols[3],
        cols[4],
        cols[5],
        cols[6],
    )
    ranges = np.empty(rays)
    ok = True
    dim = out.shape[1]
    for i in range(n):
        row = obs[i]
        for j in range(rays):
            ranges[j] = np.float64(row[c_lid + j]) * scale[c_lid + j]
        ax = np.float64(row[c_a]) * scale[c_a]
        ay = np.float64(row[c_a + 1]) * scale[c_a + 1]
        wx, wy = _pursuit_row(
            3,
            ax,
            ay,
            np.float64(row[c_v]) * scale[c_v],
            np.float64(row[c_v + 1]) * scale[c_v + 1],
            np.float64(row[c_l]) * scale[c_l],
            np.float64(row[c_l + 1]) * scale[c_l + 1],
            np.float64(row[c_lv]) * scale[c_lv],
            np.float64(row[c_lv + 1]) * scale[c_lv + 1],
            np.float64(row[c_age]) * scale[c_age],
            ranges,
            0.0,
            0.0,
            target_params,
            step_params,
            ray_dirs,
            hit_range,
            offsets,
            clearance,
        )
        out[i, 0] = _unit_clip((wx - ax) / action_scale)
        out[i, 1] = _unit_clip((wy - ay) / action_scale)
        if dim == 3:
            out[i, 2] = stop
        for j in range(dim):
            if not (out[i, j] >= low[j] and out[i, j] <= high[j]):
                ok = False
    return ok


@njit
def _unit_clip(v: float) -> float:
    """``np.clip(v, -1.0, 1.0)`` (NaN stays NaN)."""
    if v < -1.0:
        return -1.0
    if v > 1.0:
        return 1.0
    return v


@njit
def residual_clip(
    base: NDArray[np.floating],
    correction: NDArray[np.floating],
    scale: float,
    low: NDArray[np.floating],
    high: NDArray[np.floating],
    out: NDArray[np.float32],
) -> None:
    """``out = float32(clip(base + scale · correction, low, high))`` for rows ``(N, d)``, bounds
    ``(d,)``: the sum in float64, clipped as ``np.clip`` clips by bound arrays (a value not above
    ``low`` becomes ``low``, then one not below ``high`` becomes ``high``, so a tie gives the
    bound and its sign of zero; NaN stays NaN), then rounded to float32."""
    for i in range(base.shape[0]):
        for j in range(base.shape[1]):
            a = np.float64(base[i, j]) + scale * np.float64(correction[i, j])
            if a == a:  # (not NaN)
                lo, hi = np.float64(low[j]), np.float64(high[j])
                if not a > lo:
                    a = lo
                if not a < hi:
                    a = hi
            out[i, j] = np.float32(a)
