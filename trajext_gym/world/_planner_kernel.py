"""The leader's leg planning compiled: :meth:`Leader._ensure_planned` in one kernel call.

:func:`plan_legs` plans the leader's next legs with the float operations of the Python planner
in ``leader.py``, in its order: the pattern's motion model, the walking leg's tries, the
fallback, the pause or the leg walked back. Its uniform draws come from the leader's
generator itself, in the planner's order (every draw of the planner is a float64 ``random()``;
:func:`~trajext_gym._bitgen.next_double` draws them from the bit generator's state), so the
generator ends where the Python planner leaves it. Each try's leg is checked by
:func:`~trajext_gym.world._kernels.thick_segment_verdict` on the scene's tables, the compiled
verdict of the world's clear-path query; a leg within its margin of a contact (UNSURE) needs
pymunk, which a kernel cannot call: the kernel then stops and returns :data:`NEED_PYTHON`, and
the leader takes the pass's draws back (:func:`~trajext_gym._bitgen.rewind`) and plans it in
Python from the unchanged state. Distances are ``math.hypot``'s
floats (:func:`~trajext_gym._pymath.py_hypot`).

The new legs are written as rows of the leader's own leg table (columns
:class:`~trajext_gym.world._leader_kernels.L`; a leg's kind is an index into :data:`KINDS`, its
model an index into ``LEADER_MODELS``) after the rows in use.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from trajext_gym._bitgen import next_double
from trajext_gym._jit import njit
from trajext_gym._pymath import py_hypot
from trajext_gym.world._kernels import CLEAR, UNSURE, thick_segment_verdict
from trajext_gym.world._leader_kernels import L

__all__ = ["KINDS", "NEED_PYTHON", "P", "S", "plan_legs"]

FloatArray = NDArray[np.float64]

#: the kinds of legs, by code (a yield leg is never planned; the yield walk inserts them)
KINDS: tuple[str, ...] = ("walk", "pause", "reverse", "yield")
_WALK, _PAUSE, _REVERSE = 0, 1, 2
_STOP_AND_GO, _REVERSAL = 1, 2  # model codes (LEADER_MODELS' order)
#: :func:`plan_legs`' answer when a leg check needs pymunk or the output rows run out
NEED_PYTHON = -1


@njit
def _draw(u: tuple[int, int], state: FloatArray) -> float:
    """The generator's next uniform draw (``u``: its :func:`~trajext_gym._bitgen.draw_source`),
    counted in ``state[S.DRAWN]``."""
    state[S.DRAWN] += 1.0
    return next_double(u[0], u[1])


class S(IntEnum):
    """Indices of the planner's state vector (read and written by :func:`plan_legs`)."""

    END_X, END_Y, END_T, HEADING, HAS_LAST, LAST_AX, LAST_AY, LAST_BX, LAST_BY = range(9)
    DRAWN, SIZE = 9, 10  # the draws used so far (a count, exact as a float)


class P(IntEnum):
    """Indices of the planner's parameter vector (constants of a leader and its scene)."""

    LEG_LO, LEG_HI, REV_LO, REV_HI, PAUSE_LO, PAUSE_HI, SPEED_MIN, SPEED_MAX = range(8)
    WALL_LO, WALL_X, WALL_Y, R_CLEAR, MARGIN, SIZE = range(8, 14)


@njit
def _add_leg(
    state: FloatArray,
    out: FloatArray,
    k: int,
    duration: float,
    vx: float,
    vy: float,
    kind: int,
    model: int,
) -> int:
    """``Leader._add_leg``: row ``k`` of ``out``, the plan's end moved on; returns ``k + 1``."""
    px, py, t0 = state[S.END_X], state[S.END_Y], state[S.END_T]
    t1 = t0 + duration
    ex, ey = px + vx * duration, py + vy * duration
    if kind != _PAUSE:
        state[S.HAS_LAST] = 1.0
        state[S.LAST_AX], state[S.LAST_AY], state[S.LAST_BX], state[S.LAST_BY] = px, py, ex, ey
        state[S.HEADING] = math.atan2(vy, vx)
    row = out[k]
    row[L.T0], row[L.PX], row[L.PY], row[L.VX], row[L.VY] = t0, px, py, vx, vy
    row[L.T1], row[L.KIND], row[L.MODEL], row[L.HEADING] = t1, kind, model, state[S.HEADING]
    state[S.END_X], state[S.END_Y], state[S.END_T] = ex, ey, t1
    return k + 1


@njit
def _fallback(
    u: tuple[int, int], state: FloatArray, p: FloatArray, model: int, out: FloatArray, k: int
) -> int:
    """``Leader._fallback``: walk back along the previous moving leg, else pause 1 s."""
    speed = p[P.SPEED_MIN] + (p[P.SPEED_MAX] - p[P.SPEED_MIN]) * _draw(u, state)
    if state[S.HAS_LAST] == 0.0:
        return _add_leg(state, out, k, 1.0, 0.0, 0.0, _PAUSE, model)
    ex, ey = state[S.END_X], state[S.END_Y]
    dx, dy = state[S.LAST_AX] - ex, state[S.LAST_AY] - ey
    length = py_hypot(dx, dy)
    if length < 1e-9:  # standing at the start of the previous leg: walk it forward again
        dx, dy = state[S.LAST_BX] - ex, state[S.LAST_BY] - ey
        length = py_hypot(dx, dy)
    if length < 1e-9:
        return _add_leg(state, out, k, 1.0, 0.0, 0.0, _PAUSE, model)
    return _add_leg(
        state, out, k, length / speed, speed * dx / length, speed * dy / length, _REVERSE, model
    )


