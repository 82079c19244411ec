"""Polynomial trajectory segments and the piecewise (resultant) trajectory.

A :class:`PolySegment` is a planar polynomial ``f(t) = sum_i c_i (t - t0)^i`` valid on
``[t0, t0 + duration]``; coefficients are stored in powers of the *local* time ``tau = t - t0``
(see ``docs/method.md``, "Local time": the paper's equations only make sense in local time, and local time
keeps the constraint system identical for every extension step).

A :class:`PiecewiseTrajectory` is the trajectory the robot actually drives: each committed
segment is driven until the next one takes over, the last one to its end, and the robot holds
still after that (or during a STOP, until a restart segment is appended).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajext_gym._jit import njit

__all__ = [
    "PiecewiseTrajectory",
    "PolySegment",
    "derivative_coeffs",
    "held_path",
    "polyval_local",
]

FloatArray = NDArray[np.float64]


def derivative_coeffs(coeffs: FloatArray, order: int = 1) -> FloatArray:
    """Coefficients of the ``order``-th derivative (same layout: powers of tau, last axis xy).

    Works on ``(n+1, 2)`` or batched ``(..., n+1, 2)`` arrays. The derivative of a degree-0
    polynomial is the zero polynomial of degree 0 (shape ``(..., 1, 2)``).
    """
    c = np.asarray(coeffs, dtype=np.float64)
    for _ in range(order):
        n1 = c.shape[-2]
        if n1 <= 1:
            return np.zeros((*c.shape[:-2], 1, c.shape[-1]))
        powers = np.arange(1, n1, dtype=np.float64)[:, None]
        c = c[..., 1:, :] * powers
    return c


def polyval_local(coeffs: FloatArray, tau: FloatArray) -> FloatArray:
    """Evaluate ``sum_i c_i tau^i`` by Horner's rule. ``coeffs`` (n+1, 2), ``tau`` (N,) -> (N, 2)."""
    tau = np.asarray(tau, dtype=np.float64)
    out = np.broadcast_to(coeffs[-1], (tau.shape[0], coeffs.shape[-1])).copy()
    col = tau[:, None]
    for c in coeffs[-2::-1]:
        out *= col
        out += c
    return out


@njit
def _held_path_kernel(
    coeffs: FloatArray,
    t0: float,
    t_end: float,
    times: FloatArray,
    t_velocity: float,
    out: FloatArray,
    vel: FloatArray,
) -> None:
    n1 = coeffs.shape[0]
    for k in range(times.shape[0]):
        tau = min(times[k], t_end) - t0
        x = coeffs[n1 - 1, 0]
        y = coeffs[n1 - 1, 1]
        for i in range(n1 - 2, -1, -1):
            x = x * tau + coeffs[i, 0]
            y = y * tau + coeffs[i, 1]
        out[k, 0] = x
        out[k, 1] = y
    vx = 0.0
    vy = 0.0
    if t_velocity < t_end:
        tau = t_velocity - t0
        for i in range(n1 - 1, 0, -1):
            vx = vx * tau + i * coeffs[i, 0]
            vy = vy * tau + i * coeffs[i, 1]
    vel[0] = vx
    vel[1] = vy


def held_path(
    coeffs: FloatArray, t0: float, t_end: float, times: FloatArray, t_velocity: float
) -> tuple[FloatArray, FloatArray]:
    """Positions ``(N, 2)`` at ``times (N,)`` of a segment held at its end after ``t_end``, and
    its velocity ``(2,)`` at ``t_velocity`` (zero from ``t_end`` on); one compiled call.

    ``coeffs`` ``(n+1, 2)`` float64 in powers of ``tau = t - t0``. Positions are Horner's rule at
    ``tau = min(t, t_end) - t0``: the same float operations, in the same order, as
    :func:`polyval_local` (bit for bit, e.g. the end point equals ``end_position``); the
    velocity is Horner's rule on ``i * c_i`` (as the derivative coefficients).
    """
    out = np.empty((times.shape[0], 2))
    vel = np.empty(2)
    _held_path_kernel(coeffs, t0, t_end, times, t_velocity, out, vel)
    return out, vel


