"""The leader yields to the robot: it never steps closer than the yield reach, waits, replans."""

import itertools
from collections.abc import Callable
from typing import Any

import numpy as np
import pymunk
import pytest

from trajext_gym.world import World
from trajext_gym.world.obstacles import CAT_OBSTACLE, CAT_WALL, thick_segment_query

SCENE = pymunk.ShapeFilter(mask=CAT_OBSTACLE | CAT_WALL)
ONE_HOT = {"walk": (1.0, 0.0, 0.0), "stop_and_go": (0.0, 1.0, 0.0), "reversal": (0.0, 0.0, 1.0)}
MODELS = list(ONE_HOT)

# robot_path as a function of the substep times (n,) -> (n, 2)
RobotFn = Callable[[np.ndarray], np.ndarray]


def _world(model: str | None, level: int, seed: int, **kw: float) -> World:
    extra = (
        {} if model is None else {"leader_model_probs": ONE_HOT[model], "leader_mix": "per_episode"}
    )
    world = World(level=level, **extra, **kw)
    world.reset(np.random.default_rng(seed))
    return world


def _run(
    world: World, robot: RobotFn | None, steps: int, duration: float = 2.0
) -> dict[str, np.ndarray]:
    """Advance ``steps`` times; record times, positions, the robot and per-advance flags."""
    times, pos, rob, yielding, standing, waited = (
        [np.array([0.0])],
        [world.leader.position[None, :]],
        [],
        [],
        [],
        [],
    )
    for _ in range(steps):
        path = None
        if robot is not None:
            path = robot(world.leader_times(duration))
        t, p = world.step_leader(duration, robot_path=path)
        times.append(t)
        pos.append(p)
        rob.append(path if path is not None else np.full((t.shape[0], 2), np.nan))
        yielding.append(world.leader.is_yielding)
        standing.append(world.leader.is_standing)
        waited.append(world.leader.waited)
    return {
        "t": np.concatenate(times),
        "p": np.concatenate(pos),
        "robot": np.concatenate(rob),
        "yielding": np.array(yielding),
        "standing": np.array(standing),
        "waited": np.array(waited),
    }


def _plan(model: str | None, level: int, seed: int, seconds: float) -> np.ndarray:
    """The leader's positions without a robot, on the substep grid from t = 0 (row 0 = start)."""
    world = _world(model, level, seed)
    return _run(world, None, round(seconds / 2.0))["p"]


def _assert_yield_rule(run: dict[str, np.ndarray], reach: float) -> int:
    """At every substep the leader either ends outside ``reach`` of the robot or did not get closer.

    Returns the number of substeps that ended within reach (so a test can check it was exercised).
    """
    p, r = run["p"], run["robot"]
    d_new = np.linalg.norm(p[1:] - r, axis=1)
    d_old = np.linalg.norm(p[:-1] - r, axis=1)
    bad = (d_new < reach - 1e-12) & (d_new < d_old - 1e-12)
    assert not bad.any(), (
        f"the leader stepped closer within reach at substeps {np.flatnonzero(bad)[:5]}"
    )
    return int(np.sum(d_new < reach))


def _assert_clean_walk(world: World, run: dict[str, np.ndarray]) -> None:
    """In the arena, clear of every obstacle between substeps, never faster than the max speed."""
    cfg = world.config
    pos, times = run["p"], run["t"]
    w, h = world.arena
    r = cfg.leader_radius
    assert np.all(pos >= r) and np.all(pos[:, 0] <= w - r) and np.all(pos[:, 1] <= h - r)
    space = world.space
    for a, b in itertools.pairwise(pos):
        assert thick_segment_query(space, tuple(a), tuple(b), r, SCENE) is None
    speeds = np.linalg.norm(np.diff(pos, axis=0), axis=1) / np.diff(times)
    assert speeds.max() <= cfg.leader_speed_max * (1 + 1e-9)


def _blocking_point(plan: np.ndarray, reach: float) -> np.ndarray:
    """A point on the leader's planned path, >= 4 s ahead and clearly outside reach of the start."""
    start = plan[0]
    for k in range(40, plan.shape[0]):
        if np.linalg.norm(plan[k] - start) > reach + 0.3:
            return plan[k]
    raise AssertionError("the planned path never leaves the start area")  # pragma: no cover


@pytest.mark.parametrize("model", MODELS)
def test_standing_robot_in_the_path_stops_the_leader_at_the_margin(model: str) -> None:
    for seed in range(2):
        plan = _plan(model, 1, seed, 20.0)
        world = _world(model, 1, seed, leader_yield_patience=1e6)  # never replans
        cfg = world.config
        reach = cfg.robot_radius + cfg.leader_radius + cfg.leader_yield_margin
        assert world.leader.yield_reach == pytest.approx(reach)
        robot = _blocking_point(plan, reach)
        run = _run(world, lambda t, robot=robot: np.tile(robot, (t.shape[0], 1)), 100)  # 200 s
        d = np.linalg.norm(run["p"] - robot, axis=1)
        assert d.min() >= reach - 1e-12  # never inside the margin
        # it walked up to the margin (within one substep of walking) and was held there
        assert d.min() <= reach + cfg.leader_speed_max * cfg.leader_substep + 1e-9
        assert run["yielding"][-20:].all() and run["standing"][-20:].all()
        np.testing.assert_array_equal(world.leader.velocity, [0.0, 0.0])
        assert np.ptp(run["p"][-200:], axis=0).max() == 0.0  # held still for the last 20 s
        _assert_clean_walk(world, run)


