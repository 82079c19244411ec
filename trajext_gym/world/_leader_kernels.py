"""Compiled kernels of the leader's per-step work (numba, :func:`trajext_gym._jit.njit`).

The leader's planned legs are the rows of one table, sorted by start time, whose columns are
:class:`L`: ``[t0, px, py, vx, vy, t1, kind, model, heading]`` (start time [s], start position
[m], velocity [m/s], end time [s], the kind's index into
:data:`~trajext_gym.world._planner_kernel.KINDS`, the motion model's into ``LEADER_MODELS``,
the heading [rad] of the last moving leg). The walks read the first five columns
(:func:`walk_ahead` also the end time). The position at time ``t`` is that of the last leg
with ``t0 <= t`` (the first leg for earlier times): ``p0 + v * (t - t0)``, the same IEEE operations in the same order as the numpy expression
``p0s[i] + vs[i] * (times - t0s[i])[:, None]`` with ``i = searchsorted(t0s, times, "right") - 1``
it replaces, so the results are equal bit for bit.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from trajext_gym._jit import njit

__all__ = [
    "L",
    "all_finite",
    "eval_legs",
    "min_dist2_at_most",
    "walk_ahead",
    "walk_leg",
    "walk_legs",
]


class L(IntEnum):
    """The columns of the leader's leg table (see the module docstring)."""

    T0, PX, PY, VX, VY, T1, KIND, MODEL, HEADING, SIZE = range(10)


@njit
def _leg_of(legs: np.ndarray, t: float, k: int) -> int:
    """Index of the last leg with ``t0 <= t``, scanning forward from ``k`` (0 if none)."""
    m = legs.shape[0]
    while k + 1 < m and legs[k + 1, 0] <= t:
        k += 1
    return k


@njit
def all_finite(a: np.ndarray) -> bool:
    """True if every entry of the ``(n, 2)`` array ``a`` is finite."""
    for j in range(a.shape[0]):
        if not (np.isfinite(a[j, 0]) and np.isfinite(a[j, 1])):
            return False
    return True


@njit
def _first_within(positions: np.ndarray, robot: np.ndarray, reach2: float) -> int:
    """First row whose squared distance to ``robot`` is ``< reach2`` (-1 if none or no robot)."""
    if robot.shape[0] == 0:
        return -1
    for j in range(positions.shape[0]):
        dx = positions[j, 0] - robot[j, 0]
        dy = positions[j, 1] - robot[j, 1]
        if dx * dx + dy * dy < reach2:
            return j
    return -1


@njit
def _fill_times(t_prev: float, sub: float, times: np.ndarray) -> None:
    n = times.shape[0]
    for j in range(n):
        times[j] = sub * (j + 1) + t_prev
    times[n - 1] = t_prev + n * sub


@njit
def walk_leg(
    legs: np.ndarray,
    i: int,
    t_prev: float,
    sub: float,
    robot: np.ndarray,
    reach2: float,
    times: np.ndarray,
    positions: np.ndarray,
) -> int:
    """:func:`walk_legs` for an advance lying on leg ``i`` alone (no search for the legs)."""
    if not all_finite(robot):
        return -2
    _fill_times(t_prev, sub, times)
    t0, px, py, vx, vy = legs[i, L.T0], legs[i, L.PX], legs[i, L.PY], legs[i, L.VX], legs[i, L.VY]
    for j in range(times.shape[0]):
        dt = times[j] - t0
        positions[j, 0] = px + vx * dt
        positions[j, 1] = py + vy * dt
    return _first_within(positions, robot, reach2)


@njit
def walk_legs(
    legs: np.ndarray,
    t_prev: float,
    sub: float,
    robot: np.ndarray,
    reach2: float,
    times: np.ndarray,
    positions: np.ndarray,
) -> int:
    """One advance: fill ``times (n,)`` and ``positions (n, 2)``; test them against ``robot``.

    ``times[j] = sub * (j + 1) + t_prev``, the last exactly ``t_prev + n * sub``; positions on
    the legs at those times. ``robot`` is ``(n, 2)`` or ``(0, 2)`` (no robot). Returns ``-2``
    if ``robot`` has a non-finite entry (nothing computed), else the first substep whose
    squared distance to the robot is ``< reach2`` (``-1`` if none).
    """
    if not all_finite(robot):
        return -2
    _fill_times(t_prev, sub, times)
    k = 0
    for j in range(times.shape[0]):
        t = times[j]
        k = _leg_of(legs, t, k)
        dt = t - legs[k, 0]
        positions[j, 0] = legs[k, 1] + legs[k, 3] * dt
        positions[j, 1] = legs[k, 2] + legs[k, 4] * dt
    return _first_within(positions, robot, reach2)


@njit
def walk_ahead(
    legs: np.ndarray,
    i: int,
    t_prev: float,
    sub: float,
    robot: np.ndarray,
    reach2: float,
    times: np.ndarray,
    positions: np.ndarray,
) -> tuple[int, int, int]:
    """One advance of the leader from ``t_prev`` on the leg table's rows in use ``legs``,
    ``i`` being the current leg: :func:`walk_leg` on leg ``i`` when the advance ends before
    it does, else :func:`walk_legs` (the same floats either way).

    Returns ``(k0, k_end, drop)``: ``k0`` as :func:`walk_legs` (``-2``: ``robot`` not finite,
    nothing else computed); ``k_end`` the leg holding the advance's end; ``drop`` how many
    legs at the front ended before ``t_prev`` (the last leg is never counted), which the
    leader prunes.
    """
    n = times.shape[0]
    t_new = t_prev + n * sub  # (the last substep time, as _fill_times sets it)
    if legs[i, L.T1] > t_new and legs[i, L.T0] <= t_prev:
        k0 = walk_leg(legs, i, t_prev, sub, robot, reach2, times, positions)
        k_end = i
    else:
        k0 = walk_legs(legs, t_prev, sub, robot, reach2, times, positions)
        k_end = _leg_of(legs, t_new, 0)
    m = legs.shape[0]
    drop = 0
    while drop + 1 < m and legs[drop, L.T1] < t_prev:
        drop += 1
    return k0, k_end, drop


@njit
def eval_legs(legs: np.ndarray, times: np.ndarray, out: np.ndarray) -> None:
    """Positions ``out (N, 2)`` on the legs at ``times (N,)`` (any order)."""
    for j in range(times.shape[0]):
        t = times[j]
        k = _leg_of(legs, t, 0)
        dt = t - legs[k, 0]
        out[j, 0] = legs[k, 1] + legs[k, 3] * dt
        out[j, 1] = legs[k, 2] + legs[k, 4] * dt


@njit
def min_dist2_at_most(a: np.ndarray, b: np.ndarray, limit2: float) -> bool:
    """True if ``min_j |a_j - b_j|^2 <= limit2``; ``b`` is ``(N, 2)`` like ``a`` or ``(1, 2)``.

    As ``np.minimum.reduce`` of the squared distances then ``<=``: no rows, or a NaN in any
    distance, gives False.
    """
    n = a.shape[0]
    if n == 0:
        return False
    one = b.shape[0] == 1
    best = np.inf
    for j in range(n):
        k = 0 if one else j
        dx = a[j, 0] - b[k, 0]
        dy = a[j, 1] - b[k, 1]
        d = dx * dx + dy * dy
        if d != d:
            return False
        if d < best:
            best = d
    return best <= limit2
