"""The extension solver: the next trajectory segment as an affine map of the previous one.

Kawabata (2016), Eqs. 5-21, read in segment-local time (``docs/method.md``, "Local time" and
"Conditioning"). Let ``prev`` be the current segment in its local time ``sigma`` and the next
segment ``f`` in its own local time ``tau = sigma - dt`` (it starts at the junction, ``prev``'s
``sigma = dt``). The next segment satisfies, per axis:

* ``f(0) = prev(dt)`` and ``f'(0) = prev'(dt)`` (C1; ``"C2"`` adds ``f''(0) = prev''(dt)``),
* ``f(j dt) = prev((j+1) dt)`` for ``j = 1 .. m-1`` (the shared waypoints keep their times),
* ``f(m dt) = waypoint`` (the newly designated waypoint) and ``f'(m dt) = 0`` (stop-capable).

In local time these rows do not depend on the step index ``k``, so the solution is a fixed affine
map computed once: ``next = G @ prev + g[:, None] * waypoint[None, :]`` (the same for x and y).
The free coefficients (there are ``n + 1 - rows`` of them) are fixed by ``objective``:

* ``"min-norm"`` -- the paper's mode (Eq. 21, ``D^+ H``): the minimum Euclidean norm of
  ``A1..An`` with time in seconds (``A0`` is fixed by the junction),
* ``"min-acceleration"`` / ``"min-jerk"`` -- minimum ``int_0^{m dt} |f''|^2`` resp. ``|f'''|^2``
  ``dtau`` (an equality-constrained quadratic program, solved once in closed form).

Also here: :func:`literal_next_coeffs`, the paper-literal absolute-time formulation (``D`` built
from absolute times, a pseudo-inverse every step), kept for the accuracy tests and benchmarks only.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajext_gym._jit import njit
from trajext_gym.core.polynomial import PolySegment

__all__ = ["CONTINUITIES", "OBJECTIVES", "ExtensionSolver", "literal_matrix", "literal_next_coeffs"]

FloatArray = NDArray[np.float64]

OBJECTIVES: tuple[str, ...] = ("min-norm", "min-acceleration", "min-jerk")
CONTINUITIES: tuple[str, ...] = ("C1", "C2")


# -- small linear-algebra helpers --------------------------------------------------------------
def _value_row(n: int, tau: float, order: int = 0) -> FloatArray:
    """Row ``r`` with ``r @ c = d^order/dtau^order sum_i c_i tau^i`` for ``n + 1`` coefficients."""
    row = np.zeros(n + 1)
    for i in range(order, n + 1):
        row[i] = math.perm(i, order) * tau ** (i - order)
    return row


def _objective_matrix(n: int, objective: str, duration: float) -> FloatArray:
    """Quadratic form ``Q`` (n+1, n+1) of the objective on the coefficient vector (one axis)."""
    if objective == "min-norm":
        q = np.eye(n + 1)
        q[0, 0] = 0.0  # A0 is fixed by the junction; the paper minimises |A1..An|
        return q
    order = 2 if objective == "min-acceleration" else 3
    q = np.zeros((n + 1, n + 1))
    for i in range(order, n + 1):
        for j in range(order, n + 1):
            p = i + j - 2 * order + 1
            q[i, j] = math.perm(i, order) * math.perm(j, order) * duration**p / p
    return q


def _qp_solution_map(a: FloatArray, q: FloatArray) -> FloatArray:
    """Linear map ``M`` with ``c = M @ b`` minimising ``c^T q c`` subject to ``a @ c = b``.

    Null-space method: ``c = a^+ b + N z`` with ``N`` an orthonormal basis of ``ker a``; the
    minimiser over ``z`` solves ``(N^T q N) z = -N^T q a^+ b``. ``a`` must have full row rank and
    ``q`` must be positive definite on ``ker a``: true for every setting the solver accepts (a
    polynomial that satisfies the homogeneous rows and has zero 2nd (3rd) derivative is zero).
    """
    a_pinv = np.linalg.pinv(a)
    _, s, vt = np.linalg.svd(a)
    rank = int(np.sum(s > s[0] * 1e-12))
    if rank < a.shape[0]:
        raise ValueError(f"constraint rows are linearly dependent (rank {rank} < {a.shape[0]})")
    null = vt[rank:].T
    if null.shape[1] == 0:
        sol = a_pinv
    else:
        reduced = null.T @ q @ null
        sol = a_pinv - null @ np.linalg.solve(reduced, null.T @ q @ a_pinv)
    # Iterative refinement of the right inverse (a @ sol = I): the Vandermonde rows are badly
    # scaled for large n and m*dt (columns tau^i), which leaves constraint residuals up to ~1e-5
    # (n=9, m=4, dt=5 s); each step squares the residual, and stays within the optimal family.
    eye = np.eye(a.shape[0])
    for _ in range(2):
        sol = sol + sol @ (eye - a @ sol)
    return np.asarray(sol, dtype=np.float64)


# -- compiled affine maps (one kernel call per query) --------------------------------------------
@njit
def _carry(big_g: FloatArray, prev: FloatArray, base: FloatArray) -> None:
    """``base[:] = G[:, :k] @ prev`` for ``prev (k, 2)``, ``k <= n + 1``: row ``i`` is
    ``sum_j G[i, j] prev[j]``, summed in increasing ``j`` (shared by the single and batched
    maps, so both give the same floats)."""
    k = prev.shape[0]
    for i in range(big_g.shape[0]):
        sx = 0.0
        sy = 0.0
        for j in range(k):
            gij = big_g[i, j]
            sx += gij * prev[j, 0]
            sy += gij * prev[j, 1]
        base[i, 0] = sx
        base[i, 1] = sy


@njit
def _affine_next(
    big_g: FloatArray, g: FloatArray, prev: FloatArray, wx: float, wy: float, out: FloatArray
) -> bool:
    """``out[:] = G[:, :k] @ prev + outer(g, (wx, wy))`` for ``prev (k, 2)``, ``k <= n + 1``;
    returns whether every result is finite.

    Row ``i`` is :func:`_carry`'s row plus ``g[i] w``: the batched :func:`_affine_next_batch`
    does the very same float operations (bit-identical results).
    """
    _carry(big_g, prev, out)
    ok = True
    for i in range(big_g.shape[0]):
        x = out[i, 0] + g[i] * wx
        y = out[i, 1] + g[i] * wy
        out[i, 0] = x
        out[i, 1] = y
        if not (np.isfinite(x) and np.isfinite(y)):
            ok = False
    return ok


@njit
def _affine_next_batch(
    big_g: FloatArray, g: FloatArray, prev: FloatArray, w: FloatArray, out: FloatArray
) -> bool:
    """:func:`_affine_next` for ``K`` waypoints ``w (K, 2)`` into ``out (K, n+1, 2)``."""
    n1 = big_g.shape[0]
    base = np.empty((n1, 2))
    _carry(big_g, prev, base)
    ok = True
    for c in range(w.shape[0]):
        wx = w[c, 0]
        wy = w[c, 1]
        for i in range(n1):
            x = base[i, 0] + g[i] * wx
            y = base[i, 1] + g[i] * wy
            out[c, i, 0] = x
            out[c, i, 1] = y
            if not (np.isfinite(x) and np.isfinite(y)):
                ok = False
    return ok


@njit
def _affine_restart(
    r_pos: FloatArray,
    r_wp: FloatArray,
    px: float,
    py: float,
    wx: float,
    wy: float,
    out: FloatArray,
) -> None:
    """``out[:] = outer(r_pos, p) + outer(r_wp, w)``: the restart coefficients ``(n+1, 2)``."""
    for i in range(r_pos.shape[0]):
        out[i, 0] = r_pos[i] * px + r_wp[i] * wx
        out[i, 1] = r_pos[i] * py + r_wp[i] * wy


def _as_xy(waypoint: ArrayLike, what: str = "waypoint") -> tuple[float, float]:
    """A finite ``(2,)`` point as two floats (``ValueError`` naming ``what`` otherwise)."""
    if type(waypoint) is tuple and len(waypoint) == 2:  # two Python floats: no array needed
        x, y = waypoint
        if type(x) is float and type(y) is float:
            if not (math.isfinite(x) and math.isfinite(y)):
                raise ValueError(f"{what} must be finite, got {[x, y]}")
            return x, y
    w = np.asarray(waypoint, dtype=np.float64)
    if w.shape != (2,):
        raise ValueError(f"{what} must have shape (2,), got {w.shape}")
    x, y = w.tolist()
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{what} must be finite, got {[x, y]}")
    return x, y


def _as_waypoints(waypoints: ArrayLike) -> FloatArray:
    w = np.asarray(waypoints, dtype=np.float64)
    if w.ndim != 2 or w.shape[1] != 2:
        raise ValueError(f"waypoints must have shape (K, 2), got {w.shape}")
    if not np.all(np.isfinite(w)):
        bad = np.flatnonzero(~np.all(np.isfinite(w), axis=1))
        raise ValueError(f"waypoints must be finite; rows {bad[:10].tolist()} are not")
    return w


class ExtensionSolver:
    """Computes the next trajectory segment from the current one and a designated waypoint.

    Args:
        n: polynomial degree of every segment (``n + 1`` coefficients per axis).
        m: segment length in decision periods: each segment lasts ``m * dt`` seconds, ``m >= 1``.
        dt: decision period ``Delta t`` [s], finite and > 0.
        objective: how the coefficients left free by the constraints are chosen, one of
            :data:`OBJECTIVES` (``"min-norm"`` is the paper's mode).
        continuity: ``"C1"`` (position and velocity at the junction, the paper) or ``"C2"``
            (also acceleration).

    Needs ``n + 1 >= m + 3`` coefficients for C1 (``m + 4`` for C2). All matrices are
    precomputed at construction; every call is an affine map (a compiled kernel: one call per
    query; single and batched calls give the same floats bit for bit). Attributes ``G`` (n+1, n+1) and
    ``g`` (n+1,) are read-only: ``next = G @ prev + g[:, None] * waypoint[None, :]`` with ``prev``
    the previous coefficients (zero-padded to degree ``n``). Restarts from rest use a second
    precomputed map (:meth:`restart_coeffs`). Other attributes: ``n``, ``m``, ``dt``,
    ``duration`` (= ``m * dt`` [s]), ``objective``, ``continuity``, ``n_rows`` (constraint rows
    per axis) and :attr:`spectral_radius` (min-norm with spare coefficients can exceed 1: the
    chain then grows without bound on long missions even with bounded waypoints).
    """

    def __init__(
        self,
        n: int = 5,
        m: int = 2,
        dt: float = 2.0,
        objective: str = "min-norm",
        continuity: str = "C1",
    ) -> None:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise ValueError(f"n must be an int, got {n!r}")
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)):
            raise ValueError(f"m must be an int, got {m!r}")
        n, m = int(n), int(m)
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be finite and > 0 [s], got {dt}")
        if m < 1:
            raise ValueError(f"m must be >= 1, got {m}")
        if objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {objective!r}; expected one of {OBJECTIVES}")
        if continuity not in CONTINUITIES:
            raise ValueError(f"unknown continuity {continuity!r}; expected one of {CONTINUITIES}")
        rows = m + 3 + (1 if continuity == "C2" else 0)
        if n + 1 < rows:
            raise ValueError(
                f"n={n} gives {n + 1} coefficients per axis but m={m} with {continuity} continuity "
                f"imposes {rows} constraint rows: need n >= {rows - 1}"
            )
        self.n = n
        self.m = m
        self.dt = dt
        self.objective = objective
        self.continuity = continuity
        self.duration = m * dt
        self.n_rows = rows

        q = _objective_matrix(n, objective, self.duration)
        big_g, small_g = self._build_extension(q)
        big_g.setflags(write=False)
        small_g.setflags(write=False)
        self._G = big_g
        self._g = small_g
        self._min_prev_duration = self.duration * (1.0 - 1e-12)
        self._rho: float | None = None
        r_pos, r_wp = self._build_restart(q)
        r_pos.setflags(write=False)
        r_wp.setflags(write=False)
        self._r_pos = r_pos  # (n+1,): restart coeffs = outer(r_pos, position) + outer(r_wp, wp)
        self._r_wp = r_wp
        # writeable private copies for the kernels (a read-only array costs more to pass)
        self._Gk, self._gk = big_g.copy(), small_g.copy()
        self._rk_pos, self._rk_wp = r_pos.copy(), r_wp.copy()

    # -- construction of the affine maps ----------------------------------------------------
    def _build_extension(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        n, m, dt = self.n, self.m, self.dt
        rows_a: list[FloatArray] = []
        rows_b: list[FloatArray] = []  # rhs as a linear function of (prev coeffs (n+1), waypoint)
        zero_wp = np.zeros(n + 2)

        def rhs_prev(sigma: float, order: int) -> FloatArray:
            r = zero_wp.copy()
            r[: n + 1] = _value_row(n, sigma, order)
            return r

        rows_a.append(_value_row(n, 0.0, 0))
        rows_b.append(rhs_prev(dt, 0))
        rows_a.append(_value_row(n, 0.0, 1))
        rows_b.append(rhs_prev(dt, 1))
        if self.continuity == "C2":
            rows_a.append(_value_row(n, 0.0, 2))
            rows_b.append(rhs_prev(dt, 2))
        for j in range(1, m):
            rows_a.append(_value_row(n, j * dt, 0))
            rows_b.append(rhs_prev((j + 1) * dt, 0))
        rows_a.append(_value_row(n, m * dt, 0))
        r = zero_wp.copy()
        r[n + 1] = 1.0
        rows_b.append(r)
        rows_a.append(_value_row(n, m * dt, 1))
        rows_b.append(zero_wp.copy())
        a = np.array(rows_a)
        b = np.array(rows_b)
        sol = _qp_solution_map(a, q) @ b  # (n+1, n+2)
        return np.ascontiguousarray(sol[:, : n + 1]), np.ascontiguousarray(sol[:, n + 1])

    def _build_restart(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        n, dur = self.n, self.duration
        rows_a = [_value_row(n, 0.0, 0), _value_row(n, 0.0, 1)]
        rows_b = [[1.0, 0.0], [0.0, 0.0]]
        if self.continuity == "C2":  # at rest: zero acceleration too
            rows_a.append(_value_row(n, 0.0, 2))
            rows_b.append([0.0, 0.0])
        rows_a += [_value_row(n, dur, 0), _value_row(n, dur, 1)]
        rows_b += [[0.0, 1.0], [0.0, 0.0]]
        sol = _qp_solution_map(np.array(rows_a), q) @ np.array(rows_b)  # (n+1, 2)
        return np.ascontiguousarray(sol[:, 0]), np.ascontiguousarray(sol[:, 1])

    # -- properties ---------------------------------------------------------------------------
    @property
    def G(self) -> FloatArray:
        """Read-only ``(n+1, n+1)`` map from the previous coefficients to the next."""
        return self._G

    @property
    def spectral_radius(self) -> float:
        """``max |eig(G)|``: above 1 the chain amplifies its own state geometrically.

        With waypoints held bounded, a long mission stays bounded only if this is below 1. The
        paper's setting (n=5, m=2, dt=2 s, C1, min-norm) gives about 0.57; min-acceleration and min-jerk
        stay below 1 in every setting tried, but min-norm with spare coefficients (e.g. n=7, m=2)
        does not (``benchmarks/bench_core.py`` prints a table).
        """
        if self._rho is None:
            self._rho = float(np.max(np.abs(np.linalg.eigvals(self._G))))
        return self._rho

    @property
    def g(self) -> FloatArray:
        """Read-only ``(n+1,)`` map from the designated waypoint to the next coefficients."""
        return self._g

    def __repr__(self) -> str:
        return (
            f"ExtensionSolver(n={self.n}, m={self.m}, dt={self.dt:g}, "
            f"objective={self.objective!r}, continuity={self.continuity!r})"
        )

    # -- extension ----------------------------------------------------------------------------
    def _prev_array(self, prev_coeffs: ArrayLike) -> FloatArray:
        """Shape-checked previous coefficients (finiteness is checked on the result)."""
        p = np.asarray(prev_coeffs, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 1:
            raise ValueError(f"prev_coeffs must have shape (n'+1, 2), got {p.shape}")
        if p.shape[0] > self.n + 1:
            raise ValueError(
                f"previous segment has degree {p.shape[0] - 1} > solver degree n={self.n}"
            )
        return p

    @staticmethod
    def _check_result(out: FloatArray, p: FloatArray, w: FloatArray) -> None:
        """Raise a ``ValueError`` naming the culprit of a non-finite ``out``.

        A NaN or inf anywhere in the inputs propagates to ``out`` (``0 * nan = nan``), so the
        kernels' exact finiteness test of the result covers the inputs; this is called only
        when it failed, to name the culprit.
        """
        if np.isfinite(out).all():
            return
        if not np.all(np.isfinite(w)):
            raise ValueError(f"waypoint must be finite, got {w.tolist()}")
        if not np.all(np.isfinite(p)):
            raise ValueError("prev_coeffs must be finite (found NaN or inf)")
        raise ValueError("next segment coefficients overflowed (non-finite result)")

    def next_coeffs(self, prev_coeffs: ArrayLike, waypoint: ArrayLike) -> FloatArray:
        """Coefficients ``(n+1, 2)`` of the next segment (its local time, [m / s^i]).

        Args:
            prev_coeffs: ``(n'+1, 2)`` coefficients of the current segment in its local time,
                ``n' <= n`` (lower degrees are zero-padded).
            waypoint: ``(2,)`` designated waypoint [m], reached at the next segment's end.

        The same floats, bit for bit, as :meth:`next_segment` and :meth:`next_coeffs_batch`.
        """
        p = np.asarray(prev_coeffs, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 2 or not 1 <= p.shape[0] <= self.n + 1:
            self._prev_array(p)  # raises the precise error
        wx, wy = _as_xy(waypoint)
        out = np.empty((self.n + 1, 2))
        if not _affine_next(self._Gk, self._gk, p, wx, wy, out):
            self._check_result(out, p, np.array((wx, wy)))
        return out

    def next_coeffs_batch(self, prev_coeffs: ArrayLike, waypoints: ArrayLike) -> FloatArray:
        """Candidate next coefficients ``(K, n+1, 2)`` for ``K`` waypoints ``(K, 2)``, one call.

        Row ``k`` is bit for bit ``next_coeffs(prev_coeffs, waypoints[k])``.
        """
        p = self._prev_array(prev_coeffs)
        if not np.all(np.isfinite(p)):
            raise ValueError("prev_coeffs must be finite (found NaN or inf)")
        w = _as_waypoints(waypoints)
        out = np.empty((w.shape[0], self.n + 1, 2))
        if not _affine_next_batch(self._Gk, self._gk, p, w, out):
            raise ValueError("next segment coefficients overflowed (non-finite result)")
        return out

    def next_segment(self, segment: PolySegment, waypoint: ArrayLike) -> PolySegment:
        """The next segment after ``segment`` for a designated ``waypoint`` ``(2,)`` [m].

        It starts at the junction ``segment.t0 + dt`` and lasts ``m * dt``. ``segment`` must last
        at least ``m * dt`` (its waypoints up to local ``m * dt`` are carried over) and have
        degree ``<= n``. One compiled affine map (:meth:`next_coeffs`'s floats).
        """
        if not isinstance(segment, PolySegment):
            raise ValueError(f"segment must be a PolySegment, got {type(segment).__name__}")
        c = segment.coeffs
        if c.shape[0] > self.n + 1:
            raise ValueError(
                f"previous segment has degree {c.shape[0] - 1} > solver degree n={self.n}"
            )
        if segment.duration < self._min_prev_duration:
            raise ValueError(
                f"previous segment lasts {segment.duration:g} s < m*dt = {self.duration:g} s"
            )
        return self._next_segment(segment, *_as_xy(waypoint))

    def _next_segment(self, segment: PolySegment, wx: float, wy: float) -> PolySegment:
        """:meth:`next_segment` once its arguments are checked (the extender checks them where
        they enter it, so they are checked once)."""
        c = segment.coeffs
        out = np.empty((self.n + 1, 2))
        if not _affine_next(self._Gk, self._gk, c, wx, wy, out):
            self._check_result(out, c, np.array((wx, wy)))
        return PolySegment._trusted(segment.t0 + self.dt, self.duration, out)

    # -- restart from rest ------------------------------------------------------------------
    def restart_coeffs(self, position: ArrayLike, waypoint: ArrayLike) -> FloatArray:
        """Coefficients ``(n+1, 2)`` from rest at ``position`` to ``waypoint`` at ``tau = m dt``.

        Zero velocity at both ends (C2: zero initial acceleration too); the free coefficients
        follow ``objective`` (min-norm: minimum norm of ``A1..An``). Row ``i`` is
        ``r_pos[i] * position + r_wp[i] * waypoint`` (as :meth:`restart_coeffs_batch`).
        """
        px, py = _as_xy(position, "position")
        wx, wy = _as_xy(waypoint)
        out = np.empty((self.n + 1, 2))
        _affine_restart(self._rk_pos, self._rk_wp, px, py, wx, wy, out)
        return out

    def restart_coeffs_batch(self, position: ArrayLike, waypoints: ArrayLike) -> FloatArray:
        """Restart candidates ``(K, n+1, 2)`` from rest at ``position`` for ``K`` waypoints."""
        p = np.array(_as_xy(position, "position"))
        w = _as_waypoints(waypoints)
        base = np.multiply.outer(self._r_pos, p)
        return base[None, :, :] + self._r_wp[None, :, None] * w[:, None, :]

    def restart_segment(self, position: ArrayLike, waypoint: ArrayLike, t0: float) -> PolySegment:
        """Restart segment starting at absolute time ``t0`` [s], lasting ``m * dt``."""
        t0 = float(t0)
        if not math.isfinite(t0):
            raise ValueError(f"t0 must be finite, got {t0}")
        px, py = _as_xy(position, "position")
        return self._restart_segment((px, py), _as_xy(waypoint), t0)

    def _restart_segment(
        self, position: tuple[float, float], waypoint: tuple[float, float], t0: float
    ) -> PolySegment:
        """:meth:`restart_segment` once its arguments are checked (see :meth:`_next_segment`)."""
        out = np.empty((self.n + 1, 2))
        _affine_restart(self._rk_pos, self._rk_wp, *position, *waypoint, out)
        return PolySegment._trusted(t0, self.duration, out)


# -- the paper-literal absolute-time formulation (tests and benchmarks only) ------------------
def literal_matrix(k: int, n: int = 5, m: int = 2, dt: float = 2.0) -> FloatArray:
    """Eq. 20's ``D`` (per axis, ``(m+3, n)``) built from absolute times for step ``k``.

    Rows: positions at ``(k+1) dt .. (k+m+1) dt`` (powers 1..n), then the velocities at
    ``(k+1) dt`` and ``(k+m+1) dt`` (the ``i tau^(i-1)`` reading of docs/method.md, "Departures").
    """
    times = [(k + j) * dt for j in range(1, m + 2)]
    rows = [_value_row(n, t)[1:] for t in times]
    rows.append(_value_row(n, times[0], 1)[1:])
    rows.append(_value_row(n, times[-1], 1)[1:])
    return np.array(rows)


def literal_next_coeffs(
    prev_abs: ArrayLike, waypoint: ArrayLike, k: int, n: int = 5, m: int = 2, dt: float = 2.0
) -> FloatArray:
    """Eqs. 18-21 taken literally: coefficients in powers of *absolute* time, ``pinv`` each step.

    ``prev_abs`` (n'+1, 2) are the coefficients of segment ``k`` in powers of absolute ``t``;
    returns segment ``k+1``'s ``(n+1, 2)`` absolute coefficients: ``A0 = prev((k+1) dt)`` (Eq. 12
    as printed), then ``[A1..An] = pinv(D) H`` with :func:`literal_matrix`. Numerically unusable
    for large ``k`` (``cond(D)`` grows like ``k^8``): kept only to show that, in
    ``tests/core/test_solver.py`` and ``benchmarks/bench_core.py``.
    """
    prev = np.asarray(prev_abs, dtype=np.float64)
    w = np.asarray(waypoint, dtype=np.float64)
    times = [(k + j) * dt for j in range(1, m + 2)]  # (k+1)dt .. (k+m+1)dt
    deg = prev.shape[0] - 1

    def val(t: float, order: int = 0) -> FloatArray:
        return _value_row(deg, t, order) @ prev

    a0 = val(times[0])
    h = [val(t) - a0 for t in times[:-1]]
    h.append(w - a0)
    h.append(val(times[0], 1))
    h.append(np.zeros(2))
    coeffs = np.empty((n + 1, 2))
    coeffs[0] = a0
    coeffs[1:] = np.linalg.pinv(literal_matrix(k, n, m, dt)) @ np.array(h)
    return coeffs
