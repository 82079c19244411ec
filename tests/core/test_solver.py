"""ExtensionSolver: constraints, objectives, batching, long-horizon exactness, bad input."""

from __future__ import annotations

import numpy as np
import numpy.polynomial.polynomial as npoly
import pytest
from hypothesis import given
from hypothesis import strategies as st

from trajext_gym.core import INITIAL_SEGMENT, ExtensionSolver, PolySegment
from trajext_gym.core.solver import literal_matrix, literal_next_coeffs

# -- independent evaluation helpers (numpy.polynomial, not the solver's own rows) -------------


def ev(coeffs: np.ndarray, tau: float, order: int = 0) -> np.ndarray:
    """Value of the ``order``-th derivative at local time ``tau``, both axes."""
    c = np.asarray(coeffs, dtype=np.float64)
    return np.array([npoly.polyval(tau, npoly.polyder(c[:, ax], order)) for ax in range(2)])


def scale(coeffs: np.ndarray, tau_max: float) -> float:
    """A magnitude for relative tolerances: sum |c_i| tau_max^i."""
    powers = tau_max ** np.arange(coeffs.shape[0])
    return 1.0 + float(np.max(np.abs(coeffs).T @ powers))


def constraint_errors(
    prev: np.ndarray, new: np.ndarray, wp: np.ndarray, m: int, dt: float, c2: bool = False
) -> dict[str, float]:
    """Largest violation of each constraint row of the next segment [m, m/s, m/s^2]."""
    errs = {
        "junction_position": np.abs(ev(new, 0.0) - ev(prev, dt)).max(),
        "junction_velocity": np.abs(ev(new, 0.0, 1) - ev(prev, dt, 1)).max(),
        "waypoint": np.abs(ev(new, m * dt) - wp).max(),
        "end_velocity": np.abs(ev(new, m * dt, 1)).max(),
        "shared_waypoints": max(
            [np.abs(ev(new, j * dt) - ev(prev, (j + 1) * dt)).max() for j in range(1, m)],
            default=0.0,
        ),
    }
    if c2:
        errs["junction_acceleration"] = np.abs(ev(new, 0.0, 2) - ev(prev, dt, 2)).max()
    return {k: float(v) for k, v in errs.items()}


def integral_sq(coeffs: np.ndarray, order: int, duration: float) -> float:
    """int_0^duration |f^(order)|^2 dtau, exactly via polynomial arithmetic."""
    total = 0.0
    for ax in range(2):
        d = npoly.polyder(coeffs[:, ax], order)
        sq = npoly.polyint(npoly.polymul(d, d))
        total += npoly.polyval(duration, sq) - npoly.polyval(0.0, sq)
    return float(total)


PAPER = ExtensionSolver()


# -- paper mode -----------------------------------------------------------------------------


def test_paper_mode_equals_pinv_of_the_local_time_eq20() -> None:
    """Eq. 21 read in local time: [A1..An] = pinv(D) H with D's first row identically zero."""
    n, m, dt = 5, 2, 2.0
    prev = INITIAL_SEGMENT.coeffs
    wp = np.array([0.65, 0.1])
    times = [j * dt for j in range(0, m + 1)]  # new-local times of the junction .. the end
    d = np.array(
        [[t**i for i in range(1, n + 1)] for t in times]
        + [[i * 0.0 ** (i - 1) for i in range(1, n + 1)]]
        + [[i * (m * dt) ** (i - 1) for i in range(1, n + 1)]]
    )
    assert np.all(d[0] == 0.0)  # the Eq. 12 row is 0 = 0 in local time
    a0 = ev(prev, dt)
    h = np.array(
        [ev(prev, t + dt) - a0 for t in times[:-1]] + [wp - a0, ev(prev, dt, 1), np.zeros(2)]
    )
    expected = np.vstack([a0, np.linalg.pinv(d) @ h])
    np.testing.assert_allclose(PAPER.next_coeffs(prev, wp), expected, atol=1e-12)


