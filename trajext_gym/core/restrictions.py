"""CheckRestrictions (paper Eqs. 22–25) in the practical form of ``docs/method.md``, "CheckRestrictions".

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
interval (``numpy.linspace``): velocity and acceleration by Horner's scheme from the
coefficients, then ``|v|^2 = vx^2 + vy^2``, ``|a|^2`` and ``v x a = x'y'' - x''y'``. Then the
best grid point of each quantity of an *active* limit is refined locally (speed always), with
the values and derivatives of ``|v|^2``, ``|a|^2`` and ``v x a`` computed from ``v``, ``a``,
jerk and snap evaluated there. Every reported value is attained at some instant of the
interval, so it never exceeds the true maximum. The whole per-candidate check is one compiled
loop (:mod:`trajext_gym.core._check_kernel`).

* **speed** (``s = |v|^2`` is a polynomial of degree ``2(n-1)``): the vertex of the parabola
  through the best grid point and its neighbours, then one Newton step on ``s'``; values are
  ``vx^2 + vy^2`` of the evaluated velocity (which keeps its relative accuracy next to a stop,
  where the expanded polynomial ``s`` would not). Certified error bound, per candidate
  (``speed_error_bound``): with grid spacing ``h``, ``max s - max_grid s <= h^2/8 max|s''|``
  (the maximiser is an endpoint, on the grid, or a stationary point within ``h/2`` of a grid
  point), and ``max|s''| <= sum_q |s''^(q)(mid)| r^q / q!`` (the exact Taylor form of the
  polynomial ``s''`` about the midpoint, ``r`` the half-length). The **speed verdict is exact**
  up to rounding: a candidate with ``max_speed <= v_max < max_speed + speed_error_bound`` is
  *settled* in the same kernel call: its ``max_speed`` becomes the largest ``|v|`` over the
  interval's ends and the real roots of ``s'`` in it (then ``speed_error_bound = 0``); a
  candidate whose attained ``max_speed`` exceeds ``v_max`` is decided by it. The roots are
  found from the top derivative down: the roots of ``s^(k+1)`` (and of the higher ones) cut
  the interval into pieces where ``s^(k)`` is monotone, and each piece whose ends differ in
  sign holds one root, solved by safeguarded Newton (bisection fallback) to ~2 ulp; ``s'`` is
  evaluated as ``2 v.a`` and ``s`` as ``vx^2 + vy^2``, as for the refined values
  (``_check_kernel._exact_max_s``). Measured: it agrees with the ``numpy.polynomial`` roots of
  ``s'`` (expanded ``s`` by ``polyval``) to <= 1.1e-15 of ``sum_i |s_i| max(|a|, |b|)^i``
  (20,000 random and degenerate polynomials; tested to 1e-12), i.e. within that formulation's
  own rounding, and on a LeaderFollow-v0 rollout to <= 6e-14 relative (there the kernel was the
  accurate one: 2e-16 from a 50-digit reference, numpy 2e-14), with no verdict changed. ~1.6%
  of a LeaderFollow-v0 random rollout's checks settle; such a check costs ~3.5 µs (~2.8 µs
  without). In practice the refined value agrees with a 10^6-point brute force to ~1e-12 m/s
  (measured on the segments of the paper's Cases 1–4: <= 2e-13 m/s).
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
:meth:`Restrictions.check` and :meth:`Restrictions.check_batch` run the same compiled
per-candidate kernel (``check_batch`` loops over the ``K`` candidates inside it), so a single
check and the batched check of the same coefficients give the same verdicts and the same floats
bit for bit (tested). Against the former numpy formulation (bilinear-feature matrix products)
the maxima differ only in rounding: ~1e-14 relative for speed and acceleration, ~1e-12 for the
curvature, up to ~5e-10 for the turn rate next to a stop (where the numpy grid values carried
the ~1e-17 m^2/s^2 absolute rounding of the expanded ``|v|^2``; with ``v_curv = 0`` the
curvature, which then peaks where ``|v| = 1e-5 m/s`` at a stop, ~4e-5), and no verdict changed
on 32,000 solver and random candidates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajext_gym.core import _check_kernel as _kernel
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
_V_EPS = _kernel.V_EPS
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


def _result(
    code: int,
    values: tuple[float, float, float, float],
    limits: tuple[tuple[int, str, float], ...],
    bound: float,
) -> CheckResult:
    """The :class:`CheckResult` of violation bits ``code``, the four maxima and the active
    ``(index, name, limit)`` triples (one builder for the single and the batched checks)."""
    return CheckResult(
        ok=code == 0,
        max_speed=values[0],
        max_curvature=values[1],
        max_turn_rate=values[2],
        max_acceleration=values[3],
        violations=_NAMES_BY_CODE[code],
        margins={name: limit - values[i] for i, name, limit in limits},
        speed_error_bound=bound,
    )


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
        values = (
            float(self.max_speed[i]),
            float(self.max_curvature[i]),
            float(self.max_turn_rate[i]),
            float(self.max_acceleration[i]),
        )
        code = sum(1 << q for q, bad in enumerate(self.violation_mask[i].tolist()) if bad)
        limits = self.restrictions._limits
        return _result(code, values, limits, float(self.speed_error_bound[i]))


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

    @cached_property
    def _kernel_args(self) -> tuple[int, float, float, float, float, float]:
        """``(samples, max(v_curv, 1e-5)^2, v_max, c_max, omega_max, a_max)`` for the kernel,
        inactive limits as ``inf`` (computed once; stored in the instance ``__dict__``)."""
        inf = math.inf

        def lim(x: float | None) -> float:
            return inf if x is None else float(x)

        return (
            int(self.samples),
            max(float(self.v_curv), _V_EPS) ** 2,
            float(self.v_max),
            lim(self.c_max),
            lim(self.omega_max),
            lim(self.a_max),
        )

    @cached_property
    def _limits(self) -> tuple[tuple[int, str, float], ...]:
        """``(index in LIMIT_NAMES, name, limit)`` of the active limits."""
        return tuple(
            (LIMIT_NAMES.index(name), name, limit) for name, limit in self.active_limits().items()
        )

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
        c = segment.coeffs
        if not c.flags.c_contiguous:
            c = np.ascontiguousarray(c)
        if t_start is None and t_end is None:  # the whole span (duration: finite, > 0)
            return self._check_one(c, 0.0, segment.duration)
        a = segment.t0 if t_start is None else float(t_start)
        b = segment.t_end if t_end is None else float(t_end)
        if not (math.isfinite(a) and math.isfinite(b) and b > a):
            raise ValueError(f"check interval must be finite with t_end > t_start, got [{a}, {b}]")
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
        return self._check_local(np.ascontiguousarray(c), 0.0, d)

    # -- the work (the kernels of ``_check_kernel``) ---------------------------------------------
    def _check_one(self, c: FloatArray, a: float, b: float) -> CheckResult:
        """One candidate ``c (n+1, 2)`` (C-contiguous) on ``[a, b]`` (local time)."""
        ms, mk, mw, ma, bound, code, _ = _kernel.check_one(c, a, b, *self._kernel_args)
        return _result(code, (ms, mk, mw, ma), self._limits, bound)

    def _check_local(self, c: FloatArray, a: float, b: float) -> BatchCheckResult:
        """Candidates ``c (K, n+1, 2)`` (C-contiguous) on ``[a, b]`` (local time)."""
        k = c.shape[0]
        out = np.empty((5, k))
        mask = np.empty((k, len(LIMIT_NAMES)), dtype=bool)
        ok = np.empty(k, dtype=bool)
        _kernel.check_batch(c, a, b, *self._kernel_args, out, mask, ok)
        return BatchCheckResult(
            ok=ok,
            max_speed=out[0],
            max_curvature=out[1],
            max_turn_rate=out[2],
            max_acceleration=out[3],
            violation_mask=mask,
            speed_error_bound=out[4],
            restrictions=self,
        )
