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
The map is computed exactly, in rational arithmetic from the float ``dt``, and each entry is
rounded to float64 once: the same floats on every machine, whatever the BLAS library.
The free coefficients (there are ``n + 1 - rows`` of them) are fixed by ``objective``:

* ``"min-norm"`` -- the paper's mode (Eq. 21, ``D^+ H``): the minimum Euclidean norm of
  ``A1..An`` with time in seconds (``A0`` is fixed by the junction),
* ``"min-acceleration"`` / ``"min-jerk"`` -- minimum ``int_0^{m dt} |f''|^2`` resp. ``|f'''|^2``
  ``dtau`` (an equality-constrained quadratic program, solved once in closed form).

Also here: :func:`literal_next_coeffs`, the paper-literal absolute-time formulation (``D`` built
from absolute times, a pseudo-inverse every step), kept for the accuracy tests and benchmarks only.
"""

from __future__ import annotations

import functools
import math
from fractions import Fraction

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


def _exact_row(n: int, tau: Fraction, order: int = 0) -> list[Fraction]:
    """:func:`_value_row` in exact rational arithmetic."""
    return [
        Fraction(math.perm(i, order)) * tau ** (i - order) if i >= order else Fraction(0)
        for i in range(n + 1)
    ]


def _objective_exact(n: int, objective: str, duration: Fraction) -> list[list[Fraction]]:
    """Quadratic form ``Q`` (n+1, n+1) of the objective on the coefficient vector (one axis)."""
    q = [[Fraction(0)] * (n + 1) for _ in range(n + 1)]
    if objective == "min-norm":
        for i in range(1, n + 1):  # A0 is fixed by the junction; the paper minimises |A1..An|
            q[i][i] = Fraction(1)
        return q
    order = 2 if objective == "min-acceleration" else 3
    for i in range(order, n + 1):
        for j in range(order, n + 1):
            p = i + j - 2 * order + 1
            q[i][j] = Fraction(math.perm(i, order) * math.perm(j, order), p) * duration**p
    return q


def _solve_exact(mat: list[list[Fraction]], rhs: list[list[Fraction]]) -> list[list[Fraction]]:
    """``X`` with ``mat @ X = rhs``, by Gauss-Jordan elimination in rationals (exact: any
    nonzero pivot will do). A singular ``mat`` raises ``ValueError``."""
    size = len(mat)
    aug = [list(mat[i]) + list(rhs[i]) for i in range(size)]
    for col in range(size):
        pivot = next((r for r in range(col, size) if aug[r][col] != 0), None)
        if pivot is None:
            raise ValueError("singular system")
        aug[col], aug[pivot] = aug[pivot], aug[col]
        inv = 1 / aug[col][col]
        aug[col] = [v * inv for v in aug[col]]
        for r in range(size):
            f = aug[r][col]
            if r != col and f != 0:
                aug[r] = [v - f * w for v, w in zip(aug[r], aug[col], strict=True)]
    return [row[size:] for row in aug]


def _exact_solution(
    a: list[list[Fraction]], q: list[list[Fraction]], b: list[list[Fraction]]
) -> FloatArray:
    """``C = M @ b`` as float64, with ``c = M b`` minimising ``c^T q c`` subject to ``a c = b``.

    Solved exactly from the optimality (KKT) system ``[[2q, a^T], [a, 0]] [c; l] = [0; b]`` in
    rational arithmetic, then each entry rounded to the nearest float64 once: the maps are the
    same floats on every machine, whatever the BLAS library or CPU. The system is regular when
    ``a`` has full row rank and ``q`` is positive definite on ``ker a``: true for every setting
    the solver accepts (a polynomial that satisfies the homogeneous rows and has zero 2nd (3rd)
    derivative is zero).
    """
    n1, rows, cols = len(q), len(a), len(b[0])
    kkt = [[2 * q[i][j] for j in range(n1)] + [a[r][i] for r in range(rows)] for i in range(n1)]
    kkt += [list(a[r]) + [Fraction(0)] * rows for r in range(rows)]
    rhs = [[Fraction(0)] * cols for _ in range(n1)] + [list(row) for row in b]
    try:
        x = _solve_exact(kkt, rhs)
    except ValueError:
        raise ValueError(
            f"the {rows} constraint rows are linearly dependent or leave the objective "
            "unbounded on the free coefficients"
        ) from None
    return np.array([[float(v) for v in x[i]] for i in range(n1)], dtype=np.float64)


def _check_conditioning(a: list[list[Fraction]]) -> None:
    """Refuse constraint rows that float64 cannot use (``ValueError``).

    The rows are independent in exact arithmetic for every setting the solver accepts, but at
    large ``n`` and ``m * dt`` (columns ``tau^i``) they are numerically dependent: the segments'
    float evaluation then misses the constraints by far more than rounding (decimetres at n=13,
    m=8, dt=2 s). The test is the rows' numerical rank (singular values below ``1e-12`` of the
    largest); only whether a setting is accepted depends on it, never a float of an episode.
    """
    s = np.linalg.svd(np.array([[float(v) for v in row] for row in a]), compute_uv=False)
    rank = int(np.sum(s > s[0] * 1e-12))
    if rank < len(a):
        raise ValueError(f"constraint rows are linearly dependent (rank {rank} < {len(a)})")


@functools.lru_cache(maxsize=64)
def _exact_maps(
    n: int, m: int, dt: float, objective: str, continuity: str
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The extension map ``(G, g)`` and the restart map ``(r_pos, r_wp)``, read-only (cached:
    every solver of one setting shares them)."""
    step = Fraction(dt)
    duration = m * step
    q = _objective_exact(n, objective, duration)
    one, zero = Fraction(1), Fraction(0)
    # extension: rows of a (on the next coefficients) and of b (on (prev coeffs, waypoint))
    a = [_exact_row(n, zero, 0), _exact_row(n, zero, 1)]
    b = [[*_exact_row(n, step, 0), zero], [*_exact_row(n, step, 1), zero]]
    if continuity == "C2":
        a.append(_exact_row(n, zero, 2))
        b.append([*_exact_row(n, step, 2), zero])
    for j in range(1, m):
        a.append(_exact_row(n, j * step, 0))
        b.append([*_exact_row(n, (j + 1) * step, 0), zero])
    a += [_exact_row(n, duration, 0), _exact_row(n, duration, 1)]
    b += [[zero] * (n + 1) + [one], [zero] * (n + 2)]
    _check_conditioning(a)
    ext = _exact_solution(a, q, b)  # (n+1, n+2)
    # restart from rest: position (then zero velocity / acceleration) at 0, waypoint at rest
    a = [_exact_row(n, zero, 0), _exact_row(n, zero, 1)]
    b = [[one, zero], [zero, zero]]
    if continuity == "C2":
        a.append(_exact_row(n, zero, 2))
        b.append([zero, zero])
    a += [_exact_row(n, duration, 0), _exact_row(n, duration, 1)]
    b += [[zero, one], [zero, zero]]
    rst = _exact_solution(a, q, b)  # (n+1, 2)
    maps = (
        np.ascontiguousarray(ext[:, : n + 1]),
        np.ascontiguousarray(ext[:, n + 1]),
        np.ascontiguousarray(rst[:, 0]),
        np.ascontiguousarray(rst[:, 1]),
    )
    for arr in maps:
        arr.setflags(write=False)
    return maps


def _char_poly(big_g: FloatArray) -> tuple[list[int], int]:
    """``(c, e)``: the characteristic polynomial ``l^n + c[1] l^(n-1) + ... + c[n]`` of the
    integer matrix ``2^e G`` (``G``'s floats are dyadic rationals, so ``2^e G`` is exact),
    by Faddeev-LeVerrier in integers (each division by ``k`` is exact)."""
    frac = [[Fraction(v) for v in row] for row in big_g.tolist()]
    e = max(f.denominator.bit_length() - 1 for row in frac for f in row)
    b = [[int(f * (1 << e)) for f in row] for row in frac]
    n = len(b)
    m = [[0] * n for _ in range(n)]
    c = [1]
    for k in range(1, n + 1):
        m = [[sum(b[i][t] * m[t][j] for t in range(n)) for j in range(n)] for i in range(n)]
        for i in range(n):
            m[i][i] += c[-1]
        trace = sum(sum(b[i][t] * m[t][i] for t in range(n)) for i in range(n))
        c.append(-trace // k)
    return c, e


def _roots_inside_unit_circle(coeffs: list[Fraction]) -> bool:
    """Whether every root of ``sum coeffs[k] z^(n-k)`` (highest first) has ``|z| < 1``: the
    Schur-Cohn test, exact in rationals (a root on the circle counts as outside)."""
    p = coeffs
    while len(p) > 1:
        lead, const = p[0], p[-1]
        if abs(const) >= abs(lead):
            return False
        rev = p[::-1]
        q = [lead * p[k] - const * rev[k] for k in range(len(p) - 1)]
        p = [v / q[0] for v in q]
    return True


@functools.lru_cache(maxsize=64)
def _stable(n: int, m: int, dt: float, objective: str, continuity: str) -> bool:
    """Every eigenvalue of the float extension map ``G`` strictly inside the unit circle, decided
    exactly (its characteristic polynomial in integers, then Schur-Cohn), so that whether a
    setting is accepted does not depend on LAPACK: ``eigvals`` of the ill-conditioned maps of
    large ``n`` and ``m * dt`` differs by several percent between BLAS kernels."""
    c, e = _char_poly(_exact_maps(n, m, dt, objective, continuity)[0])
    scale = Fraction(1, 1 << e)
    return _roots_inside_unit_circle([Fraction(ck) * scale**k for k, ck in enumerate(c)])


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

        big_g, small_g, r_pos, r_wp = _exact_maps(n, m, dt, objective, continuity)
        self._G = big_g
        self._g = small_g
        self._min_prev_duration = self.duration * (1.0 - 1e-12)
        self._rho: float | None = None
        self._r_pos = r_pos  # (n+1,): restart coeffs = outer(r_pos, position) + outer(r_wp, wp)
        self._r_wp = r_wp
        # writeable private copies for the kernels (a read-only array costs more to pass)
        self._Gk, self._gk = big_g.copy(), small_g.copy()
        self._rk_pos, self._rk_wp = r_pos.copy(), r_wp.copy()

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
    def is_stable(self) -> bool:
        """Whether every eigenvalue of ``G`` lies strictly inside the unit circle (then a chain
        driven by bounded waypoints stays bounded), decided exactly: the same answer on every
        machine, where :attr:`spectral_radius` (LAPACK's eigenvalues) is an estimate that can be
        far off for the ill-conditioned maps of large ``n`` and ``m * dt``."""
        return _stable(self.n, self.m, self.dt, self.objective, self.continuity)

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