def test_next_segment_timing_and_readonly_maps() -> None:
    seg = PAPER.next_segment(INITIAL_SEGMENT, [0.65, 0.1])
    assert seg.t0 == pytest.approx(2.0) and seg.duration == pytest.approx(4.0)
    assert seg.degree == 5
    np.testing.assert_allclose(seg.coeffs, PAPER.next_coeffs(INITIAL_SEGMENT.coeffs, [0.65, 0.1]))
    with pytest.raises(ValueError):
        PAPER.G[0, 0] = 1.0
    with pytest.raises(ValueError):
        PAPER.g[0] = 1.0
    assert PAPER.duration == pytest.approx(PAPER.m * PAPER.dt)


def test_lower_degree_previous_segment_is_zero_padded() -> None:
    cubic = PolySegment(0.0, 4.0, [[0.0, 0.0], [0.0, 0.0], [0.075, 0.01], [-0.0125, -0.001]])
    padded = np.vstack([cubic.coeffs, np.zeros((2, 2))])
    wp = [0.5, 0.2]
    np.testing.assert_allclose(
        PAPER.next_coeffs(cubic.coeffs, wp), PAPER.next_coeffs(padded, wp), atol=1e-15
    )
    hold = PolySegment.hold([1.0, 2.0], 3.0, 4.0)
    nxt = PAPER.next_segment(hold, [1.5, 2.0])
    errs = constraint_errors(hold.coeffs, nxt.coeffs, np.array([1.5, 2.0]), 2, 2.0)
    assert max(errs.values()) <= 1e-12


# -- properties over solver parameters and waypoint chains -----------------------------------


@st.composite
def solver_params(draw: st.DrawFn) -> tuple[int, int, float, str, str]:
    m = draw(st.integers(1, 4))
    continuity = draw(st.sampled_from(["C1", "C2"]))
    n_min = m + 2 + (1 if continuity == "C2" else 0)
    n = draw(st.integers(n_min, min(n_min + 3, 9)))
    dt = draw(st.floats(0.2, 5.0))
    objective = draw(st.sampled_from(["min-norm", "min-acceleration", "min-jerk"]))
    return n, m, dt, objective, continuity


waypoint_chain = st.lists(
    st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0)), min_size=1, max_size=6
)


@given(params=solver_params(), chain=waypoint_chain)
def test_constraints_hold_over_a_chain(
    params: tuple[int, int, float, str, str], chain: list[tuple[float, float]]
) -> None:
    n, m, dt, objective, continuity = params
    solver = ExtensionSolver(n=n, m=m, dt=dt, objective=objective, continuity=continuity)
    seg = solver.restart_segment([0.1, -0.2], [0.5, 0.3], t0=1.0)
    for wp in chain:
        nxt = solver.next_segment(seg, wp)
        assert np.all(np.isfinite(nxt.coeffs))
        assert nxt.t0 == pytest.approx(seg.t0 + dt)
        tol = 1e-9 * max(scale(seg.coeffs, m * dt), scale(nxt.coeffs, m * dt)) / min(1.0, dt)
        errs = constraint_errors(seg.coeffs, nxt.coeffs, np.array(wp), m, dt, continuity == "C2")
        assert max(errs.values()) <= tol, errs
        seg = nxt


@given(params=solver_params(), chain=waypoint_chain)
def test_smooth_objectives_do_not_exceed_min_norm_integrals(
    params: tuple[int, int, float, str, str], chain: list[tuple[float, float]]
) -> None:
    n, m, dt, _, continuity = params
    solvers = {
        o: ExtensionSolver(n=n, m=m, dt=dt, objective=o, continuity=continuity)
        for o in ("min-norm", "min-acceleration", "min-jerk")
    }
    prev = solvers["min-norm"].restart_coeffs([0.0, 0.0], [0.4, 0.1])
    for wp in chain:
        base = solvers["min-norm"].next_coeffs(prev, wp)
        for objective, order in (("min-acceleration", 2), ("min-jerk", 3)):
            cand = solvers[objective].next_coeffs(prev, wp)
            ref = integral_sq(base, order, m * dt)
            got = integral_sq(cand, order, m * dt)
            assert got <= ref * (1 + 1e-7) + 1e-12, (objective, got, ref)
            # and it is the minimiser among the other objective's feasible alternatives too
            other = solvers["min-jerk" if order == 2 else "min-acceleration"].next_coeffs(prev, wp)
            assert got <= integral_sq(other, order, m * dt) * (1 + 1e-7) + 1e-12
        prev = base


