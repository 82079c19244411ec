"""Compiled kernel of :mod:`trajext_gym.core.restrictions` (the algorithm is documented there).

One per-candidate function, :func:`_candidate`, does the whole check of one polynomial segment
(grid, parabolic vertices, Newton refinement, curvature edge, standstill turn-rate limit,
certified speed bound) and, where the certified bound leaves the speed verdict open, the exact
settling of :func:`_settle` (the maximum of ``|v|^2`` over the real roots of its derivative,
found by :func:`_exact_max_s`); :func:`check_one` and :func:`check_batch` both call them, so a
single check and a batched one give the same floats bit for bit. Plain loops with Horner
evaluation of the derivative polynomials; no fastmath (see :mod:`trajext_gym._jit`).

Layout of the per-candidate work buffers:

* ``dv (5, n + 1, 2)``: rows ``0..3`` the coefficients of velocity, acceleration, jerk and snap
  (``n - k`` coefficients for row ``k``), row 4 scratch for Taylor coefficients;
* ``g (8, samples + 1)``: grid values of ``|v|^2``, curvature, turn rate, ``|a|^2`` and of the
  components of velocity and acceleration.

Limits are passed as floats, ``inf`` for an inactive one (never violated, not refined).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from trajext_gym._jit import njit

__all__ = ["V_EPS", "check_batch", "check_one", "exact_max_s"]

# m/s: below this speed the turn rate uses its limit at a zero of v (see restrictions.py)
V_EPS = 1e-5
_EPS2 = V_EPS * V_EPS
_TAYLOR_EPS = 1e-12  # a Taylor coefficient of v below this counts as zero
_EDGE = 1.0 + 1e-9  # the curvature edge is refined onto |v|^2 = v_curv^2 (1 + 1e-9)
_ROOT_ITER = 100  # iteration cap of one safeguarded Newton root (converges in ~5-10)
_ROOT_TOL = 4.0 * 2.220446049250313e-16  # relative: a root's bracket / last step at ~2 ulp


@njit
def _tau(j: int, last: int, step: float, a: float, b: float) -> float:
    """Grid time ``j`` (``numpy.linspace(a, b, last + 1)``: ``j * step + a``, the last one ``b``)."""
    if j >= last:
        return b
    return j * step + a


@njit
def _grid(a: float, b: float, samples: int) -> NDArray[np.float64]:
    """The grid times ``numpy.linspace(a, b, samples + 1)``."""
    taus = np.empty(samples + 1)
    for j in range(samples + 1):
        taus[j] = _tau(j, samples, (b - a) / samples, a, b)
    return taus


@njit
def _eval(dv: NDArray[np.float64], n: int, t: float) -> tuple[float, ...]:
    """``|v|^2, |a|^2, v x a`` and the derivatives the refinement needs, at ``t``:
    ``(S, A, C, S', S'', A', A'', C')``."""
    # one Horner loop for all four (rows k >= 1 are zero beyond their n - k coefficients, and
    # leading zeros leave Horner's result unchanged)
    vx = vy = ax = ay = jx = jy = sx = sy = 0.0
    for i in range(n - 1, -1, -1):
        vx = vx * t + dv[0, i, 0]
        vy = vy * t + dv[0, i, 1]
        ax = ax * t + dv[1, i, 0]
        ay = ay * t + dv[1, i, 1]
        jx = jx * t + dv[2, i, 0]
        jy = jy * t + dv[2, i, 1]
        sx = sx * t + dv[3, i, 0]
        sy = sy * t + dv[3, i, 1]
    s = vx * vx + vy * vy
    asq = ax * ax + ay * ay
    cr = vx * ay - vy * ax
    ds = 2.0 * (vx * ax + vy * ay)
    dds = 2.0 * (asq + vx * jx + vy * jy)
    da = 2.0 * (ax * jx + ay * jy)
    dda = 2.0 * (jx * jx + jy * jy + ax * sx + ay * sy)
    dc = vx * jy - vy * jx
    return s, asq, cr, ds, dds, da, dda, dc


@njit
def _kappa(s: float, cr: float, vc2: float) -> float:
    """Curvature ``|v x a| / |v|^3`` where ``|v|^2 = s > vc2`` (else 0)."""
    if s > vc2:
        sf = max(s, _EPS2)
        return abs(cr) / sf / math.sqrt(sf)
    return 0.0


@njit
def _turn_rate_limit(dv: NDArray[np.float64], n: int, t: float) -> float:
    """Limit of ``|v x a| / |v|^2`` at a zero of ``v`` near ``t``: ``|w x u| / |w|^2`` with
    ``w = v^(p)/p!``, ``u = v^(p+1)/(p+1)!`` the Taylor coefficients at ``t`` (``p >= 1`` the
    first with ``|w| > 1e-12``); 0 when there is none (standing still)."""
    for i in range(n + 1):  # row 4 <- velocity coefficients (row n stays zero)
        for ax in range(2):
            dv[4, i, ax] = dv[0, i, ax] if i < n else 0.0
    for q in range(n):  # Taylor shift to t by repeated synthetic division
        for i in range(n - 2, q - 1, -1):
            for ax in range(2):
                dv[4, i, ax] += t * dv[4, i + 1, ax]
    for q in range(1, n):
        wx = dv[4, q, 0]
        wy = dv[4, q, 1]
        if math.hypot(wx, wy) > _TAYLOR_EPS:
            ux = dv[4, q + 1, 0]
            uy = dv[4, q + 1, 1]
            return abs(wx * uy - wy * ux) / max(wx * wx + wy * wy, _EPS2)
    return 0.0


@njit
def _vertex(
    y: NDArray[np.float64], j: int, last: int, step: float, a: float, b: float, h: float
) -> tuple[float, float]:
    """Vertex time of the parabola through grid values ``y`` around ``j`` (within one cell of
    them, in ``[a, b]``) and its second derivative (-inf where not concave: then the vertex is
    the centre point)."""
    jc = min(max(j, 1), last - 1)  # at an end, fit the first/last three points
    y0 = y[jc - 1]
    y1 = y[jc]
    y2 = y[jc + 1]
    denom = y0 - 2.0 * y1 + y2
    if not denom < 0.0:
        denom = -math.inf
    off = 0.5 * h * (y0 - y2) / denom
    t = _tau(jc, last, step, a, b) + min(max(off, -h), h)
    return min(max(t, a), b), denom / (h * h)


@njit
def _step(t: float, grad: float, hess: float, ok: bool, h: float, a: float, b: float) -> float:
    """One (quasi-)Newton step ``-grad / hess`` from ``t``, at most ``h``, kept in ``[a, b]``."""
    st = min(max(-grad / hess, -h), h) if ok else 0.0
    return min(max(t + st, a), b)


@njit
def _candidate(
    c: NDArray[np.float64],
    a: float,
    b: float,
    samples: int,
    vc2: float,
    use_c: bool,
    use_w: bool,
    use_a: bool,
    taus: NDArray[np.float64],
    dv: NDArray[np.float64],
    g: NDArray[np.float64],
) -> tuple[float, float, float, float, float]:
    """The check of one candidate ``c (n+1, 2)`` on ``[a, b]`` (local time): ``(max |v|^2,
    max curvature, max turn rate, max |a|^2, certified bound on true max |v|^2 - the first)``."""
    n = c.shape[0] - 1
    for i in range(n):
        for ax in range(2):
            dv[0, i, ax] = (i + 1) * c[i + 1, ax]
    for k in range(1, 4):
        for i in range(n - k):
            for ax in range(2):
                dv[k, i, ax] = (i + 1) * dv[k - 1, i + 1, ax]
    last = samples
    step = (b - a) / samples
    h = taus[1] - taus[0]
    eps2 = _EPS2

    # -- the grid: Horner across all grid points at once (loops the compiler vectorises)
    nn = last + 1
    vx, vy, ax, ay = g[4], g[5], g[6], g[7]
    vx[:] = 0.0
    vy[:] = 0.0
    ax[:] = 0.0
    ay[:] = 0.0
    for i in range(n - 1, -1, -1):
        cx = dv[0, i, 0]
        cy = dv[0, i, 1]
        for j in range(nn):
            vx[j] = vx[j] * taus[j] + cx
            vy[j] = vy[j] * taus[j] + cy
    for i in range(n - 2, -1, -1):
        cx = dv[1, i, 0]
        cy = dv[1, i, 1]
        for j in range(nn):
            ax[j] = ax[j] * taus[j] + cx
            ay[j] = ay[j] * taus[j] + cy
    gs, gk, gw, ga = g[0], g[1], g[2], g[3]
    n_still = 0
    for j in range(nn):
        s = vx[j] * vx[j] + vy[j] * vy[j]
        den = max(s, eps2)
        om = abs(vx[j] * ay[j] - vy[j] * ax[j]) / den
        kap = om / math.sqrt(den)
        gs[j] = s
        gk[j] = kap if s > vc2 else 0.0
        gw[j] = om
        ga[j] = ax[j] * ax[j] + ay[j] * ay[j]
        n_still += s <= eps2
    if n_still:  # standstill: the turn rate's limit (0 when the limit is inactive)
        for j in range(nn):
            if gs[j] <= eps2:
                gw[j] = _turn_rate_limit(dv, n, taus[j]) if use_w else 0.0
    # one pass for the four maxima (the first on ties, as numpy.argmax) and the curvature's
    # best edge: of the transitions (j-1, j) between |v| > v_curv and not, the one with the
    # largest curvature at its valid point (the earliest on ties; none: score -1)
    j_s = j_k = j_w = j_a = j_t = 0
    best_s = gs[0]
    best_k = gk[0]
    best_w = gw[0]
    best_a = ga[0]
    score = -1.0
    prev_valid = gs[0] > vc2
    for j in range(1, nn):
        x = gs[j]
        if x > best_s:
            best_s = x
            j_s = j
        if gk[j] > best_k:
            best_k = gk[j]
            j_k = j
        if gw[j] > best_w:
            best_w = gw[j]
            j_w = j
        if ga[j] > best_a:
            best_a = ga[j]
            j_a = j
        valid = x > vc2
        if valid != prev_valid:
            sc = gk[j - 1] + gk[j]
            if sc > score:
                score = sc
                j_t = j - 1
        prev_valid = valid

    # -- refinement round 1: parabolic vertices (and the curvature's v_curv edge)
    t_s, _ = _vertex(g[0], j_s, last, step, a, b, h)
    r = _eval(dv, n, t_s)
    best_s = max(best_s, r[0])
    p_s = _step(t_s, r[3], r[4], r[4] < 0.0, h, a, b)
    p_kv = p_ke = p_w = p_a = a
    if use_c:
        # interior maximum: quasi-Newton (exact slope d kappa = sgn(C) (C' S - 1.5 C S') /
        # S^2.5, the parabola's second derivative)
        t_kv, c_k = _vertex(g[1], j_k, last, step, a, b, h)
        r = _eval(dv, n, t_kv)
        best_k = max(best_k, _kappa(r[0], r[2], vc2))
        sf = max(r[0], eps2)
        sgn = 1.0 if r[2] > 0.0 else (-1.0 if r[2] < 0.0 else 0.0)
        dk = sgn * (r[7] * r[0] - 1.5 * r[2] * r[3]) / (sf * sf * math.sqrt(sf))
        p_kv = _step(t_kv, dk, c_k, math.isfinite(c_k), h, a, b)
        # the best edge (found with the maxima)
        has_edge = score >= 0.0
        right = g[0, j_t] > vc2
        j_e = j_t if right else j_t + 1
        jn = min(j_e + 1, last) if right else max(j_e - 1, 0)
        s0 = g[0, j_e]
        s1 = g[0, jn]
        frac = min(max((s0 - vc2) / (s0 - s1 if s0 > s1 else 1.0), 0.0), 1.0)
        t_ke = _tau(j_e, last, step, a, b) + (h if right else -h) * frac * (
            1.0 if has_edge else 0.0
        )
        r = _eval(dv, n, t_ke)
        best_k = max(best_k, _kappa(r[0], r[2], vc2))
        # Newton on |v|^2 = v_curv^2 (1 + 1e-9): just inside the region where curvature counts
        p_ke = _step(t_ke, r[0] - vc2 * _EDGE, r[3], has_edge and r[3] != 0.0, h, a, b)
    if use_w:
        # quasi-Newton with d omega = sgn(C) (C' S - C S') / S^2
        t_w, c_w = _vertex(g[2], j_w, last, step, a, b, h)
        r = _eval(dv, n, t_w)
        moving = r[0] > eps2
        sf = max(r[0], eps2)
        if moving:
            best_w = max(best_w, abs(r[2]) / sf)
        sgn = 1.0 if r[2] > 0.0 else (-1.0 if r[2] < 0.0 else 0.0)
        dw = sgn * (r[7] * r[0] - r[2] * r[3]) / (sf * sf)
        p_w = _step(t_w, dw, c_w, math.isfinite(c_w) and moving, h, a, b)
    if use_a:
        t_a, _ = _vertex(g[3], j_a, last, step, a, b, h)
        r = _eval(dv, n, t_a)
        best_a = max(best_a, r[1])
        p_a = _step(t_a, r[5], r[6], r[6] < 0.0, h, a, b)

    # -- refinement round 2: the Newton points
    r = _eval(dv, n, p_s)
    best_s = max(best_s, r[0])
    if use_c:
        r = _eval(dv, n, p_kv)
        best_k = max(best_k, _kappa(r[0], r[2], vc2))
        r = _eval(dv, n, p_ke)
        best_k = max(best_k, _kappa(r[0], r[2], vc2))
    if use_w:
        r = _eval(dv, n, p_w)
        if r[0] > eps2:
            best_w = max(best_w, abs(r[2]) / max(r[0], eps2))
    if use_a:
        r = _eval(dv, n, p_a)
        best_a = max(best_a, r[1])

    # -- certified bound: h^2/8 max|s''|, max|s''| <= sum_q |s''^(q)(mid)| rad^q / q! = sum_q
    # (q+2)(q+1) |W_(q+2)| / rad^2 with W(u) = |v(mid + rad u)|^2 = sum_m W_m u^m
    mid = 0.5 * (a + b)
    rad = 0.5 * (b - a)
    for i in range(n + 1):
        for ax in range(2):
            dv[4, i, ax] = dv[0, i, ax] if i < n else 0.0
    for q in range(n):  # Taylor coefficients of v at mid
        for i in range(n - 2, q - 1, -1):
            for ax in range(2):
                dv[4, i, ax] += mid * dv[4, i + 1, ax]
    scale = 1.0
    for q in range(n):  # ... of u -> v(mid + rad u)
        for ax in range(2):
            dv[4, q, ax] *= scale
        scale *= rad
    total = 0.0
    for m in range(2, 2 * n - 1):
        w = 0.0
        for i in range(max(0, m - n + 1), min(m, n - 1) + 1):
            w += dv[4, i, 0] * dv[4, m - i, 0] + dv[4, i, 1] * dv[4, m - i, 1]
        total += m * (m - 1) * abs(w)
    eps_s = h * h / 8.0 * (total / (rad * rad))
    return max(best_s, 0.0), best_k, best_w, max(best_a, 0.0), eps_s


# -- the exact speed settling ------------------------------------------------------------------


@njit
def _horner(p: NDArray[np.float64], m: int, t: float) -> float:
    """``p[0] + p[1] t + ... + p[m-1] t^(m-1)`` by Horner's scheme."""
    y = 0.0
    for i in range(m - 1, -1, -1):
        y = y * t + p[i]
    return y


@njit
def _speed2(dv: NDArray[np.float64], n: int, t: float) -> float:
    """``|v|^2 = vx^2 + vy^2`` at ``t`` (the same floats as ``_eval(dv, n, t)[0]``)."""
    vx = vy = 0.0
    for i in range(n - 1, -1, -1):
        vx = vx * t + dv[0, i, 0]
        vy = vy * t + dv[0, i, 1]
    return vx * vx + vy * vy


@njit
def _deriv(
    ds: NDArray[np.float64], k: int, d: int, dv: NDArray[np.float64], n: int, t: float
) -> float:
    """``s^(k)(t)`` of ``s = |v|^2``: ``2 v.a`` from the evaluated velocity and acceleration for
    ``k = 1`` (relative accuracy next to a stop), else the expanded coefficients ``ds[k]``."""
    if k == 1:
        vx = vy = ax = ay = 0.0
        for i in range(n - 1, -1, -1):
            vx = vx * t + dv[0, i, 0]
            vy = vy * t + dv[0, i, 1]
            ax = ax * t + dv[1, i, 0]
            ay = ay * t + dv[1, i, 1]
        return 2.0 * (vx * ax + vy * ay)
    return _horner(ds[k], d - k + 1, t)


@njit
def _root(
    ds: NDArray[np.float64],
    k: int,
    d: int,
    dv: NDArray[np.float64],
    n: int,
    lo: float,
    hi: float,
    f_lo: float,
) -> float:
    """The root in ``(lo, hi)`` of ``s^(k)``, monotone there with ``f_lo = s^(k)(lo)`` and
    ``s^(k)(hi)`` of opposite (nonzero) signs: safeguarded Newton (derivative ``s^(k+1)``; a
    bisection whenever the Newton point leaves the bracket or the step does not halve the one
    before last), to ~2 ulp of the bracket or of the last step, at most ``_ROOT_ITER`` steps.
    Always returns a point of ``[lo, hi]``."""
    neg = f_lo < 0.0
    x = 0.5 * (lo + hi)
    dx_old = hi - lo
    dx = dx_old
    for _ in range(_ROOT_ITER):
        f = _deriv(ds, k, d, dv, n, x)
        if f == 0.0:
            return x
        if (f < 0.0) == neg:
            lo = x
        else:
            hi = x
        if hi - lo <= _ROOT_TOL * max(abs(lo), abs(hi)):
            return x
        xn = x - f / _horner(ds[k + 1], d - k, x)  # nan/inf on a zero slope: not in the bracket
        if lo < xn < hi and abs(xn - x) < 0.5 * abs(dx_old):
            dx_old = dx
            dx = xn - x
            x = xn
            if abs(dx) <= _ROOT_TOL * abs(x):
                return x
        else:
            dx_old = dx
            dx = 0.5 * (hi - lo)
            x = lo + dx
    return x


@njit
def _exact_max_s(dv: NDArray[np.float64], n: int, a: float, b: float) -> float:
    """Exact ``max |v|^2`` on ``[a, b]`` of the velocity ``dv[0]`` (``n`` coefficients per axis,
    acceleration in ``dv[1]``): the largest ``vx^2 + vy^2`` over ``a``, ``b`` and the real roots
    of ``s'`` in ``(a, b)``, ``s = |v|^2`` of degree ``d = 2(n-1)``.

    The roots come from the top down: ``s^(d-1)`` is linear; the points found so far (``a``,
    ``b`` and the roots of ``s^(d-1), ..., s^(k+1)`` in ``(a, b)``, sorted) cut ``[a, b]`` into
    pieces on which ``s^(k)`` is monotone, so each piece holds at most one root of ``s^(k)``,
    there exactly when the values at its ends have opposite signs; :func:`_root` solves it. The
    maximum is taken over all the points (every one is an instant of ``[a, b]``, so its value is
    attained; the roots of higher derivatives only add candidates, which also covers a root of
    ``s'`` whose bracket is off by rounding: ``s`` is within ``|s'| * (the offset)`` of it)."""
    d = 2 * (n - 1) if n >= 1 else 0
    best = max(_speed2(dv, n, a), _speed2(dv, n, b))
    if d < 2:  # constant velocity (or none): |v|^2 is constant
        return best
    ds = np.zeros((d + 1, d + 1))  # ds[k, i]: coefficient i of s^(k)
    for m in range(d + 1):
        w = 0.0
        for i in range(max(0, m - n + 1), min(m, n - 1) + 1):
            w += dv[0, i, 0] * dv[0, m - i, 0] + dv[0, i, 1] * dv[0, m - i, 1]
        ds[0, m] = w
    for k in range(1, d + 1):
        for i in range(d - k + 1):
            ds[k, i] = (i + 1) * ds[k - 1, i + 1]
    cap = 2 + d * (d - 1) // 2
    pts = np.empty(cap)
    nxt = np.empty(cap)
    pts[0] = a
    pts[1] = b
    m = 2
    for k in range(d - 1, 0, -1):  # s^(k) is monotone between consecutive points
        f_lo = _deriv(ds, k, d, dv, n, pts[0])
        nxt[0] = pts[0]
        q = 1
        for i in range(m - 1):
            lo = pts[i]
            hi = pts[i + 1]
            f_hi = _deriv(ds, k, d, dv, n, hi)
            if (f_lo < 0.0 and f_hi > 0.0) or (f_lo > 0.0 and f_hi < 0.0):
                r = _root(ds, k, d, dv, n, lo, hi, f_lo)
                if lo < r < hi:
                    nxt[q] = r
                    q += 1
            nxt[q] = hi
            q += 1
            f_lo = f_hi
        pts, nxt = nxt, pts
        m = q
    for i in range(1, m - 1):
        best = max(best, _speed2(dv, n, pts[i]))
    return best


@njit
def _settle(
    dv: NDArray[np.float64], n: int, a: float, b: float, best_s: float, v_max: float, code: int
) -> tuple[float, float, int]:
    """Exact speed verdict of a candidate (velocity and acceleration in ``dv``) whose refined
    ``max |v|^2 = best_s <= v_max^2 < best_s + bound``: ``(max speed, bound 0, violation bits
    with the speed bit decided)``."""
    ms = math.sqrt(max(best_s, _exact_max_s(dv, n, a, b)))
    return ms, 0.0, (code & ~1) | (1 if ms > v_max else 0)


@njit
def exact_max_s(c: NDArray[np.float64], a: float, b: float) -> float:
    """Exact ``max |v|^2`` on ``[a, b]`` (local time) of the candidate ``c (n+1, 2)``: what the
    settling of :func:`check_one` / :func:`check_batch` computes (for tests and benchmarks)."""
    n = c.shape[0] - 1
    dv = np.zeros((5, n + 1, 2))
    for i in range(n):
        for ax in range(2):
            dv[0, i, ax] = (i + 1) * c[i + 1, ax]
    for i in range(n - 1):
        for ax in range(2):
            dv[1, i, ax] = (i + 1) * dv[0, i + 1, ax]
    return _exact_max_s(dv, n, a, b)


@njit
def _finish(
    best_s: float,
    best_k: float,
    best_w: float,
    best_a: float,
    eps_s: float,
    v_max: float,
    c_max: float,
    w_max: float,
    a_max: float,
) -> tuple[float, float, float, float, float, int, bool]:
    """``(max speed, curvature, turn rate, acceleration, speed bound, violation bits, whether
    the speed verdict needs the exact settling of :func:`_settle`)`` (bit ``i``: limit
    ``LIMIT_NAMES[i]``)."""
    max_speed = math.sqrt(best_s)
    max_acc = math.sqrt(best_a)
    code = 0
    if max_speed > v_max:
        code |= 1
    if best_k > c_max:
        code |= 2
    if best_w > w_max:
        code |= 4
    if max_acc > a_max:
        code |= 8
    vmax2 = v_max * v_max
    settle = best_s <= vmax2 and best_s + eps_s > vmax2
    bound = math.sqrt(best_s + eps_s) - max_speed
    return max_speed, best_k, best_w, max_acc, bound, code, settle


@njit
def check_one(
    c: NDArray[np.float64],
    a: float,
    b: float,
    samples: int,
    vc2: float,
    v_max: float,
    c_max: float,
    w_max: float,
    a_max: float,
) -> tuple[float, float, float, float, float, int, bool]:
    """Check one candidate ``c (n+1, 2)`` on ``[a, b]`` (local time): ``(max speed, curvature,
    turn rate, acceleration, speed bound, violation bits, whether the speed was settled)``
    (bit ``i``: limit ``LIMIT_NAMES[i]``; a settled candidate has bound 0)."""
    n = c.shape[0] - 1
    dv = np.zeros((5, n + 1, 2))
    g = np.empty((8, samples + 1))
    taus = _grid(a, b, samples)
    bs, bk, bw, ba, es = _candidate(
        c, a, b, samples, vc2, c_max < math.inf, w_max < math.inf, a_max < math.inf, taus, dv, g
    )
    ms, mk, mw, ma, bound, code, settle = _finish(bs, bk, bw, ba, es, v_max, c_max, w_max, a_max)
    if settle:
        ms, bound, code = _settle(dv, n, a, b, bs, v_max, code)
    return ms, mk, mw, ma, bound, code, settle


@njit
def check_batch(
    c: NDArray[np.float64],
    a: float,
    b: float,
    samples: int,
    vc2: float,
    v_max: float,
    c_max: float,
    w_max: float,
    a_max: float,
    out: NDArray[np.float64],
    mask: NDArray[np.bool_],
    ok: NDArray[np.bool_],
) -> int:
    """Check ``K`` candidates ``c (K, n+1, 2)`` as :func:`check_one` does each: fills
    ``out (5, K)`` with the max speed, curvature, turn rate, acceleration and speed bound,
    ``mask (K, 4)`` with the violations and ``ok (K,)``. Returns how many were settled."""
    k = c.shape[0]
    n = c.shape[1] - 1
    dv = np.zeros((5, n + 1, 2))
    g = np.empty((8, samples + 1))
    taus = _grid(a, b, samples)
    use_c = c_max < math.inf
    use_w = w_max < math.inf
    use_a = a_max < math.inf
    n_settle = 0
    for i in range(k):
        bs, bk, bw, ba, es = _candidate(c[i], a, b, samples, vc2, use_c, use_w, use_a, taus, dv, g)
        ms, mk, mw, ma, bound, code, settle = _finish(
            bs, bk, bw, ba, es, v_max, c_max, w_max, a_max
        )
        if settle:
            ms, bound, code = _settle(dv, n, a, b, bs, v_max, code)
        out[0, i] = ms
        out[1, i] = mk
        out[2, i] = mw
        out[3, i] = ma
        out[4, i] = bound
        for q in range(4):
            mask[i, q] = ((code >> q) & 1) != 0
        ok[i] = code == 0
        n_settle += 1 if settle else 0
    return n_settle
