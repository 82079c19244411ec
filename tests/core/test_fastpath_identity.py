"""Fast scalar re-implementations in the core must give the very same floats (bit for bit) as
the numpy code they replace, and a single check the same floats as the batched one: the
environments' observations and rewards depend on them."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from numpy.polynomial import polynomial as P

from trajext_gym.core import PolySegment
from trajext_gym.core.extender import _end_position
from trajext_gym.core.restrictions import Restrictions, _exact_max_s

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


def _reference_exact_max_s(s: np.ndarray, a: float, b: float) -> float:
    """The numpy formulation: roots of s' by numpy.polynomial, clipped, max of P.polyval."""
    cand = [a, b]
    der = np.trim_zeros(P.polyder(s), "b")
    if der.shape[0] > 1:
        cand.extend(float(np.clip(r.real, a, b)) for r in np.atleast_1d(P.polyroots(der)))
    return float(np.max(P.polyval(np.asarray(cand), s)))


@given(
    s=st.lists(_coef, min_size=1, max_size=10),
    zeros=st.integers(0, 3),
    a=st.floats(-5.0, 5.0, allow_nan=False),
    length=st.floats(1e-2, 10.0, allow_nan=False),
)
def test_exact_max_s_matches_the_numpy_polynomial_formulation(
    s: list[float], zeros: int, a: float, length: float
) -> None:
    c = np.array(s + [0.0] * zeros)  # trailing zeros: the derivative must be trimmed alike
    b = a + length
    got, want = _exact_max_s(c, a, b), _reference_exact_max_s(c, a, b)
    assert np.float64(got).tobytes() == np.float64(want).tobytes()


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