@given(params=solver_params(), k=st.integers(1, 20), seed=st.integers(0, 2**32 - 1))
def test_batched_equals_one_by_one(
    params: tuple[int, int, float, str, str], k: int, seed: int
) -> None:
    n, m, dt, objective, continuity = params
    solver = ExtensionSolver(n=n, m=m, dt=dt, objective=objective, continuity=continuity)
    rng = np.random.default_rng(seed)
    prev = rng.normal(size=(n + 1, 2)) * 0.1
    wps = rng.uniform(-2, 2, size=(k, 2))
    batch = solver.next_coeffs_batch(prev, wps)
    assert batch.shape == (k, n + 1, 2)
    single = np.stack([solver.next_coeffs(prev, w) for w in wps])
    # the same float operations in the single, batched and segment paths: bit for bit
    assert batch.tobytes() == single.tobytes()
    seg = PolySegment(0.0, solver.duration, prev)
    assert solver.next_segment(seg, wps[0]).coeffs.tobytes() == single[0].tobytes()
    # and the affine map itself, against numpy's matrix product
    ref = solver.G @ prev + solver.g[:, None] * wps[:, None, :]
    np.testing.assert_allclose(batch, ref, rtol=1e-12, atol=1e-12)
    start = rng.uniform(-1, 1, size=2)
    rbatch = solver.restart_coeffs_batch(start, wps)
    rsingle = np.stack([solver.restart_coeffs(start, w) for w in wps])
    assert rbatch.tobytes() == rsingle.tobytes()
    rseg = solver.restart_segment(tuple(start.tolist()), tuple(wps[0].tolist()), 3.0)
    assert rseg.coeffs.tobytes() == rsingle[0].tobytes() and rseg.t0 == 3.0


@given(params=solver_params(), seed=st.integers(0, 2**32 - 1))
def test_restart_from_rest(params: tuple[int, int, float, str, str], seed: int) -> None:
    n, m, dt, objective, continuity = params
    solver = ExtensionSolver(n=n, m=m, dt=dt, objective=objective, continuity=continuity)
    rng = np.random.default_rng(seed)
    start, wp = rng.uniform(-2, 2, size=(2, 2))
    seg = solver.restart_segment(start, wp, t0=7.5)
    c = seg.coeffs
    tol = 1e-9 * scale(c, m * dt) / min(1.0, dt)
    assert seg.t0 == 7.5 and seg.duration == pytest.approx(m * dt)
    assert np.abs(ev(c, 0.0) - start).max() <= tol
    assert np.abs(ev(c, 0.0, 1)).max() <= tol
    assert np.abs(ev(c, m * dt) - wp).max() <= tol
    assert np.abs(ev(c, m * dt, 1)).max() <= tol
    if continuity == "C2":
        assert np.abs(ev(c, 0.0, 2)).max() <= tol


def test_restart_min_norm_is_min_norm_of_a1_to_an() -> None:
    """Any other feasible restart (e.g. Eq. 27's shape) has a larger |A1..An|."""
    solver = ExtensionSolver()
    c = solver.restart_coeffs([0.0, 0.0], [0.4, 0.0])
    eq27 = INITIAL_SEGMENT.coeffs  # also from rest at 0 to [0.4, 0] at rest at tau=4
    assert np.linalg.norm(c[1:]) < np.linalg.norm(eq27[1:])
    errs = [np.abs(ev(c, 4.0) - [0.4, 0.0]).max(), np.abs(ev(c, 4.0, 1)).max()]
    assert max(errs) <= 1e-12


