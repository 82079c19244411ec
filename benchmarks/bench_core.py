"""Core benchmark: the local-time affine solver against the paper-literal formulation.

Usage::

    python benchmarks/bench_core.py [--repeats 7] [--number 20000] [--sections NAME ...]

Prints, side by side (median over ``--repeats`` timed loops of ``--number`` calls, with
``time.perf_counter``; the machine is shared, so run it more than once):

* ``step``      -- us per ``next_segment`` (incl. PolySegment construction), per raw
                   ``next_coeffs``, and per paper-literal step (absolute-time ``D``, ``H`` and
                   ``pinv`` every step), and the ratio;
* ``batch``     -- candidate segments solved per second with ``next_coeffs_batch`` (K = 256);
* ``accuracy``  -- the literal formulation's constraint error and ``cond(D)`` at
                   k = 0, 20, 50, 500 against the local-time error on the same chain;
* ``stability`` -- ``spectral_radius`` of ``G`` for a few solver settings;
* ``checks``    -- us per ``Restrictions.check`` and per ``check_batch`` (K = 256), and
                   candidates solved + checked per second, for a few limit settings.

Sections are plain functions registered with :func:`section`; add one by decorating a function
``f(ctx: BenchContext) -> None`` that prints its own lines.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

# this checkout's package, not an installed one (so a worktree benchmarks its own code)
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from trajext_gym.core import INITIAL_SEGMENT, ExtensionSolver, PolySegment
from trajext_gym.core.solver import _value_row, literal_matrix, literal_next_coeffs


@dataclass
class BenchContext:
    """Shared inputs of all sections (pre-built so that sections time only what they name)."""

    repeats: int
    number: int
    solver: ExtensionSolver = field(default_factory=ExtensionSolver)
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    k_batch: int = 256
    segment: PolySegment = field(init=False)
    waypoint: np.ndarray = field(init=False)
    waypoints: np.ndarray = field(init=False)  # (k_batch, 2), pre-sampled
    results: dict[str, float] = field(default_factory=dict)  # figures other sections may reuse

    def __post_init__(self) -> None:
        self.segment = self.solver.next_segment(INITIAL_SEGMENT, [0.65, 0.1])
        self.waypoint = np.array([0.9, 0.175])
        self.waypoints = self.segment.end_position + self.rng.uniform(
            -0.3, 0.3, size=(self.k_batch, 2)
        )


SECTIONS: dict[str, Callable[[BenchContext], None]] = {}


def section(
    name: str,
) -> Callable[[Callable[[BenchContext], None]], Callable[[BenchContext], None]]:
    """Register a benchmark section under ``name`` (run in registration order)."""

    def deco(fn: Callable[[BenchContext], None]) -> Callable[[BenchContext], None]:
        SECTIONS[name] = fn
        return fn

    return deco


def time_per_call(fn: Callable[[], object], number: int, repeats: int) -> float:
    """Median seconds per call of ``fn`` over ``repeats`` loops of ``number`` calls."""
    fn()  # warm-up
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number)
    return statistics.median(samples)


# -- sections ---------------------------------------------------------------------------------


@section("step")
def bench_step(ctx: BenchContext) -> None:
    s, seg, w = ctx.solver, ctx.segment, ctx.waypoint
    coeffs = seg.coeffs
    t_seg = time_per_call(lambda: s.next_segment(seg, w), ctx.number, ctx.repeats)
    t_raw = time_per_call(lambda: s.next_coeffs(coeffs, w), ctx.number, ctx.repeats)
    # the literal step at a moderate k (the cost does not depend on k)
    t_lit = time_per_call(
        lambda: literal_next_coeffs(coeffs, w, 10), max(ctx.number // 10, 100), ctx.repeats
    )
    ctx.results.update(us_next_segment=t_seg * 1e6, us_next_coeffs=t_raw * 1e6)
    print(f"  {s!r}")
    print(f"  next_segment (incl. PolySegment)   {t_seg * 1e6:8.2f} us")
    print(f"  next_coeffs (raw affine map)       {t_raw * 1e6:8.2f} us")
    print(f"  paper-literal step (D, H, pinv)    {t_lit * 1e6:8.2f} us")
    print(f"  ratio literal / next_segment       {t_lit / t_seg:8.1f} x")


@section("batch")
def bench_batch(ctx: BenchContext) -> None:
    s, coeffs, wps = ctx.solver, ctx.segment.coeffs, ctx.waypoints
    k = wps.shape[0]
    t_batch = time_per_call(
        lambda: s.next_coeffs_batch(coeffs, wps), max(ctx.number // 20, 50), ctx.repeats
    )
    t_loop = time_per_call(
        lambda: [s.next_coeffs(coeffs, w) for w in wps], max(ctx.number // 2000, 5), ctx.repeats
    )
    ctx.results.update(batch_solved_per_s=k / t_batch)
    print(f"  next_coeffs_batch, K={k}            {t_batch * 1e6:8.1f} us per call")
    print(f"  candidates solved per second       {k / t_batch:12,.0f}")
    print(f"  one-by-one loop, per second        {k / t_loop:12,.0f}")


def _literal_errors(coeffs_abs: np.ndarray, prev_abs: np.ndarray, wp: np.ndarray, k: int) -> float:
    n, m, dt = 5, 2, 2.0
    t1, t_end = (k + 1) * dt, (k + m + 1) * dt

    def val(c: np.ndarray, t: float, order: int = 0) -> np.ndarray:
        return _value_row(n, t, order) @ c

    return float(
        max(
            np.abs(val(coeffs_abs, t1) - val(prev_abs, t1)).max(),
            np.abs(val(coeffs_abs, t1 + dt) - val(prev_abs, t1 + dt)).max(),
            np.abs(val(coeffs_abs, t_end) - wp).max(),
            np.abs(val(coeffs_abs, t1, 1) - val(prev_abs, t1, 1)).max(),
            np.abs(val(coeffs_abs, t_end, 1)).max(),
        )
    )


def _local_errors(prev: np.ndarray, new: np.ndarray, wp: np.ndarray) -> float:
    n, m, dt = 5, 2, 2.0

    def val(c: np.ndarray, t: float, order: int = 0) -> np.ndarray:
        return _value_row(n, t, order) @ c

    return float(
        max(
            np.abs(val(new, 0.0) - val(prev, dt)).max(),
            np.abs(val(new, dt) - val(prev, 2 * dt)).max(),
            np.abs(val(new, m * dt) - wp).max(),
            np.abs(val(new, 0.0, 1) - val(prev, dt, 1)).max(),
            np.abs(val(new, m * dt, 1)).max(),
        )
    )


@section("accuracy")
def bench_accuracy(ctx: BenchContext) -> None:
    """Both formulations extend the same chain (waypoints 0.25 m apart, a gentle weave)."""
    report_at = (0, 20, 50, 500)
    solver = ExtensionSolver()
    literal = np.array(INITIAL_SEGMENT.coeffs)
    local = INITIAL_SEGMENT
    print("      k      cond(D)   literal err [m]   local err [m]")
    for k in range(max(report_at) + 1):
        wp = np.array([0.4 + 0.25 * (k + 1), 0.1 * np.sin(0.7 * k)])
        new_lit = literal_next_coeffs(literal, wp, k)
        new_loc = solver.next_segment(local, wp)
        if k in report_at:
            cond = np.linalg.cond(literal_matrix(k))
            e_lit = _literal_errors(new_lit, literal, wp, k)
            e_loc = _local_errors(local.coeffs, new_loc.coeffs, wp)
            print(f"  {k:5d}  {cond:11.3g}   {e_lit:15.3g}   {e_loc:13.3g}")
        literal, local = new_lit, new_loc


@section("stability")
def bench_stability(ctx: BenchContext) -> None:
    print("  spectral radius of G (> 1: the chain amplifies its state)")
    for n, m, objective, continuity in [
        (5, 2, "min-norm", "C1"),
        (6, 2, "min-norm", "C1"),
        (7, 2, "min-norm", "C1"),
        (7, 2, "min-acceleration", "C1"),
        (7, 2, "min-jerk", "C1"),
        (6, 2, "min-jerk", "C2"),
        (6, 1, "min-norm", "C2"),
    ]:
        s = ExtensionSolver(n=n, m=m, objective=objective, continuity=continuity)
        print(f"  n={n} m={m} {objective:17s} {continuity}  {s.spectral_radius:7.3f}")


# targets of the compiled restriction check (trajext_gym.core._check_kernel)
_TARGET_US_CHECK = 10.0  # Restrictions.check of a typical n = 5 segment, incl. the wrapper
_TARGET_PER_S = 1_000_000  # check_batch at K = 256, solved + checked candidates per second
_TARGET_US_SETTLE = 5.0  # Restrictions.check of a segment whose speed verdict needs settling


def _verdict(ok: bool) -> str:
    return "met" if ok else "NOT MET"


@section("checks")
def bench_checks(ctx: BenchContext) -> None:
    """Restriction checks: single ``check`` and the batched solve + check at K = k_batch."""
    from trajext_gym.core import Restrictions

    s, seg, wps = ctx.solver, ctx.segment, ctx.waypoints
    k = wps.shape[0]
    n_single = max(ctx.number // 20, 100)
    n_batch = max(ctx.number // 100, 30)
    singles: list[float] = []
    rates: list[float] = []
    for label, r in [
        ("speed+curvature (default)", Restrictions()),
        ("all four limits", Restrictions(omega_max=1.0, a_max=1.0)),
        ("default, samples=32", Restrictions(samples=32)),
    ]:
        coeffs = s.next_coeffs_batch(seg.coeffs, wps)
        r.check(seg)  # compile / load the kernels outside the timing
        t_single = time_per_call(lambda r=r: r.check(seg), n_single, ctx.repeats)
        t_check = time_per_call(
            lambda r=r, c=coeffs: r.check_batch(c, s.duration), n_batch, ctx.repeats
        )
        t_both = time_per_call(
            lambda r=r: r.check_batch(s.next_coeffs_batch(seg.coeffs, wps), s.duration),
            n_batch,
            ctx.repeats,
        )
        ok = r.check_batch(coeffs, s.duration).ok.mean()
        singles.append(t_single * 1e6)
        rates.append(k / t_both)
        print(f"  {label}  ({ok:.0%} of the candidates pass)")
        print(f"    check(segment)                   {t_single * 1e6:8.1f} us")
        print(f"    check_batch, K={k}              {t_check * 1e6:8.1f} us per call")
        print(f"    solved + checked per second      {k / t_both:12,.0f}")
    ctx.results.update(us_check=singles[0], checked_per_s=rates[0])
    print(
        f"  target check <= {_TARGET_US_CHECK:.0f} us: default {singles[0]:.1f} us, all four "
        f"limits {singles[1]:.1f} us -> {_verdict(max(singles[:2]) <= _TARGET_US_CHECK)}"
    )
    print(
        f"  target solved + checked >= {_TARGET_PER_S:,} /s (K={k}, default): "
        f"{rates[0]:,.0f} /s -> {_verdict(rates[0] >= _TARGET_PER_S)}"
    )
    # a check whose speed verdict needs the exact settling: the speed maximum 0.4 - 1e-9 m/s
    # (just below v_max = 0.4) lies off the grid, within the certified bound of the refined value
    # (x = vm tau - g/3 (tau - tc)^3 on [0, 4])
    vm, g, tc = 0.4 - 1e-9, 0.01, 1.2345
    near = np.zeros((6, 2))
    near[:4, 0] = [g / 3 * tc**3, vm - g * tc**2, g * tc, -g / 3]
    near_seg = PolySegment(0.0, 4.0, near)
    r = Restrictions()
    res = r.check(near_seg)
    t_near = time_per_call(lambda: r.check(near_seg), n_single, ctx.repeats)
    ctx.results.update(us_check_settle=t_near * 1e6)
    print(
        f"  check needing the exact settling   {t_near * 1e6:8.1f} us  (ok={res.ok}, bound={res.speed_error_bound:g})"
    )
    print(
        f"  target settling check <= {_TARGET_US_SETTLE:.0f} us: {t_near * 1e6:.1f} us -> "
        f"{_verdict(t_near * 1e6 <= _TARGET_US_SETTLE)}"
    )
    from trajext_gym.core import TrajectoryExtender

    ex = TrajectoryExtender(s, Restrictions(), INITIAL_SEGMENT)
    ex.extend([0.65, 0.1])
    t_eval = time_per_call(lambda: ex.evaluate_batch(wps), n_batch, ctx.repeats)
    t_one = time_per_call(lambda: ex.evaluate(ctx.waypoint), n_single, ctx.repeats)
    print(f"  TrajectoryExtender.evaluate        {t_one * 1e6:8.1f} us")
    print(f"  TrajectoryExtender.evaluate_batch  {t_eval * 1e6:8.1f} us per call (K={k})")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="trajext_gym.core benchmark")
    parser.add_argument("--repeats", type=int, default=7, help="timed loops per figure (median)")
    parser.add_argument("--number", type=int, default=20000, help="calls per timed loop")
    parser.add_argument(
        "--sections", nargs="+", default=list(SECTIONS), choices=list(SECTIONS), help="which"
    )
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.number < 1:
        parser.error("--repeats and --number must be >= 1")
    ctx = BenchContext(repeats=args.repeats, number=args.number)
    for name in args.sections:
        print(f"[{name}]")
        SECTIONS[name](ctx)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
