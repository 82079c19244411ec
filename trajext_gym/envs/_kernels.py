"""Compiled kernels of the environment's step that join the core's and the world's kernels.

:func:`evaluate_candidate` is one decision's test of a designated waypoint, the work of
``TrajectoryExtender.evaluate`` with the env's collision validator, in one call: the solver's
affine map (:func:`~trajext_gym.core.solver._affine_next` from the current segment, or
:func:`~trajext_gym.core.solver._affine_restart` from rest), the restrictions check
(:func:`~trajext_gym.core._check_kernel.check_one` on the whole candidate) and, if it passes,
the world's collision sweep (:func:`~trajext_gym.world._kernels.sweep` over the candidate's
whole span). The same kernels on the same floats in the same order, so the verdicts are those
of the object path bit for bit (``tests/envs/test_env_golden.py`` and the what-if tests check
it); what it saves is the Python between them (checked public layers and per-step records).

:func:`drive_and_walk` is a step's motion unless the leader yields: the robot's positions on
its committed segment at the leader's substep times
(:func:`~trajext_gym.core.polynomial.held_path`'s kernel), the leader's walk on its planned legs
with the yield pre-test (:func:`~trajext_gym.world._leader_kernels.walk_ahead`, as
``Leader.advance`` walks) and, when the leader did not come within yield reach, the
contact test (:func:`~trajext_gym.world._leader_kernels.min_dist2_at_most`).

:func:`sense_and_encode` is what the robot senses at the end of a step and the observation it
gets: the line of sight to the leader (:func:`~trajext_gym.world._kernels.segment_clear`), the
lidar (:func:`~trajext_gym.world._kernels.lidar`) and the encoding
(:func:`~trajext_gym.envs.observation._encode_kernel`, as ``ObservationCodec.encode`` calls it).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trajext_gym._jit import njit
from trajext_gym._pymath import py_hypot
from trajext_gym.core._check_kernel import check_one
from trajext_gym.core.polynomial import _held_path_kernel
from trajext_gym.core.restrictions import LIMIT_NAMES
from trajext_gym.core.solver import _affine_next, _affine_restart
from trajext_gym.envs.observation import _encode_kernel
from trajext_gym.world._kernels import lidar, segment_clear, sweep
from trajext_gym.world._leader_kernels import _fill_times, min_dist2_at_most, walk_ahead

__all__ = [
    "COLLISION",
    "OVERFLOW",
    "clip_rows",
    "drive_and_walk",
    "evaluate_candidate",
    "sense_and_encode",
]

#: verdict bit of a candidate that meets the limits but whose sweep meets an obstacle or a wall
COLLISION = 1 << len(LIMIT_NAMES)
#: verdict of a next segment whose coefficients are not finite (the object path raises then)
OVERFLOW = -1

FloatArray = NDArray[np.float64]


@njit
def _acceleration(coeffs: FloatArray, tau: float) -> tuple[float, float]:
    """Acceleration of the local polynomial ``coeffs`` at ``tau`` (scalar Horner; at 0:
    ``2 c_2``), the float operations of the env's ``LeaderFollowEnv._acceleration``."""
    rows = coeffs.shape[0]
    if tau == 0.0:
        if rows < 3:
            return 0.0, 0.0
        return 2 * coeffs[2, 0], 2 * coeffs[2, 1]
    ax = ay = 0.0
    for i in range(rows - 1, 1, -1):
        k = i * (i - 1)
        ax = ax * tau + k * coeffs[i, 0]
        ay = ay * tau + k * coeffs[i, 1]
    return ax, ay


@njit
def _end_point(coeffs: FloatArray, t0: float, duration: float) -> tuple[float, float]:
    """The end point of the segment ``coeffs`` from ``t0`` lasting ``duration`` (scalar
    Horner, the float operations of ``core.extender._end_xy``)."""
    tau = (t0 + duration) - t0
    last = coeffs.shape[0] - 1
    x, y = coeffs[last, 0], coeffs[last, 1]
    for r in range(last - 1, -1, -1):
        x = x * tau + coeffs[r, 0]
        y = y * tau + coeffs[r, 1]
    return x, y