# -- long horizon -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("n", "objective", "continuity"),
    [(5, "min-norm", "C1"), (6, "min-jerk", "C2"), (6, "min-acceleration", "C1")],
)
def test_ten_thousand_extensions_stay_exact(n: int, objective: str, continuity: str) -> None:
    solver = ExtensionSolver(n=n, objective=objective, continuity=continuity)
    rng = np.random.default_rng(123)
    steps = 10_000
    # a wandering but bounded mission: waypoints ~0.25 m from the current end point
    seg = solver.restart_segment([0.0, 0.0], [0.4, 0.0], t0=0.0)
    prevs = np.empty((steps, n + 1, 2))
    news = np.empty((steps, n + 1, 2))
    wps = np.empty((steps, 2))
    for k in range(steps):
        end = seg.end_position
        wp = np.clip(end + rng.normal(scale=0.25, size=2), -5.0, 5.0)
        nxt = solver.next_segment(seg, wp)
        prevs[k], news[k], wps[k] = seg.coeffs, nxt.coeffs, wp
        seg = nxt
    assert seg.t0 == pytest.approx(steps * solver.dt)
    dt, m = solver.dt, solver.m
    worst = 0.0
    for k in range(0, steps, 7):  # a stride keeps the check quick; every 7th step is evaluated
        errs = constraint_errors(prevs[k], news[k], wps[k], m, dt, continuity == "C2")
        worst = max(worst, *errs.values())
    last = constraint_errors(prevs[-1], news[-1], wps[-1], m, dt, continuity == "C2")
    assert worst <= 1e-9 and max(last.values()) <= 1e-9


def test_paper_literal_absolute_time_loses_accuracy() -> None:
    """Eqs. 18-21 in absolute time: error passes 1e-6 m by k = 50; the local form stays exact."""
    n, m, dt = 5, 2, 2.0
    literal = np.array(INITIAL_SEGMENT.coeffs)  # t0 = 0: absolute = local for segment 0
    local = INITIAL_SEGMENT
    literal_err = []
    local_err = []
    conds = []
    for k in range(51):
        wp = np.array([0.4 + 0.25 * (k + 1), 0.1 * np.sin(0.7 * k)])
        new_lit = literal_next_coeffs(literal, wp, k, n=n, m=m, dt=dt)
        conds.append(np.linalg.cond(literal_matrix(k, n, m, dt)))
        t1, t_end = (k + 1) * dt, (k + m + 1) * dt
        literal_err.append(
            max(
                np.abs(ev(new_lit, t1) - ev(literal, t1)).max(),
                np.abs(ev(new_lit, t1 + dt) - ev(literal, t1 + dt)).max(),
                np.abs(ev(new_lit, t_end) - wp).max(),
                np.abs(ev(new_lit, t1, 1) - ev(literal, t1, 1)).max(),
                np.abs(ev(new_lit, t_end, 1)).max(),
            )
        )
        new_local = PAPER.next_segment(local, wp)
        local_err.append(max(constraint_errors(local.coeffs, new_local.coeffs, wp, m, dt).values()))
        literal, local = new_lit, new_local
    assert literal_err[0] <= 1e-9  # fine at the start ...
    assert max(literal_err[45:]) > 1e-6  # ... unusable by k = 50
    assert max(local_err) <= 1e-9
    assert conds[50] > 1e3 * conds[0]


