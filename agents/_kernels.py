"""Compiled kernels of the hand-written designators (``agents.heuristic``).

:func:`avoid_scan` is the obstacle-avoidance loop of ``PursuitDesignator.avoid`` in one call: it
turns the lidar ranges into points, measures the anchor's own clearance and scans the candidate
directions (at step scales 1.0, 0.6, 0.3) for the first whose segment from the anchor keeps the
needed distance to every point. It performs the same IEEE operations in the same order as the
numpy formulation it replaced (``_segment_clearance`` + ``np.linalg.norm``), so it returns the
same waypoint bit for bit (tested against that numpy reference in
``tests/agents/test_designators.py``). The trigonometry (``cos``/``sin`` of the directions) stays
in numpy in the caller: numpy's SIMD ``cos``/``sin`` may differ from libm in the last bit.

Compiled with the project's settings (``trajext_gym._jit.njit``: no fastmath, so no FMA
contraction and no reassociation).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from trajext_gym._jit import njit

__all__ = ["avoid_scan"]

_SCALES = (1.0, 0.6, 0.3)


@njit
def avoid_scan(
    ranges: NDArray[np.float64],
    ray_dirs: NDArray[np.float64],
    hit_range: float,
    ax: float,
    ay: float,
    length: float,
    cos_ang: NDArray[np.float64],
    sin_ang: NDArray[np.float64],
    clearance: float,
) -> tuple[int, float, float]:
    """The avoidance scan of ``PursuitDesignator.avoid`` (robot frame, metres).

    Args:
        ranges: lidar ranges ``(R,)``; rays with ``range < hit_range`` are obstacle points
            ``range · ray_dirs[i]``.
        ray_dirs: unit ray directions ``(R, 2)``.
        hit_range: range below which a ray is a return [m].
        ax, ay: the anchor ``A``.
        length: the step length ``|W - A|`` [m].
        cos_ang, sin_ang: cos and sin of the candidate directions ``(K,)``, in preference order.
        clearance: clearance wanted from every point [m] (capped at the anchor's own
            clearance minus 1 mm).

    Returns:
        ``(status, x, y)``: status 0 when there is no obstacle point (keep the step), 1 when
        ``(x, y)`` is the first clear candidate end ``A + scale·length·(cos, sin)``, 2 when
        none is clear (hold at the anchor).
    """
    n_rays = ranges.shape[0]
    px = np.empty(n_rays)
    py = np.empty(n_rays)
    n = 0
    for i in range(n_rays):
        r = ranges[i]
        if r < hit_range:
            px[n] = r * ray_dirs[i, 0]
            py[n] = r * ray_dirs[i, 1]
            n += 1
    if n == 0:
        return 0, 0.0, 0.0
    # the anchor's own clearance: min over points of sqrt(dx² + dy²) (np.min propagates NaN)
    here = np.inf
    for p in range(n):
        dx = px[p] - ax
        dy = py[p] - ay
        dist = math.sqrt(dx * dx + dy * dy)
        if dist < here or math.isnan(dist):
            here = dist
            if math.isnan(dist):
                break
    lowered = here - 1e-3
    need = lowered if lowered < clearance else clearance  # Python's min(clearance, lowered)
    n_dirs = cos_ang.shape[0]
    for scale in _SCALES:
        reach = scale * length
        for k in range(n_dirs):
            ex = ax + reach * cos_ang[k]
            ey = ay + reach * sin_ang[k]
            sx = ex - ax
            sy = ey - ay
            dd = sx * sx + sy * sy
            den = dd if not (dd < 1e-12) else 1e-12  # np.maximum(dd, 1e-12)
            clear = True
            for p in range(n):
                rx = px[p] - ax
                ry = py[p] - ay
                u = (rx * sx + ry * sy) / den
                if u < 0.0:  # np.clip(u, 0, 1) (NaN stays NaN)
                    u = 0.0
                elif u > 1.0:
                    u = 1.0
                cx = px[p] - (ax + u * sx)
                cy = py[p] - (ay + u * sy)
                if not (math.sqrt(cx * cx + cy * cy) >= need):
                    clear = False
                    break
            if clear:
                return 1, ex, ey
    return 2, ax, ay