@njit
def evaluate_candidate(
    restart: bool,
    prev: FloatArray,
    prev_t0: float,
    prev_live: bool,
    t_jump: float,
    rest_x: float,
    rest_y: float,
    wx: float,
    wy: float,
    t0: float,
    out: FloatArray,
    big_g: FloatArray,
    g: FloatArray,
    r_pos: FloatArray,
    r_wp: FloatArray,
    duration: float,
    samples: int,
    vc2: float,
    v_max: float,
    c_max: float,
    w_max: float,
    a_max: float,
    collision_check: bool,
    obs: FloatArray,
    edges: FloatArray,
    discs: FloatArray,
    radius: float,
    tol: float,
    n_min: int,
    n_max: int,
    width: float,
    height: float,
) -> tuple[int, float, float, float, float]:
    """Fill ``out (n+1, 2)`` with the candidate for waypoint ``(wx, wy)``; return ``(verdict,
    jump_x, jump_y, end_x, end_y)``.

    The candidate starts at ``t0`` and lasts ``duration``: the next segment after ``prev``
    (``restart`` False) or the restart from rest at ``(rest_x, rest_y)`` (``restart`` True).
    Verdict: :data:`OVERFLOW` if the next segment's coefficients are not finite, else the
    restriction violation bits (bit ``i``: ``LIMIT_NAMES[i]``), or :data:`COLLISION` when the
    limits hold but ``collision_check`` is on and the robot's sweep over ``[t0, t0 + duration]``
    meets something; 0 = accepted. Only for an accepted candidate (zeros otherwise): the jump
    of the acceleration at ``t_jump``, the candidate's against the previous segment's (``prev``
    from ``prev_t0``, counted only if ``prev_live``: the robot was still driving it), and the
    candidate's end point (where it comes to rest).
    """
    if restart:
        _affine_restart(r_pos, r_wp, rest_x, rest_y, wx, wy, out)
    elif not _affine_next(big_g, g, prev, wx, wy, out):
        return OVERFLOW, 0.0, 0.0, 0.0, 0.0
    code = check_one(out, 0.0, duration, samples, vc2, v_max, c_max, w_max, a_max)[5]
    if code != 0:
        return code, 0.0, 0.0, 0.0, 0.0
    if collision_check:
        t_clear = sweep(
            obs,
            edges,
            discs,
            out.reshape((1, out.shape[0], 2)),
            0.0,
            (t0 + duration) - t0,
            radius,
            tol,
            n_min,
            n_max,
            width,
            height,
        )[0]
        if t_clear[0] != math.inf:
            return COLLISION, 0.0, 0.0, 0.0, 0.0
    ox, oy = _acceleration(prev, t_jump - prev_t0) if prev_live else (0.0, 0.0)
    nx, ny = _acceleration(out, t_jump - t0)
    ex, ey = _end_point(out, t0, duration)
    return 0, nx - ox, ny - oy, ex, ey


@njit
def drive_and_walk(
    coeffs: FloatArray,
    seg_t0: float,
    seg_t_end: float,
    hold_x: float,
    hold_y: float,
    t_velocity: float,
    contact2: float,
    t_prev: float,
    sub: float,
    n: int,
    legs: FloatArray,
    i: int,
    reach2: float,
    heading: float,
    heading_speed: float,
    robot: FloatArray,
    vel: FloatArray,
    leader: FloatArray,
) -> tuple[float, int, int, int, bool]:
    """``(heading, k0, k_end, drop, contact)`` of ``n`` substeps from ``t_prev`` (times
    ``sub * (j + 1) + t_prev``, the last exactly ``t_prev + n * sub``); the robot's positions
    go into ``robot (n, 2)``, its velocity into ``vel (2,)`` (zeros given), the leader's
    positions into ``leader (n, 2)`` (the caller allocates them: returning new arrays to
    Python costs more than allocating them there).

    The robot drives ``coeffs`` (from ``seg_t0``, held at its end after ``seg_t_end``; no rows:
    it stands at ``(hold_x, hold_y)``), its velocity taken at ``t_velocity``; its heading
    becomes the velocity's direction if its speed (``math.hypot``'s float) exceeds
    ``heading_speed``, else stays ``heading``. The leader walks its leg table's rows ``legs``
    from leg ``i`` as :func:`~trajext_gym.world._leader_kernels.walk_ahead` does (the
    arguments from ``t_prev`` on are those ``Leader._walk_ahead`` returns), which gives
    ``k0``, ``k_end`` and ``drop``; ``k0`` is the first substep within ``reach2`` (squared
    yield reach) of the robot, -1 if none (then ``contact``: some substep's squared centre
    distance is <= ``contact2``; else the leader must yield and ``contact`` is not computed).
    """
    times = np.empty(n)
    _fill_times(t_prev, sub, times)
    if coeffs.shape[0] == 0:
        for k in range(n):
            robot[k, 0] = hold_x
            robot[k, 1] = hold_y
    else:
        _held_path_kernel(coeffs, seg_t0, seg_t_end, times, t_velocity, robot, vel)
    k0, k_end, drop = walk_ahead(legs, i, t_prev, sub, robot, reach2, times, leader)
    contact = False
    if k0 == -1:
        contact = min_dist2_at_most(robot, leader, contact2)
    if py_hypot(vel[0], vel[1]) > heading_speed:
        heading = math.atan2(vel[1], vel[0])
    return heading, k0, k_end, drop, contact