# -- bad input ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n": 3}, r"n=3 gives 4 coefficients .* imposes 5 constraint rows"),
        ({"n": 4, "continuity": "C2"}, r"imposes 6 constraint rows: need n >= 5"),
        ({"dt": 0.0}, "dt must be finite and > 0"),
        ({"dt": -1.0}, "dt must be finite and > 0"),
        ({"dt": float("nan")}, "dt must be finite"),
        ({"dt": float("inf")}, "dt must be finite"),
        ({"m": 0}, "m must be >= 1"),
        ({"objective": "min-snap"}, "unknown objective 'min-snap'"),
        ({"continuity": "C3"}, "unknown continuity 'C3'"),
        ({"n": 5.0}, "n must be an int"),
    ],
)
def test_bad_parameters(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        ExtensionSolver(**kwargs)  # type: ignore[arg-type]


def test_bad_call_inputs() -> None:
    s = PAPER
    prev = INITIAL_SEGMENT.coeffs
    g_before = s.G.copy()
    with pytest.raises(ValueError, match="waypoint must be finite"):
        s.next_coeffs(prev, [np.nan, 0.0])
    with pytest.raises(ValueError, match="waypoint must be finite"):
        s.next_segment(INITIAL_SEGMENT, [0.0, np.inf])
    with pytest.raises(ValueError, match=r"waypoint must have shape \(2,\)"):
        s.next_coeffs(prev, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="prev_coeffs must be finite"):
        s.next_coeffs(np.where(prev == 0, np.nan, prev), [0.0, 0.0])
    with pytest.raises(ValueError, match=r"prev_coeffs must have shape"):
        s.next_coeffs(np.zeros((6, 3)), [0.0, 0.0])
    with pytest.raises(ValueError, match="degree 6 > solver degree n=5"):
        s.next_coeffs(np.zeros((7, 2)), [0.0, 0.0])
    with pytest.raises(ValueError, match="degree 6 > solver degree n=5"):
        s.next_segment(PolySegment(0.0, 4.0, np.zeros((7, 2))), [0.0, 0.0])
    with pytest.raises(ValueError, match="lasts 1 s < m\\*dt = 4 s"):
        s.next_segment(PolySegment(0.0, 1.0, prev), [0.0, 0.0])
    with pytest.raises(ValueError, match="must be a PolySegment"):
        s.next_segment(prev, [0.0, 0.0])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"waypoints must have shape \(K, 2\)"):
        s.next_coeffs_batch(prev, np.zeros(4))
    with pytest.raises(ValueError, match=r"rows \[1\] are not"):
        s.next_coeffs_batch(prev, [[0.0, 0.0], [np.nan, 0.0]])
    with pytest.raises(ValueError, match="position must be finite"):
        s.restart_coeffs([np.nan, 0.0], [1.0, 0.0])
    with pytest.raises(ValueError, match="waypoint must be finite"):
        s.restart_segment([0.0, 0.0], [1.0, np.inf], t0=0.0)
    with pytest.raises(ValueError, match="t0 must be finite"):
        s.restart_segment([0.0, 0.0], [1.0, 0.0], t0=np.nan)
    with (
        np.errstate(over="ignore", invalid="ignore"),
        pytest.raises(ValueError, match="overflowed"),
    ):
        s.next_coeffs(np.full((6, 2), 1e308), [0.0, 0.0])
    with pytest.raises(ValueError, match="overflowed"):
        s.next_segment(PolySegment(0.0, 4.0, np.full((6, 2), 1e308)), [0.0, 0.0])
    with pytest.raises(ValueError, match="overflowed"):
        s.next_coeffs_batch(np.full((6, 2), 1e308), [[0.0, 0.0]])
    # tuples of floats are checked like arrays
    with pytest.raises(ValueError, match="waypoint must be finite"):
        s.next_segment(INITIAL_SEGMENT, (0.0, float("nan")))
    with pytest.raises(ValueError, match="position must be finite"):
        s.restart_segment((float("inf"), 0.0), (1.0, 0.0), t0=0.0)
    np.testing.assert_array_equal(
        s.restart_coeffs((0, 0), (1, 2)), s.restart_coeffs([0.0, 0.0], [1.0, 2.0])
    )
    np.testing.assert_array_equal(s.G, g_before)  # the solver is unchanged


def test_spectral_radius_reports_stability() -> None:
    assert PAPER.spectral_radius < 1.0
    assert ExtensionSolver(n=7, m=2, objective="min-norm").spectral_radius > 1.0
    assert ExtensionSolver(n=7, m=2, objective="min-jerk").spectral_radius < 1.0


# -- the maps are exact rationals rounded once: the same floats on every machine -----------------


