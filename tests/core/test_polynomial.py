"""PolySegment, derivative_coeffs and PiecewiseTrajectory."""

from __future__ import annotations

import numpy as np
import numpy.polynomial.polynomial as npoly
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from trajext_gym.core import PiecewiseTrajectory, PolySegment, derivative_coeffs
from trajext_gym.core.polynomial import held_path

coeff_arrays = st.integers(1, 8).flatmap(
    lambda n1: arrays(np.float64, (n1, 2), elements=st.floats(-10, 10))
)


@given(c=coeff_arrays, t0=st.floats(-50, 50), tau=st.floats(0, 5))
def test_evaluation_matches_numpy_polynomial(c: np.ndarray, t0: float, tau: float) -> None:
    seg = PolySegment(t0, 5.0, c)
    t = t0 + tau
    for order, method in enumerate((seg.position, seg.velocity, seg.acceleration, seg.jerk)):
        expected = [npoly.polyval(tau, npoly.polyder(c[:, ax], order)) for ax in range(2)]
        scale = 1.0 + np.abs(c).sum() * max(1.0, tau) ** c.shape[0] * 8**order
        np.testing.assert_allclose(method(t), expected, atol=1e-12 * scale)
        batch = method(np.array([t, t]))
        assert batch.shape == (2, 2)
        np.testing.assert_allclose(batch[1], method(t))


@given(
    c=coeff_arrays,
    t0=st.floats(-50, 50),
    taus=st.lists(st.floats(0, 8), min_size=1, max_size=12),
    tau_v=st.floats(0, 8),
)
def test_held_path_is_the_segment_held_at_its_end_bit_for_bit(
    c: np.ndarray, t0: float, taus: list[float], tau_v: float
) -> None:
    seg = PolySegment(t0, 5.0, c)
    times = t0 + np.asarray(taus)
    pos, vel = held_path(seg.coeffs, seg.t0, seg.t_end, times, t0 + tau_v)
    want = seg.position(np.minimum(times, seg.t_end))
    assert pos.shape == (len(taus), 2) and pos.tobytes() == want.tobytes()
    t_v = t0 + tau_v
    want_v = seg.velocity(t_v) if t_v < seg.t_end else np.zeros(2)
    assert vel.tobytes() == want_v.tobytes()
    # past the end every position is the end point, bit for bit
    end, _ = held_path(seg.coeffs, seg.t0, seg.t_end, np.array([seg.t_end + 1.0]), 0.0)
    assert end[0].tobytes() == seg.end_position.tobytes()


def test_derivative_coeffs_batched_and_degree_zero() -> None:
    c = np.arange(12.0).reshape(6, 2)
    d = derivative_coeffs(c)
    np.testing.assert_array_equal(d, c[1:] * np.arange(1, 6)[:, None])
    batch = np.stack([c, 2 * c])
    np.testing.assert_array_equal(derivative_coeffs(batch, 2)[1], 2 * derivative_coeffs(c, 2))
    assert derivative_coeffs(np.ones((1, 2))).shape == (1, 2)
    np.testing.assert_array_equal(derivative_coeffs(np.ones((1, 2))), 0.0)


def test_segment_is_immutable_and_copies_its_input() -> None:
    c = np.ones((3, 2))
    seg = PolySegment(1.0, 2.0, c)
    c[0, 0] = 99.0
    assert seg.coeffs[0, 0] == 1.0
    with pytest.raises(ValueError):
        seg.coeffs[0, 0] = 5.0
    assert seg.t_end == 3.0 and seg.degree == 2
    np.testing.assert_array_equal(seg.start_position, [1.0, 1.0])
    assert seg == PolySegment(1.0, 2.0, np.ones((3, 2)))
    assert hash(seg) == hash(PolySegment(1.0, 2.0, np.ones((3, 2))))
    assert seg.shifted(2.0).t0 == 3.0