@pytest.mark.parametrize("model", MODELS)
def test_after_the_patience_the_leader_replans_away(model: str) -> None:
    for seed in range(2):
        plan = _plan(model, 0, seed, 20.0)
        world = _world(model, 0, seed)
        cfg = world.config
        sub = cfg.leader_substep
        reach = world.leader.yield_reach
        robot = _blocking_point(plan, reach)
        run = _run(
            world, lambda t, robot=robot: np.tile(robot, (t.shape[0], 1)), 1200, duration=sub
        )  # 120 s
        _assert_yield_rule(run, reach)
        d = np.linalg.norm(run["p"][1:] - robot, axis=1)
        assert d.min() >= reach - 1e-12
        waited = run["waited"]
        assert run["yielding"].any()
        # waits never exceed the patience (one substep of rounding)
        assert waited.max() <= cfg.leader_yield_patience + sub + 1e-9
        assert waited.max() >= cfg.leader_yield_patience - sub - 1e-9  # it waited the full patience
        first = int(np.flatnonzero(run["yielding"])[0])
        end = first + int(
            np.flatnonzero(~run["yielding"][first:])[0]
        )  # first substep walking again
        assert (end - first) * sub <= cfg.leader_yield_patience + sub + 1e-9
        # it then walks away from the robot: 3 s later it is clearly farther than the margin
        assert d[end + 30] > reach + 0.2
        _assert_clean_walk(world, run)


@pytest.mark.parametrize("model", MODELS)
def test_stopped_follower_is_not_walked_into(model: str) -> None:
    """The robot follows 2 s behind the leader on its path, then stops: reversals must not hit it."""
    for seed in range(2):
        plan = _plan(model, 1, seed, 300.0)

        def robot(t: np.ndarray, plan: np.ndarray = plan) -> np.ndarray:
            # 20 substeps (2 s) behind the leader's plan, standing still from 22 s on
            k = np.clip(np.rint(t / 0.1).astype(int) - 20, 0, 200)
            return plan[k]

        world = _world(model, 1, seed)
        run = _run(world, robot, 150)
        assert _assert_yield_rule(run, world.leader.yield_reach) > 0
        contact = (
            np.linalg.norm(run["p"][1:] - run["robot"], axis=1)
            <= world.config.robot_radius + world.config.leader_radius
        )
        assert not contact[300:].any()  # once the robot stands (after 22 s + margin), never touched
        _assert_clean_walk(world, run)


@pytest.mark.parametrize("seed", [1, 4])
def test_robot_moving_away_does_not_block(seed: int) -> None:
    """A robot 1 s behind the leader on its own path is within reach but is always walked away from."""
    plan = _plan("walk", 0, seed, 60.0)
    lag = 10

    def robot(t: np.ndarray) -> np.ndarray:
        return plan[np.maximum(np.rint(t / 0.1).astype(int) - lag, 0)]

    world = _world("walk", 0, seed)
    reach = world.leader.yield_reach
    # precondition, from the plan alone: every planned move ends outside reach or farther away
    # (true for these seeds; a sharp turn would bring the leader back towards its follower)
    r = robot(0.1 * np.arange(1, plan.shape[0]))
    d_new = np.linalg.norm(plan[1:] - r, axis=1)
    d_old = np.linalg.norm(plan[:-1] - r, axis=1)
    assert np.all((d_new >= reach) | (d_new >= d_old))
    assert np.sum(d_new < reach) > 100  # it is really within reach most of the time
    run = _run(world, robot, 30)
    np.testing.assert_array_equal(run["p"], plan)
    assert not run["yielding"].any()