def _sympy_maps(n: int, m: int, dt: float, objective: str, continuity: str) -> tuple[list, list]:
    """``(G, g)`` from an independent exact solution: the optimality (KKT) system of the QP
    solved by sympy in rationals (``dt`` read as the exact value of its float)."""
    sp = pytest.importorskip("sympy")
    step = sp.Rational(dt)
    tau = sp.Symbol("tau")
    c = sp.symbols(f"c0:{n + 1}")
    p = sp.symbols(f"p0:{n + 1}")
    w = sp.Symbol("w")
    f = sum(c[i] * tau**i for i in range(n + 1))
    prev = sum(p[i] * tau**i for i in range(n + 1))
    eqs = [f.subs(tau, 0) - prev.subs(tau, step)]
    eqs.append(sp.diff(f, tau).subs(tau, 0) - sp.diff(prev, tau).subs(tau, step))
    if continuity == "C2":
        eqs.append(sp.diff(f, tau, 2).subs(tau, 0) - sp.diff(prev, tau, 2).subs(tau, step))
    eqs += [f.subs(tau, j * step) - prev.subs(tau, (j + 1) * step) for j in range(1, m)]
    eqs += [f.subs(tau, m * step) - w, sp.diff(f, tau).subs(tau, m * step)]
    if objective == "min-norm":
        cost = sum(ci**2 for ci in c[1:])
    else:
        order = 2 if objective == "min-acceleration" else 3
        cost = sp.integrate(sp.diff(f, tau, order) ** 2, (tau, 0, m * step))
    lam = sp.symbols(f"l0:{len(eqs)}")
    lagrangian = cost + sum(li * e for li, e in zip(lam, eqs, strict=True))
    sol = sp.solve([sp.diff(lagrangian, v) for v in (*c, *lam)], (*c, *lam), dict=True)[0]
    big = [[float(sp.expand(sol[c[i]]).coeff(p[j])) for j in range(n + 1)] for i in range(n + 1)]
    small = [float(sp.expand(sol[c[i]]).coeff(w)) for i in range(n + 1)]
    return big, small


@pytest.mark.parametrize(
    ("n", "m", "dt", "objective", "continuity"),
    [
        (5, 2, 2.0, "min-norm", "C1"),
        (6, 2, 0.1, "min-jerk", "C1"),
        (6, 2, 1.5, "min-acceleration", "C2"),
    ],
)
def test_maps_are_the_exact_solution_rounded_once(
    n: int, m: int, dt: float, objective: str, continuity: str
) -> None:
    """Every entry of ``G`` and ``g`` is the float nearest to the exact rational solution of the
    constraint rows and the objective (no BLAS, no LAPACK, no rounding before the last step)."""
    s = ExtensionSolver(n=n, m=m, dt=dt, objective=objective, continuity=continuity)
    big, small = _sympy_maps(n, m, dt, objective, continuity)
    assert s.G.tolist() == big
    assert s.g.tolist() == small


def test_stability_is_decided_exactly_and_agrees_where_eigvals_is_reliable() -> None:
    """``is_stable`` (exact Schur-Cohn on the characteristic polynomial) agrees with LAPACK's
    spectral radius wherever that is well away from 1, and decides the ill-conditioned map of
    n=15, m=8, dt=0.1 s (whose ``eigvals`` radius is 0.94 or 1.003 depending on the OpenBLAS
    kernel) the same way everywhere."""
    for kw in (
        {},
        {"n": 7, "m": 2},
        {"n": 7, "m": 3},
        {"n": 6, "m": 2},
        {"n": 7, "m": 2, "objective": "min-jerk"},
        {"n": 9, "m": 4, "dt": 1.5, "objective": "min-acceleration", "continuity": "C2"},
    ):
        s = ExtensionSolver(**kw)
        assert abs(s.spectral_radius - 1.0) > 1e-3, kw  # (premise: eigvals is reliable here)
        assert s.is_stable == (s.spectral_radius < 1.0), kw
    assert ExtensionSolver(n=15, m=8, dt=0.1, objective="min-jerk").is_stable


def test_the_exact_unit_circle_test_on_known_roots() -> None:
    from fractions import Fraction

    from trajext_gym.core.solver import _roots_inside_unit_circle

    def poly(*roots: Fraction) -> list[Fraction]:
        c = [Fraction(1)]
        for r in roots:
            c = [a - r * b for a, b in zip([*c, Fraction(0)], [Fraction(0), *c], strict=True)]
        return c

    half, nine = Fraction(1, 2), Fraction(9, 10)
    assert _roots_inside_unit_circle(poly(half, -nine, Fraction(0)))
    assert not _roots_inside_unit_circle(poly(half, Fraction(1)))  # on the circle: outside
    assert not _roots_inside_unit_circle(poly(half, Fraction(-11, 10)))
    assert not _roots_inside_unit_circle(poly(Fraction(1, 1000), Fraction(1001, 1000)))
