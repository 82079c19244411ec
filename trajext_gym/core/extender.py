"""Algorithm 1 of the paper (iterative trajectory extension) as a state machine.

See :class:`TrajectoryExtender`. Segment-local time throughout (``docs/method.md``, "Local time").
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajext_gym.core.polynomial import PiecewiseTrajectory, PolySegment
from trajext_gym.core.restrictions import BatchCheckResult, CheckResult, Restrictions
from trajext_gym.core.solver import (
    ExtensionSolver,
    _as_waypoints,  # (K, 2) -> a finite float64 array
)
from trajext_gym.core.solver import _as_xy as _waypoint_xy  # (2,) -> two finite floats

__all__ = [
    "ACCEPTED_REASONS",
    "BatchEvaluation",
    "BatchValidator",
    "Designator",
    "Evaluation",
    "ExtenderState",
    "ExtensionResult",
    "TrajectoryExtender",
    "Validator",
]

FloatArray = NDArray[np.float64]

#: the reasons (:attr:`ExtensionResult.reason`) of a decision that committed its candidate
ACCEPTED_REASONS = frozenset(("extended", "restarted"))

#: Extra acceptance test: names of the failed checks for a candidate segment (empty = ok).
Validator = Callable[[PolySegment], tuple[str, ...]]

#: A designator for :meth:`TrajectoryExtender.extend_with`: called with the attempt number
#: (0, 1, ...) and the previous attempt's :class:`Evaluation` (None on the first attempt);
#: returns a waypoint ``(2,)`` [m] or None (DesignateWaypoint returned NONE).
Designator = Callable[[int, "Evaluation | None"], "ArrayLike | None"]

_TIME_TOL = 1e-9  # s: tolerance when comparing decision times with segment times


@runtime_checkable
class BatchValidator(Protocol):
    """A validator that can also check many candidates in one call."""

    def __call__(self, segment: PolySegment) -> tuple[str, ...]: ...

    def validate_batch(
        self, coeffs: FloatArray, t0: float, duration: float
    ) -> list[tuple[str, ...]]: ...


class ExtenderState(enum.Enum):
    """Algorithm 1's state: extending every ``dt`` (EXECUTE) or stopped / stopping (STOP)."""

    EXECUTE = "execute"
    STOP = "stop"


@dataclass(frozen=True)
class Evaluation:
    """What-if result for one designated waypoint (no state change).

    Attributes:
        ok: the candidate passes the restrictions and the validator.
        segment: the candidate segment, or None when there is none (coasting to a stop).
        check: the restrictions' verdict, or None without a candidate.
        violations: failed limit names (``"speed"``, ...), then validator names (e.g.
            ``"collision"``); ``("coasting",)`` when no candidate exists yet.
    """

    ok: bool
    segment: PolySegment | None
    check: CheckResult | None
    violations: tuple[str, ...]


@dataclass(frozen=True)
class BatchEvaluation:
    """What-if results for ``K`` waypoints.

    Attributes:
        ok: ``(K,)`` bools.
        coeffs: ``(K, n+1, 2)`` candidate coefficients (local time), or None while coasting.
        t0: start time of every candidate [s]; duration: their length [s].
        check: the batched restriction verdicts, or None while coasting.
        violations: per candidate, as in :class:`Evaluation`.
    """

    ok: NDArray[np.bool_]
    coeffs: FloatArray | None
    t0: float
    duration: float
    check: BatchCheckResult | None
    violations: list[tuple[str, ...]]

    def __len__(self) -> int:
        return int(self.ok.shape[0])

    def segment(self, i: int) -> PolySegment | None:
        """Candidate ``i`` as a :class:`PolySegment` (None while coasting)."""
        if self.coeffs is None:
            return None
        return PolySegment(self.t0, self.duration, self.coeffs[i])


@dataclass(frozen=True)
class ExtensionResult:
    """Outcome of one decision (:meth:`TrajectoryExtender.extend`, ``restart``, ``extend_with``).

    Attributes:
        accepted: a new segment was committed.
        state: the state after the decision.
        segment: the committed segment (None if nothing was committed).
        evaluation: the evaluation of the last candidate tried (None for NONE / coasting).
        reason: ``"extended"``, ``"restarted"``, ``"none"`` (designator returned NONE),
            ``"rejected"`` (the candidate failed; see ``evaluation.violations``), or
            ``"coasting"`` (stopped, still driving to the stop point: no candidate possible).
        t: the decision time [s] (the junction of the committed segment, if any).
        candidates: how many waypoints were evaluated for this decision.
    """

    accepted: bool
    state: ExtenderState
    segment: PolySegment | None
    evaluation: Evaluation | None
    reason: str
    t: float
    candidates: int = 0


