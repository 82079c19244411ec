"""The leader's yield walk compiled: substep by substep, waiting for the robot in its way.

:func:`yield_walk` is ``Leader._yield_walk``'s loop (see "Yielding to the robot" in
``leader.py``) on the leg table: each substep the leader moves to its planned position unless
that ends within yield reach of the robot and brings it closer, in which case it holds its
position and the plan is delayed by the substep (a yield leg is inserted or extended and the
later legs are shifted). Where the leader has waited for its patience, the plan must be cut
and a leg drawn away from the robot, which needs the leader's Python planner: the kernel stops
there and returns the substep, and the leader replans and calls it again from that substep.

It walks the leader's own leg table (columns
:class:`~trajext_gym.world._leader_kernels.L`), the first ``m`` rows in use, with room after
them for the legs it inserts; the walk's state vector is :class:`W`.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from trajext_gym._jit import njit
from trajext_gym.world._leader_kernels import L, _leg_of

__all__ = ["YIELD_KIND", "W", "yield_walk"]

FloatArray = NDArray[np.float64]

YIELD_KIND = 3  # the index of "yield" in _planner_kernel.KINDS
_ROW = int(L.SIZE)  # (a leg row's length, as a compile-time constant)


class W(IntEnum):
    """Indices of the yield walk's state vector (read and written by :func:`yield_walk`)."""

    PX, PY, T_A, WAITED, YIELDING, END_T, M, CUR, SIZE = range(9)


@njit
def _insert(legs: FloatArray, w: FloatArray, k: int, row: FloatArray) -> None:
    """``Leader._insert_leg``: ``row`` becomes leg ``k``, the current leg index follows."""
    m = int(w[W.M])
    for r in range(m, k, -1):
        legs[r] = legs[r - 1]
    legs[k] = row
    w[W.M] = m + 1
    if k <= int(w[W.CUR]):
        w[W.CUR] += 1


@njit
def _delay(legs: FloatArray, w: FloatArray, t_a: float, wait: float, eps_t: float) -> None:
    """``Leader._delay``: hold the position ``(PX, PY)`` from ``t_a`` for ``wait`` s."""
    m = int(w[W.M])
    i = _leg_of(legs[:m], t_a, 0)
    if i > 0 and legs[i - 1, L.KIND] == YIELD_KIND and abs(legs[i - 1, L.T1] - t_a) <= eps_t:
        legs[i - 1, L.T1] += wait
        shift_from = i
    else:
        px, py = w[W.PX], w[W.PY]
        model = legs[i, L.MODEL]
        split = legs[i, L.T0] < t_a - eps_t
        # standing keeps the heading of the last moving leg: the one split, else the one before
        heading = legs[i, L.HEADING] if split or i == 0 else legs[i - 1, L.HEADING]
        row = np.empty(_ROW)
        if split:  # split leg i at t_a: its rest starts at (PX, PY)
            row[:] = legs[i]
            row[L.T0], row[L.PX], row[L.PY], row[L.HEADING] = t_a, px, py, heading
            _insert(legs, w, i + 1, row)
            legs[i, L.T1] = t_a
            i += 1
        row[L.T0], row[L.PX], row[L.PY] = t_a, px, py
        row[L.VX], row[L.VY], row[L.T1] = 0.0, 0.0, t_a + wait
        row[L.KIND], row[L.MODEL], row[L.HEADING] = YIELD_KIND, model, heading
        _insert(legs, w, i, row)
        shift_from = i + 1
    for k in range(shift_from, int(w[W.M])):
        legs[k, L.T0] += wait
        legs[k, L.T1] += wait
    w[W.END_T] += wait


@njit
def yield_walk(
    legs: FloatArray,
    w: FloatArray,
    positions: FloatArray,
    times: FloatArray,
    robot: FloatArray,
    j0: int,
    replanned: bool,
    reach2: float,
    patience: float,
    eps_t: float,
) -> int:
    """Walk the substeps ``j0, j0 + 1, ...`` of ``times`` against the robot's ``robot``
    positions, writing the leader's into ``positions``; returns -1 when all are walked, else
    the substep where the leader must replan (nothing of it walked yet). ``replanned``: the
    plan was just cut at substep ``j0``, which is walked without the patience test."""
    for j in range(j0, times.shape[0]):
        t_j = times[j]
        rx, ry = robot[j, 0], robot[j, 1]
        px, py, t_a = w[W.PX], w[W.PY], w[W.T_A]
        k = _leg_of(legs[: int(w[W.M])], t_j, 0)
        dt = t_j - legs[k, L.T0]
        cx, cy = legs[k, L.PX] + legs[k, L.VX] * dt, legs[k, L.PY] + legs[k, L.VY] * dt
        dc = (cx - rx) ** 2 + (cy - ry) ** 2
        blocked = dc < reach2 and dc < (px - rx) ** 2 + (py - ry) ** 2
        if blocked and w[W.WAITED] >= patience - eps_t and not (replanned and j == j0):
            return j
        if blocked:
            _delay(legs, w, t_a, t_j - t_a, eps_t)
            w[W.WAITED] += t_j - t_a
            w[W.YIELDING] = 1.0
            cx, cy = px, py
        else:
            w[W.WAITED] = 0.0
            w[W.YIELDING] = 0.0
        positions[j, 0] = cx
        positions[j, 1] = cy
        w[W.PX], w[W.PY], w[W.T_A] = cx, cy, t_j
    return -1
