"""``py_hypot``, the compiled ``math.hypot``, gives CPython's float bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trajext_gym._jit import njit
from trajext_gym._pymath import py_hypot


@njit
def _hypots(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    out = np.empty(xs.shape[0])
    for i in range(xs.shape[0]):
        out[i] = py_hypot(xs[i], ys[i])
    return out


def _python(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    return np.array([math.hypot(x, y) for x, y in zip(xs.tolist(), ys.tolist(), strict=True)])


def _coordinates(rng: np.random.Generator, n: int, lo: float, hi: float) -> np.ndarray:
    return rng.uniform(-1.0, 1.0, n) * 10.0 ** rng.uniform(lo, hi, n)


@pytest.mark.parametrize(
    "lo, hi, spread",
    [
        (-4.0, 4.0, 3.0),  # the env's scales: metres, their differences, products
        (-6.0, 6.0, 20.0),  # coordinates of very different sizes
        (-323.0, -300.0, 10.0),  # subnormal and tiny (where CPython's versions differ)
        (290.0, 308.0, 5.0),  # huge: the scaling, near overflow
    ],
)
def test_py_hypot_is_cpythons_hypot_bit_for_bit(lo: float, hi: float, spread: float) -> None:
    rng = np.random.default_rng(int(abs(lo)))
    n = 100_000
    xs = _coordinates(rng, n, lo, hi)
    ys = xs * 10.0 ** rng.uniform(-spread, 0.0, n) * rng.uniform(-1.0, 1.0, n)
    swap = rng.random(n) < 0.5  # the larger coordinate first and second
    xs, ys = np.where(swap, ys, xs), np.where(swap, xs, ys)
    got, want = _hypots(xs, ys), _python(xs, ys)
    differ = np.flatnonzero(got.view(np.int64) != want.view(np.int64))
    assert differ.size == 0, [(xs[i], ys[i], got[i], want[i]) for i in differ[:5]]


def test_py_hypot_differs_from_the_c_library_where_cpython_does() -> None:
    """The reason it exists: numpy's (the C library's) hypot differs from CPython's for some
    inputs of the env's scales; py_hypot does not."""
    rng = np.random.default_rng(7)
    xs, ys = _coordinates(rng, 200_000, -2.0, 2.0), _coordinates(rng, 200_000, -2.0, 2.0)
    want = _python(xs, ys)
    assert np.count_nonzero(np.hypot(xs, ys) != want) > 0
    assert np.array_equal(_hypots(xs, ys), want)


def test_py_hypot_special_values() -> None:
    values = [0.0, -0.0, 5e-324, 1e-310, 2.2250738585072014e-308, 1.0, 3.0, 4.0, 1e300]
    values += [1.7976931348623157e308, math.inf, -math.inf, math.nan]
    for x in values:
        for y in values:
            want, got = math.hypot(x, y), py_hypot(x, y)
            if math.isnan(want):
                assert math.isnan(got), (x, y)
            else:
                assert got == want and math.copysign(1.0, got) == 1.0, (x, y, got, want)
    assert py_hypot(3.0, 4.0) == 5.0
    assert py_hypot(math.inf, math.nan) == math.inf  # an infinity wins over a NaN, as in CPython