def test_trusted_constructor_matches_the_public_one() -> None:
    c = np.array([[0.1, 0.2], [0.3, -0.1], [0.05, 0.02]])
    fast = PolySegment._trusted(2.0, 4.0, c.copy())
    slow = PolySegment(2.0, 4.0, c)
    assert fast == slow
    ts = np.linspace(2.0, 6.0, 7)
    np.testing.assert_array_equal(fast.velocity(ts), slow.velocity(ts))
    np.testing.assert_array_equal(fast.acceleration(ts), slow.acceleration(ts))
    with pytest.raises(ValueError):
        fast.coeffs[0, 0] = 1.0


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.nan, 1.0, np.ones((2, 2))), "t0 must be finite"),
        ((0.0, 0.0, np.ones((2, 2))), "duration must be finite and > 0"),
        ((0.0, np.inf, np.ones((2, 2))), "duration must be finite and > 0"),
        ((0.0, 1.0, np.ones((2, 3))), r"shape \(n\+1, 2\)"),
        ((0.0, 1.0, np.ones(2)), r"shape \(n\+1, 2\)"),
        ((0.0, 1.0, [[np.nan, 0.0]]), "must be finite"),
    ],
)
def test_segment_bad_input(args: tuple[float, float, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        PolySegment(*args)  # type: ignore[arg-type]


def test_segment_rejects_2d_time() -> None:
    seg = PolySegment(0.0, 1.0, np.ones((2, 2)))
    with pytest.raises(ValueError, match="1-D array"):
        seg.position(np.zeros((2, 2)))


def _line(t0: float, p0: tuple[float, float], v: tuple[float, float], d: float) -> PolySegment:
    return PolySegment(t0, d, [p0, v])


def test_piecewise_cut_and_append_and_hold() -> None:
    traj = PiecewiseTrajectory()
    a = _line(0.0, (0.0, 0.0), (1.0, 0.0), 4.0)
    traj.append(a)
    b = _line(2.0, (2.0, 0.0), (0.0, 1.0), 4.0)
    traj.cut_and_append(2.0, b)  # a is driven on [0, 2] only
    assert [(s, e) for _, s, e in traj.pieces] == [(0.0, 2.0), (2.0, 6.0)]
    np.testing.assert_allclose(traj.position(1.0), [1.0, 0.0])
    np.testing.assert_allclose(traj.position(3.0), [2.0, 1.0])
    # after the end the robot holds still
    np.testing.assert_allclose(traj.position(10.0), [2.0, 4.0])
    np.testing.assert_allclose(traj.velocity(10.0), [0.0, 0.0])
    # a restart after the end fills the gap with a hold
    c = _line(8.0, (2.0, 4.0), (-1.0, 0.0), 1.0)
    traj.cut_and_append(8.0, c)
    assert len(traj) == 4 and traj.t_end == 9.0
    np.testing.assert_allclose(traj.position(np.array([6.5, 7.5])), [[2.0, 4.0], [2.0, 4.0]])
    np.testing.assert_allclose(traj.velocity(7.0), [0.0, 0.0])
    np.testing.assert_allclose(traj.position(8.5), [1.5, 4.0])
    assert len(traj.segments) == 4


def test_piecewise_bad_input() -> None:
    traj = PiecewiseTrajectory()
    with pytest.raises(ValueError, match="empty trajectory"):
        traj.position(0.0)
    traj.append(_line(0.0, (0.0, 0.0), (1.0, 0.0), 4.0))
    with pytest.raises(ValueError, match="starts at 5"):
        traj.append(_line(5.0, (0.0, 0.0), (1.0, 0.0), 1.0))
    with pytest.raises(ValueError, match="t_end >= t_start"):
        traj.append(_line(4.0, (0.0, 0.0), (1.0, 0.0), 1.0), 4.0, 3.0)
    with pytest.raises(ValueError, match="before the trajectory start"):
        traj.position(-1.0)
    with pytest.raises(ValueError, match="precedes the start"):
        traj.cut_and_append(-1.0, _line(-1.0, (0.0, 0.0), (1.0, 0.0), 1.0))
    assert len(traj) == 1 and traj.t_end == 4.0  # state intact after the errors
