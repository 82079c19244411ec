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
interval. ``|v|^2``, ``|a|^2`` and ``v x a`` are polynomials whose monomial coefficients are
linear in the bilinear terms ``z_i conj(z_j)`` of ``z_i = x_i + i y_i``: one matrix product
gives the coefficients of these polynomials and of the derivatives the refinement needs, a
second one evaluates them on the grid for all ``K`` candidates. Then the best grid point of
each quantity of an *active* limit is refined locally (speed always). Every reported value is
attained at some instant of the interval, so it never exceeds the true maximum.

* **speed** (``s = |v|^2`` is a polynomial of degree ``2(n-1)``): the vertex of the parabola
  through the best grid point and its neighbours, then one Newton step on ``s'``; refined
  values are ``vx^2 + vy^2`` of the velocity evaluated there (the polynomial ``s`` keeps only
  an absolute accuracy of ~1e-17 m^2/s^2 next to a stop). Certified error bound, per candidate
  (``speed_error_bound``): with grid spacing ``h``, ``max s - max_grid s <= h^2/8 max|s''|``
  (the maximiser is an endpoint, on the grid, or a stationary point within ``h/2`` of a grid
  point), and ``max|s''| <= sum_q |s''^(q)(mid)| r^q / q!`` (the exact Taylor form of the
  polynomial ``s''`` about the midpoint, ``r`` the half-length). The **speed verdict is exact**
  up to rounding: a candidate with ``max_speed <= v_max < max_speed + speed_error_bound`` is
  resolved with the roots of ``s'`` (``numpy.polynomial``; rare, ~50 µs); a candidate whose
  attained ``max_speed`` exceeds ``v_max`` is decided by it. In practice the refined value
  agrees with a 10^6-point brute force to ~1e-12 m/s.
