"""The paper's initial segment and Cases 1-4 replayed in paper mode (docs/method.md, "The cases")."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from trajext_gym.core import CASES, INITIAL_SEGMENT, ExtensionSolver, PaperCase, run_case
from trajext_gym.core.cases import RESTART_EQ29, RESTART_EQ31

PAPER_CASES = ["case1", "case2", "case3", "case4"]


# -- the initial segment (Eqs. 26-27) ------------------------------------------------------------


def test_initial_segment_waypoints_and_rest() -> None:
    np.testing.assert_allclose(
        INITIAL_SEGMENT.position(np.array([0.0, 2.0, 4.0])),
        [[0.0, 0.0], [0.125, 0.0], [0.4, 0.0]],
        atol=1e-15,
    )
    np.testing.assert_allclose(INITIAL_SEGMENT.velocity(np.array([0.0, 4.0])), 0.0, atol=1e-15)
    assert INITIAL_SEGMENT.t0 == 0.0 and INITIAL_SEGMENT.t_end == 4.0


def test_initial_segment_max_speed() -> None:
    # Eq. 27 by hand: x = t^3/40 - 3t^4/640, so v = 3t^2/40 - 3t^3/160 and a = 3t/20 - 9t^2/160,
    # which vanishes at t = 8/3 s, where v = 8/45 m/s (docs/method.md, "The cases", rounds it to 0.178 m/s)
    ts = np.linspace(0.0, 4.0, 4001)
    vel = INITIAL_SEGMENT.velocity(ts)
    np.testing.assert_allclose(vel[:, 0], 3 * ts**2 / 40 - 3 * ts**3 / 160, rtol=0.0, atol=1e-14)
    np.testing.assert_array_equal(vel[:, 1], 0.0)
    speed = np.linalg.norm(vel, axis=1)
    assert speed.max() <= 8.0 / 45.0 + 1e-15
    assert np.linalg.norm(INITIAL_SEGMENT.velocity(8.0 / 3.0)) == pytest.approx(
        8.0 / 45.0, abs=1e-15
    )
    # and it is a maximum of |v|: the acceleration vanishes there
    assert abs(INITIAL_SEGMENT.acceleration(8.0 / 3.0)[0]) < 1e-12


def test_restart_segments_eq29_eq31() -> None:
    for seg in (RESTART_EQ29, RESTART_EQ31):
        assert seg.t0 == 10.0 and seg.t_end == 14.0
        np.testing.assert_allclose(seg.position(10.0), [0.9, 0.0], atol=1e-15)
        np.testing.assert_allclose(seg.velocity(np.array([10.0, 14.0])), 0.0, atol=1e-14)
    np.testing.assert_allclose(RESTART_EQ29.position(14.0), [1.3, 0.0], atol=1e-14)
    np.testing.assert_allclose(RESTART_EQ31.position(14.0), [0.7, -0.1], atol=1e-14)
    # Eq. 29 is the initial shape offset by 0.9 m in x, ten seconds later
    ts = np.linspace(0.0, 4.0, 9)
    np.testing.assert_allclose(
        RESTART_EQ29.position(ts + 10.0),
        INITIAL_SEGMENT.position(ts) + np.array([0.9, 0.0]),
        atol=1e-14,
    )


# -- the cases in paper mode ----------------------------------------------------------------------


@pytest.mark.parametrize("name", PAPER_CASES)
def test_case_passes_every_designated_waypoint_on_time(name: str) -> None:
    res = run_case(name)
    case = CASES[name]
    expected = [wp for phase in case.phases for wp in phase.waypoints if wp is not None]
    np.testing.assert_array_equal(res.waypoints, np.array(expected))
    for wp, t in zip(res.waypoints, res.waypoint_times, strict=True):
        assert np.abs(res.trajectory.position(t) - wp).max() <= 1e-9
    # one decision per period: the j-th waypoint of a phase is reached at t0 + j*dt + m*dt
    dt, m = 2.0, 2
    times = [
        phase.initial.t0 + (j + 1) * dt + m * dt
        for phase in case.phases
        for j, wp in enumerate(phase.waypoints)
        if wp is not None
    ]
    np.testing.assert_allclose(res.waypoint_times, times)


@pytest.mark.parametrize("name", PAPER_CASES)
def test_case_is_continuous_at_every_junction(name: str) -> None:
    res = run_case(name)
    traj = res.trajectory
    for _, a, _ in traj.pieces[1:]:
        eps = 1e-9
        before_p, after_p = traj.position(a - eps), traj.position(a + eps)
        before_v, after_v = traj.velocity(a - eps), traj.velocity(a + eps)
        assert np.abs(after_p - before_p).max() <= 1e-8
        assert np.abs(after_v - before_v).max() <= 1e-8
    # exact check on the segments themselves: each extension starts where its predecessor is
    for prev, nxt in zip(res.segments[:-1], res.segments[1:], strict=True):
        if nxt.t0 < prev.t_end:  # an extension (restarts begin after a hold)
            assert np.abs(nxt.position(nxt.t0) - prev.position(nxt.t0)).max() <= 1e-9
            assert np.abs(nxt.velocity(nxt.t0) - prev.velocity(nxt.t0)).max() <= 1e-9


@pytest.mark.parametrize("name", PAPER_CASES)
def test_case_segments_end_at_rest_and_case_ends_where_expected(name: str) -> None:
    res = run_case(name)
    case = CASES[name]
    for seg in res.segments:
        assert np.abs(seg.velocity(seg.t_end)).max() <= 1e-9
    assert res.trajectory.t_start == pytest.approx(case.t_span[0])
    assert res.trajectory.t_end == pytest.approx(case.t_span[1])
    np.testing.assert_allclose(
        res.trajectory.position(case.t_span[1]), case.expected_end, atol=1e-9
    )
    np.testing.assert_allclose(res.trajectory.velocity(case.t_span[1]), 0.0, atol=1e-9)


@pytest.mark.parametrize("name", ["case3", "case4"])
def test_stop_and_go_holds_still_between_8_and_10(name: str) -> None:
    traj = run_case(name).trajectory
    ts = np.linspace(8.0, 10.0, 41)
    np.testing.assert_allclose(traj.position(ts), np.tile([0.9, 0.0], (41, 1)), atol=1e-9)
    np.testing.assert_allclose(traj.velocity(ts), 0.0, atol=1e-9)
    # and it was moving before the stop and after the restart
    assert np.linalg.norm(traj.velocity(7.0)) > 1e-3
    assert np.linalg.norm(traj.velocity(11.0)) > 1e-3


def test_case4_backs_up_after_the_restart() -> None:
    traj = run_case("case4").trajectory
    ts = np.linspace(10.05, 15.95, 200)
    vx = traj.velocity(ts)[:, 0]
    assert np.all(vx < 0.0)
    assert traj.position(16.0)[0] < 0.9


def test_case2_loops_as_described() -> None:
    traj = run_case("case2").trajectory
    ts = np.linspace(0.0, 18.0, 3601)
    p = traj.position(ts)
    assert p[:, 1].min() == pytest.approx(-0.26, abs=0.01)
    assert p[:, 0].max() == pytest.approx(1.16, abs=0.01)


def test_case3_variant_overshoots_and_reverses() -> None:
    res = run_case("case3-1.05")
    traj = res.trajectory
    ts = np.linspace(10.0, 16.0, 1201)
    x = traj.position(ts)[:, 0]
    assert x.max() == pytest.approx(1.30, abs=0.01)
    assert np.any(traj.velocity(ts)[:, 0] < -1e-3)  # it reverses
    np.testing.assert_allclose(traj.position(16.0), [1.05, 0.0], atol=1e-9)
    assert "[1.05, 0]" in CASES["case3"].note


@pytest.mark.parametrize("objective", ["min-acceleration", "min-jerk"])
def test_cases_replay_with_other_objectives(objective: str) -> None:
    solver = ExtensionSolver(n=6, objective=objective, continuity="C2")
    for name in PAPER_CASES:
        res = run_case(name, solver)
        for wp, t in zip(res.waypoints, res.waypoint_times, strict=True):
            assert np.abs(res.trajectory.position(t) - wp).max() <= 1e-9
        np.testing.assert_allclose(
            res.trajectory.position(CASES[name].t_span[1]), CASES[name].expected_end, atol=1e-9
        )


def test_run_case_bad_input() -> None:
    with pytest.raises(ValueError, match="unknown case 'case9'"):
        run_case("case9")
    with pytest.raises(ValueError, match=r"need m=2, dt=2\.0 s"):
        run_case("case1", ExtensionSolver(dt=1.0))
    with pytest.raises(ValueError, match="case must be a name or a PaperCase"):
        run_case(3)  # type: ignore[arg-type]
    assert isinstance(CASES["case1"], PaperCase)
    with pytest.raises(TypeError):
        CASES["new"] = CASES["case1"]  # type: ignore[index]


def test_paper_cases_example_writes_pngs(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    script = Path(__file__).resolve().parents[2] / "examples" / "paper_cases.py"
    out = subprocess.run(
        [sys.executable, str(script), "--out", str(tmp_path), "--cases", "case2", "case4"],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert out.returncode == 0, out.stderr
    for name in ("case2", "case4"):
        png = tmp_path / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bad = subprocess.run(
        [sys.executable, str(script), "--out", str(tmp_path), "--cases", "case7"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert bad.returncode != 0 and "invalid choice" in bad.stderr
