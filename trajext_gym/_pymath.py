"""CPython's ``math.hypot`` of two floats, compiled: the same float, bit for bit, in a kernel.

Kernels that must decide exactly what the Python code around them decides (a distance against a
threshold) cannot use numba's ``math.hypot``, which is the C library's ``hypot``: it is correctly
rounded less often than CPython's, so the two differ in the last bit for some inputs. CPython
(3.10 and later; the versions differ only when the largest coordinate is subnormal, and
:func:`py_hypot` follows the running one there) computes the norm
with a power-of-two scaling, exact squares (Veltkamp-Dekker splitting), a compensated sum that
starts from 1.0 and a differential correction of the square root; :func:`py_hypot` is that
algorithm for two coordinates, every operation in CPython's order (the project's numba settings
keep IEEE arithmetic in source order, ``trajext_gym._jit``). ``tests/test_pymath.py`` checks it
against ``math.hypot`` on random, tiny, huge, subnormal and special inputs.
"""

from __future__ import annotations

import math
import sys

from trajext_gym._jit import njit

__all__ = ["py_hypot"]

_SPLIT = 134217729.0  # 2**27 + 1: Veltkamp's splitting constant for doubles
_DBL_MIN = 2.2250738585072014e-308  # the smallest normal double
#: how the running CPython treats a subnormal largest coordinate (the one place where its
#: versions differ; the normal range is the same algorithm in all of them)
_DIVIDE_BY_MAX = sys.version_info < (3, 12)


@njit
def _two_product(x: float, y: float) -> tuple[float, float]:
    """``(hi, lo)`` with ``hi = fl(x * y)`` and ``hi + lo == x * y`` exactly (Dekker)."""
    hi = x * y
    c = _SPLIT * x
    xh = c - (c - x)
    xl = x - xh
    c = _SPLIT * y
    yh = c - (c - y)
    yl = y - yh
    lo = ((xh * yh - hi) + xh * yl + xl * yh) + xl * yl
    return hi, lo


@njit
def _norm2(a: float, b: float, top: float) -> float:
    """CPython's ``vector_norm`` of ``(a, b)``, both finite and >= 0, ``top = max(a, b) > 0``."""
    e = math.frexp(top)[1]
    if e < -1023:  # 2**-e would overflow (a subnormal largest coordinate)
        if _DIVIDE_BY_MAX:  # CPython 3.10 and 3.11: divide by the largest coordinate
            csum, frac = 1.0, 0.0
            for x in (a / top, b / top):
                x = x * x
                s = csum + x
                frac += (csum - s) + x
                csum = s
            return top * math.sqrt(csum - 1.0 + frac)
        # CPython 3.12 and later: scale the coordinates up into the normal range
        return _DBL_MIN * _norm2(a / _DBL_MIN, b / _DBL_MIN, top / _DBL_MIN)
    scale = math.ldexp(1.0, -e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for x in (a * scale, b * scale):
        hi, lo = _two_product(x, x)
        s = csum + hi
        frac2 += (csum - s) + hi
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _two_product(-h, h)
    s = csum + hi
    frac2 += (csum - s) + hi
    csum = s
    frac1 += lo
    x = csum - 1.0 + (frac1 + frac2)
    h += x / (2.0 * h)
    return h / scale


@njit
def py_hypot(x: float, y: float) -> float:
    """``math.hypot(x, y)`` as CPython computes it (see the module docstring)."""
    a, b = abs(x), abs(y)
    if math.isinf(a) or math.isinf(b):
        return math.inf
    if math.isnan(a) or math.isnan(b):
        return math.nan
    top = a if a > b else b
    if top == 0.0:
        return 0.0
    return _norm2(a, b, top)
