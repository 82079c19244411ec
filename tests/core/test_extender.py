"""Tests of the TrajectoryExtender (Algorithm 1 as a state machine)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from trajext_gym.core import cases
from trajext_gym.core.extender import (
    Evaluation,
    ExtenderState,
    TrajectoryExtender,
)
from trajext_gym.core.polynomial import PolySegment
from trajext_gym.core.restrictions import Restrictions
from trajext_gym.core.solver import ExtensionSolver

# The paper's own cases are unchecked replays (docs/method.md, "CheckRestrictions": Cases 2 and 4 exceed c_max while
# moving), so the replays use generous limits; the rejection tests use the paper's limits.
LOOSE = Restrictions(v_max=10.0, c_max=None)


def _paper_extender(restrictions: Restrictions = LOOSE, **kw: object) -> TrajectoryExtender:
    return TrajectoryExtender(ExtensionSolver(), restrictions, cases.INITIAL_SEGMENT, **kw)  # type: ignore[arg-type]


def _snapshot(ex: TrajectoryExtender) -> tuple[object, ...]:
    return (
        ex.state,
        ex.t,
        ex.k,
        ex.current_segment,
        ex.stop_time,
        tuple(ex.stop_position),
        tuple((s, a, b) for s, a, b in ex.trajectory.pieces),
    )


# -- the paper's Case 3 ---------------------------------------------------------------------------
def test_case3_replay_stop_and_go() -> None:
    ex = _paper_extender()
    r1 = ex.extend([0.65, 0.0])
    r2 = ex.extend([0.9, 0.0])
    assert r1.accepted and r2.accepted and r1.reason == "extended"
    assert (r1.t, r2.t) == (2.0, 4.0)
    r3 = ex.extend(None)  # DesignateWaypoint returned NONE at t = 6
    assert r3.reason == "none" and not r3.accepted
    assert ex.state is ExtenderState.STOP
    assert ex.stop_time == pytest.approx(8.0)
    np.testing.assert_allclose(ex.stop_position, [0.9, 0.0], atol=1e-12)
    ex.extend(None)  # t = 8: at rest, nothing designated: hold
    assert ex.at_rest and ex.t == pytest.approx(10.0)
    r5 = ex.restart(cases.RESTART_EQ29)
    assert r5.accepted and r5.reason == "restarted" and ex.k == 0
    assert ex.state is ExtenderState.EXECUTE
    r6 = ex.extend([1.55, 0.0])
    assert r6.accepted and ex.k == 1
    ex.extend(None)

    traj = ex.trajectory
    assert traj.t_start == 0.0 and traj.t_end == pytest.approx(16.0)
    # hold at [0.9, 0] with zero velocity for t in [8, 10]
    hold = np.linspace(8.0, 10.0, 21)
    np.testing.assert_allclose(traj.position(hold), np.tile([0.9, 0.0], (21, 1)), atol=1e-12)
    np.testing.assert_allclose(traj.velocity(hold), 0.0, atol=1e-12)
    # Eq. 29 is driven on [10, 12]: the initial shape offset by 0.9 m
    tau = np.linspace(0.0, 2.0, 11)
    np.testing.assert_allclose(
        traj.position(10.0 + tau)[:, 0], 0.9 + tau**3 / 40 - 3 * tau**4 / 640, atol=1e-12
    )
    np.testing.assert_allclose(traj.position(16.0), [1.55, 0.0], atol=1e-9)
    np.testing.assert_allclose(traj.velocity(16.0), [0.0, 0.0], atol=1e-9)
    # the designated waypoints are passed at their times
    np.testing.assert_allclose(
        traj.position(np.array([6.0, 8.0])), [[0.65, 0.0], [0.9, 0.0]], atol=1e-9
    )
    # and it is exactly the cases module's replay
    ts = np.linspace(0.0, 18.0, 361)
    ref = cases.run_case("case3").trajectory
    np.testing.assert_allclose(traj.position(ts), ref.position(ts), atol=1e-12)


def test_case1_with_paper_limits_is_accepted_throughout() -> None:
    # Case 1 meets the paper's limits under the practical rule (docs/method.md, "CheckRestrictions")
    ex = _paper_extender(Restrictions())
    for wp in cases.CASES["case1"].phases[0].waypoints:
        res = ex.extend(wp)
        assert res.accepted, res.evaluation
    ex.extend(None)
    np.testing.assert_allclose(ex.trajectory.position(14.0), [1.65, 0.2], atol=1e-9)


# -- rejection, STOP and restart from rest --------------------------------------------------------
def test_rejection_stops_at_rest_and_a_later_waypoint_restarts_from_rest() -> None:
    ex = _paper_extender(Restrictions())
    assert ex.extend([0.65, 0.0]).accepted
    current = ex.current_segment
    assert current is not None
    res = ex.extend([5.0, 0.0])  # far too far for v_max = 0.4 m/s in 4 s
    assert not res.accepted and res.reason == "rejected"
    assert res.evaluation is not None and "speed" in res.evaluation.violations
    assert ex.state is ExtenderState.STOP
    # the robot drives the current segment to its stop point and holds with zero velocity
    assert ex.stop_time == pytest.approx(current.t_end)
    stop_point = current.end_position
    np.testing.assert_allclose(ex.velocity(current.t_end), 0.0, atol=1e-12)
    np.testing.assert_allclose(ex.position(current.t_end + 1.0), stop_point, atol=1e-12)
    np.testing.assert_allclose(ex.velocity(current.t_end + 1.0), 0.0, atol=1e-12)
    # m = 2: at the next decision the robot is at rest; a waypoint is a restart from rest
    assert ex.at_rest and ex.t == pytest.approx(current.t_end)
    ex.extend(None)  # hold one more period
    t_restart = ex.t
    res = ex.extend(stop_point + np.array([0.3, 0.1]))
    assert res.accepted and res.reason == "restarted"
    assert ex.state is ExtenderState.EXECUTE and ex.k == 0
    seg = res.segment
    assert seg is not None and seg.t0 == pytest.approx(t_restart)
    np.testing.assert_allclose(seg.velocity(t_restart), 0.0, atol=1e-12)
    np.testing.assert_allclose(seg.position(t_restart), stop_point, atol=1e-12)
    # the driven trajectory is continuous and at rest through the hold and the restart
    ts = np.array([t_restart - 1e-9, t_restart, t_restart + 1e-9])
    np.testing.assert_allclose(ex.position(ts), np.tile(stop_point, (3, 1)), atol=1e-9)
    np.testing.assert_allclose(ex.velocity(t_restart), 0.0, atol=1e-12)
    np.testing.assert_allclose(
        ex.position(t_restart + 4.0), stop_point + np.array([0.3, 0.1]), atol=1e-9
    )


def test_coasting_when_m_is_three() -> None:
    solver = ExtensionSolver(n=6, m=3, dt=1.0)
    start = solver.restart_segment([0.0, 0.0], [0.3, 0.0], 0.0)
    ex = TrajectoryExtender(solver, Restrictions(), start)
    assert ex.extend(None).reason == "none"  # t = 1 -> STOP, the segment ends at t = 3
    assert not ex.at_rest
    ev = ex.evaluate([0.5, 0.0])
    assert not ev.ok and ev.segment is None and ev.violations == ("coasting",)
    assert ex.evaluate_batch(np.zeros((3, 2))).violations == [("coasting",)] * 3
    res = ex.extend([0.5, 0.0])  # t = 2: still coasting
    assert res.reason == "coasting" and not res.accepted
    assert ex.at_rest and ex.t == pytest.approx(3.0)
    assert ex.extend([0.5, 0.0]).reason == "restarted"


def test_validator_rejection_works_like_a_restriction_rejection() -> None:
    calls: list[PolySegment] = []

    def no_left_half(seg: PolySegment) -> tuple[str, ...]:
        calls.append(seg)
        return ("collision",) if seg.end_position[1] > 0.05 else ()

    ex = _paper_extender(Restrictions(), validator=no_left_half)
    assert ex.extend([0.65, 0.0]).accepted
    res = ex.extend([0.9, 0.1])
    assert not res.accepted and res.reason == "rejected"
    assert res.evaluation is not None and res.evaluation.violations == ("collision",)
    assert ex.state is ExtenderState.STOP
    # a candidate failing the restrictions never reaches the validator
    n_calls = len(calls)
    ex2 = _paper_extender(Restrictions(), validator=no_left_half)
    far = ex2.evaluate([5.0, 0.2])  # fails the speed limit and would fail the validator too
    assert "speed" in far.violations and "collision" not in far.violations
    assert len(calls) == n_calls


class _BatchValidator:
    def __init__(self) -> None:
        self.batch_calls = 0

    def __call__(self, seg: PolySegment) -> tuple[str, ...]:
        return ("collision",) if seg.end_position[1] > 0.05 else ()

    def validate_batch(
        self, coeffs: np.ndarray, t0: float, duration: float
    ) -> list[tuple[str, ...]]:
        self.batch_calls += 1
        return [self(PolySegment(t0, duration, c)) for c in coeffs]


@pytest.mark.parametrize("batched", [False, True])
def test_evaluate_batch_matches_evaluate(batched: bool) -> None:
    validator = _BatchValidator()
    ex = _paper_extender(Restrictions(), validator=validator if batched else validator.__call__)
    ex.extend([0.65, 0.0])
    rng = np.random.default_rng(3)
    wps = np.array([0.9, 0.0]) + rng.uniform(-0.4, 0.4, size=(24, 2))
    before = _snapshot(ex)
    batch = ex.evaluate_batch(wps)
    assert _snapshot(ex) == before
    assert batch.ok.dtype == bool and len(batch) == 24
    kinds = {v for viol in batch.violations for v in viol}
    assert "collision" in kinds and batch.ok.any()
    for i, wp in enumerate(wps):
        single = ex.evaluate(wp)
        assert single.ok == bool(batch.ok[i])
        assert single.violations == batch.violations[i]
        seg = batch.segment(i)
        assert seg is not None and single.segment is not None
        np.testing.assert_allclose(seg.coeffs, single.segment.coeffs, atol=1e-14)
    assert validator.batch_calls == (1 if batched else 0)


def test_evaluate_does_not_change_state() -> None:
    ex = _paper_extender(Restrictions())
    ex.extend([0.65, 0.0])
    before = _snapshot(ex)
    ev = ex.evaluate([0.9, 0.05])
    ex.evaluate([5.0, 0.0])
    ex.evaluate_batch(np.array([[0.9, 0.0], [4.0, 4.0]]))
    assert isinstance(ev, Evaluation) and ev.ok
    assert _snapshot(ex) == before
    # and committing the evaluated waypoint gives the evaluated segment
    res = ex.extend([0.9, 0.05])
    assert res.segment == ev.segment


@pytest.mark.parametrize(
    "bad",
    [
        [np.nan, 0.0],
        [0.0, np.inf],
        [1.0, 2.0, 3.0],
        [[1.0, 2.0]],
        "ab",
        (math.nan, 0.0),  # tuples of two Python floats take a shortcut: still checked
        (0.0, -math.inf),
    ],
)
def test_bad_waypoint_raises_and_leaves_state_unchanged(bad: object) -> None:
    ex = _paper_extender(Restrictions())
    ex.extend([0.65, 0.0])
    before = _snapshot(ex)
    with pytest.raises(ValueError):
        ex.extend(bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        ex.evaluate(bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        ex.extend_with(lambda i, last: bad, max_candidates=3)  # type: ignore[arg-type,return-value]
    assert _snapshot(ex) == before
    with pytest.raises(ValueError, match="shape"):
        ex.evaluate_batch(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="finite"):
        ex.evaluate_batch(np.array([[0.0, np.nan]]))
    assert _snapshot(ex) == before


def test_bad_restart_raises_and_leaves_state_unchanged() -> None:
    ex = _paper_extender()
    with pytest.raises(ValueError, match="rest"):
        ex.restart(cases.RESTART_EQ29)  # still executing
    ex.extend([0.65, 0.0])
    ex.extend([0.9, 0.0])
    ex.extend(None)
    before = _snapshot(ex)
    with pytest.raises(ValueError, match="starts at"):
        ex.restart(cases.RESTART_EQ29)  # t = 8, Eq. 29 starts at 10
    with pytest.raises(ValueError, match="rests at"):  # right time, wrong place
        ex.restart(PolySegment(8.0, 4.0, cases.INITIAL_SEGMENT.coeffs))
    moving = np.array(cases.RESTART_EQ29.coeffs)
    moving[1] = [0.1, 0.0]
    with pytest.raises(ValueError, match="zero velocity"):
        ex.restart(PolySegment(8.0, 4.0, moving))
    assert _snapshot(ex) == before


def test_constructor_validation() -> None:
    solver = ExtensionSolver()
    with pytest.raises(ValueError, match="exactly one"):
        TrajectoryExtender(solver, Restrictions())
    with pytest.raises(ValueError, match="exactly one"):
        TrajectoryExtender(solver, Restrictions(), cases.INITIAL_SEGMENT, start_position=[0, 0])
    with pytest.raises(ValueError, match="lasts"):
        TrajectoryExtender(solver, Restrictions(), PolySegment(0.0, 3.0, np.zeros((6, 2))))
    with pytest.raises(ValueError, match="start_position"):
        TrajectoryExtender(solver, Restrictions(), start_position=[np.nan, 0.0])


def test_start_at_rest_from_a_position() -> None:
    ex = TrajectoryExtender(ExtensionSolver(), Restrictions(), start_position=[1.0, 2.0], t0=3.0)
    assert ex.state is ExtenderState.STOP and ex.at_rest and len(ex.trajectory) == 0
    np.testing.assert_allclose(ex.position(3.0), [1.0, 2.0])
    ex.extend(None)
    res = ex.extend([1.3, 2.1])  # restart from rest at t = 5
    assert res.accepted and res.segment is not None and res.segment.t0 == pytest.approx(5.0)
    np.testing.assert_allclose(ex.position(np.array([3.0, 4.0, 5.0])), [[1.0, 2.0]] * 3, atol=1e-12)
    np.testing.assert_allclose(ex.position(9.0), [1.3, 2.1], atol=1e-9)


# -- the retry loop --------------------------------------------------------------------------------
def test_extend_with_commits_the_first_accepted_candidate() -> None:
    ex = _paper_extender(Restrictions())
    proposals = [[5.0, 0.0], [4.0, 0.0], [0.65, 0.0], [0.7, 0.0]]
    asked: list[int] = []

    def designator(attempt: int, last: Evaluation | None) -> list[float]:
        asked.append(attempt)
        assert (last is None) == (attempt == 0)
        if last is not None:
            assert not last.ok
        return proposals[attempt]

    res = ex.extend_with(designator, max_candidates=4)
    assert res.accepted and res.candidates == 3 and asked == [0, 1, 2]
    assert res.segment == ex.solver.next_segment(cases.INITIAL_SEGMENT, [0.65, 0.0])


def test_extend_with_budget_exhausted_means_stop() -> None:
    ex = _paper_extender(Restrictions())
    res = ex.extend_with(lambda i, last: [5.0 + i, 0.0], max_candidates=3)
    assert not res.accepted and res.reason == "rejected" and res.candidates == 3
    assert ex.state is ExtenderState.STOP and ex.t == pytest.approx(4.0)
    ex2 = _paper_extender(Restrictions())
    res2 = ex2.extend_with(lambda i, last: None, max_candidates=3)
    assert res2.reason == "none" and ex2.state is ExtenderState.STOP
    # a wall-clock budget only ever shortens the loop
    ex3 = _paper_extender(Restrictions())
    res3 = ex3.extend_with(lambda i, last: [5.0, 0.0], max_candidates=5, time_budget=1e-12)
    assert res3.candidates == 1 and not res3.accepted
    with pytest.raises(ValueError, match="max_candidates"):
        ex3.extend_with(lambda i, last: None, max_candidates=0)
    with pytest.raises(ValueError, match="time_budget"):
        ex3.extend_with(lambda i, last: None, time_budget=-1.0)


# -- long random chains --------------------------------------------------------------------------
@given(
    st.lists(
        st.one_of(
            st.none(),
            st.tuples(st.floats(-0.35, 0.6), st.floats(-0.35, 0.35)),
        ),
        min_size=1,
        max_size=40,
    )
)
def test_random_chains_keep_the_trajectory_c1(steps: list[tuple[float, float] | None]) -> None:
    ex = _paper_extender(Restrictions(v_max=0.5, c_max=8.0))
    times = []
    for step in steps:
        # waypoints relative to where the robot would stop, so that both verdicts occur
        wp = None if step is None else ex.stop_position + np.asarray(step)
        t_before = ex.t
        res = ex.extend(wp)
        assert ex.t == pytest.approx(t_before + 2.0)
        if res.accepted:
            times.append(res.t)
    traj = ex.trajectory
    junctions = [a for _, a, _ in traj.pieces[1:]]
    for tj in junctions:
        eps = 1e-9
        np.testing.assert_allclose(traj.position(tj - eps), traj.position(tj + eps), atol=1e-8)
        np.testing.assert_allclose(traj.velocity(tj - eps), traj.velocity(tj + eps), atol=1e-8)
    # every committed piece passes the restrictions on the part that is driven
    for seg, a, b in traj.pieces:
        if b > a and seg.degree > 0:
            assert ex.restrictions.check(seg).ok
    assert all(t in junctions or t == 0.0 for t in times)


def test_results_are_the_documented_frozen_dataclasses_and_stop_point_is_the_stop_position() -> (
    None
):
    """Results equal, print and freeze like the documented dataclasses; ``stop_point`` is
    ``stop_position``, the committed segment's end point bit for bit."""
    import dataclasses

    from trajext_gym.core.extender import ExtensionResult

    ex = _paper_extender(Restrictions())
    reasons = []
    for wp in ([0.65, 0.0], [5.0, 0.0], [0.7, 0.1]):
        res = ex.extend(wp)
        reasons.append(res.reason)
        fields = {f.name: getattr(res, f.name) for f in dataclasses.fields(ExtensionResult)}
        assert res == ExtensionResult(**fields) and repr(res) == repr(ExtensionResult(**fields))
        ev = res.evaluation
        assert ev is not None
        rebuilt = Evaluation(ev.ok, ev.segment, ev.check, ev.violations)
        assert ev == rebuilt and repr(ev) == repr(rebuilt)
        with pytest.raises(dataclasses.FrozenInstanceError):
            res.accepted = not res.accepted  # type: ignore[misc]
        with pytest.raises(dataclasses.FrozenInstanceError):
            ev.ok = not ev.ok  # type: ignore[misc]
        x, y = ex.stop_point
        assert type(x) is float and type(y) is float
        assert np.array([x, y]).tobytes() == ex.stop_position.tobytes()
        seg = ex.current_segment
        assert seg is not None and ex.stop_position.tobytes() == seg.end_position.tobytes()
    assert reasons == ["extended", "rejected", "restarted"]