* **acceleration** (``|a|^2`` is a polynomial): the same vertex + Newton refinement (no bound).
* **curvature and turn rate** (rational): the parabola vertex, then one quasi-Newton step (exact
  slope, the parabola's second derivative). The curvature also refines its best *edge*: of the
  grid transitions between ``|v| > v_curv`` and not (near a stop its supremum lies there), the
  one with the largest curvature at its valid point (the earliest on ties); linear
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

Single and batched checks
-------------------------
:meth:`Restrictions.check` runs the algorithm of :meth:`Restrictions.check_batch` on a scalar
fast path (numpy for the grid, Python floats for the refinement). Both give the same verdicts
(up to values within rounding of a limit) and maxima that agree to 1e-12 relative for speed
and acceleration (measured: ~3e-15). The curvature and turn rate agree to ~1e-13 where their
maximiser moves at ``|v| >~ 1e-3 m/s``; next to a stop their grid values divide the rounding of
``|v|^2`` (~1e-17 m^2/s^2 absolute) by ``|v|^2``, so there the two paths agree to about
``1e-17 / |v|^2`` relative (measured on solver candidates ending at rest: <= 5e-10, tested to
1e-9); with ``v_curv = 0`` (the literal Eq. 25) the curvature peaks where ``|v| = 1e-5 m/s``
at a stop and the paths agree to ~1e-4 relative only.
"""

from __future__ import annotations

import math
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


# -- precomputed maps ----------------------------------------------------------------------------
# Rows of the per-candidate polynomial table (each zero-padded to D = 2n - 1 coefficients):
# |v|^2, |a|^2, v x a, their derivatives used by the refinement, and the midpoint Taylor form of
# (|v|^2)'' (scaled by r^q / q!) for the certified speed bound.
_S, _A, _C, _DS, _DDS, _DA, _DDA, _DC, _TB = range(9)
_NPOLY = 9
_NEIGHBOURS = np.array([-1, 0, 1], dtype=np.intp)


def _rate_tables() -> tuple[FloatArray, BoolArray]:
    """Per refinement column (indexed by which of curvature / turn rate / acceleration are active):
    the power ``p`` of the rational slopes ``sgn(C) (C' S - p C S') / S^(p+1)`` and whether the
    extra ``1 / sqrt(S)`` of the curvature applies."""
    power = np.zeros((2, 2, 2, 5))
    root = np.zeros((2, 2, 2, 5), dtype=bool)
    for uc in (0, 1):
        for uw in (0, 1):
            for ua in (0, 1):
                cols = (
                    [0.0]
                    + ([1.5, 1.5] if uc else [])
                    + ([1.0] if uw else [])
                    + ([0.0] if ua else [])
                )
                power[uc, uw, ua, : len(cols)] = cols
                root[uc, uw, ua, 1:3] = bool(uc)
    power.setflags(write=False)
    root.setflags(write=False)
    return power, root


_RATE_POWER, _RATE_ROOT = _rate_tables()


@dataclass(frozen=True)
class _Maps:
    """Precomputed maps for one ``(n, a, b, samples)`` (see :func:`_maps`)."""

    taus: FloatArray  # (N,) grid times
    tau_list: list[float]
    h: float  # grid spacing
    d: int  # coefficients per polynomial
    feat_idx: NDArray[np.intp]  # the independent bilinear features among the 2 n^2
    feat_grid: FloatArray  # (F, 3 d): features -> |v|^2, |a|^2, v x a coefficients, poly-major
    feat_tab: FloatArray  # (F, 9 d): features -> all table polynomials, power-major
    grid: FloatArray  # (d, N): powers of the grid times
    n_grid: int  # N
    vfac: FloatArray  # (n, 1): 1 .. n, coefficients c[1:] -> velocity coefficients
    vrow: FloatArray  # (2 (n+1),): the same, interleaved per axis, for flattened c (0 first)
    taylor_v: FloatArray  # (N, n + 1, n + 1): c -> Taylor coefficients of v at each grid time


@lru_cache(maxsize=64)
def _maps(n: int, a: float, b: float, samples: int) -> _Maps:
    """Maps from a candidate's coefficients to the polynomials of its checked quantities.

    With ``z_i = x_i + i y_i`` (``i = 1..n``), the outer product ``z_i conj(z_j)`` has real part
    ``P_ij = x_i x_j + y_i y_j`` and imaginary part ``y_i x_j - x_i y_j``. Then ``|v|^2 = sum P_ij
    i j tau^(i+j-2)``, ``|a|^2 = sum P_ij i(i-1) j(j-1) tau^(i+j-4)`` and ``v x a = x'y'' - x''y'
    = -1/2 sum Im_ij i j (j - i) tau^(i+j-3)``: one matrix product maps the ``2 n^2`` real
    features to the monomial coefficients of all table rows (derivatives and the Taylor form of
    ``(|v|^2)''`` about the midpoint folded in), a second one evaluates ``|v|^2``, ``|a|^2`` and
    ``v x a`` on the grid.
    """
    taus = np.linspace(a, b, samples + 1)
    d = max(2 * n - 1, 1)
    base5 = np.zeros((n, n, 2, 3, d))
    for i in range(1, n + 1):
        for j in range(1, n + 1):
            base5[i - 1, j - 1, 0, 0, i + j - 2] += i * j
            if i >= 2 and j >= 2:
                base5[i - 1, j - 1, 0, 1, i + j - 4] += i * (i - 1) * j * (j - 1)
            if i != j:
                base5[i - 1, j - 1, 1, 2, i + j - 3] += -0.5 * i * j * (j - i)
    base = base5.reshape(2 * n * n, 3 * d)
    der = np.zeros((d, d))  # row vector p -> p @ der = coefficients of p'
    for m in range(1, d):
        der[m, m - 1] = m
    mid, r = 0.5 * (a + b), 0.5 * (b - a)
    shift = np.zeros((d, d))  # p -> coefficients of u -> p(mid + r u)
    for m in range(d):
        for q in range(m + 1):
            shift[m, q] = math.comb(m, q) * mid ** (m - q) * r**q
    eye = np.eye(d)
    lift = np.zeros((3, d, _NPOLY, d))
    for src, dst, op in [
        (0, _S, eye), (1, _A, eye), (2, _C, eye),
        (0, _DS, der), (0, _DDS, der @ der), (1, _DA, der), (1, _DDA, der @ der),
        (2, _DC, der), (0, _TB, der @ der @ shift),
    ]:  # fmt: skip
        lift[src, :, dst, :] = op
    feat = (base @ lift.reshape(3 * d, _NPOLY * d)).reshape(2 * n * n, _NPOLY, d)
    # P_ij is symmetric and Im_ij antisymmetric: keep i <= j (real) and i < j (imaginary)
    idx = [2 * (i * n + j) + part for i in range(n) for j in range(i, n) for part in (0, 1)]
    idx = [f for f in idx if f % 2 == 0 or (f // 2) // n != (f // 2) % n]
    sym = np.zeros(2 * n * n, dtype=np.intp)  # feature -> its transposed twin
    for i in range(n):
        for j in range(n):
            sym[2 * (i * n + j)] = 2 * (j * n + i)
            sym[2 * (i * n + j) + 1] = 2 * (j * n + i) + 1
    folded = feat.copy()  # fold the twin's weight onto the kept feature (sign for Im)
    for f in idx:
        t = int(sym[f])
        if t != f:
            folded[f] += feat[t] if f % 2 == 0 else -feat[t]
    fk = folded[np.array(idx, dtype=np.intp)]  # (F, 9, d)
    grid = taus[None, :] ** np.arange(d, dtype=np.float64)[:, None]
    out = _Maps(
        taus=taus,
        tau_list=taus.tolist(),
        h=float(taus[1] - taus[0]),
        d=d,
        feat_idx=np.array(idx, dtype=np.intp),
        feat_grid=np.ascontiguousarray(fk[:, :3].reshape(len(idx), 3 * d)),
        feat_tab=np.ascontiguousarray(fk.transpose(0, 2, 1).reshape(len(idx), d * _NPOLY)),
        grid=grid,
        n_grid=int(taus.shape[0]),
        vfac=np.arange(1.0, n + 1.0)[:, None],
        vrow=np.repeat(np.arange(0.0, n + 1.0), 2),
        taylor_v=_taylor_v(taus, n),
    )
    for arr in (
        out.taus,
        out.feat_idx,
        out.feat_grid,
        out.feat_tab,
        out.grid,
        out.vfac,
        out.taylor_v,
    ):
        arr.setflags(write=False)
    return out


def _table(c: FloatArray, maps: _Maps) -> tuple[tuple[FloatArray, ...], FloatArray]:
    """Grid values ``(K, N)`` of ``|v|^2``, ``|a|^2``, ``v x a`` and the polynomial table
    ``(K, d, 9)`` (power-major: ``tab[k, m, p]`` is coefficient ``m`` of polynomial ``p``) of
    candidates ``c (K, n+1, 2)`` (C-contiguous)."""
    z = c[:, 1:].view(np.complex128)  # (K, n, 1)
    o = z * z.conj().transpose(0, 2, 1)  # (K, n, n): z_i conj(z_j)
    k = c.shape[0]
    f = o.view(np.float64).reshape(k, -1)[:, maps.feat_idx]
    coef = (f @ maps.feat_grid).reshape(k, 3, maps.d)
    # three (K, N) products rather than one (3K, N): smaller temporaries stay in the heap
    grids = tuple(coef[:, p] @ maps.grid for p in range(3))
    tab = (f @ maps.feat_tab).reshape(k, maps.d, _NPOLY)
    return grids, tab


def _eval_rows(tab: FloatArray, vtab: FloatArray, taus: FloatArray) -> FloatArray:
    """All table polynomials ``tab (K, d, 9)`` at per-candidate ``taus (K, Q)`` -> ``(K, Q, 9)``.

    The ``|v|^2`` column is recomputed from the velocity's coefficients ``vtab (K, n, 2)``:
    near a stop the polynomial ``|v|^2`` loses its relative accuracy (absolute rounding ~1e-17
    m^2/s^2), the sum of the squared components keeps it.
    """
    k, q = taus.shape
    d = tab.shape[1]
    pw = np.empty((d, k, q))  # power-major: contiguous running products
    pw[0] = 1.0
    for m in range(1, d):  # (the scalar path multiplies in the same order)
        np.multiply(pw[m - 1], taus, out=pw[m])
    pwt = pw.transpose(1, 2, 0)
    out = np.ascontiguousarray(pwt) @ tab
    v = np.ascontiguousarray(pwt[..., : vtab.shape[1]]) @ vtab
    out[..., _S] = v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1]
    return out


def _eval_one(tab: FloatArray, vtab: FloatArray, taus: list[float]) -> list[list[float]]:
    """:func:`_eval_rows` for one candidate (``tab (d, 9)``, ``vtab (n, 2)``), as Python lists."""
    q, d = len(taus), tab.shape[0]
    pw = np.empty((q, d))
    pw[:, 0] = 1.0
    pw[:, 1:] = np.asarray(taus)[:, None]
    pw.cumprod(axis=1, out=pw)
    out = (pw @ tab).tolist()
    # |v|^2 from the velocity components, on Python floats (the same operations as
    # ``_eval_rows``: vx * vx + vy * vy)
    for r, (vx, vy) in zip(out, (pw[:, : vtab.shape[0]] @ vtab).tolist(), strict=True):
        r[_S] = vx * vx + vy * vy
    return out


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


def _taylor_v(taus: FloatArray, n: int) -> FloatArray:
    """``T (N, n+1, n+1)``: ``T[j] @ c`` are the Taylor coefficients ``v^(q)(tau_j) / q!`` of the
    velocity at grid time ``tau_j`` (row ``q``; row ``n`` is zero, so that ``q + 1`` always
    exists), from ``v = sum_i i c_i tau^(i-1)``."""
    t = np.zeros((taus.shape[0], n + 1, n + 1))
    for q in range(n):
        for i in range(q + 1, n + 1):
            t[:, q, i] = i * math.comb(i - 1, q) * taus ** (i - 1 - q)
    return t


def _turn_rate_limit(vd: FloatArray) -> FloatArray:
    """Limit of ``|v x a| / |v|^2`` where ``v`` vanishes, from its Taylor coefficients ``vd (P,
    n+1, 2)`` there (last row zero).

    At a zero of order ``p`` (``v = w e^p + u e^(p+1) + ...``) the limit is ``|w x u| / |w|^2``
    with ``w = v^(p)/p!`` and ``u = v^(p+1)/(p+1)!``; 0 when the velocity vanishes identically.
    """
    n = vd.shape[1] - 1
    norms = np.hypot(vd[..., 0], vd[..., 1])
    big = norms[:, 1:n] > _TAYLOR_EPS
    has = big.any(axis=1)
    p = np.argmax(big, axis=1) + 1
    rows = np.arange(vd.shape[0])
    w = vd[rows, p]
    u = vd[rows, p + 1]
    cross = np.abs(w[:, 0] * u[:, 1] - w[:, 1] * u[:, 0])
    wsq = np.maximum(w[:, 0] ** 2 + w[:, 1] ** 2, _V_EPS * _V_EPS)
    return np.where(has, cross / wsq, 0.0)


def _turn_rate_limit_one(vd: list[list[float]]) -> float:
    """:func:`_turn_rate_limit` for one point, on Python floats."""
    n = len(vd) - 1
    for q in range(1, n):
        wx, wy = vd[q]
        if math.hypot(wx, wy) > _TAYLOR_EPS:
            ux, uy = vd[q + 1]
            return abs(wx * uy - wy * ux) / max(wx**2 + wy**2, _V_EPS * _V_EPS)
    return 0.0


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
            if isinstance(value, bool) or not isinstance(
                value, (int, float, np.floating, np.integer)
            ):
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
        if (
            isinstance(self.samples, bool)
            or not isinstance(self.samples, (int, np.integer))
            or self.samples < 4
        ):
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
        c = segment.coeffs
        if not c.flags.c_contiguous:
            c = np.ascontiguousarray(c)
        if t_start is None and t_end is None:
            return self._check_one(c, 0.0, float(segment.duration))
        return self._check_one(c, a - segment.t0, b - segment.t0)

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
        c = np.ascontiguousarray(c)
        maps = _maps(n1 - 1, float(a), float(b), int(self.samples))
        taus, h = maps.taus, maps.h
        last = taus.shape[0] - 1
        lo, hi = float(taus[0]), float(taus[-1])
        eps2 = _V_EPS * _V_EPS
        vc2 = max(float(self.v_curv), _V_EPS) ** 2
        use_c = self.c_max is not None
        use_w = self.omega_max is not None
        use_a = self.a_max is not None

        # -- the grid: |v|^2, |a|^2, v x a from the polynomial table (two matrix products)
        (s, asq, cr), tab = _table(c, maps)  # (K, N) each, (K, d, 9); s may round below 0
        omega = np.abs(cr, out=cr)  # in place: few large temporaries
        den = np.maximum(s, eps2)
        omega /= den  # |v x a| / |v|^2
        np.sqrt(den, out=den)
        kappa = np.divide(omega, den, out=den)  # |v x a| / |v|^3
        invalid = s <= vc2
        np.putmask(kappa, invalid, 0.0)
        valid = ~invalid
        still = s <= eps2
        if use_w:
            kk, jj = np.nonzero(still)
            if kk.shape[0]:  # standstill points: the turn rate's limit
                omega[kk, jj] = _turn_rate_limit(maps.taylor_v[jj] @ c[kk])
        else:
            np.putmask(omega, still, 0.0)
        rows = np.arange(k)
        j_s = np.argmax(s, axis=1)
        j_k = np.argmax(kappa, axis=1)
        j_w = np.argmax(omega, axis=1)
        j_a = np.argmax(asq, axis=1)
        best_s = np.maximum(s[rows, j_s], 0.0)
        best_k = kappa[rows, j_k]
        best_w = omega[rows, j_w]
        best_a = np.maximum(asq[rows, j_a], 0.0)

        # -- refinement round 1: parabolic vertices of every refined quantity at once (and the
        # v_curv edge for the curvature); columns: speed, [curvature vertex, curvature edge],
        # [turn rate], [acceleration]
        quant = (
            [s] + ([kappa] if use_c else []) + ([omega] if use_w else []) + ([asq] if use_a else [])
        )
        jv = [j_s] + ([j_k] if use_c else []) + ([j_w] if use_w else []) + ([j_a] if use_a else [])
        jc = np.minimum(np.maximum(np.stack(jv, axis=1), 1), last - 1)  # (K, V)
        ys = np.stack(
            [q[rows[:, None], jc[:, i, None] + _NEIGHBOURS] for i, q in enumerate(quant)], axis=1
        )
        y0, y1, y2 = ys[..., 0], ys[..., 1], ys[..., 2]
        denom = y0 - 2.0 * y1 + y2
        denom = np.where(denom < 0.0, denom, -np.inf)
        off = 0.5 * h * (y0 - y2) / denom
        tv = np.minimum(np.maximum(taus[jc] + np.minimum(np.maximum(off, -h), h), lo), hi)
        curv = denom / (h * h)  # the parabolas' second derivatives (-inf: not concave)
        ic_e = 2 if use_c else -1
        if use_c:
            # the best "edge" grid point (valid, with a masked neighbour): near a stop kappa is
            # steep and its sup sits on the edge |v| = v_curv, between grid points. The
            # transition (j, j+1) with the largest kappa at its valid point (the other is 0),
            # the earliest on ties; none (score -1) without a transition.
            score = kappa[:, :-1] + kappa[:, 1:]
            np.putmask(score, valid[:, :-1] == valid[:, 1:], -1.0)
            j_t = np.argmax(score, axis=1)
            has_edge = score[rows, j_t] >= 0.0
            right = valid[rows, j_t]
            j_e = j_t + ~right
            jn = np.where(right, np.minimum(j_e + 1, last), np.maximum(j_e - 1, 0))
            s0 = s[rows, j_e]
            s1 = s[rows, jn]
            frac = np.minimum(np.maximum((s0 - vc2) / np.where(s0 > s1, s0 - s1, 1.0), 0.0), 1.0)
            t_e = taus[j_e] + np.where(right, h, -h) * frac * has_edge
            p1 = np.concatenate([tv[:, :2], t_e[:, None], tv[:, 2:]], axis=1)
            curv = np.concatenate([curv[:, :2], np.zeros((k, 1)), curv[:, 2:]], axis=1)
        else:
            p1 = tv
        nq = p1.shape[1]
        ic_w = nq - 1 - use_a if use_w else -1
        ic_a = nq - 1 if use_a else -1
        vtab = np.ascontiguousarray((c.reshape(k, -1) * maps.vrow).reshape(k, n1, 2)[:, 1:])
        e1 = _eval_rows(tab, vtab, p1)  # (K, Q, 9)
        sv1, cr1, ds1 = e1[..., _S], e1[..., _C], e1[..., _DS]
        safe1 = np.maximum(sv1, eps2)
        rt1 = np.sqrt(safe1)
        best_s = np.maximum(best_s, sv1[:, 0])

        # Newton steps, all columns at once: on (|v|^2)' and (|a|^2)' (exact), on |v|^2 =
        # v_curv^2 (1 + 1e-9) at a curvature edge (just inside the region where curvature
        # counts), and quasi-Newton (exact slope, second derivative of the grid parabola) for
        # the interior maxima of kappa (d kappa = sgn(C) (C' S - 1.5 C S') / S^2.5) and omega
        # (d omega = sgn(C) (C' S - C S') / S^2).
        rat = (
            e1[..., _DC] * sv1 - _RATE_POWER[int(use_c), int(use_w), int(use_a)][:nq] * cr1 * ds1
        ) * np.sign(cr1)
        rat /= safe1 * safe1
        grad = np.where(_RATE_ROOT[int(use_c), int(use_w), int(use_a)][:nq], rat / rt1, rat)
        grad[:, 0] = ds1[:, 0]
        hess = curv
        hess[:, 0] = e1[:, 0, _DDS]
        ok = np.isfinite(hess)
        ok[:, 0] = hess[:, 0] < 0.0
        if use_c:
            kap1 = np.where(
                sv1[:, 1:3] > vc2, np.abs(cr1[:, 1:3]) / (safe1[:, 1:3] * rt1[:, 1:3]), 0.0
            )
            best_k = np.maximum(best_k, kap1.max(axis=1))
            grad[:, ic_e] = sv1[:, ic_e] - vc2 * (1.0 + 1e-9)
            hess[:, ic_e] = ds1[:, ic_e]
            ok[:, ic_e] = has_edge & (ds1[:, ic_e] != 0.0)
        if use_w:
            moving = sv1[:, ic_w] > eps2
            best_w = np.maximum(
                best_w, np.where(moving, np.abs(cr1[:, ic_w]) / safe1[:, ic_w], 0.0)
            )
            ok[:, ic_w] &= moving
        if use_a:
            best_a = np.maximum(best_a, e1[:, ic_a, _A])
            grad[:, ic_a] = e1[:, ic_a, _DA]
            hess[:, ic_a] = e1[:, ic_a, _DDA]
            ok[:, ic_a] = hess[:, ic_a] < 0.0
        st = -grad / np.where(ok, hess, 1.0)
        st = np.where(ok, np.minimum(np.maximum(st, -h), h), 0.0)
        p2 = np.minimum(np.maximum(p1 + st, lo), hi)

        # -- refinement round 2: evaluate the Newton points
        e2 = _eval_rows(tab, vtab, p2)
        sv2 = e2[..., _S]
        best_s = np.maximum(best_s, sv2[:, 0])
        if use_c or use_w:
            cr2 = np.abs(e2[..., _C])
            safe2 = np.maximum(sv2, eps2)
        if use_c:
            kap2 = np.where(
                sv2[:, 1:3] > vc2, cr2[:, 1:3] / (safe2[:, 1:3] * np.sqrt(safe2[:, 1:3])), 0.0
            )
            best_k = np.maximum(best_k, kap2.max(axis=1))
        if use_w:
            best_w = np.maximum(
                best_w, np.where(sv2[:, ic_w] > eps2, cr2[:, ic_w] / safe2[:, ic_w], 0.0)
            )
        if use_a:
            best_a = np.maximum(best_a, e2[:, ic_a, _A])

        # -- certified bound on max|v|^2 - best_s, and exact resolution of ambiguous verdicts
        eps_s = h * h / 8.0 * np.abs(tab[:, :, _TB]).sum(axis=1)
        vmax2 = float(self.v_max) ** 2
        for i in np.nonzero((best_s <= vmax2) & (best_s + eps_s > vmax2))[0]:
            best_s[i] = max(best_s[i], _exact_max_s(tab[i, :, _S], float(a), float(b)))
            eps_s[i] = 0.0
        max_speed = np.sqrt(best_s)
        speed_bound = np.sqrt(best_s + eps_s) - max_speed
        return self._verdict(max_speed, best_k, best_w, np.sqrt(best_a), speed_bound)

    def _check_one(self, c: FloatArray, a: float, b: float) -> CheckResult:
        """The scalar fast path of :meth:`check`: the algorithm of :meth:`_check_local` for one
        candidate, numpy for the grid and plain Python floats for the refinement."""
        n1 = c.shape[0]
        if n1 < 2:
            return self._check_local(c[None], a, b).result(0)
        maps = _maps(n1 - 1, a, b, int(self.samples))
        taus, h, nn = maps.tau_list, maps.h, maps.n_grid
        last = nn - 1
        lo, hi = taus[0], taus[-1]
        eps2 = _V_EPS * _V_EPS
        vc2 = max(float(self.v_curv), _V_EPS) ** 2
        use_c = self.c_max is not None
        use_w = self.omega_max is not None
        use_a = self.a_max is not None

        # -- the grid (one matrix product from the bilinear features) and the polynomial table
        g3, tab3 = _table(c[None], maps)  # the batched arithmetic, so that the grid agrees
        s, asq, cr = g3[0][0], g3[1][0], g3[2][0]
        tabm = tab3[0]
        den = np.maximum(s, eps2)
        omega = np.abs(cr)
        omega /= den
        np.sqrt(den, out=den)
        kappa = np.divide(omega, den, out=den)
        invalid = s <= vc2
        np.putmask(kappa, invalid, 0.0)
        valid = ~invalid
        still = s <= eps2
        if use_w:
            jj = still.nonzero()[0]
            if jj.shape[0]:
                tv = maps.taylor_v
                # one stacked product (the same per-point matrix products as ``tv[j] @ c``)
                omega[jj] = [_turn_rate_limit_one(vd) for vd in (tv[jj] @ c).tolist()]
        else:
            np.putmask(omega, still, 0.0)
        j_s, j_k, j_w, j_a = (
            int(s.argmax()),
            int(kappa.argmax()),
            int(omega.argmax()),
            int(asq.argmax()),
        )
        best_s = max(s.item(j_s), 0.0)
        best_k = kappa.item(j_k)
        best_w = omega.item(j_w)
        best_a = max(asq.item(j_a), 0.0)

        def vertex(y: FloatArray, j: int) -> tuple[float, float]:
            jc = min(max(j, 1), last - 1)
            y0, y1, y2 = y.item(jc - 1), y.item(jc), y.item(jc + 1)
            denom = y0 - 2.0 * y1 + y2
            if not denom < 0.0:
                denom = -math.inf
            off = 0.5 * h * (y0 - y2) / denom
            t = taus[jc] + min(max(off, -h), h)
            return min(max(t, lo), hi), denom / (h * h)

        def step(t: float, g: float, hh: float, ok: bool) -> float:
            st = min(max(-g / hh, -h), h) if ok else 0.0
            return min(max(t + st, lo), hi)

        def kap(sv: float, crv: float) -> float:
            return abs(crv) / max(sv, eps2) ** 1.5 if sv > vc2 else 0.0

        # -- refinement round 1
        pts = [vertex(s, j_s)[0]]
        if use_c:
            t_kv, c_k = vertex(kappa, j_k)
            pts.append(t_kv)
            score = kappa[:-1] + kappa[1:]
            np.putmask(score, valid[:-1] == valid[1:], -1.0)
            j_t = int(score.argmax())
            has_edge = score.item(j_t) >= 0.0
            right = bool(valid[j_t])
            j_e = j_t if right else j_t + 1
            jn = min(j_e + 1, last) if right else max(j_e - 1, 0)
            s0, s1 = s.item(j_e), s.item(jn)
            frac = min(max((s0 - vc2) / (s0 - s1 if s0 > s1 else 1.0), 0.0), 1.0)
            pts.append(taus[j_e] + (h if right else -h) * frac * has_edge)
        if use_w:
            t_w, c_w = vertex(omega, j_w)
            pts.append(t_w)
        if use_a:
            pts.append(vertex(asq, j_a)[0])
        vtab = c[1:] * maps.vfac
        e1 = _eval_one(tabm, vtab, pts)
        best_s = max(best_s, e1[0][_S])
        r0 = e1[0]
        p2 = [step(pts[0], r0[_DS], r0[_DDS], r0[_DDS] < 0.0)]
        col = 1
        if use_c:
            rv, re = e1[col], e1[col + 1]
            best_k = max(best_k, kap(rv[_S], rv[_C]), kap(re[_S], re[_C]))
            sk, ck = rv[_S], rv[_C]
            sgn = (ck > 0.0) - (ck < 0.0)
            dk = sgn * (rv[_DC] * sk - 1.5 * ck * rv[_DS]) / max(sk, eps2) ** 2.5
            p2.append(step(pts[col], dk, c_k, math.isfinite(c_k)))
            e_ok = has_edge and re[_DS] != 0.0
            p2.append(step(pts[col + 1], re[_S] - vc2 * (1.0 + 1e-9), re[_DS], e_ok))
            col += 2
        if use_w:
            rw = e1[col]
            sw, cw = rw[_S], rw[_C]
            moving = sw > eps2
            if moving:
                best_w = max(best_w, abs(cw) / max(sw, eps2))
            sgn = (cw > 0.0) - (cw < 0.0)
            dw = sgn * (rw[_DC] * sw - cw * rw[_DS]) / max(sw, eps2) ** 2
            p2.append(step(pts[col], dw, c_w, math.isfinite(c_w) and moving))
            col += 1
        if use_a:
            ra = e1[col]
            best_a = max(best_a, ra[_A])
            p2.append(step(pts[col], ra[_DA], ra[_DDA], ra[_DDA] < 0.0))

        # -- refinement round 2
        e2 = _eval_one(tabm, vtab, p2)
        best_s = max(best_s, e2[0][_S])
        col = 1
        if use_c:
            best_k = max(best_k, kap(e2[1][_S], e2[1][_C]), kap(e2[2][_S], e2[2][_C]))
            col += 2
        if use_w:
            rw = e2[col]
            if rw[_S] > eps2:
                best_w = max(best_w, abs(rw[_C]) / max(rw[_S], eps2))
            col += 1
        if use_a:
            best_a = max(best_a, e2[col][_A])

        # -- certified speed bound and exact settling
        eps_s = h * h / 8.0 * sum(map(abs, tabm[:, _TB].tolist()))
        vmax2 = float(self.v_max) ** 2
        if best_s <= vmax2 < best_s + eps_s:
            best_s = max(best_s, _exact_max_s(tabm[:, _S], a, b))
            eps_s = 0.0
        max_speed = math.sqrt(best_s)
        values = (max_speed, best_k, best_w, math.sqrt(best_a))
        limits = (float(self.v_max), self.c_max, self.omega_max, self.a_max)
        margins: dict[str, float] = {}
        violations = []
        for name, value, limit in zip(LIMIT_NAMES, values, limits, strict=True):
            if limit is not None:
                margins[name] = float(limit) - value
                if value > limit:
                    violations.append(name)
        return CheckResult(
            ok=not violations,
            max_speed=max_speed,
            max_curvature=best_k,
            max_turn_rate=best_w,
            max_acceleration=values[3],
            violations=tuple(violations),
            margins=margins,
            speed_error_bound=math.sqrt(best_s + eps_s) - max_speed,
        )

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


def _exact_max_s(s_coeffs: FloatArray, a: float, b: float) -> float:
    """Exact ``max s(tau)`` on ``[a, b]`` of the polynomial ``s_coeffs`` via the roots of ``s'``."""
    from numpy.polynomial import polynomial as P

    cand = [a, b]
    der = P.polyder(s_coeffs)
    k = der.shape[0]
    while k and der[k - 1] == 0.0:  # trailing zeros off (``np.trim_zeros(der, "b")``)
        k -= 1
    der = der[:k]
    if k > 1:
        # every point of [a, b] gives an attained value, so clipped real parts are safe
        cand.extend(min(max(r.real, a), b) for r in np.atleast_1d(P.polyroots(der)).tolist())
    # ``P.polyval`` (Horner: ``c0 = c[-1] + x*0``, then ``c0 = c[-i] + c0*x``) on Python floats
    coeffs = s_coeffs.tolist()
    top = coeffs[-1]
    rest = coeffs[-2::-1]
    vals = []
    for x in cand:
        c0 = top + x * 0.0
        for ci in rest:
            c0 = ci + c0 * x
        vals.append(c0)
    return float(np.max(np.array(vals)))
