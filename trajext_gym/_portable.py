"""Elementwise math that gives the same floats on every machine, for code outside the kernels.

numpy picks the loops of its transcendental ufuncs by CPU at run time (``np.arctan2``,
``np.exp``, ``np.log``, ``np.tan``, ... have AVX-512 versions that differ from the C library in
the last bit on a few percent of inputs), and ``np.linalg.norm`` of a vector, ``@`` and
``np.dot`` go to the BLAS library, whose kernel also depends on the CPU (and on
``OPENBLAS_CORETYPE``). Nothing that an episode depends on may use them. These helpers compute
the same quantities from the C library's functions (``math.cos``, ``math.sin``,
``math.atan2``: the same functions the compiled kernels call) and from IEEE ``+ - * /`` and
``sqrt`` in a fixed order, which are exactly rounded everywhere.

They run where speed does not matter (tables built once, a few rows per decision); the hot paths
are compiled kernels, which call the same C functions.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["atan2", "norm2", "unit_vectors", "weighted_sums"]


def unit_vectors(angles: ArrayLike) -> NDArray[np.float64]:
    """``(K, 2)`` rows ``(cos a, sin a)`` for the angles ``(K,)`` [rad]."""
    a = np.asarray(angles, dtype=np.float64).reshape(-1)
    out = np.empty((a.shape[0], 2))
    for i, x in enumerate(a.tolist()):
        out[i, 0] = math.cos(x)
        out[i, 1] = math.sin(x)
    return out


def atan2(y: ArrayLike, x: ArrayLike) -> NDArray[np.float64]:
    """``atan2(y, x)`` elementwise (broadcast), from the C library."""
    yy, xx = np.broadcast_arrays(np.asarray(y, dtype=np.float64), np.asarray(x, dtype=np.float64))
    flat = [
        math.atan2(b, a)
        for b, a in zip(yy.reshape(-1).tolist(), xx.reshape(-1).tolist(), strict=True)
    ]
    return np.array(flat, dtype=np.float64).reshape(yy.shape)


def norm2(v: ArrayLike) -> float:
    """``sqrt(x*x + y*y)`` of a 2-vector, in that order (what ``np.linalg.norm`` of a 2-vector
    means, without its BLAS dot product)."""
    x, y = (float(c) for c in np.asarray(v, dtype=np.float64).reshape(2))
    return math.sqrt(x * x + y * y)


def weighted_sums(rows: ArrayLike, weights: ArrayLike) -> NDArray[np.float64]:
    """``rows @ weights`` for ``rows (K, S)`` and ``weights (S,)``: each product rounded, then
    summed exactly rounded (``math.fsum``), so the result does not depend on a summation order."""
    r = np.asarray(rows, dtype=np.float64)
    prod = r * np.asarray(weights, dtype=np.float64)[None, :]
    return np.array([math.fsum(row) for row in prod.tolist()], dtype=np.float64)
