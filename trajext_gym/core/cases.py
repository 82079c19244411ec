"""The paper's worked examples (Kawabata 2016, Section 5) as data, and a replay.

* :data:`INITIAL_SEGMENT` -- Eqs. 26-27: ``x = t^3/40 - 3 t^4/640``, ``y = 0`` on ``t in [0, 4]`` s.
* Cases 1-4 (:data:`CASES`): the designated waypoints of every phase (``None`` = the designator
  returned NONE), the restart segments of Eqs. 29 and 31 (``PolySegment`` at ``t0 = 10`` s,
  coefficients in local time ``tau = t - 10``), the expected end point and time span.
* ``"case3-1.05"``: Case 3 with the literal ``[1.05, 0]`` of the text, which does not reach the
  stated end point ``[1.55, 0]`` (it overshoots to x ~ 1.30 and reverses; ``docs/method.md``,
  "The cases").

:func:`run_case` replays a case with an :class:`~trajext_gym.core.solver.ExtensionSolver` and no
restriction check: the paper's own Cases 2 and 4 exceed its curvature limit ``Cmax = 5`` while
moving (``docs/method.md``, "CheckRestrictions"), so they are unchecked replays, not check fixtures.

Timeline of a replay (Algorithm 1 with decisions every ``dt``): a phase starts with its initial
segment at ``t0``; at each decision time ``t = current.t0 + dt`` the next designated waypoint gives
``solver.next_segment(current, waypoint)``, which replaces the current segment from ``t`` on.
``None`` or the end of the phase's list stops the phase: the robot drives the current segment to
its end and holds still until the next phase's restart segment begins.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from trajext_gym.core.polynomial import PiecewiseTrajectory, PolySegment
from trajext_gym.core.solver import ExtensionSolver

__all__ = [
    "CASES",
    "INITIAL_SEGMENT",
    "CaseResult",
    "PaperCase",
    "Phase",
    "run_case",
]

FloatArray = NDArray[np.float64]
Waypoint = tuple[float, float]

#: Paper setting for every case: degree, segment length in periods, period [s].
PAPER_N, PAPER_M, PAPER_DT = 5, 2, 2.0

#: Eqs. 26-27: the initial segment, t in [0, 4] s (powers of t; t0 = 0 so local = absolute).
INITIAL_SEGMENT = PolySegment(
    0.0, 4.0, [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1 / 40, 0.0], [-3 / 640, 0.0], [0.0, 0.0]]
)

#: Eq. 29: Case 3's restart at t = 10 s, the initial shape offset by 0.9 m in x (tau = t - 10).
RESTART_EQ29 = PolySegment(
    10.0, 4.0, [[0.9, 0.0], [0.0, 0.0], [0.0, 0.0], [1 / 40, 0.0], [-3 / 640, 0.0], [0.0, 0.0]]
)

#: Eq. 31: Case 4's back-up restart at t = 10 s; reaches [0.7, -0.1] at tau = 4 s at rest.
RESTART_EQ31 = PolySegment(
    10.0,
    4.0,
    [
        [0.9, 0.0],
        [0.0, 0.0],
        [-3 / 80, 1 / 800],
        [1 / 160, -11 / 1600],
        [0.0, 1 / 800],
        [0.0, 0.0],
    ],
)


@dataclass(frozen=True)
class Phase:
    """One call of Algorithm 1: an initial (or restart) segment and its designated waypoints.

    Attributes:
        initial: the phase's first segment (absolute ``t0`` [s], coefficients in local time).
        waypoints: designated waypoints [m] in decision order; ``None`` = DesignateWaypoint
            returned NONE (the phase stops there; the end of the tuple stops it as well).
    """

    initial: PolySegment
    waypoints: tuple[Waypoint | None, ...]


@dataclass(frozen=True)
class PaperCase:
    """A worked example of Section 5.

    Attributes:
        name: key in :data:`CASES`.
        title: short description (with the paper's figure).
        phases: the phases in time order.
        expected_end: where the resultant trajectory ends [m].
        t_span: ``(t_start, t_end)`` of the resultant trajectory [s].
        note: how the data was read from the paper.
    """

    name: str
    title: str
    phases: tuple[Phase, ...]
    expected_end: Waypoint
    t_span: tuple[float, float]
    note: str = ""


_PHASE1_STOP = Phase(INITIAL_SEGMENT, ((0.65, 0.0), (0.9, 0.0), None))

_CASES = {
    "case1": PaperCase(
        "case1",
        "Case 1, forward motion (Fig. 2)",
        (
            Phase(
                INITIAL_SEGMENT,
                ((0.65, 0.1), (0.9, 0.175), (1.15, 0.2), (1.4, 0.2), (1.65, 0.2)),
            ),
        ),
        expected_end=(1.65, 0.2),
        t_span=(0.0, 14.0),
    ),
    "case2": PaperCase(
        "case2",
        "Case 2, forward motion with a loop (Fig. 3)",
        (
            Phase(
                INITIAL_SEGMENT,
                (
                    (0.6, -0.12),
                    (0.775, -0.25),
                    (1.0, -0.225),
                    (1.15, -0.04),
                    (1.125, 0.175),
                    (1.0, 0.32),
                    (0.78, 0.35),
                ),
            ),
        ),
        expected_end=(0.78, 0.35),
        t_span=(0.0, 18.0),
    ),
    "case3": PaperCase(
        "case3",
        "Case 3, stop-and-go (Fig. 4)",
        (_PHASE1_STOP, Phase(RESTART_EQ29, ((1.55, 0.0),))),
        expected_end=(1.55, 0.0),
        t_span=(0.0, 16.0),
        note=(
            "The text says both '[1.05, 0] was designated' and 'terminated at [1.55, 0]' with "
            "t in [0, 16]; only [1.55, 0] at t = 16 fits the end point. See 'case3-1.05'."
        ),
    ),
    "case3-1.05": PaperCase(
        "case3-1.05",
        "Case 3 variant with the literal [1.05, 0] waypoint",
        (_PHASE1_STOP, Phase(RESTART_EQ29, ((1.05, 0.0),))),
        expected_end=(1.05, 0.0),
        t_span=(0.0, 16.0),
        note="Overshoots to x ~ 1.30 at t = 14 s and reverses to [1.05, 0]: not the paper's figure.",
    ),
    "case4": PaperCase(
        "case4",
        "Case 4, back-up motion (Fig. 5)",
        (_PHASE1_STOP, Phase(RESTART_EQ31, ((0.67, -0.25),))),
        expected_end=(0.67, -0.25),
        t_span=(0.0, 16.0),
    ),
}

#: Read-only registry of the cases by name.
CASES: Mapping[str, PaperCase] = MappingProxyType(_CASES)


@dataclass(frozen=True)
class CaseResult:
    """A replayed case.

    Attributes:
        case: the replayed :class:`PaperCase`.
        trajectory: the resultant (driven) trajectory.
        segments: every segment in the order it was committed (initial, extensions, restarts).
        waypoints: ``(N, 2)`` designated waypoints [m] (NONE entries omitted).
        waypoint_times: ``(N,)`` times [s] at which each is reached (its segment's end).
        junctions: ``(J,)`` times [s] at which a segment replaced another or a restart began.
    """

    case: PaperCase
    trajectory: PiecewiseTrajectory
    segments: tuple[PolySegment, ...]
    waypoints: FloatArray
    waypoint_times: FloatArray
    junctions: FloatArray


def run_case(case: str | PaperCase, solver: ExtensionSolver | None = None) -> CaseResult:
    """Replay a paper case with ``solver`` (default: the paper mode ``ExtensionSolver()``).

    No restriction check is applied. The solver must use the case's ``m = 2`` and ``dt = 2`` s
    (the waypoint times are the paper's) and ``n >= 5`` (the paper's segments are stored with six
    coefficients); its objective and continuity are free. Raises
    ``ValueError`` for an unknown case name or an incompatible solver.
    """
    if isinstance(case, str):
        if case not in CASES:
            raise ValueError(f"unknown case {case!r}; expected one of {sorted(CASES)}")
        case = CASES[case]
    elif not isinstance(case, PaperCase):
        raise ValueError(f"case must be a name or a PaperCase, got {type(case).__name__}")
    if solver is None:
        solver = ExtensionSolver(PAPER_N, PAPER_M, PAPER_DT)
    if solver.m != PAPER_M or solver.dt != PAPER_DT:
        raise ValueError(
            f"the paper's cases need m={PAPER_M}, dt={PAPER_DT} s; got m={solver.m}, dt={solver.dt}"
        )
    traj = PiecewiseTrajectory()
    segments: list[PolySegment] = []
    wps: list[Waypoint] = []
    wp_times: list[float] = []
    junctions: list[float] = []
    for phase in case.phases:
        current = phase.initial
        if segments:
            junctions.append(current.t0)
        traj.cut_and_append(current.t0, current)
        segments.append(current)
        for wp in phase.waypoints:
            if wp is None:
                break
            nxt = solver.next_segment(current, wp)
            traj.cut_and_append(nxt.t0, nxt)
            junctions.append(nxt.t0)
            segments.append(nxt)
            wps.append(wp)
            wp_times.append(nxt.t_end)
            current = nxt
    return CaseResult(
        case=case,
        trajectory=traj,
        segments=tuple(segments),
        waypoints=np.array(wps, dtype=np.float64).reshape(-1, 2),
        waypoint_times=np.array(wp_times, dtype=np.float64),
        junctions=np.array(junctions, dtype=np.float64),
    )