def _as_time_array(t: ArrayLike) -> tuple[FloatArray, bool]:
    arr = np.asarray(t, dtype=np.float64)
    if arr.ndim == 0:
        return arr.reshape(1), True
    if arr.ndim != 1:
        raise ValueError(f"time must be a float or a 1-D array, got an array of shape {arr.shape}")
    return arr, False


class PolySegment:
    """A planar polynomial segment in local time.

    Args:
        t0: absolute start time [s].
        duration: length of the validity interval [s], > 0.
        coeffs: array of shape ``(n+1, 2)``: row ``i`` is the xy coefficient of ``(t - t0)^i``
            [m / s^i].

    ``position``, ``velocity``, ``acceleration`` and ``jerk`` take *absolute* time: a float gives an
    array of shape ``(2,)``, a 1-D array of N times gives ``(N, 2)``. Evaluation outside
    ``[t0, t_end]`` extrapolates the polynomial (callers that need clamping use
    :class:`PiecewiseTrajectory`). Instances are immutable (the coefficient array is read-only).
    """

    __slots__ = ("_coeffs", "_derivs", "duration", "t0")

    def __init__(self, t0: float, duration: float, coeffs: ArrayLike) -> None:
        t0 = float(t0)
        duration = float(duration)
        if not np.isfinite(t0):
            raise ValueError(f"PolySegment t0 must be finite, got {t0}")
        if not (np.isfinite(duration) and duration > 0.0):
            raise ValueError(f"PolySegment duration must be finite and > 0, got {duration}")
        c = np.array(coeffs, dtype=np.float64)
        if c.ndim != 2 or c.shape[1] != 2 or c.shape[0] < 1:
            raise ValueError(f"PolySegment coeffs must have shape (n+1, 2), got {c.shape}")
        if not np.all(np.isfinite(c)):
            raise ValueError("PolySegment coeffs must be finite (found NaN or inf)")
        c.setflags(write=False)
        self.t0 = t0
        self.duration = duration
        self._coeffs = c
        self._derivs: list[FloatArray] | None = None

    @classmethod
    def _trusted(cls, t0: float, duration: float, coeffs: FloatArray) -> PolySegment:
        """Fast constructor for trusted inputs: no validation, no copy.

        For library code only (the solver's hot path): ``t0`` a finite float [s], ``duration``
        > 0 [s], ``coeffs`` a fresh finite float64 ``(n+1, 2)`` array that nobody else holds (it
        is made read-only here). Derivatives are computed lazily, as for the public constructor.
        """
        seg = object.__new__(cls)
        coeffs.setflags(write=False)
        seg.t0 = t0
        seg.duration = duration
        seg._coeffs = coeffs
        seg._derivs = None
        return seg

    @classmethod
    def _trusted_hold(cls, x: float, y: float, t0: float, duration: float) -> PolySegment:
        """:meth:`hold` for trusted inputs (finite floats, ``duration > 0``), no validation."""
        return cls._trusted(t0, duration, np.array(((x, y),)))

    def _derivatives(self) -> list[FloatArray]:
        """Position, velocity, acceleration, jerk coefficient arrays (computed once, cached)."""
        if self._derivs is None:
            d1 = derivative_coeffs(self._coeffs, 1)
            d2 = derivative_coeffs(d1, 1)
            d3 = derivative_coeffs(d2, 1)
            for d in (d1, d2, d3):
                d.setflags(write=False)
            self._derivs = [self._coeffs, d1, d2, d3]
        return self._derivs

    @property
    def _d1(self) -> FloatArray:
        return self._derivatives()[1]

    @property
    def _d2(self) -> FloatArray:
        return self._derivatives()[2]

    @property
    def _d3(self) -> FloatArray:
        return self._derivatives()[3]

    # -- construction helpers -------------------------------------------------------------
    @classmethod
    def hold(cls, position: ArrayLike, t0: float, duration: float) -> PolySegment:
        """A constant segment: the robot standing still at ``position``."""
        p = np.asarray(position, dtype=np.float64).reshape(1, 2)
        return cls(t0, duration, p)

    # -- properties --------------------------------------------------------------------------
    @property
    def coeffs(self) -> FloatArray:
        """Read-only ``(n+1, 2)`` coefficients in powers of local time."""
        return self._coeffs

    @property
    def degree(self) -> int:
        return int(self._coeffs.shape[0] - 1)

    @property
    def t_end(self) -> float:
        return self.t0 + self.duration

    @property
    def start_position(self) -> FloatArray:
        return self._coeffs[0].copy()

    @property
    def end_position(self) -> FloatArray:
        return self.position(self.t_end)

    # -- evaluation --------------------------------------------------------------------------
    def _eval(self, coeffs: FloatArray, t: ArrayLike) -> FloatArray:
        arr, scalar = _as_time_array(t)
        out = polyval_local(coeffs, arr - self.t0)
        return out[0] if scalar else out

    @overload
    def position(self, t: float) -> FloatArray: ...
    @overload
    def position(self, t: ArrayLike) -> FloatArray: ...
    def position(self, t: ArrayLike) -> FloatArray:
        """Position [m] at absolute time(s) ``t``."""
        return self._eval(self._coeffs, t)

    def velocity(self, t: ArrayLike) -> FloatArray:
        """Velocity [m/s] at absolute time(s) ``t``."""
        return self._eval(self._d1, t)

    def acceleration(self, t: ArrayLike) -> FloatArray:
        """Acceleration [m/s^2] at absolute time(s) ``t``."""
        return self._eval(self._d2, t)

    def jerk(self, t: ArrayLike) -> FloatArray:
        """Jerk [m/s^3] at absolute time(s) ``t``."""
        return self._eval(self._d3, t)

    def sample(
        self, num: int = 50, t_start: float | None = None, t_end: float | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """``num`` evenly spaced times in ``[t_start, t_end]`` (default the whole segment) and positions."""
        a = self.t0 if t_start is None else float(t_start)
        b = self.t_end if t_end is None else float(t_end)
        ts = np.linspace(a, b, int(num))
        return ts, self.position(ts)

    def shifted(self, dt: float) -> PolySegment:
        """The same path delayed by ``dt`` seconds (``t0 + dt``)."""
        return PolySegment(self.t0 + dt, self.duration, self._coeffs)

    def __repr__(self) -> str:
        return f"PolySegment(t0={self.t0:g}, duration={self.duration:g}, degree={self.degree})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PolySegment):
            return NotImplemented
        return (
            self.t0 == other.t0
            and self.duration == other.duration
            and self._coeffs.shape == other._coeffs.shape
            and bool(np.array_equal(self._coeffs, other._coeffs))
        )

    def __hash__(self) -> int:
        return hash((self.t0, self.duration, self._coeffs.tobytes()))


class PiecewiseTrajectory:
    """The resultant trajectory: consecutive pieces ``(segment, t_start, t_end)``.

    Invariant: pieces are contiguous in time (each starts where the previous ends). The robot
    holds still at the final position for any time after :attr:`t_end` (it always ends at rest in
    this method, since every segment ends with zero velocity). Querying before :attr:`t_start`
    raises ``ValueError``.
    """

    def __init__(self, pieces: Sequence[tuple[PolySegment, float, float]] = ()) -> None:
        self._segments: list[PolySegment] = []
        self._starts: list[float] = []
        self._ends: list[float] = []
        for seg, a, b in pieces:
            self.append(seg, a, b)

    # -- building -----------------------------------------------------------------------------
    def append(
        self, segment: PolySegment, t_start: float | None = None, t_end: float | None = None
    ) -> None:
        """Append ``segment`` driven over ``[t_start, t_end]`` (defaults: the segment's own span)."""
        a = segment.t0 if t_start is None else float(t_start)
        b = segment.t_end if t_end is None else float(t_end)
        if not b >= a:
            raise ValueError(f"piece must have t_end >= t_start, got [{a}, {b}]")
        if self._ends and abs(a - self._ends[-1]) > 1e-9 * max(1.0, abs(a)):
            raise ValueError(f"piece starts at {a} but the trajectory ends at {self._ends[-1]}")
        self._segments.append(segment)
        self._starts.append(a)
        self._ends.append(b)

    def _append_trusted(self, segment: PolySegment, t_start: float, t_end: float) -> None:
        """:meth:`append` for library code that guarantees contiguity and ``t_end >= t_start``."""
        self._segments.append(segment)
        self._starts.append(t_start)
        self._ends.append(t_end)

    def cut_and_append(self, t_junction: float, segment: PolySegment) -> None:
        """Truncate the last piece at ``t_junction`` and append ``segment`` up to its end.

        This is the extension step: the current segment is driven only until the next one starts.
        If the trajectory ended before ``t_junction`` (the robot was standing), a hold piece fills
        the gap.
        """
        t_junction = float(t_junction)
        if not self._segments:
            self.append(segment, t_junction, segment.t_end)
            return
        if t_junction < self._starts[-1]:
            raise ValueError(
                f"junction time {t_junction} precedes the start of the last piece {self._starts[-1]}"
            )
        if t_junction <= self._ends[-1]:
            self._ends[-1] = t_junction
        else:
            self.append(
                PolySegment.hold(
                    self.position(self._ends[-1]), self._ends[-1], t_junction - self._ends[-1]
                ),
                self._ends[-1],
                t_junction,
            )
        t_end = segment.t_end
        if not t_end >= t_junction:
            raise ValueError(f"piece must have t_end >= t_start, got [{t_junction}, {t_end}]")
        self._append_trusted(segment, t_junction, t_end)

    # -- inspection ---------------------------------------------------------------------------
    @property
    def pieces(self) -> list[tuple[PolySegment, float, float]]:
        return list(zip(self._segments, self._starts, self._ends, strict=True))

    @property
    def segments(self) -> list[PolySegment]:
        return list(self._segments)

    def __len__(self) -> int:
        return len(self._segments)

    @property
    def t_start(self) -> float:
        if not self._segments:
            raise ValueError("empty trajectory")
        return self._starts[0]

    @property
    def t_end(self) -> float:
        if not self._segments:
            raise ValueError("empty trajectory")
        return self._ends[-1]

    # -- evaluation ---------------------------------------------------------------------------
    def _query(self, t: ArrayLike, order: int) -> FloatArray:
        if not self._segments:
            raise ValueError("empty trajectory")
        arr, scalar = _as_time_array(t)
        if np.any(arr < self._starts[0] - 1e-12):
            raise ValueError(f"time before the trajectory start {self._starts[0]}")
        starts = np.asarray(self._starts)
        idx = np.clip(np.searchsorted(starts, arr, side="right") - 1, 0, len(starts) - 1)
        out = np.empty((arr.shape[0], 2))
        end = self._ends[-1]
        for i in np.unique(idx):
            mask = idx == i
            seg = self._segments[i]
            tt = np.minimum(arr[mask], self._ends[i])
            if order == 0:
                out[mask] = seg.position(tt)
            elif order == 1:
                out[mask] = seg.velocity(tt)
            else:
                out[mask] = seg.acceleration(tt)
        if order > 0:
            out[arr > end] = 0.0  # holding still after the end
        return out[0] if scalar else out

    def position(self, t: ArrayLike) -> FloatArray:
        return self._query(t, 0)

    def velocity(self, t: ArrayLike) -> FloatArray:
        return self._query(t, 1)

    def acceleration(self, t: ArrayLike) -> FloatArray:
        return self._query(t, 2)

    def __repr__(self) -> str:
        if not self._segments:
            return "PiecewiseTrajectory(empty)"
        return f"PiecewiseTrajectory({len(self)} pieces, t=[{self.t_start:g}, {self.t_end:g}])"
