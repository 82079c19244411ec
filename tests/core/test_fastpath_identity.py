"""Fast scalar re-implementations in the core must give the very same floats (bit for bit) as
the numpy code they replace, and a single check the same floats as the batched one: the
environments' observations and rewards depend on them. The compiled speed settling, which
replaced a numpy-roots formulation, is held to that formulation within a stated tolerance."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.polynomial import polynomial as P

from trajext_gym.core import PolySegment
from trajext_gym.core._check_kernel import exact_max_s
from trajext_gym.core.extender import _end_position
from trajext_gym.core.restrictions import Restrictions

_finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
# polynomial coefficients: zero or of moderate magnitude (no companion matrix overflowing to inf)
_coef = st.one_of(st.just(0.0), st.floats(1e-3, 1e2), st.floats(-1e2, -1e-3))


@given(
    t0=st.floats(-1e4, 1e4, allow_nan=False),
    duration=st.floats(1e-3, 100.0, allow_nan=False),
    coeffs=st.lists(st.tuples(_finite, _finite), min_size=1, max_size=8),
)
def test_end_position_is_polysegment_end_position_bit_for_bit(
    t0: float, duration: float, coeffs: list[tuple[float, float]]
) -> None:
    seg = PolySegment(t0, duration, np.array(coeffs))
    assert _end_position(seg).tobytes() == seg.end_position.tobytes()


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


@given(
    c=_velocities(),
    a=st.floats(-1.0, 2.0, allow_nan=False),
    length=st.floats(1e-2, 6.0, allow_nan=False),
)
def test_kernel_settling_matches_numpy_roots(c: np.ndarray, a: float, length: float) -> None:
    """The settling's exact ``max |v|^2`` (the kernel's recursive root search) agrees with the
    numpy roots of ``s'`` to 1e-12 of ``s``'s rounding scale, both ways (no maximum missed)."""
    b = a + length
    got = exact_max_s(c, a, b)
    want, scale = _reference_max_s(c, a, b)
    assert abs(got - want) <= 1e-12 * scale + 1e-300, (got, want, scale)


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


_LIMITS = [
    Restrictions(),
    Restrictions(omega_max=1.0, a_max=0.5),
    Restrictions(c_max=None),
    Restrictions(v_curv=0.0, samples=16),
    Restrictions(omega_max=0.3, samples=5),
]
_FIELDS = ("max_speed", "max_curvature", "max_turn_rate", "max_acceleration", "speed_error_bound")


@given(
    raw=st.lists(
        st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False), min_size=16, max_size=16
    ),
    degree=st.integers(0, 7),
    duration=st.floats(0.1, 8.0, allow_nan=False),
    which=st.sampled_from(range(len(_LIMITS))),
    rest=st.booleans(),
)
def test_check_is_check_batch_bit_for_bit(
    raw: list[float], degree: int, duration: float, which: int, rest: bool
) -> None:
    """``check`` (one candidate) and ``check_batch`` (a loop in the kernel) give the same bits."""
    scales = 0.5 ** np.arange(degree + 1)
    c = np.array(raw[: 2 * (degree + 1)]).reshape(degree + 1, 2) * scales[:, None]
    if rest and degree >= 1:
        c[1] = 0.0  # starting from rest: the turn rate's standstill limit and the curvature edge
    batch_c = np.stack([c[::-1].copy(), c, -c])  # the candidate among others
    r = _LIMITS[which]
    batch = r.check_batch(batch_c, duration)
    single = r.check(PolySegment(3.0, duration, c))
    got = batch.result(1)
    assert single.violations == got.violations
    assert single.ok is got.ok
    for name in _FIELDS:
        assert (
            np.float64(getattr(single, name)).tobytes() == np.float64(getattr(got, name)).tobytes()
        ), name
    assert single.margins == got.margins