@njit
def sense_and_encode(
    robot: FloatArray,
    velocity: FloatArray,
    leader: FloatArray,
    leader_velocity: FloatArray,
    sight_range: float,
    c: float,
    s: float,
    obs: FloatArray,
    edges: FloatArray,
    discs: FloatArray,
    units: FloatArray,
    length: float,
    width: float,
    height: float,
    o: NDArray[np.float32],
    start: NDArray[np.intp],
    scale: FloatArray,
    bounds: FloatArray,
    ax: float,
    ay: float,
    seen: FloatArray,
    seen_velocity: FloatArray,
    seen_age: float,
    stopped: float,
    time_to_stop: float,
    prev_rejected: float,
    prev_action: FloatArray,
    waypoints: FloatArray,
    ranges: FloatArray,
) -> tuple[float, bool]:
    """``(distance to the leader, visible)`` of the robot at ``robot (2,)`` heading ``(c, s)``
    (cosine, sine), its lidar ranges into ``ranges (K,)`` and its observation into ``o``
    (float32).

    The distance is ``math.hypot``'s float (:func:`~trajext_gym._pymath.py_hypot`). The leader
    at ``leader (2,)`` with velocity ``leader_velocity`` is visible when its distance is within
    ``sight_range`` and the segment to it is clear. The observation then holds the leader as
    seen now (age 0), else as last seen (``seen``, ``seen_velocity``, ``seen_age`` s ago);
    ``velocity`` is the robot's, ``(ax, ay)`` the anchor, all world frame; the flags and
    ``time_to_stop`` as ``ObservationCodec.encode`` takes them.
    """
    px, py, lx, ly = robot[0], robot[1], leader[0], leader[1]
    distance = py_hypot(lx - px, ly - py)
    visible = distance <= sight_range and segment_clear(obs, edges, discs, px, py, lx, ly)
    lidar(obs, edges, discs, px, py, c, s, units, length, width, height, ranges)
    sight, sight_velocity, age = (
        (leader, leader_velocity, 0.0) if visible else (seen, seen_velocity, seen_age)
    )
    _encode_kernel(
        o,
        start,
        scale,
        bounds,
        c,
        s,
        velocity[0],
        velocity[1],
        ax - px,
        ay - py,
        sight[0] - px,
        sight[1] - py,
        sight_velocity[0],
        sight_velocity[1],
        1.0 if visible else 0.0,
        age,
        stopped,
        time_to_stop,
        prev_rejected,
        ranges,
        prev_action,
        waypoints,
    )
    return distance, visible


@njit
def clip_rows(actions: NDArray[Any], out: FloatArray) -> int:
    """``out = clip(float64(actions), -1, 1)`` for rows ``(N, d)`` of any real dtype; returns
    the first row holding a non-finite entry (``out`` then incomplete), -1 if none."""
    for i in range(actions.shape[0]):
        for j in range(actions.shape[1]):
            v = np.float64(actions[i, j])
            if not math.isfinite(v):
                return i
            out[i, j] = min(max(v, -1.0), 1.0)
    return -1
