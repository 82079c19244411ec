"""Tests of CheckRestrictions: hand-computed limits, the terminal divergence, exactness, batching."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.polynomial import polynomial as P

from trajext_gym.core import _check_kernel as _kernel
from trajext_gym.core import cases
from trajext_gym.core._check_kernel import exact_max_s
from trajext_gym.core.polynomial import PolySegment
from trajext_gym.core.restrictions import LIMIT_NAMES, CheckResult, Restrictions
from trajext_gym.core.solver import ExtensionSolver


def _seg(rows: list[list[float]], duration: float = 4.0, t0: float = 0.0) -> PolySegment:
    c = np.zeros((6, 2))
    c[: len(rows)] = rows
    return PolySegment(t0, duration, c)


def _parabola(v0: float, beta: float, tc: float, duration: float = 4.0) -> PolySegment:
    """x = v0 (tau - tc), y = beta (tau - tc)^2: v = (v0, 2 beta (tau - tc)), a = (0, 2 beta).

    kappa = 2 beta v0 / (v0^2 + 4 beta^2 u^2)^1.5 (max 2 beta / v0^2 at u = 0), omega = kappa |v|
    (max 2 beta / v0), |a| = 2 beta, |v| max at the end farther from tc.
    """
    return _seg([[-v0 * tc, beta * tc**2], [v0, -2 * beta * tc], [0.0, beta]], duration)


def _brute(seg: PolySegment, v_curv: float = 0.05, num: int = 1_000_001) -> dict[str, float]:
    ts = np.linspace(seg.t0, seg.t_end, num)
    v = seg.velocity(ts)
    a = seg.acceleration(ts)
    sp = np.hypot(v[:, 0], v[:, 1])
    cr = np.abs(v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0])
    m = sp > v_curv
    return {
        "speed": float(sp.max()),
        "curvature": float((cr[m] / sp[m] ** 3).max()) if m.any() else 0.0,
        "acceleration": float(np.hypot(a[:, 0], a[:, 1]).max()),
    }


# -- validation -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"v_max": 0.0}, "v_max"),
        ({"v_max": -1.0}, "v_max"),
        ({"v_max": math.inf}, "v_max"),
        ({"v_max": None}, "v_max"),
        ({"c_max": math.nan}, "c_max"),
        ({"c_max": 0.0}, "c_max"),
        ({"v_curv": -0.01}, "v_curv"),
        ({"v_curv": math.inf}, "v_curv"),
        ({"omega_max": -1.0}, "omega_max"),
        ({"a_max": 0.0}, "a_max"),
        ({"a_max": "1"}, "a_max"),
        ({"samples": 2}, "samples"),
        ({"samples": 16.5}, "samples"),
    ],
)
def test_invalid_limits_raise_naming_the_field(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(ValueError, match=field):
        Restrictions(**kwargs)  # type: ignore[arg-type]


def test_unknown_keyword_is_an_error() -> None:
    with pytest.raises(TypeError):
        Restrictions(vmax=0.4)  # type: ignore[call-arg]


def test_v_curv_zero_and_disabled_curvature_are_allowed() -> None:
    r = Restrictions(v_curv=0.0, c_max=None)
    assert r.active_limits() == {"speed": 0.4}


def test_check_batch_rejects_bad_input() -> None:
    r = Restrictions()
    with pytest.raises(ValueError, match="shape"):
        r.check_batch(np.zeros((6, 2)), 4.0)
    bad = np.zeros((3, 6, 2))
    bad[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        r.check_batch(bad, 4.0)
    with pytest.raises(ValueError, match="duration"):
        r.check_batch(np.zeros((3, 6, 2)), 0.0)


def test_check_rejects_bad_interval() -> None:
    with pytest.raises(ValueError, match="interval"):
        Restrictions().check(cases.INITIAL_SEGMENT, 2.0, 1.0)


# -- hand-computed cases ----------------------------------------------------------------------
def test_straight_segment_ending_at_rest_passes() -> None:
    # Eq. 27: x = t^3/40 - 3 t^4/640; v = 3t^2/40 - 3t^3/160, max at t = 8/3: 8/45 m/s.
    res = Restrictions(omega_max=1.0).check(cases.INITIAL_SEGMENT)
    assert res.ok
    assert res.violations == ()
    assert res.max_speed == pytest.approx(8 / 45, abs=1e-12)
    assert res.max_curvature == 0.0
    assert res.max_turn_rate == 0.0
    # a = 3t/20 - 9t^2/160: |a| max at the ends, 0.3 m/s^2 at t = 4
    assert res.max_acceleration == pytest.approx(0.3, abs=1e-12)


@pytest.mark.parametrize(("speed", "ok"), [(0.3999, True), (0.4001, False), (0.4, True)])
def test_constant_speed_line_against_v_max(speed: float, ok: bool) -> None:
    angle = 0.7
    seg = _seg([[1.0, 2.0], [speed * math.cos(angle), speed * math.sin(angle)]])
    res = Restrictions().check(seg)
    assert res.ok is ok
    assert res.max_speed == pytest.approx(speed, rel=1e-12)
    assert res.margins["speed"] == pytest.approx(0.4 - speed, abs=1e-12)
    assert res.violations == (() if ok else ("speed",))


@pytest.mark.parametrize("delta", [1e-9, -1e-9])
def test_interior_speed_maximum_just_above_or_below_is_decided_exactly(delta: float) -> None:
    # v_x = vm - g (tau - tc)^2 with tc off the grid: max vm at tau = tc, strictly interior.
    vm, g, tc = 0.4 + delta, 0.01, 1.2345
    # x = vm tau - g/3 (tau - tc)^3 expanded in powers of tau
    c0 = g / 3 * tc**3
    c1 = vm - g * tc**2
    c2 = g * tc
    c3 = -g / 3
    seg = _seg([[c0, 0.0], [c1, 0.0], [c2, 0.0], [c3, 0.0]])
    res = Restrictions().check(seg)
    assert res.max_speed == pytest.approx(vm, abs=1e-12)
    assert res.ok is (delta < 0)


@pytest.mark.parametrize("tc", [1.7, 0.03, 2.0, 3.99])
def test_parabola_curvature_turn_rate_and_acceleration(tc: float) -> None:
    v0, beta = 0.3, 0.05
    res = Restrictions(omega_max=1.0, a_max=1.0).check(_parabola(v0, beta, tc))
    assert res.max_curvature == pytest.approx(2 * beta / v0**2, rel=1e-9)
    assert res.max_turn_rate == pytest.approx(2 * beta / v0, rel=1e-9)
    assert res.max_acceleration == pytest.approx(2 * beta, rel=1e-12)
    u = max(tc, 4.0 - tc)
    assert res.max_speed == pytest.approx(math.hypot(v0, 2 * beta * u), rel=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({"c_max": 1.0}, ("curvature",)),  # kappa max = 1.111
        ({"c_max": 1.2}, ()),
        ({"omega_max": 0.3}, ("turn_rate",)),  # omega max = 1/3
        ({"omega_max": 0.34}, ()),
        ({"a_max": 0.099}, ("acceleration",)),  # |a| = 0.1
        ({"a_max": 0.101}, ()),
        ({"v_max": 0.35, "c_max": 1.0, "a_max": 0.05}, ("speed", "curvature", "acceleration")),
    ],
)
def test_violations_and_margins(kwargs: dict[str, float], expected: tuple[str, ...]) -> None:
    v0, beta = 0.3, 0.05
    values = {
        "speed": math.hypot(v0, 2 * beta * 2.3),
        "curvature": 2 * beta / v0**2,
        "turn_rate": 2 * beta / v0,
        "acceleration": 2 * beta,
    }
    r = Restrictions(**kwargs)
    res = r.check(_parabola(v0, beta, 1.7))
    assert res.violations == expected
    assert res.ok is (expected == ())
    assert set(res.margins) == set(r.active_limits())
    for name, limit in r.active_limits().items():
        assert res.margins[name] == pytest.approx(limit - values[name], rel=1e-8, abs=1e-12)
        assert (res.margins[name] < 0) is (name in expected)


def test_sub_interval_check() -> None:
    seg = _seg([[0.0, 0.0], [0.0, 0.0], [0.1, 0.0]], t0=5.0)  # v = 0.2 tau
    assert Restrictions().check(seg, 5.0, 6.0).max_speed == pytest.approx(0.2, abs=1e-12)
    whole = Restrictions().check(seg)
    assert whole.max_speed == pytest.approx(0.8, abs=1e-12)
    assert whole.violations == ("speed",)


# -- standstill and the terminal divergence ---------------------------------------------------
@pytest.mark.parametrize("degree", [0, 5])
def test_standing_still_is_finite_and_ok(degree: int) -> None:
    c = np.zeros((degree + 1, 2))
    c[0] = [0.3, -0.2]
    res = Restrictions(omega_max=0.1, a_max=0.1).check(PolySegment(2.0, 4.0, c))
    assert res.ok
    for value in (res.max_speed, res.max_curvature, res.max_turn_rate, res.max_acceleration):
        assert value == 0.0


def test_case2_terminal_divergence_gives_no_false_rejection_and_no_nan() -> None:
    seg = cases.run_case("case2").segments[1]
    # the divergence is real: kappa ~ K/(T - tau) near the stop (docs/method.md, "CheckRestrictions")
    tau = np.array([seg.t_end - 0.01])
    v, a = seg.velocity(tau)[0], seg.acceleration(tau)[0]
    assert abs(v[0] * a[1] - v[1] * a[0]) / np.hypot(*v) ** 3 > 40.0
    res = Restrictions(omega_max=1.0).check(seg)
    assert res.ok, res
    values = [res.max_speed, res.max_curvature, res.max_turn_rate, res.max_acceleration]
    assert all(math.isfinite(x) for x in values)
    assert res.max_curvature == pytest.approx(_brute(seg)["curvature"], rel=1e-6)
    # the literal Eq. 25 (v_curv = 0) rejects it, with finite numbers
    literal = Restrictions(v_curv=0.0).check(seg)
    assert literal.violations == ("curvature",)
    assert math.isfinite(literal.max_curvature)


def test_turn_rate_at_the_stop_is_finite_and_continuous() -> None:
    seg = cases.run_case("case2").segments[1]
    # omega from the plain formula converges as tau -> T (docs/method.md, "CheckRestrictions": about 0.13 rad/s)
    ts = seg.t_end - np.array([1e-2, 1e-3, 1e-4])
    v, a = seg.velocity(ts), seg.acceleration(ts)
    omega = np.abs(v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0]) / np.sum(v * v, axis=1)
    # a check of only the last 1 ms must report the (continuous) value there
    r = Restrictions(omega_max=1.0)
    tail = r.check(seg, seg.t_end - 1e-3, seg.t_end)
    assert math.isfinite(tail.max_turn_rate)
    assert 0.12 < tail.max_turn_rate < 0.14
    assert tail.max_turn_rate == pytest.approx(max(omega[1], omega[2]), rel=1e-3)
    # and a segment whose velocity vanishes in the middle (a cusp-free stop-and-go in x)
    stopgo = _seg([[0.0, 0.0], [0.0, 0.0], [0.0, 0.01], [0.02, 0.0], [-0.005, 0.0]])
    res = r.check(stopgo)
    assert all(math.isfinite(x) for x in (res.max_turn_rate, res.max_curvature))


@pytest.mark.parametrize("name", ["case1", "case2", "case4"])
def test_paper_segments_agree_with_brute_force(name: str) -> None:
    r = Restrictions(a_max=10.0)
    for seg in cases.run_case(name).segments:
        res = r.check(seg)
        bf = _brute(seg)
        assert bf["speed"] - res.speed_error_bound - 1e-12 <= res.max_speed <= bf["speed"] + 1e-9
        assert res.max_acceleration == pytest.approx(bf["acceleration"], rel=1e-9, abs=1e-12)
        assert res.max_curvature == pytest.approx(bf["curvature"], rel=1e-4, abs=1e-12)


# -- batching -----------------------------------------------------------------------------------
def _candidates(k: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    solver = ExtensionSolver()
    current = cases.run_case("case1").segments[2]
    wps = current.end_position + np.array([0.25, 0.0]) + rng.uniform(-0.3, 0.3, size=(k, 2))
    return solver.next_coeffs_batch(current.coeffs, wps)


@pytest.mark.parametrize("kwargs", [{}, {"omega_max": 1.0, "a_max": 0.5}])
def test_batched_equals_single(kwargs: dict[str, float]) -> None:
    coeffs = _candidates(40, seed=1)
    r = Restrictions(**kwargs)
    batch = r.check_batch(coeffs, 4.0)
    assert len(batch) == 40
    assert batch.violation_mask.shape == (40, len(LIMIT_NAMES))
    assert 0 < int(batch.ok.sum()) < 40  # the fixture exercises both verdicts
    names = batch.all_violations()
    for i in range(40):
        assert names[i] == batch.violations(i)
        assert (names[i] == ()) is bool(batch.ok[i])
        single = r.check(PolySegment(0.0, 4.0, coeffs[i]))
        from_batch = batch.result(i)
        assert isinstance(from_batch, CheckResult)
        assert single == from_batch  # the same kernel: equal floats


def test_batch_results_never_nan() -> None:
    coeffs = _candidates(64, seed=2)
    coeffs[0] = 0.0  # a standstill among them
    b = Restrictions(omega_max=1.0, a_max=1.0).check_batch(coeffs, 4.0)
    for arr in (b.max_speed, b.max_curvature, b.max_turn_rate, b.max_acceleration):
        assert np.all(np.isfinite(arr))


_scales = np.array([1.0, 0.3, 0.1, 0.03, 0.01, 0.003])


@given(
    st.lists(st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False), min_size=12, max_size=12),
    st.floats(0.5, 6.0),
)
def test_max_speed_matches_brute_force(raw: list[float], duration: float) -> None:
    c = np.array(raw).reshape(6, 2) * _scales[:, None]
    seg = PolySegment(0.0, duration, c)
    res = Restrictions().check(seg)
    ts = np.linspace(0.0, duration, 1_000_001)
    brute = float(np.hypot(*seg.velocity(ts).T).max())
    # the guarantee: attained (<= the true max, itself within the brute grid's tiny error of
    # the brute maximum) and at most speed_error_bound below the true max (>= brute max)
    assert res.max_speed <= brute + 1e-9
    assert res.max_speed >= brute - res.speed_error_bound - 1e-12
    assert res.speed_error_bound >= 0.0


# -- check() against check_batch(): one kernel, the same bits ------------------------------------
_LIMIT_SETS = [
    {},
    {"omega_max": 1.0, "a_max": 0.5},
    {"c_max": None},
    {"v_curv": 0.0, "samples": 16},
]
_FIELDS = ("max_speed", "max_curvature", "max_turn_rate", "max_acceleration")


def _bits(x: float) -> bytes:
    return np.float64(x).tobytes()


def _assert_single_matches_batch(r: Restrictions, coeffs: np.ndarray, duration: float) -> None:
    """check() and check_batch() run the same compiled per-candidate kernel: the same verdicts,
    margins and floats bit for bit (module docstring), all finite."""
    batch = r.check_batch(coeffs, duration)
    for i in range(coeffs.shape[0]):
        single = r.check(PolySegment(0.0, duration, coeffs[i]))
        from_batch = batch.result(i)
        assert single.ok == from_batch.ok
        assert single.violations == from_batch.violations
        assert list(single.margins) == list(from_batch.margins) == list(r.active_limits())
        for name in (*_FIELDS, "speed_error_bound"):
            assert _bits(getattr(single, name)) == _bits(getattr(from_batch, name)), name
        for name, margin in single.margins.items():
            assert _bits(margin) == _bits(from_batch.margins[name])
        for name in _FIELDS:
            assert math.isfinite(getattr(single, name))


@given(
    st.lists(st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False), min_size=36, max_size=36),
    st.floats(0.5, 6.0),
    st.sampled_from(range(len(_LIMIT_SETS))),
)
def test_scalar_path_matches_batched_on_random_polynomials(
    raw: list[float], duration: float, which: int
) -> None:
    c = np.array(raw).reshape(3, 6, 2) * _scales[None, :, None]
    c[2, 1] = 0.0  # one candidate starting from rest (a standstill at tau = 0)
    _assert_single_matches_batch(Restrictions(**_LIMIT_SETS[which]), c, duration)


@pytest.mark.parametrize("kwargs", _LIMIT_SETS)
def test_scalar_path_matches_batched_on_solver_candidates(kwargs: dict[str, object]) -> None:
    # candidates end at rest: the curvature edge and the turn-rate standstill limit are exercised
    _assert_single_matches_batch(Restrictions(**kwargs), _candidates(24, seed=3), 4.0)  # type: ignore[arg-type]


def _interior_max(vm: float, g: float = 0.01, tc: float = 1.2345) -> np.ndarray:
    """x = vm tau - g/3 (tau - tc)^3: speed max ``vm`` at the off-grid interior ``tau = tc``."""
    c = np.zeros((6, 2))
    c[:4, 0] = [g / 3 * tc**3, vm - g * tc**2, g * tc, -g / 3]
    return c


@pytest.mark.parametrize("delta", [1e-7, 1e-9, -1e-9, -1e-7])
def test_near_limit_speed_is_settled_exactly_on_both_paths(delta: float) -> None:
    vm = 0.4 + delta
    # the candidates: near the limit (within the bound: exact settling), and far below it
    coeffs = np.stack([_interior_max(vm), _interior_max(0.3)])
    r = Restrictions()
    batch = r.check_batch(coeffs, 4.0)
    single = r.check(PolySegment(0.0, 4.0, coeffs[0]))
    for res in (single, batch.result(0)):
        assert res.ok is (delta < 0)
        assert res.max_speed == pytest.approx(vm, abs=1e-12)
        if delta < 0:  # refined value <= v_max < value + bound: settled with the roots of s'
            assert res.speed_error_bound == 0.0
        else:  # an attained value above v_max decides the verdict; the bound is kept
            assert res.max_speed > r.v_max
            assert res.speed_error_bound > 0.0
    # the far candidate keeps a (positive) certified bound that covers its true maximum
    far = batch.result(1)
    assert far.ok
    assert far.speed_error_bound > 0.0
    assert far.max_speed <= 0.3 + 1e-12 <= far.max_speed + far.speed_error_bound + 1e-12


def test_check_result_is_a_frozen_dataclass_equal_to_one_built_by_its_constructor() -> None:
    r = Restrictions(omega_max=1.0)
    res = r.check(_parabola(0.3, 0.05, 1.7))
    built = CheckResult(
        ok=res.ok,
        max_speed=res.max_speed,
        max_curvature=res.max_curvature,
        max_turn_rate=res.max_turn_rate,
        max_acceleration=res.max_acceleration,
        violations=res.violations,
        margins=dict(res.margins),
        speed_error_bound=res.speed_error_bound,
    )
    assert res == built
    assert repr(res) == repr(built)
    assert list(res.margins) == ["speed", "curvature", "turn_rate"]
    assert res.margins["turn_rate"] == 1.0 - res.max_turn_rate
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.ok = False  # type: ignore[misc]
    # a result's margins are its own (not shared with another check)
    other = r.check(_parabola(0.3, 0.05, 1.7))
    assert other.margins is not res.margins


# -- the exact speed settling (in the kernel) -----------------------------------------------------
def _brute_max_s(c: np.ndarray, a: float, b: float, num: int = 20_001) -> tuple[float, float]:
    """Dense brute force of ``max |v|^2`` on ``[a, b]`` and its own certified bound
    ``h^2/8 max|s''|`` (``max|s''| <= sum_i |s''_i| max(|a|, |b|)^i``): the true maximum lies in
    ``[brute, brute + bound]`` (up to rounding)."""
    from numpy.polynomial import polynomial as P

    n = c.shape[0] - 1
    v = c[1:] * np.arange(1.0, n + 1.0)[:, None]
    ts = np.linspace(a, b, num)
    vx, vy = P.polyval(ts, v[:, 0]), P.polyval(ts, v[:, 1])
    s = np.convolve(v[:, 0], v[:, 0]) + np.convolve(v[:, 1], v[:, 1])
    d2 = P.polyder(s, 2) if s.shape[0] > 2 else np.zeros(1)
    h = (b - a) / (num - 1)
    return float((vx * vx + vy * vy).max()), h * h / 8.0 * float(
        P.polyval(max(abs(a), abs(b)), np.abs(d2))
    )


@given(
    st.lists(st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False), min_size=16, max_size=16),
    st.integers(1, 7),
    st.floats(0.5, 6.0),
    st.integers(0, 2),
)
def test_settling_max_within_dense_brute_force_bound(
    raw: list[float], degree: int, duration: float, rest: int
) -> None:
    c = (
        np.array(raw[: 2 * (degree + 1)]).reshape(degree + 1, 2)
        * (0.5 ** np.arange(degree + 1))[:, None]
    )
    if rest and degree >= 2:  # v = 0 at tau = 0 (rest = 1) or a double zero (rest = 2)
        c[1 : 1 + rest] = 0.0
    got = exact_max_s(c, 0.0, duration)
    brute, bound = _brute_max_s(c, 0.0, duration)
    tol = 1e-13 * max(brute, 1e-300)
    assert brute - tol <= got <= brute + bound + tol


def test_settling_degenerate_polynomials() -> None:
    # zero velocity, constant velocity: |v|^2 constant (no roots to find)
    assert exact_max_s(np.array([[0.3, -0.2]]), 0.0, 4.0) == 0.0
    assert exact_max_s(np.array([[0.3, -0.2], [0.0, 0.0], [0.0, 0.0]]), 0.0, 4.0) == 0.0
    assert exact_max_s(np.array([[0.0, 0.0], [0.3, -0.4], [0.0, 0.0]]), 0.0, 4.0) == pytest.approx(
        0.25, rel=1e-15
    )
    # max at an endpoint (v = (0.1 + 0.1 t, 0.04 t), |v|^2 increasing): the end value
    c = np.array([[0.0, 0.0], [0.1, 0.0], [0.05, 0.02]])
    assert exact_max_s(c, 0.0, 3.0) == pytest.approx(0.4**2 + 0.12**2, rel=1e-14)
    # a flat interior maximum: vx = 1 - (t - r)^4 / 2, s = 1 - u^4 + u^8 / 4 (s' has a triple
    # root at r; numpy's companion roots put it ~1e-5 off, the kernel's at the rounding level)
    r = 1.7
    vx = np.polynomial.polynomial.polysub(
        [1.0], 0.5 * np.polynomial.polynomial.polyfromroots([r] * 4)
    )
    c = np.zeros((6, 2))
    c[1:, 0] = vx / np.arange(1.0, 6.0)
    assert exact_max_s(c, r - 1.3, r + 1.2) == pytest.approx(1.0, rel=1e-15)  # |u| <= 1.3
    # a double zero of v inside (v = (t - 1)^2 (t - 3): s' has a triple root at the stop t = 1);
    # v' = (t - 1)(3t - 7): the local max of |v| at t = 7/3, |v| = (4/3)^2 (2/3) = 32/27
    vx = np.polynomial.polynomial.polyfromroots([1.0, 1.0, 3.0])
    c = np.zeros((5, 2))
    c[1:, 0] = vx / np.arange(1.0, 5.0)
    assert exact_max_s(c, 0.0, 2.9) == pytest.approx(9.0, rel=1e-14)  # |v(0)| = 3
    assert exact_max_s(c, 1.5, 2.9) == pytest.approx((32.0 / 27.0) ** 2, rel=1e-14)


@pytest.mark.parametrize("delta", [0.0, 1e-15, -1e-15, 1e-12, -1e-12, 1e-9, -1e-9])
def test_max_speed_exactly_at_the_limit_is_settled(delta: float) -> None:
    # speed max v_max (1 + delta) at the off-grid interior tau = 1.2345, within the bound
    vm = 0.4 * (1.0 + delta)
    c = _interior_max(vm)
    r = Restrictions()
    raw = _kernel.check_one(c, 0.0, 4.0, *r._kernel_args)
    res = r.check(PolySegment(0.0, 4.0, c))
    batch = r.check_batch(c[None], 4.0).result(0)
    assert res.max_speed == pytest.approx(vm, rel=1e-13)
    assert _bits(res.max_speed) == _bits(batch.max_speed) and res.ok is batch.ok
    if raw[6]:  # settled: the verdict is the exact maximum's (bound 0)
        assert res.speed_error_bound == 0.0
    if abs(delta) >= 1e-12:  # beyond rounding of v_max: the verdict is the true one
        assert res.ok is (delta < 0)
    if delta < 0 and abs(delta) >= 1e-12:
        assert raw[6]  # refined <= v_max < refined + bound: the settling ran


# -- the speed verdict against an independent numpy-roots reference ------------------------------
_coef = st.one_of(st.just(0.0), st.floats(1e-3, 1e2), st.floats(-1e2, -1e-3))


def _reference_max_s(c: np.ndarray, a: float, b: float) -> tuple[float, float]:
    """Independent reference of the settling: ``max |v|^2`` on ``[a, b]`` from the expanded
    polynomial ``s = |v|^2`` (the velocity rows as the kernel forms them), the real parts of
    ``numpy.polynomial`` roots of ``s'`` (clipped) and ``P.polyval``; and the scale of ``s``'s
    rounding, ``sum_i |s_i| max(|a|, |b|)^i``."""
    n = c.shape[0] - 1
    if n == 0:
        return 0.0, 0.0
    v = c[1:] * np.arange(1.0, n + 1.0)[:, None]
    s = np.convolve(v[:, 0], v[:, 0]) + np.convolve(v[:, 1], v[:, 1])
    cand = [a, b]
    der = np.trim_zeros(P.polyder(s), "b")
    if der.shape[0] > 1:
        cand.extend(float(np.clip(r.real, a, b)) for r in np.atleast_1d(P.polyroots(der)))
    scale = float(P.polyval(max(abs(a), abs(b)), np.abs(s)))
    return float(np.max(P.polyval(np.asarray(cand), s))), scale


def _from_velocity(vx: np.ndarray, vy: np.ndarray, x0: float = 0.3) -> np.ndarray:
    """Position coefficients ``(n+1, 2)`` of the velocity ``(vx, vy)`` (``n`` coefficients each)."""
    n = max(vx.shape[0], vy.shape[0])
    c = np.zeros((n + 1, 2))
    c[0] = x0
    c[1 : vx.shape[0] + 1, 0] = vx / np.arange(1.0, vx.shape[0] + 1.0)
    c[1 : vy.shape[0] + 1, 1] = vy / np.arange(1.0, vy.shape[0] + 1.0)
    return c


_root = st.floats(-1.0, 5.0, allow_nan=False)


@st.composite
def _velocities(draw: st.DrawFn) -> np.ndarray:
    """Candidates ``c (n+1, 2)``: random velocities and the degenerate kinds (repeated roots of
    ``v`` and so of ``s'``, a flat maximum, constant speed, zero velocity), with trailing zero
    coefficients at times."""
    kind = draw(st.sampled_from(["random", "repeated", "flat", "constant", "zero"]))
    if kind == "random":
        m = draw(st.integers(1, 8))
        vx = np.array(draw(st.lists(_coef, min_size=m, max_size=m)))
        vy = np.array(draw(st.lists(_coef, min_size=m, max_size=m)))
    elif kind == "repeated":  # v = k (t - r1)^m1 (t - r2)^m2 (u, w): s' has roots of order 2m - 1
        r1, r2 = draw(_root), draw(_root)
        m1, m2 = draw(st.integers(1, 3)), draw(st.integers(0, 2))
        vx = draw(_coef) * P.polyfromroots([r1] * m1 + [r2] * m2)
        vy = draw(_coef) * P.polyfromroots([r1] * m1) if draw(st.booleans()) else np.zeros(1)
    elif kind == "flat":  # vx = k (1 - (t - r)^4 / 2): s = k^2 (1 - u^4 + u^8 / 4), flat max at r
        r, k = draw(_root), draw(st.floats(0.1, 2.0))
        vx = k * P.polysub([1.0], 0.5 * P.polyfromroots([r] * 4))
        vy = np.zeros(1)
    elif kind == "constant":  # constant velocity: |v|^2 constant
        vx, vy = np.array([draw(_coef)]), np.array([draw(_coef)])
    else:
        vx = vy = np.zeros(draw(st.integers(0, 6)))
    zeros = draw(st.integers(0, 2))
    return _from_velocity(np.concatenate([vx, np.zeros(zeros)]), vy)


# zero or of magnitude >= 1e-3 (the reference's companion matrix overflows on a subnormal one)
_unit = st.one_of(st.just(0.0), st.floats(1e-3, 1.0), st.floats(-1.0, -1e-3))


@given(
    st.lists(_unit, min_size=12, max_size=12),
    st.floats(0.5, 6.0),
    st.sampled_from([0.0, 1e-14, -1e-14, 1e-11, -1e-11, 1e-8, -1e-8, 1e-6, -1e-6]),
)
def test_speed_verdict_near_the_limit_agrees_with_numpy_roots(
    raw: list[float], duration: float, delta: float
) -> None:
    """Scaled so that the true max speed is v_max (1 + delta): the verdict (single and batched)
    is the numpy-roots reference's except within 1e-12 relative of v_max, and a settled
    max_speed agrees with the reference to 1e-12 relative."""
    c = np.array(raw).reshape(6, 2) * (0.3 ** np.arange(6.0))[:, None]
    s0, _ = _reference_max_s(c, 0.0, duration)
    if not s0 > 1e-6:
        return
    c[1:] *= 0.4 * (1.0 + delta) / math.sqrt(s0)
    want = math.sqrt(_reference_max_s(c, 0.0, duration)[0])
    r = Restrictions(c_max=None)
    res = r.check(PolySegment(0.0, duration, c))
    batch = r.check_batch(c[None], duration).result(0)
    assert res.ok is batch.ok and res.max_speed == batch.max_speed
    if abs(want - 0.4) > 1e-12 * 0.4:
        assert res.ok is (want < 0.4)
    if res.speed_error_bound == 0.0:  # settled
        assert res.max_speed == pytest.approx(want, rel=1e-12)
    else:  # decided without settling: attained and certified
        assert res.max_speed <= want * (1 + 1e-12)
        assert res.max_speed + res.speed_error_bound >= want * (1 - 1e-12)


@given(
    c=_velocities(),
    duration=st.floats(1e-2, 6.0, allow_nan=False),
    delta=st.sampled_from([0.0, 1e-14, -1e-14, 1e-11, -1e-11, 1e-8, -1e-8, 1e-6, -1e-6]),
)
def test_speed_verdict_on_degenerate_velocities_agrees_with_numpy_roots(
    c: np.ndarray, duration: float, delta: float
) -> None:
    """Repeated roots of v (and of s'), flat maxima, constant speed, trailing zero coefficients,
    scaled so that the true max speed is v_max (1 + delta): ``check`` decides as the reference
    except within 1e-12 relative of v_max, and a settled max_speed is the reference's."""
    s0, _ = _reference_max_s(c, 0.0, duration)
    if not s0 > 1e-6:
        return
    c = c.copy()
    c[1:] *= 0.4 * (1.0 + delta) / math.sqrt(s0)
    want = math.sqrt(_reference_max_s(c, 0.0, duration)[0])
    res = Restrictions(c_max=None).check(PolySegment(0.0, duration, c))
    if abs(want - 0.4) > 1e-12 * 0.4:
        assert res.ok is (want < 0.4)
    if res.speed_error_bound == 0.0:  # settled
        assert res.max_speed == pytest.approx(want, rel=1e-12)
    else:
        assert res.max_speed <= want * (1 + 1e-12)
        assert res.max_speed + res.speed_error_bound >= want * (1 - 1e-12)
