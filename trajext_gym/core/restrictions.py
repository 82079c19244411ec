"""CheckRestrictions (paper Eqs. 22–25) in the practical form of ``shared/PAPER_NOTES.md``.

A candidate segment is *qualified* when, over the whole checked interval:

* speed ``|v| <= v_max`` everywhere (Eq. 22, read as a maximum of ``|f'|``, not ``|f'|/t``);
* curvature ``kappa = |x'y'' - x''y'| / |v|^3 <= c_max`` only where ``|v| > v_curv`` (Eq. 25
  diverges at every curved terminal stop, so a literal check would reject nearly every segment);
* optionally turn rate ``omega = kappa |v| = |x'y'' - x''y'| / |v|^2 <= omega_max`` everywhere
  (finite at standstill: at an isolated zero of ``v`` its limit is used, see below);
* optionally acceleration ``|a| <= a_max`` everywhere.

How the maxima are computed, and what is guaranteed
---------------------------------------------------
All quantities are evaluated on a fixed uniform grid of ``samples`` intervals over the checked
interval (``|v|^2``, ``|a|^2`` and ``v x a`` are bilinear in the coefficients: three small matrix
products evaluate them for all ``K`` candidates at all grid points), then the best grid point of each quantity of an *active* limit is refined locally
(speed always). Every reported value is attained at some instant of the interval, so it never
exceeds the true maximum.

* **speed** (``s = |v|^2`` is a polynomial of degree ``2(n-1)``): the vertex of the parabola
  through the best grid point and its neighbours, then one Newton step on ``s'``, evaluated
  exactly. Certified error bound, per candidate (``speed_error_bound``): with grid spacing
  ``h``, ``max s - max_grid s <= h^2/8 max|s''|`` (the maximiser is an endpoint, on the grid,
  or a stationary point within ``h/2`` of a grid point), and ``max|s''| <= 2(|a|_b^2 +
  |v|_b . |j|_b)`` where ``|p|_b = sum_q |p^(q)(mid)| r^q / q!`` bounds each coordinate on the
  interval (Taylor form about the midpoint, ``r`` the half-length). The **speed verdict is
  exact** up to rounding: a candidate with ``max_speed <= v_max < max_speed +
  speed_error_bound`` is resolved with the roots of ``s'`` (``numpy.polynomial``; rare, ~50 µs).
  In practice the refined value agrees with a 10^6-point brute force to ~1e-12 m/s.
* **acceleration** (``|a|^2`` is a polynomial): the same vertex + Newton refinement (no bound).
* **curvature and turn rate** (rational): the parabola vertex, then one quasi-Newton step (exact
  slope, the parabola's second derivative). The curvature also refines its best *edge* grid
  point (``|v| > v_curv`` next to a point without, where near a stop its supremum lies): linear
  interpolation of ``|v|^2`` and one Newton step onto ``|v|^2 = v_curv^2 (1 + 1e-9)``.
  Tolerance (measured, not proved): on the segments of the paper's Cases 1–4 the curvature
  agrees with a 10^6-point brute force to 2e-5 relative (1e-9 where its maximum is interior),
  the turn rate to 1e-9. A local maximum can be missed only when another one, lower on the
  grid, lies within the grid's resolution; raise ``samples`` for more margin.
* **inactive limits** (``omega_max`` / ``a_max`` None): the reported turn rate / acceleration is
  the grid maximum (informative only, not refined), and the turn rate is 0 at standstill points.
* **never NaN/inf**: curvature is only evaluated where ``|v| > max(v_curv, 1e-5 m/s)``; with an
  active turn-rate limit, the turn rate at points with ``|v| <= 1e-5 m/s`` is its limit at a
  zero of order ``p`` of ``v``, ``|w x u| / |w|^2`` with ``w = v^(p)/p!``, ``u = v^(p+1)/(p+1)!``
  (0 for a standstill).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajext_gym.core.polynomial import PolySegment

__all__ = ["LIMIT_NAMES", "BatchCheckResult", "CheckResult", "Restrictions"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Names of the limits, in the column order of :attr:`BatchCheckResult.violation_mask`.
LIMIT_NAMES: tuple[str, ...] = ("speed", "curvature", "turn_rate", "acceleration")

# m/s: below this speed the turn rate uses its limit at a zero of v. Velocities carry absolute
# rounding errors of ~1e-14 m/s (cancellation in the polynomial), so the plain formula's error
# grows like 1e-14 / |v|^2 while the limit's grows like |v| / |a|: 1e-5 m/s balances the two
# (both ~1e-5 rad/s on the paper's segments). Curvature is never evaluated below it.
_V_EPS = 1e-5
_TAYLOR_EPS = 1e-12  # a Taylor coefficient of v below this counts as zero
_BITS = 1 << np.arange(len(LIMIT_NAMES), dtype=np.intp)
_NAMES_BY_CODE = [
    tuple(name for b, name in enumerate(LIMIT_NAMES) if code >> b & 1)
    for code in range(1 << len(LIMIT_NAMES))
]


@dataclass(frozen=True)
class CheckResult:
    """Verdict of :meth:`Restrictions.check` for one segment.

    Attributes:
        ok: True when no active limit is violated.
        max_speed: maximum of ``|v|`` on the checked interval [m/s].
        max_curvature: maximum of ``kappa`` where ``|v| > v_curv`` [1/m] (0 if nowhere).
        max_turn_rate: maximum of ``omega = kappa |v|`` [rad/s].
        max_acceleration: maximum of ``|a|`` [m/s^2].
        violations: names (from :data:`LIMIT_NAMES`) of the limits that failed; empty when ok.
        margins: ``limit - value`` for each active limit (negative when violated).
        speed_error_bound: certified bound on ``true max speed - max_speed`` [m/s] (>= 0).
    """

    ok: bool
    max_speed: float
    max_curvature: float
    max_turn_rate: float
    max_acceleration: float
    violations: tuple[str, ...] = ()
    margins: dict[str, float] = field(default_factory=dict)
    speed_error_bound: float = 0.0


@dataclass(frozen=True)
class BatchCheckResult:
    """Verdicts of :meth:`Restrictions.check_batch` for ``K`` candidates (arrays of shape ``(K,)``).

    ``violation_mask`` has shape ``(K, len(LIMIT_NAMES))``; inactive limits are never violated.
    """

    ok: BoolArray
    max_speed: FloatArray
    max_curvature: FloatArray
    max_turn_rate: FloatArray
    max_acceleration: FloatArray
    violation_mask: BoolArray
    speed_error_bound: FloatArray
    restrictions: Restrictions

    def __len__(self) -> int:
        return int(self.ok.shape[0])

    def violations(self, i: int) -> tuple[str, ...]:
        """Names of the limits candidate ``i`` violates."""
        row = self.violation_mask[i]
        return tuple(name for name, bad in zip(LIMIT_NAMES, row, strict=True) if bad)

    def all_violations(self) -> list[tuple[str, ...]]:
        """``violations(i)`` for every candidate (vectorised; empty tuples for the ok ones)."""
        codes = self.violation_mask.astype(np.intp) @ _BITS
        return [_NAMES_BY_CODE[c] for c in codes.tolist()]

    def result(self, i: int) -> CheckResult:
        """The :class:`CheckResult` of candidate ``i``."""
        values = {
            "speed": float(self.max_speed[i]),
            "curvature": float(self.max_curvature[i]),
            "turn_rate": float(self.max_turn_rate[i]),
            "acceleration": float(self.max_acceleration[i]),
        }
        margins = {
            name: limit - values[name] for name, limit in self.restrictions.active_limits().items()
        }
        return CheckResult(
            ok=bool(self.ok[i]),
            max_speed=values["speed"],
            max_curvature=values["curvature"],
            max_turn_rate=values["turn_rate"],
            max_acceleration=values["acceleration"],
            violations=self.violations(i),
            margins=margins,
            speed_error_bound=float(self.speed_error_bound[i]),
        )


@dataclass(frozen=True)
class _Grid:
    """Precomputed grid maps for one ``(degree, interval, samples)`` (see :func:`_grid`)."""

    taus: FloatArray  # (N,) grid times
    speed_idx: NDArray[np.intp]  # flat (i, j) indices, i <= j, i, j >= 1
    acc_idx: NDArray[np.intp]  # i <= j, i, j >= 2
    cross_idx: NDArray[np.intp]  # i < j, i, j >= 1 ...
    cross_idx_t: NDArray[np.intp]  # ... and the transposed (j, i)
    speed_mat: FloatArray  # (len(speed_idx), N)
    acc_mat: FloatArray
    cross_mat: FloatArray


@lru_cache(maxsize=64)
def _grid(n: int, a: float, b: float, samples: int) -> _Grid:
    """Maps giving ``|v|^2``, ``|a|^2`` and ``v x a`` on the grid from bilinear coefficient terms.

    With ``P_ij = x_i x_j + y_i y_j`` and ``Q_ij = x_i y_j``: ``|v|^2(tau) = sum P_ij i j
    tau^(i+j-2)``, ``|a|^2 = sum P_ij i(i-1) j(j-1) tau^(i+j-4)`` and ``v x a = x'y'' - x''y' =
    sum_(i<j) (Q_ij - Q_ji) i j (j - i) tau^(i+j-3)``. Using the symmetry, three small matrix
    products evaluate all three for the whole batch, with contiguous outputs.
    """
    taus = np.linspace(a, b, samples + 1)
    n1 = n + 1

    def rows(pairs: list[tuple[int, int]], fac: Callable[[int, int], float], shift: int) -> FloatArray:
        if not pairs:
            return np.zeros((0, taus.shape[0]))
        return np.stack([fac(i, j) * taus ** (i + j - shift) for i, j in pairs])

    sp = [(i, j) for i in range(1, n1) for j in range(i, n1)]
    ac = [(i, j) for i in range(2, n1) for j in range(i, n1)]
    cr = [(i, j) for i in range(1, n1) for j in range(i + 1, n1)]
    sym = lambda i, j: 1.0 if i == j else 2.0  # noqa: E731 - P_ij = P_ji counted twice
    out = _Grid(
        taus=taus,
        speed_idx=np.array([i * n1 + j for i, j in sp], dtype=np.intp),
        acc_idx=np.array([i * n1 + j for i, j in ac], dtype=np.intp),
        cross_idx=np.array([i * n1 + j for i, j in cr], dtype=np.intp),
        cross_idx_t=np.array([j * n1 + i for i, j in cr], dtype=np.intp),
        speed_mat=rows(sp, lambda i, j: sym(i, j) * i * j, 2),
        acc_mat=rows(ac, lambda i, j: sym(i, j) * i * (i - 1) * j * (j - 1), 4),
        cross_mat=rows(cr, lambda i, j: float(i * j * (j - i)), 3),
    )
    for arr in (out.taus, out.speed_mat, out.acc_mat, out.cross_mat):
        arr.setflags(write=False)
    return out


@lru_cache(maxsize=32)
def _deriv_maps(n: int, orders: tuple[int, ...]) -> FloatArray:
    """``(n+1, len(orders) * (n+1))``: column ``r (n+1) + j`` gives coefficient ``j`` of derivative
    ``orders[r]`` (zero-padded) as a linear form in the coefficients."""
    m = np.zeros((len(orders), n + 1, n + 1))
    for r, q in enumerate(orders):
        for i in range(q, n + 1):
            m[r, i - q, i] = math.perm(i, q)
    out = np.ascontiguousarray(m.reshape(len(orders) * (n + 1), n + 1).T)
    out.setflags(write=False)
    return out


def _derivative_table(c: FloatArray, orders: tuple[int, ...]) -> FloatArray:
    """Coefficients of the derivatives ``orders`` of ``c (K, n+1, 2)``: ``(K, n+1, 2R)``.

    Column ``2 r + d`` holds axis ``d`` of derivative ``orders[r]`` (zero-padded); one matrix
    product for the whole batch, laid out for :func:`_eval_table`.
    """
    k, n1, _ = c.shape
    r = len(orders)
    t = (c.transpose(0, 2, 1).reshape(2 * k, n1) @ _deriv_maps(n1 - 1, orders)).reshape(
        k, 2, r, n1
    )
    return np.ascontiguousarray(t.transpose(0, 3, 2, 1)).reshape(k, n1, 2 * r)


def _eval_table(table: FloatArray, taus: FloatArray) -> FloatArray:
    """Evaluate a derivative table ``(K, n+1, 2R)`` at per-candidate ``taus (K, Q)`` -> ``(K, Q, R, 2)``."""
    k, n1, r2 = table.shape
    q = taus.shape[1]
    pw = np.empty((k, q, n1))
    pw[..., 0] = 1.0
    pw[..., 1:] = taus[..., None]
    np.cumprod(pw, axis=-1, out=pw)
    return (pw @ table).reshape(k, q, r2 // 2, 2)


@lru_cache(maxsize=64)
def _taylor_bound_maps(n: int, a: float, b: float) -> tuple[FloatArray, FloatArray]:
    """Maps for :func:`_second_derivative_bound` on ``[a, b]``.

    ``M (n+1, n)``: coefficients -> ``v^(q)(mid) r^q / q!`` (q = 0..n-1, ``mid``/``r`` the
    interval's midpoint/half-length); ``W (n, 3)``: weights turning the absolute values of
    those into bounds of ``|v|``, ``|a|``, ``|j|`` per axis on the interval.
    """
    mid, r = 0.5 * (a + b), 0.5 * (b - a)
    m = np.zeros((n + 1, n))
    for q in range(n):
        for i in range(q + 1, n + 1):
            m[i, q] = math.perm(i, q + 1) * mid ** (i - q - 1) * r**q / math.factorial(q)
    qs = np.arange(n, dtype=np.float64)
    w = np.stack([np.ones(n), qs / r, qs * (qs - 1.0) / r**2], axis=1)
    m.setflags(write=False)
    w.setflags(write=False)
    return m, w


def _second_derivative_bound(c: FloatArray, a: float, b: float) -> FloatArray:
    """Rigorous bound of ``max |d^2/dtau^2 |v|^2|`` on ``[a, b]`` for ``c (K, n+1, 2)``.

    ``(|v|^2)'' = 2(|a|^2 + v . j)``. Each coordinate of ``v``, ``a``, ``j`` is expanded in
    Taylor form about the midpoint ``mid`` and bounded by ``sum_q |p^(q)(mid)| / q! r^q`` with
    ``r = (b - a) / 2`` (two small matrix products for the whole batch).
    """
    k, n1, _ = c.shape
    m, w = _taylor_bound_maps(n1 - 1, a, b)
    t = np.abs(c.transpose(0, 2, 1).reshape(2 * k, n1) @ m)  # (2K, n)
    bnd = (t @ w).reshape(k, 2, 3)  # per axis: bounds of |v|, |a|, |j|
    return 2.0 * (
        np.einsum("kd,kd->k", bnd[:, :, 1], bnd[:, :, 1])
        + np.einsum("kd,kd->k", bnd[:, :, 0], bnd[:, :, 2])
    )


def _vertex(
    vals: FloatArray, j: NDArray[np.intp], rows: NDArray[np.intp], taus: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Vertex of the parabola through the grid values around ``j`` (within one cell of them).

    Returns the vertex times and the parabola's second derivative (negative, or -inf where the
    three points are not concave: then the vertex is the centre point).
    """
    last = vals.shape[1] - 1
    h = taus[1] - taus[0]
    jc = np.minimum(np.maximum(j, 1), last - 1)  # at an end, fit the first/last three points
    y0 = vals[rows, jc - 1]
    y1 = vals[rows, jc]
    y2 = vals[rows, jc + 1]
    denom = y0 - 2.0 * y1 + y2
    denom = np.where(denom < 0.0, denom, -np.inf)
    off = 0.5 * h * (y0 - y2) / denom
    t = taus[jc] + np.minimum(np.maximum(off, -h), h)
    return np.minimum(np.maximum(t, taus[0]), taus[-1]), denom / (h * h)


def _turn_rate_limit(coeffs: FloatArray, taus: FloatArray) -> FloatArray:
    """Limit of ``|v x a| / |v|^2`` where ``v`` vanishes; ``coeffs (P, n+1, 2)``, ``taus (P,)``.

    At a zero of order ``p`` (``v = w e^p + u e^(p+1) + ...``) the limit is ``|w x u| / |w|^2``
    with ``w = v^(p)/p!`` and ``u = v^(p+1)/(p+1)!``; 0 when the velocity vanishes identically.
    """
    n = coeffs.shape[1] - 1
    orders = tuple(range(1, n + 1))  # v^(0) .. v^(n-1)
    vd = _eval_table(_derivative_table(coeffs, orders), taus[:, None])[:, 0]  # (P, n, 2)
    fact = np.array([math.factorial(q) for q in range(n)], dtype=np.float64)
    vd = np.concatenate([vd / fact[None, :, None], np.zeros((vd.shape[0], 1, 2))], axis=1)
    norms = np.hypot(vd[..., 0], vd[..., 1])
    big = norms[:, 1:n] > _TAYLOR_EPS
    has = big.any(axis=1)
    p = np.argmax(big, axis=1) + 1
    rows = np.arange(coeffs.shape[0])
    w = vd[rows, p]
    u = vd[rows, p + 1]
    cross = np.abs(w[:, 0] * u[:, 1] - w[:, 1] * u[:, 0])
    wsq = np.maximum(w[:, 0] ** 2 + w[:, 1] ** 2, _V_EPS * _V_EPS)
    return np.where(has, cross / wsq, 0.0)


@dataclass(frozen=True)
class Restrictions:
    """Kinematic limits of the robot and the CheckRestrictions test (see the module docstring).

    Args:
        v_max: speed limit [m/s], > 0 (paper: 0.4).
        c_max: curvature limit [1/m], > 0, or None to disable (paper: 5.0).
        v_curv: curvature only counts where ``|v| > v_curv`` [m/s], >= 0 (0.05 removes the
            terminal blow-ups of the paper's Cases 1–2; 0 is the literal Eq. 25).
        omega_max: turn-rate limit [rad/s], > 0, or None (no limit).
        a_max: acceleration limit [m/s^2], > 0, or None (no limit).
        samples: number of grid intervals over the checked interval (>= 4).
    """

    v_max: float = 0.4
    c_max: float | None = 5.0
    v_curv: float = 0.05
    omega_max: float | None = None
    a_max: float | None = None
    samples: int = 64

    def __post_init__(self) -> None:
        def positive(name: str, value: object, optional: bool) -> None:
            if value is None and optional:
                return
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ValueError(f"Restrictions.{name} must be a number, got {value!r}")
            if not (math.isfinite(float(value)) and float(value) > 0.0):
                raise ValueError(f"Restrictions.{name} must be finite and > 0, got {value!r}")

        positive("v_max", self.v_max, False)
        positive("c_max", self.c_max, True)
        positive("omega_max", self.omega_max, True)
        positive("a_max", self.a_max, True)
        vc = self.v_curv
        if isinstance(vc, bool) or not isinstance(vc, (int, float, np.floating, np.integer)):
            raise ValueError(f"Restrictions.v_curv must be a number, got {vc!r}")
        if not (math.isfinite(float(vc)) and float(vc) >= 0.0):
            raise ValueError(f"Restrictions.v_curv must be finite and >= 0, got {vc!r}")
        if isinstance(self.samples, bool) or not isinstance(self.samples, (int, np.integer)) or self.samples < 4:
            raise ValueError(f"Restrictions.samples must be an integer >= 4, got {self.samples!r}")

    def active_limits(self) -> dict[str, float]:
        """``{name: limit}`` of the enabled limits, in :data:`LIMIT_NAMES` order."""
        out: dict[str, float] = {"speed": float(self.v_max)}
        if self.c_max is not None:
            out["curvature"] = float(self.c_max)
        if self.omega_max is not None:
            out["turn_rate"] = float(self.omega_max)
        if self.a_max is not None:
            out["acceleration"] = float(self.a_max)
        return out

    # -- public checks ----------------------------------------------------------------------
    def check(
        self, segment: PolySegment, t_start: float | None = None, t_end: float | None = None
    ) -> CheckResult:
        """Check ``segment`` on ``[t_start, t_end]`` (absolute times; default its whole span)."""
        if not isinstance(segment, PolySegment):
            raise ValueError(f"check expects a PolySegment, got {type(segment).__name__}")
        a = segment.t0 if t_start is None else float(t_start)
        b = segment.t_end if t_end is None else float(t_end)
        if not (math.isfinite(a) and math.isfinite(b) and b > a):
            raise ValueError(f"check interval must be finite with t_end > t_start, got [{a}, {b}]")
        coeffs = segment.coeffs[None]
        return self._check_local(coeffs, a - segment.t0, b - segment.t0).result(0)

    def check_batch(self, coeffs: ArrayLike, duration: float) -> BatchCheckResult:
        """Check ``K`` candidates ``coeffs (K, n+1, 2)`` (local time) on ``[0, duration]``."""
        c = np.asarray(coeffs, dtype=np.float64)
        if c.ndim != 3 or c.shape[2] != 2 or c.shape[1] < 1:
            raise ValueError(f"check_batch coeffs must have shape (K, n+1, 2), got {c.shape}")
        if not np.all(np.isfinite(c)):
            raise ValueError("check_batch coeffs must be finite (found NaN or inf)")
        d = float(duration)
        if not (math.isfinite(d) and d > 0.0):
            raise ValueError(f"check_batch duration must be finite and > 0, got {duration!r}")
        return self._check_local(c, 0.0, d)

    # -- the work ---------------------------------------------------------------------------
    def _check_local(self, c: FloatArray, a: float, b: float) -> BatchCheckResult:
        k, n1, _ = c.shape
        if n1 < 2:  # a constant: standing still
            z = np.zeros(k)
            return self._verdict(z, z.copy(), z.copy(), z.copy(), z.copy())
        grid = _grid(n1 - 1, float(a), float(b), int(self.samples))
        taus = grid.taus
        last = taus.shape[0] - 1
        h = float(taus[1] - taus[0])
        lo, hi = float(taus[0]), float(taus[-1])
        eps2 = _V_EPS * _V_EPS
        vc2 = max(float(self.v_curv), _V_EPS) ** 2
        use_c = self.c_max is not None
        use_w = self.omega_max is not None
        use_a = self.a_max is not None

        # -- the grid: three small matrix products give |v|^2, |a|^2, v x a at all grid points
        x, y = c[:, :, 0], c[:, :, 1]
        pp = np.einsum("ki,kj->kij", x, x)
        pp += np.einsum("ki,kj->kij", y, y)
        pp = pp.reshape(k, -1)
        qq = np.einsum("ki,kj->kij", x, y).reshape(k, -1)
        s = pp[:, grid.speed_idx] @ grid.speed_mat  # may round slightly below 0 near a stop
        asq = pp[:, grid.acc_idx] @ grid.acc_mat
        omega = (qq[:, grid.cross_idx] - qq[:, grid.cross_idx_t]) @ grid.cross_mat  # v x a
        np.abs(omega, out=omega)
        kappa = np.maximum(s, eps2)  # in-place chain: few large temporaries
        np.reciprocal(kappa, out=kappa)  # 1/|v|^2
        omega *= kappa  # |v x a| / |v|^2
        np.sqrt(kappa, out=kappa)
        kappa *= omega  # |v x a| / |v|^3
        np.putmask(kappa, s <= vc2, 0.0)
        still = s <= eps2
        if use_w:
            kk, jj = np.nonzero(still)
            if kk.shape[0]:  # standstill points: the turn rate's limit
                omega[kk, jj] = _turn_rate_limit(c[kk], taus[jj])
        else:
            np.putmask(omega, still, 0.0)
        rows = np.arange(k)
        j_s, j_k, j_w, j_a = (np.argmax(x, axis=1) for x in (s, kappa, omega, asq))
        best_s, best_k, best_w, best_a = (
            x[rows, j] for x, j in ((s, j_s), (kappa, j_k), (omega, j_w), (asq, j_a))
        )

        best_s = np.maximum(best_s, 0.0)
        best_a = np.maximum(best_a, 0.0)

        # -- refinement round 1: parabolic vertices (the v_curv edge for the curvature)
        pts = [_vertex(s, j_s, rows, taus)[0]]
        if use_c:
            t_kv, c_k = _vertex(kappa, j_k, rows, taus)
            pts.append(t_kv)
            # the best "edge" grid point (valid, with a masked neighbour): near a stop kappa is
            # steep and its sup sits on the edge |v| = v_curv, between grid points
            valid = s > vc2
            edge_r = valid[:, :-1] & ~valid[:, 1:]
            on_edge = np.zeros_like(valid)
            on_edge[:, :-1] = edge_r
            on_edge[:, 1:] |= valid[:, 1:] & ~valid[:, :-1]
            j_e = np.argmax(kappa * on_edge, axis=1)
            has_edge = on_edge[rows, j_e]
            right = edge_r[rows, np.minimum(j_e, last - 1)] & (j_e < last)
            jn = np.where(right, np.minimum(j_e + 1, last), np.maximum(j_e - 1, 0))
            s0 = s[rows, j_e]
            s1 = s[rows, jn]
            frac = np.minimum(np.maximum((s0 - vc2) / np.where(s0 > s1, s0 - s1, 1.0), 0.0), 1.0)
            pts.append(taus[j_e] + np.where(right, h, -h) * frac * has_edge)
        if use_w:
            t_w, c_w = _vertex(omega, j_w, rows, taus)
            pts.append(t_w)
        if use_a:
            pts.append(_vertex(asq, j_a, rows, taus)[0])
        table = _derivative_table(c, (1, 2, 3, 4) if use_a else (1, 2, 3))
        p1 = np.stack(pts, axis=1)
        e1 = _eval_table(table, p1)  # (K, Q, orders, 2)
        v1, a1, j1 = e1[:, :, 0], e1[:, :, 1], e1[:, :, 2]
        sv1 = np.einsum("kqd,kqd->kq", v1, v1)
        va1 = np.einsum("kqd,kqd->kq", v1, a1)
        cr1 = v1[..., 0] * a1[..., 1] - v1[..., 1] * a1[..., 0]  # signed cross product
        safe1 = np.maximum(sv1, eps2)
        best_s = np.maximum(best_s, sv1[:, 0])

        # Newton steps: on d|v|^2 and d|a|^2 (exact), on |v|^2 = v_curv^2 (1 + 1e-9) at a
        # curvature edge (just inside the region where curvature counts),
        # and quasi-Newton (exact slope, second derivative of the grid parabola) for the
        # interior maxima of kappa and omega.
        def step(t: FloatArray, g: FloatArray, hh: FloatArray, ok: BoolArray) -> FloatArray:
            st = -g / np.where(ok, hh, 1.0)
            st = np.where(ok, np.minimum(np.maximum(st, -h), h), 0.0)
            return np.minimum(np.maximum(t + st, lo), hi)

        hs = np.einsum("kd,kd->k", a1[:, 0], a1[:, 0]) + np.einsum("kd,kd->k", v1[:, 0], j1[:, 0])
        p2 = [step(p1[:, 0], va1[:, 0], hs, hs < 0.0)]
        col = 1
        if use_c or use_w:
            dcr1 = v1[..., 0] * j1[..., 1] - v1[..., 1] * j1[..., 0]  # d(cross)/dtau
        if use_c:
            sk, ck, vak = sv1[:, col : col + 2], cr1[:, col : col + 2], va1[:, col : col + 2]
            kap = np.where(sk > vc2, np.abs(ck) / safe1[:, col : col + 2] ** 1.5, 0.0)
            best_k = np.maximum(best_k, kap.max(axis=1))
            dk = np.sign(ck[:, 0]) * (dcr1[:, col] * sk[:, 0] - 3.0 * ck[:, 0] * vak[:, 0])
            dk = dk / safe1[:, col] ** 2.5
            p2.append(step(p1[:, col], dk, c_k, np.isfinite(c_k)))
            e_ok = has_edge & (vak[:, 1] != 0.0)
            p2.append(step(p1[:, col + 1], sk[:, 1] - vc2 * (1.0 + 1e-9), 2.0 * vak[:, 1], e_ok))
            col += 2
        if use_w:
            sw, cw = sv1[:, col], cr1[:, col]
            moving = sw > eps2
            best_w = np.maximum(best_w, np.where(moving, np.abs(cw) / safe1[:, col], 0.0))
            dw = np.sign(cw) * (dcr1[:, col] * sw - 2.0 * cw * va1[:, col]) / safe1[:, col] ** 2
            p2.append(step(p1[:, col], dw, c_w, np.isfinite(c_w) & moving))
            col += 1
        if use_a:
            a_c, j_c, q_c = a1[:, col], j1[:, col], e1[:, col, 3]
            best_a = np.maximum(best_a, np.einsum("kd,kd->k", a_c, a_c))
            ha = np.einsum("kd,kd->k", j_c, j_c) + np.einsum("kd,kd->k", a_c, q_c)
            p2.append(step(p1[:, col], np.einsum("kd,kd->k", a_c, j_c), ha, ha < 0.0))

        # -- refinement round 2: evaluate the Newton points
        e2 = _eval_table(table, np.stack(p2, axis=1))
        v2, a2 = e2[:, :, 0], e2[:, :, 1]
        sv2 = np.einsum("kqd,kqd->kq", v2, v2)
        best_s = np.maximum(best_s, sv2[:, 0])
        col = 1
        if use_c or use_w:
            cr2 = np.abs(v2[..., 0] * a2[..., 1] - v2[..., 1] * a2[..., 0])
            safe2 = np.maximum(sv2, eps2)
        if use_c:
            kap2 = np.where(
                sv2[:, col : col + 2] > vc2, cr2[:, col : col + 2] / safe2[:, col : col + 2] ** 1.5, 0.0
            )
            best_k = np.maximum(best_k, kap2.max(axis=1))
            col += 2
        if use_w:
            best_w = np.maximum(best_w, np.where(sv2[:, col] > eps2, cr2[:, col] / safe2[:, col], 0.0))
            col += 1
        if use_a:
            best_a = np.maximum(best_a, np.einsum("kd,kd->k", a2[:, col], a2[:, col]))

        # -- certified bound on max|v|^2 - best_s, and exact resolution of ambiguous verdicts
        m2 = _second_derivative_bound(c, float(a), float(b))
        eps_s = h * h / 8.0 * m2
        vmax2 = float(self.v_max) ** 2
        for i in np.nonzero((best_s <= vmax2) & (best_s + eps_s > vmax2))[0]:
            best_s[i] = max(best_s[i], _exact_max_sq(table[i, :, 0:2], float(a), float(b)))
            eps_s[i] = 0.0
        max_speed = np.sqrt(best_s)
        speed_bound = np.sqrt(best_s + eps_s) - max_speed
        return self._verdict(max_speed, best_k, best_w, np.sqrt(best_a), speed_bound)

    def _verdict(
        self,
        max_speed: FloatArray,
        max_curv: FloatArray,
        max_omega: FloatArray,
        max_acc: FloatArray,
        speed_bound: FloatArray,
    ) -> BatchCheckResult:
        k = max_speed.shape[0]
        mask = np.zeros((k, len(LIMIT_NAMES)), dtype=bool)
        mask[:, 0] = max_speed > self.v_max
        if self.c_max is not None:
            mask[:, 1] = max_curv > self.c_max
        if self.omega_max is not None:
            mask[:, 2] = max_omega > self.omega_max
        if self.a_max is not None:
            mask[:, 3] = max_acc > self.a_max
        return BatchCheckResult(
            ok=np.logical_not(np.any(mask, axis=1)),
            max_speed=max_speed,
            max_curvature=max_curv,
            max_turn_rate=max_omega,
            max_acceleration=max_acc,
            violation_mask=mask,
            speed_error_bound=speed_bound,
            restrictions=self,
        )


def _exact_max_sq(dcoeffs: FloatArray, a: float, b: float) -> float:
    """Exact ``max |p(tau)|^2`` on ``[a, b]`` for ``dcoeffs (d+1, 2)`` via the roots of its derivative."""
    from numpy.polynomial import polynomial as P

    sq = P.polyadd(P.polymul(dcoeffs[:, 0], dcoeffs[:, 0]), P.polymul(dcoeffs[:, 1], dcoeffs[:, 1]))
    cand = [a, b]
    der = P.polyder(sq)
    if np.any(der != 0.0):
        roots = P.polyroots(np.trim_zeros(der, "b")) if der.shape[0] > 1 else np.array([])
        # every point of [a, b] gives an attained value, so clipped real parts are safe
        cand.extend(float(np.clip(r.real, a, b)) for r in np.atleast_1d(roots))
    return float(np.max(P.polyval(np.asarray(cand), sq)))