@njit
def _leg(
    u: tuple[int, int],
    state: FloatArray,
    p: FloatArray,
    turn: float,
    tries: FloatArray,
    lo: float,
    hi: float,
    kind: int,
    model: int,
    out: FloatArray,
    k: int,
    scene: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
) -> int:
    """``Leader._walk_leg`` (``turn`` 0) or ``_reverse_leg`` (``turn`` pi): the tries of
    ``_try_legs`` (with ``_try_leg``), turned from the last heading by ``turn``, until one is
    clear, else the fallback; returns the new row count, or :data:`NEED_PYTHON` if a check was
    UNSURE. ``scene``: the leg check's ``(obs, edges, discs, segments)``."""
    obs, edges, discs, segments = scene
    base = state[S.HEADING] + turn if turn != 0.0 else state[S.HEADING]
    smin, smax = p[P.SPEED_MIN], p[P.SPEED_MAX]
    for a in range(tries.shape[0]):
        u0, u1, u2 = _draw(u, state), _draw(u, state), _draw(u, state)
        heading = base + (2.0 * u0 - 1.0) * tries[a, 0]
        length = (lo + (hi - lo) * u1) * tries[a, 1]
        speed = smin + (smax - smin) * u2
        px, py = state[S.END_X], state[S.END_Y]
        c, s = math.cos(heading), math.sin(heading)
        ex, ey = px + length * c, py + length * s
        if ex < p[P.WALL_LO] or ey < p[P.WALL_LO] or ex > p[P.WALL_X] or ey > p[P.WALL_Y]:
            continue
        verdict = thick_segment_verdict(
            obs, edges, discs, segments, px, py, ex, ey, p[P.R_CLEAR], p[P.MARGIN]
        )
        if verdict == UNSURE:
            return NEED_PYTHON
        if verdict == CLEAR:
            return _add_leg(state, out, k, length / speed, speed * c, speed * s, kind, model)
    return _fallback(u, state, p, model, out, k)


@njit
def plan_legs(
    u: tuple[int, int],
    t: float,
    state: FloatArray,
    p: FloatArray,
    fixed_model: int,
    cum_models: FloatArray,
    walk_tries: FloatArray,
    reverse_tries: FloatArray,
    obs: FloatArray,
    edges: FloatArray,
    discs: FloatArray,
    segments: FloatArray,
    out: FloatArray,
    k: int,
) -> int:
    """``Leader._ensure_planned(t)``: plan patterns of legs until the plan's end reaches ``t``.

    ``u`` is the generator's :func:`~trajext_gym._bitgen.draw_source`; ``state`` (:class:`S`)
    the plan's end, heading and last moving leg, updated in place (``DRAWN``: the draws made,
    0 at the start);
    ``p`` (:class:`P`) the constants; ``fixed_model`` the episode's model code with the
    per-episode mix, else -1: each pattern draws its model from ``cum_models``, the cumulative
    model probabilities; ``walk_tries``/``reverse_tries`` the ``(spread, length scale)`` of
    each try; the obstacle tables and the scene's segments those of the clear-path query. The
    new legs go into the rows ``k, k + 1, ...`` of the leg table ``out (cap, L.SIZE)``; returns
    the rows then in use, or :data:`NEED_PYTHON` (a leg check needed pymunk, or ``out`` is
    full), after which ``state`` and the rows from ``k`` on are to be discarded and the draws
    taken back (the leader plans that pass in Python).
    """
    cap = out.shape[0]
    scene = (obs, edges, discs, segments)
    while state[S.END_T] < t:
        if k + 3 > cap:  # (a pattern adds <= 2 legs)
            return NEED_PYTHON
        model = fixed_model
        if model < 0:
            w = _draw(u, state)
            model = 0
            while model < cum_models.shape[0] and cum_models[model] <= w:  # bisect_right
                model += 1
            model = min(model, cum_models.shape[0] - 1)
        k = _leg(
            u, state, p, 0.0, walk_tries, p[P.LEG_LO], p[P.LEG_HI], _WALK, model, out, k, scene
        )
        if k == NEED_PYTHON:
            return NEED_PYTHON
        if model == _STOP_AND_GO:
            lo, hi = p[P.PAUSE_LO], p[P.PAUSE_HI]
            k = _add_leg(state, out, k, lo + (hi - lo) * _draw(u, state), 0.0, 0.0, _PAUSE, model)
        elif model == _REVERSAL:
            lo, hi = p[P.REV_LO], p[P.REV_HI]
            k = _leg(u, state, p, math.pi, reverse_tries, lo, hi, _REVERSE, model, out, k, scene)
            if k == NEED_PYTHON:
                return NEED_PYTHON
    return k