@pytest.mark.parametrize("level", [1, 2])
def test_yielding_leader_stays_clear_in_the_arena_and_below_max_speed(level: int) -> None:
    rng = np.random.default_rng(11)
    for seed in range(2):
        world = _world(None, level, seed)
        w, h = world.arena
        # the robot hops between random points every 10 s, sometimes right onto the leader's path
        spots = np.column_stack([rng.uniform(0.5, w - 0.5, 40), rng.uniform(0.5, h - 0.5, 40)])

        def robot(t: np.ndarray, spots: np.ndarray = spots, world: World = world) -> np.ndarray:
            k = (t // 10.0).astype(int) % spots.shape[0]
            out = spots[k].copy()
            near = k % 3 == 0  # every third period: stand 0.9 m ahead of the leader
            if near.any():
                lp = world.leader.position
                hd = world.leader.heading
                out[near] = lp + 0.9 * np.array([np.cos(hd), np.sin(hd)])
            return out

        run = _run(world, robot, 150)
        assert _assert_yield_rule(run, world.leader.yield_reach) > 0
        assert run["yielding"].any()
        _assert_clean_walk(world, run)


def test_same_seed_same_robot_path_same_leader_path() -> None:
    plan = _plan("reversal", 1, 4, 20.0)
    reach = _world("reversal", 1, 4).leader.yield_reach
    robot = _blocking_point(plan, reach)
    runs = [
        _run(_world("reversal", 1, 4), lambda t: np.tile(robot, (t.shape[0], 1)), 60)
        for _ in range(2)
    ]
    assert runs[0]["yielding"].any()
    np.testing.assert_array_equal(runs[0]["p"], runs[1]["p"])
    np.testing.assert_array_equal(runs[0]["t"], runs[1]["t"])


@pytest.mark.parametrize("model", [*MODELS, None])
def test_without_a_robot_in_reach_nothing_changes(model: str | None) -> None:
    """None, and a robot far away, give the very same walk; a robot in the way changes it."""
    plain = _run(_world(model, 2, 6), None, 80)
    far = _run(_world(model, 2, 6), lambda t: np.full((t.shape[0], 2), 1.0e3), 80)
    for key in ("t", "p", "standing"):
        np.testing.assert_array_equal(plain[key], far[key])
    reach = _world(model, 2, 6).leader.yield_reach
    robot = _blocking_point(plain["p"], reach)
    blocked = _run(_world(model, 2, 6), lambda t: np.tile(robot, (t.shape[0], 1)), 80)
    assert not np.array_equal(plain["p"], blocked["p"])


def test_leader_times_match_step_leader() -> None:
    world = _world(None, 1, 0)
    for duration in (2.0, 0.3, 2.0, 0.1):
        expected = world.leader_times(duration)
        t, _ = world.step_leader(duration, robot_path=np.zeros((expected.shape[0], 2)))
        np.testing.assert_array_equal(t, expected)


@pytest.mark.parametrize(
    ("path", "match"),
    [
        (np.zeros((19, 2)), "shape"),
        (np.zeros((20, 3)), "shape"),
        (np.zeros(2), "shape"),
        (np.full((20, 2), np.nan), "finite"),
    ],
)
def test_bad_robot_path_raises_and_leaves_state(path: np.ndarray, match: str) -> None:
    world = _world(None, 1, 0)
    world.step_leader(2.0)
    before = (world.time, world.leader.position.copy())
    with pytest.raises(ValueError, match=match):
        world.step_leader(2.0, robot_path=path)
    assert world.time == before[0]
    np.testing.assert_array_equal(world.leader.position, before[1])
    # and the next advance is the one a clean twin makes
    twin = _world(None, 1, 0)
    twin.step_leader(2.0)
    np.testing.assert_array_equal(world.step_leader(2.0)[1], twin.step_leader(2.0)[1])


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("leader_yield_margin", -0.1),
        ("leader_yield_margin", float("nan")),
        ("leader_yield_patience", -1.0),
        ("leader_yield_patience", float("inf")),
        ("leader_yield_margin", "0.3"),
    ],
)
def test_yield_config_validated(key: str, value: object) -> None:
    with pytest.raises(ValueError, match=key):
        World(**{key: value})


@pytest.mark.parametrize(("level", "patience"), [(0, 0.5), (2, 0.5), (0, 0.0), (1, 0.0)])
def test_the_legs_stay_one_chain_through_waits_and_replans(level: int, patience: float) -> None:
    """While the plan is delayed, split and cut (patience 0: replans at once, also right at
    the start of the plan), each leg starts when and where the one before it ends, and the
    current leg holds the leader's time and position."""
    world = _world(None, level, 3, leader_yield_patience=patience)
    leader = world.leader
    rng = np.random.default_rng(8)
    replans = [0]
    replan = leader._replan_away

    def counted(*args: Any) -> None:
        replans[0] += 1
        replan(*args)

    leader._replan_away = counted  # type: ignore[method-assign]
    for k in range(400):
        if k % 5 == 0 or not patience:  # stand just ahead of the leader
            lp, hd = leader.position, leader.heading
            spot = lp + 0.7 * np.array([np.cos(hd), np.sin(hd)])
        path = np.tile(spot, (3, 1)) + rng.normal(0.0, 0.01, (3, 2))
        world.step_leader(0.3, robot_path=path)
        legs = leader.legs
        for (a0, a1, p, v, _), (b0, _, q, _, _) in itertools.pairwise(legs):
            assert a1 == b0 and a0 <= b0
            np.testing.assert_allclose(p + v * (a1 - a0), q, rtol=0, atol=1e-9)
        t0, t1, p, v, _ = legs[leader._cur]
        assert t0 <= leader.time <= t1 + 1e-9
        np.testing.assert_allclose(p + v * (leader.time - t0), leader.position, rtol=0, atol=1e-9)
    assert replans[0] > 5