def _end_xy(segment: PolySegment) -> tuple[float, float]:
    """``segment.end_position`` as two floats by scalar Horner (the same float operations, in
    the same order, as :func:`~trajext_gym.core.polynomial.polyval_local`: bit-identical,
    without its array overhead)."""
    tau = (segment.t0 + segment.duration) - segment.t0
    rows = segment.coeffs.tolist()
    x, y = rows[-1]
    for cx, cy in rows[-2::-1]:
        x = x * tau + cx
        y = y * tau + cy
    return x, y


class TrajectoryExtender:
    """Algorithm 1 (iterative trajectory extension) as a state machine driven step by step.

    Args:
        solver: the :class:`ExtensionSolver` (its ``n``, ``m``, ``dt`` fix every segment).
        restrictions: the :class:`Restrictions` each candidate must meet.
        initial_segment: the phase's first segment (e.g. the paper's Eq. 27); it must last
            ``m * dt`` and have degree ``<= n``. The extender starts in EXECUTE, its first
            decision time being ``initial_segment.t0 + dt``.
        start_position: instead of an initial segment, start at rest at this ``(2,)`` position
            [m] at time ``t0`` in STOP: the first accepted waypoint is a restart from rest.
            Exactly one of ``initial_segment`` / ``start_position`` must be given.
        t0: start time [s] with ``start_position`` (ignored otherwise; use the segment's t0).
        validator: optional extra acceptance test (e.g. the world's collision sweep),
            ``validator(segment) -> tuple of failed check names``; if it also has
            ``validate_batch(coeffs (K, n+1, 2), t0, duration) -> list[tuple[str, ...]]``,
            :meth:`evaluate_batch` uses that.

    Design choices (where the paper leaves room):

    * **Checked interval**: the whole candidate segment ``[t0, t0 + m dt]``, not only the part
      that will be driven before the next junction: any accepted segment may turn out to be
      the last one and be driven to its stop point.
    * **Validator order**: the validator is called only for candidates that pass the
      restrictions (it is typically the expensive part); a candidate failing the restrictions
      reports only the restriction violations.
    * **Decision times** are spaced by ``dt``: :attr:`t` is the next decision time (the next
      junction). Every :meth:`extend` / :meth:`restart` / :meth:`extend_with` call is one
      decision and advances :attr:`t` by ``dt`` whatever the outcome.
    * **STOP**: a rejected waypoint (no candidate qualified) or ``None`` (DesignateWaypoint
      returned NONE) sets STOP: the robot drives the current segment to its end (its stop
      point, zero velocity) and holds there. While ``t`` is before that end (only possible when
      ``m > 2``) no candidate exists ("coasting"). Once at rest, a waypoint is a **restart
      from rest** (``solver.restart_segment(stop_position, wp, t)``) at the current decision
      time; it starts a new phase (``k = 0``) in EXECUTE. A rejected restart stays in STOP.
    * :meth:`restart` commits a *given* segment (the paper's Eqs. 29/31) or a waypoint's
      restart segment; it requires being at rest and the segment to start at :attr:`t`.
    * **Retry loop** (:meth:`extend_with`): a deterministic budget of ``max_candidates``
      waypoints per decision, optionally also a wall-clock ``time_budget`` (the paper's
      ``Delta tau <= Delta t``, non-deterministic, off by default).
    * **Bad input** (NaN/inf waypoint, wrong shape, wrong segment) raises ``ValueError`` and
      leaves the state unchanged.

    The driven (resultant) trajectory is :attr:`trajectory`: each segment is driven from its
    junction until the next one takes over, the last one to its end, with holds in between.
    """

    def __init__(
        self,
        solver: ExtensionSolver,
        restrictions: Restrictions,
        initial_segment: PolySegment | None = None,
        *,
        start_position: ArrayLike | None = None,
        t0: float = 0.0,
        validator: Validator | None = None,
    ) -> None:
        if not isinstance(solver, ExtensionSolver):
            raise ValueError(f"solver must be an ExtensionSolver, got {type(solver).__name__}")
        if not isinstance(restrictions, Restrictions):
            raise ValueError(
                f"restrictions must be a Restrictions, got {type(restrictions).__name__}"
            )
        if validator is not None and not callable(validator):
            raise ValueError("validator must be callable (segment -> tuple of failed names)")
        if (initial_segment is None) == (start_position is None):
            raise ValueError("give exactly one of initial_segment and start_position")
        self._solver = solver
        self._restrictions = restrictions
        self._validator = validator
        # (a runtime Protocol check costs ~7 us: done once here, not per batch)
        self._batch_validator = isinstance(validator, BatchValidator)
        self._trajectory = PiecewiseTrajectory()
        self._k = 0
        self._current: PolySegment | None
        if initial_segment is not None:
            self._check_phase_segment(initial_segment, "initial_segment")
            self._current = initial_segment
            self._trajectory.append(initial_segment)
            self._state = ExtenderState.EXECUTE
            self._t = initial_segment.t0 + solver.dt
            self._origin = initial_segment.t0
            self._set_rest(_end_xy(initial_segment))
        else:
            t0 = float(t0)
            if not math.isfinite(t0):
                raise ValueError(f"t0 must be finite, got {t0}")
            self._set_rest(_waypoint_xy(start_position, "start_position"))  # type: ignore[arg-type]
            self._current = None
            self._state = ExtenderState.STOP
            self._t = t0
            self._origin = t0

    # -- inspection ---------------------------------------------------------------------------
    @property
    def solver(self) -> ExtensionSolver:
        return self._solver

    @property
    def restrictions(self) -> Restrictions:
        return self._restrictions

    @property
    def state(self) -> ExtenderState:
        return self._state

    @property
    def t(self) -> float:
        """The next decision time [s] (the junction of the next segment)."""
        return self._t

    @property
    def k(self) -> int:
        """Number of extensions since the current phase's initial (or restart) segment."""
        return self._k

    @property
    def current_segment(self) -> PolySegment | None:
        """The last committed segment (None before the first one with ``start_position``)."""
        return self._current

    @property
    def stop_time(self) -> float:
        """When the robot is at rest if nothing more is accepted [s]: the current segment's end."""
        return self._origin if self._current is None else self._current.t_end

    @property
    def stop_position(self) -> FloatArray:
        """Where the robot comes to rest if nothing more is accepted [m] (a fresh ``(2,)``)."""
        return np.array(self._rest_xy)

    @property
    def stop_point(self) -> tuple[float, float]:
        """:attr:`stop_position` as two floats (no array; for scalar hot paths)."""
        return self._rest_xy

    def _set_rest(self, xy: tuple[float, float]) -> None:
        self._rest_xy = xy

    @property
    def at_rest(self) -> bool:
        """In STOP and the stop point is reached at the current decision time."""
        if self._state is not ExtenderState.STOP:
            return False
        cur = self._current
        return self._t >= (self._origin if cur is None else cur.t_end) - _TIME_TOL

    @property
    def trajectory(self) -> PiecewiseTrajectory:
        """The driven (resultant) trajectory so far (do not modify it)."""
        return self._trajectory

    def position(self, t: ArrayLike) -> FloatArray:
        """Planned position [m] at absolute time(s) ``t`` (holding still after the last segment)."""
        return self._query(t, 0)

    def velocity(self, t: ArrayLike) -> FloatArray:
        """Planned velocity [m/s] at absolute time(s) ``t``."""
        return self._query(t, 1)

    def _query(self, t: ArrayLike, order: int) -> FloatArray:
        if len(self._trajectory) == 0:
            arr = np.asarray(t, dtype=np.float64)
            base = np.array(self._rest_xy) if order == 0 else np.zeros(2)
            return np.broadcast_to(base, (*arr.shape, 2)).copy()
        return self._trajectory.position(t) if order == 0 else self._trajectory.velocity(t)

    def __repr__(self) -> str:
        return f"TrajectoryExtender(state={self._state.name}, t={self._t:g}, k={self._k})"

    # -- evaluation (no state change) ---------------------------------------------------------
    def _check_phase_segment(self, segment: PolySegment, what: str) -> None:
        if not isinstance(segment, PolySegment):
            raise ValueError(f"{what} must be a PolySegment, got {type(segment).__name__}")
        if segment.degree > self._solver.n:
            raise ValueError(f"{what} has degree {segment.degree} > solver degree {self._solver.n}")
        if abs(segment.duration - self._solver.duration) > _TIME_TOL * max(1.0, segment.duration):
            raise ValueError(
                f"{what} lasts {segment.duration:g} s; segments must last m*dt = "
                f"{self._solver.duration:g} s"
            )

    def _validate(self, segment: PolySegment) -> tuple[str, ...]:
        if self._validator is None:
            return ()
        return tuple(self._validator(segment))

    def _evaluate_segment(self, segment: PolySegment) -> Evaluation:
        check = self._restrictions.check(segment)
        if not check.ok:
            return Evaluation(False, segment, check, check.violations)
        failed = self._validate(segment)
        return Evaluation(not failed, segment, check, failed)

    def evaluate(self, waypoint: ArrayLike) -> Evaluation:
        """The candidate for ``waypoint`` at the current decision time and its verdict.

        No state change. Raises ``ValueError`` for a non-finite or mis-shaped waypoint.
        """
        w = _waypoint_xy(waypoint)
        if self._state is ExtenderState.EXECUTE:
            assert self._current is not None
            cand = self._solver._next_segment(self._current, *w)
        elif self.at_rest:
            cand = self._solver._restart_segment(self._rest_xy, w, self._t)
        else:
            return Evaluation(False, None, None, ("coasting",))
        return self._evaluate_segment(cand)

    def evaluate_batch(self, waypoints: ArrayLike) -> BatchEvaluation:
        """Candidates and verdicts for ``waypoints (K, 2)`` in one vectorised call; no state change."""
        w = _as_waypoints(waypoints)
        k = w.shape[0]
        duration = self._solver.duration
        if self._state is ExtenderState.EXECUTE:
            assert self._current is not None
            coeffs = self._solver.next_coeffs_batch(self._current.coeffs, w)
        elif self.at_rest:
            coeffs = self._solver.restart_coeffs_batch(self._rest_xy, w)
        else:
            return BatchEvaluation(
                np.zeros(k, dtype=bool), None, self._t, duration, None, [("coasting",)] * k
            )
        check = self._restrictions.check_batch(coeffs, duration)
        ok = check.ok.copy()
        violations = check.all_violations()
        idx = np.flatnonzero(ok)
        if self._validator is not None and idx.shape[0]:
            if self._batch_validator:
                failed = list(self._validator.validate_batch(coeffs[idx], self._t, duration))  # type: ignore[attr-defined]
                if len(failed) != idx.shape[0]:
                    raise ValueError(
                        f"validate_batch returned {len(failed)} results for {idx.shape[0]} candidates"
                    )
            else:
                failed = [self._validate(PolySegment(self._t, duration, coeffs[i])) for i in idx]
            for i, f in zip(idx, failed, strict=True):
                f = tuple(f)
                if f:
                    ok[i] = False
                    violations[i] = f
        return BatchEvaluation(ok, coeffs, self._t, duration, check, violations)

    # -- decisions (state changes) ------------------------------------------------------------
    def _commit(
        self, segment: PolySegment, restart: bool, rest_xy: tuple[float, float] | None = None
    ) -> None:
        tr = self._trajectory
        t_j = float(segment.t0)
        x, y = self._rest_xy
        if len(tr) == 0:
            if t_j > self._origin + _TIME_TOL:
                org = self._origin
                tr._append_trusted(PolySegment._trusted_hold(x, y, org, t_j - org), org, t_j)
        else:
            end = tr.t_end
            if t_j > end:
                # standing since the last piece ended: hold at the rest point until the junction
                # (what ``cut_and_append`` would insert, without its trajectory query: the last
                # piece is the previous segment up to its own end, where the robot rests)
                tr._append_trusted(PolySegment._trusted_hold(x, y, end, t_j - end), end, t_j)
        tr.cut_and_append(t_j, segment)
        self._current = segment
        self._rest_xy = _end_xy(segment) if rest_xy is None else rest_xy
        self._state = ExtenderState.EXECUTE
        self._k = 0 if restart else self._k + 1

    def _decide(self, evaluation: Evaluation | None, candidates: int) -> ExtensionResult:
        """Apply one decision at ``self._t`` and advance the decision time by ``dt``."""
        t = self._t
        if evaluation is None:
            reason = self._apply(None, accepted=False)
        elif evaluation.segment is None:
            reason = self._apply(None, accepted=False, coasting=True)
        else:
            reason = self._apply(evaluation.segment, accepted=evaluation.ok)
        accepted = reason in ACCEPTED_REASONS
        seg = evaluation.segment if evaluation is not None and accepted else None
        return ExtensionResult(accepted, self._state, seg, evaluation, reason, t, candidates)

    def _apply(
        self,
        candidate: PolySegment | None,
        accepted: bool,
        coasting: bool = False,
        rest_xy: tuple[float, float] | None = None,
    ) -> str:
        """Algorithm 1's state change for one decision at ``self._t``; returns its reason.

        ``coasting``: no candidate existed (STOP, before the stop point); nothing changes.
        ``candidate`` None otherwise: NONE, STOP. A candidate is committed if ``accepted``
        (EXECUTE; a restart from rest when it was not executing), else rejected (STOP). The
        decision time advances by ``dt`` in every case. The one implementation of the
        transition, for :meth:`_decide` and for a caller that evaluated its candidate itself
        (the environment's compiled step), which must pass exactly what :meth:`evaluate` would
        have found; such a caller may pass the accepted candidate's end point as ``rest_xy``
        (bit for bit ``_end_xy(candidate)``), which the commit would compute otherwise.
        """
        was_executing = self._state is ExtenderState.EXECUTE
        if coasting:
            reason = "coasting"
        elif candidate is None:
            self._state = ExtenderState.STOP
            reason = "none"
        elif accepted:
            self._commit(candidate, restart=not was_executing, rest_xy=rest_xy)
            reason = "extended" if was_executing else "restarted"
        else:
            self._state = ExtenderState.STOP
            reason = "rejected"
        self._t = self._t + self._solver.dt
        return reason

    def extend(self, waypoint: ArrayLike | None) -> ExtensionResult:
        """One decision: extend with ``waypoint`` (or restart from rest when stopped).

        ``None`` means DesignateWaypoint returned NONE: STOP (the robot drives the current
        segment to its stop point). A rejected waypoint also means STOP. Advances :attr:`t` by
        ``dt`` in all cases. Bad input raises ``ValueError`` with the state unchanged.
        """
        if waypoint is None:
            return self._decide(None, 0)
        ev = self.evaluate(waypoint)
        return self._decide(ev, 1 if ev.segment is not None else 0)

    def extend_with(
        self,
        designator: Designator,
        max_candidates: int = 8,
        time_budget: float | None = None,
    ) -> ExtensionResult:
        """Algorithm 1's retry loop for one decision.

        Asks ``designator(attempt, previous_evaluation)`` for up to ``max_candidates`` waypoints
        (and, if ``time_budget`` [s] is given, stops asking once that much wall-clock time has
        passed) and commits the first accepted one. ``None`` from the designator means NONE
        (STOP). If no candidate qualifies, STOP. While coasting to a stop the designator is not
        called. A bad waypoint from the designator raises ``ValueError`` with the state unchanged.
        """
        if isinstance(max_candidates, bool) or not isinstance(max_candidates, (int, np.integer)):
            raise ValueError(f"max_candidates must be an int, got {max_candidates!r}")
        if max_candidates < 1:
            raise ValueError(f"max_candidates must be >= 1, got {max_candidates}")
        if time_budget is not None and not (math.isfinite(time_budget) and time_budget > 0.0):
            raise ValueError(f"time_budget must be finite and > 0 [s], got {time_budget!r}")
        if self._state is ExtenderState.STOP and not self.at_rest:
            return self._decide(Evaluation(False, None, None, ("coasting",)), 0)
        start = time.perf_counter()
        last: Evaluation | None = None
        for attempt in range(int(max_candidates)):
            wp = designator(attempt, last)
            if wp is None:
                return self._decide(None, attempt)
            last = self.evaluate(wp)
            if last.ok:
                break
            if time_budget is not None and time.perf_counter() - start > time_budget:
                break
        assert last is not None
        return self._decide(last, attempt + 1)

    def restart(self, segment_or_waypoint: PolySegment | ArrayLike) -> ExtensionResult:
        """Explicit restart at the current decision time, from rest.

        With a :class:`PolySegment` (e.g. the paper's Eq. 29 or 31 restart segment), it must
        start at :attr:`t` at the stop position with zero velocity and last ``m * dt``; it is
        checked like any candidate. With a waypoint ``(2,)``, the solver's restart segment is
        used. Requires being at rest (:attr:`at_rest`), else ``ValueError``. Advances :attr:`t`.
        """
        if not self.at_rest:
            raise ValueError(
                f"restart needs the robot at rest (state {self._state.name}, t={self._t:g}, "
                f"stop time {self.stop_time:g})"
            )
        if isinstance(segment_or_waypoint, PolySegment):
            seg = segment_or_waypoint
            self._check_phase_segment(seg, "restart segment")
            if abs(seg.t0 - self._t) > _TIME_TOL * max(1.0, abs(self._t)):
                raise ValueError(
                    f"restart segment starts at {seg.t0:g} s, the decision time is {self._t:g} s"
                )
            p0 = seg.position(seg.t0)
            if not np.allclose(p0, self._rest_xy, rtol=0.0, atol=1e-9):
                raise ValueError(
                    f"restart segment starts at {p0.tolist()}, the robot rests at "
                    f"{list(self._rest_xy)}"
                )
            if not np.allclose(seg.velocity(seg.t0), 0.0, rtol=0.0, atol=1e-9):
                raise ValueError("restart segment must start with zero velocity")
            ev = self._evaluate_segment(seg)
        else:
            ev = self.evaluate(segment_or_waypoint)
        return self._decide(ev, 1)
