"""The leader: obstacle-free, in the arena, below max speed; pauses and reversals happen."""

import copy
import itertools
import math
from collections.abc import Callable

import numpy as np
import pymunk
import pytest

from trajext_gym.world import World
from trajext_gym.world._planner_kernel import P
from trajext_gym.world.leader import Leader
from trajext_gym.world.obstacles import CAT_OBSTACLE, CAT_WALL, thick_segment_query

SCENE = pymunk.ShapeFilter(mask=CAT_OBSTACLE | CAT_WALL)
ONE_HOT = {"walk": (1.0, 0.0, 0.0), "stop_and_go": (0.0, 1.0, 0.0), "reversal": (0.0, 0.0, 1.0)}


def _walk(
    model: str, level: int, seed: int, steps: int
) -> tuple[World, np.ndarray, np.ndarray, list[bool]]:
    world = World(level=level, leader_model_probs=ONE_HOT[model], leader_mix="per_episode")
    world.reset(np.random.default_rng(seed))
    times = [np.array([0.0])]
    pos = [world.leader.position[None, :]]
    standing = []
    for _ in range(steps):
        t, p = world.step_leader(2.0)
        times.append(t)
        pos.append(p)
        standing.append(world.leader.is_standing)
    return world, np.concatenate(times), np.concatenate(pos), standing


@pytest.mark.parametrize("model", ["walk", "stop_and_go", "reversal"])
@pytest.mark.parametrize("level", [1, 2])
def test_leader_never_overlaps_obstacles(model: str, level: int) -> None:
    for seed in range(2):
        world, times, pos, _ = _walk(model, level, seed, 150)
        cfg = world.config
        space = world.space
        w, h = world.arena
        r = cfg.leader_radius
        assert np.all(pos >= r) and np.all(pos[:, 0] <= w - r) and np.all(pos[:, 1] <= h - r)
        for a, b in itertools.pairwise(pos):
            # the leader moves straight between substeps (legs are straight): a thick segment
            # query at the leader's radius covers every intermediate position
            assert thick_segment_query(space, tuple(a), tuple(b), r, SCENE) is None
        speeds = np.linalg.norm(np.diff(pos, axis=0), axis=1) / np.diff(times)
        assert speeds.max() <= cfg.leader_speed_max * (1 + 1e-9)
        assert speeds.max() > 0.5 * cfg.leader_speed_min  # it actually walks


def test_leader_mixture_per_leg_stays_clear() -> None:
    world = World(level=2)
    world.reset(np.random.default_rng(5))
    space = world.space
    prev = world.leader.position
    models = set()
    for _ in range(300):
        _, p = world.step_leader(2.0)
        models.add(world.leader.model)
        for a, b in zip(np.vstack([prev, p[:-1]]), p, strict=True):
            assert (
                thick_segment_query(space, tuple(a), tuple(b), world.config.leader_radius, SCENE)
                is None
            )
        prev = p[-1]
    assert models == {"walk", "stop_and_go", "reversal"}


def test_stop_and_go_pauses_for_seconds() -> None:
    world, _, pos, standing = _walk("stop_and_go", 1, 3, 100)
    assert any(standing) and not all(standing)
    still = np.linalg.norm(np.diff(pos, axis=0), axis=1) < 1e-12
    # longest run of zero motion, in seconds
    best = run = 0
    for s in still:
        run = run + 1 if s else 0
        best = max(best, run)
    assert best * world.config.leader_substep >= world.config.leader_pause[0] - 1e-9
    _, _, _, walk_standing = _walk("walk", 1, 3, 100)
    assert not any(walk_standing)


def test_heading_follows_motion_and_holds_while_standing() -> None:
    world = World(level=1, leader_model_probs=ONE_HOT["stop_and_go"], leader_mix="per_episode")
    world.reset(np.random.default_rng(8))
    seen_standing = False
    for _ in range(100):
        world.step_leader(2.0)
        leader = world.leader
        if leader.is_standing:
            seen_standing = True
            np.testing.assert_array_equal(leader.velocity, [0.0, 0.0])
        else:
            assert leader.heading == pytest.approx(
                math.atan2(leader.velocity[1], leader.velocity[0])
            )
        moved = np.diff(leader.history[-21:], axis=0)
        moved = moved[np.linalg.norm(moved, axis=1) > 1e-9]
        if leader.is_standing and moved.shape[0]:
            # the heading kept while standing is that of the last displacement
            assert leader.heading == pytest.approx(math.atan2(moved[-1, 1], moved[-1, 0]))
    assert seen_standing


def _sharp_turns(pos: np.ndarray) -> int:
    v = np.diff(pos, axis=0)
    moving = v[np.linalg.norm(v, axis=1) > 1e-9]
    u = moving / np.linalg.norm(moving, axis=1, keepdims=True)
    # heading change of more than ~143 degrees between successive substeps (a leg junction)
    return int(np.sum(np.einsum("ij,ij->i", u[:-1], u[1:]) < -0.8))


def test_reversal_walks_back() -> None:
    _, _, pos, _ = _walk("reversal", 0, 4, 100)
    _, _, walk_pos, _ = _walk("walk", 0, 4, 100)
    reversals = _sharp_turns(pos)
    # 200 s of walking, legs of 1-4 m at <= 0.3 m/s: a reversal every other leg
    assert reversals >= 5
    # steady walking turns by <= leader_turn_max unless a wall forces a wider search
    assert _sharp_turns(walk_pos) < reversals / 2


def test_open_field_walk_turns_are_bounded_away_from_walls() -> None:
    cfg_turn = World().config.leader_turn_max
    _, _, pos, _ = _walk("walk", 0, 7, 10)  # 20 s from the start point: far from the walls
    v = np.diff(pos, axis=0)
    u = v / np.linalg.norm(v, axis=1, keepdims=True)
    assert np.einsum("ij,ij->i", u[:-1], u[1:]).min() >= math.cos(cfg_turn) - 1e-9


def test_position_at_matches_returned_substeps() -> None:
    world = World(level=1)
    world.reset(np.random.default_rng(0))
    prev = world.leader.position.copy()
    half = 0.5 * world.config.leader_substep
    reach = world.config.leader_speed_max * half * (1 + 1e-9)
    for _ in range(20):
        t, p = world.step_leader(2.0)
        assert t.shape == (20,) and p.shape == (20, 2)
        np.testing.assert_allclose(world.leader.position_at(t), p, atol=1e-12)
        np.testing.assert_allclose(world.leader.position, p[-1])
        assert world.time == pytest.approx(t[-1])
        # half a substep before the first new substep: within half a substep's walk at the
        # maximum speed of both neighbouring substep positions
        mid = world.leader.position_at(t[0] - half)
        assert mid.shape == (2,)
        assert np.linalg.norm(mid - prev) <= reach and np.linalg.norm(mid - p[0]) <= reach
        prev = p[-1].copy()
    with pytest.raises(ValueError, match="last advance"):
        world.leader.position_at(world.time + 1.0)
    hist = world.leader.history
    assert hist.shape == (world.config.leader_history, 2)
    np.testing.assert_allclose(hist[-20:], p)


@pytest.mark.parametrize("duration", [0.0, -2.0, 0.05, float("nan")])
def test_bad_duration(duration: float) -> None:
    world = World(level=0)
    world.reset(np.random.default_rng(0))
    before = world.leader.position.copy()
    with pytest.raises(ValueError, match="duration"):
        world.step_leader(duration)
    assert world.time == 0.0
    np.testing.assert_array_equal(world.leader.position, before)


def test_leader_contact_and_distance() -> None:
    world = World(level=0)
    world.reset(np.random.default_rng(0))
    lp = world.leader.position
    dx = np.array([1.0, 0.0])
    reach = world.config.robot_radius + world.config.leader_radius
    assert world.leader_distance() == pytest.approx(world.config.robot_start_distance)
    assert world.leader_contact(lp + (reach - 1e-6) * dx)
    assert not world.leader_contact(lp + (reach + 1e-6) * dx)
    far = np.tile(lp + 3.0 * dx, (3, 1))
    near = far.copy()
    near[1] = lp
    leaders = np.tile(lp, (3, 1))
    assert not world.leader_contact(far, leaders)
    assert world.leader_contact(near, leaders)


def _reference_positions(legs: np.ndarray, times: np.ndarray) -> np.ndarray:
    """The numpy evaluation the kernels replace: the last leg with t0 <= t (else the first)."""
    t0s, p0s, vs = legs[:, 0], legs[:, 1:3], legs[:, 3:5]
    i = np.maximum(np.searchsorted(t0s, times, side="right") - 1, 0)
    return p0s[i] + vs[i] * (times - t0s[i])[:, None]


def test_leg_kernels_match_the_numpy_evaluation_bit_for_bit() -> None:
    from trajext_gym.world._leader_kernels import eval_legs, walk_ahead, walk_leg, walk_legs

    rng = np.random.default_rng(3)
    for _ in range(200):
        m = int(rng.integers(1, 6))
        durations = rng.uniform(0.0, 3.0, m)
        durations[rng.random(m) < 0.3] = 0.0  # zero-length legs (a cut plan keeps one)
        t0s = 10.0 + np.concatenate([[0.0], np.cumsum(durations[:-1])])
        legs = np.column_stack([t0s, rng.uniform(0, 16, (m, 2)), rng.uniform(-0.3, 0.3, (m, 2))])
        t_prev = float(t0s[0] + rng.uniform(-0.5, 2.0))
        n = int(rng.integers(1, 25))
        times, pos = np.empty(n), np.empty((n, 2))
        robot = rng.uniform(0, 16, (n, 2))
        k0 = walk_legs(legs, t_prev, 0.1, robot, 4.0, times, pos)
        expected_t = 0.1 * np.arange(1, n + 1, dtype=np.float64) + t_prev
        expected_t[-1] = t_prev + n * 0.1
        np.testing.assert_array_equal(times, expected_t)
        expected = _reference_positions(legs, times)
        np.testing.assert_array_equal(pos, expected)
        near = np.flatnonzero(np.sum((expected - robot) ** 2, axis=1) < 4.0)
        assert k0 == (int(near[0]) if near.size else -1)
        # any order of times, including before the first leg
        q = rng.uniform(t0s[0] - 1.0, t0s[-1] + 2.0, 9)
        out = np.empty((9, 2))
        eval_legs(legs, q, out)
        np.testing.assert_array_equal(out, _reference_positions(legs, q))
        # one leg: the scalar kernel gives the same as the packed one
        one = legs[:1]
        t2, p2 = np.empty(n), np.empty((n, 2))
        k1 = walk_leg(one, 0, t_prev, 0.1, robot, 4.0, t2, p2)
        np.testing.assert_array_equal(p2, _reference_positions(one, times))
        assert k1 == walk_legs(one, t_prev, 0.1, robot, 4.0, t2, p2)
        # the leg table's walk: the same positions, the end's leg and the legs ended before
        table = np.zeros((m, 9))
        table[:, :5], table[:, 5] = legs, t0s + durations
        i = max(int(np.searchsorted(t0s, t_prev, side="right")) - 1, 0)
        t3, p3 = np.empty(n), np.empty((n, 2))
        k2, k_end, drop = walk_ahead(table, i, t_prev, 0.1, robot, 4.0, t3, p3)
        np.testing.assert_array_equal(p3, expected)
        assert k2 == k0
        assert k_end == max(int(np.searchsorted(t0s, t_prev + n * 0.1, side="right")) - 1, 0)
        ended = (t0s + durations)[:-1] < t_prev
        assert drop == (int(np.argmin(ended)) if not ended.all() else m - 1)
    bad = np.zeros((3, 2))
    bad[1, 0] = np.inf
    assert walk_legs(legs, 0.0, 0.1, bad, 1.0, np.empty(3), np.empty((3, 2))) == -2
    # no robot path: no yield test
    assert walk_legs(legs, 0.0, 0.1, np.zeros((0, 2)), 1e9, np.empty(3), np.empty((3, 2))) == -1


def test_leader_contact_matches_the_numpy_reference() -> None:
    world = World(level=0)
    world.reset(np.random.default_rng(2))
    reach2 = (world.config.robot_radius + world.config.leader_radius) ** 2
    rng = np.random.default_rng(4)
    for _ in range(300):
        n = int(rng.integers(0, 6))
        r = world.leader.position + rng.normal(0.0, 0.6, (n, 2))
        lp = world.leader.position + rng.normal(0.0, 0.3, (n, 2))
        if n and rng.random() < 0.2:
            r[int(rng.integers(n)), 0] = np.nan  # a NaN distance: min is NaN, no contact
        d2 = np.sum((r - lp) ** 2, axis=1)
        expected = bool(n) and bool(np.minimum.reduce(d2) <= reach2)
        assert world.leader_contact(r, lp) is expected
        # the same through the other input forms: lists, Fortran order, a strided view
        assert world.leader_contact(r.tolist(), lp.tolist()) is expected
        assert world.leader_contact(np.asfortranarray(r), np.repeat(lp, 2, axis=0)[::2]) is expected
        d_now = np.sum((r - world.leader.position) ** 2, axis=1)
        assert world.leader_contact(r) is (bool(n) and bool(np.minimum.reduce(d_now) <= reach2))
    with pytest.raises(ValueError, match="must match"):
        world.leader_contact(np.zeros((3, 2)), np.zeros((2, 2)))


def test_legs_ending_beyond_a_wall_are_refused_by_the_query_too() -> None:
    """The leader refuses a leg ending past ``leader_radius + leader_margin`` of a wall without
    a query; from clear starts the pymunk query refuses every such leg as well."""
    world = World(level=0)
    world.reset(np.random.default_rng(1))
    cfg = world.config
    w, h = world.arena
    r = cfg.leader_radius + cfg.leader_margin
    rng = np.random.default_rng(5)
    refused = 0
    for _ in range(400):
        a = np.array([rng.uniform(r + 1e-6, w - r - 1e-6), rng.uniform(r + 1e-6, h - r - 1e-6)])
        if not world._leader_clear(a, a):  # the start must be clear
            continue
        # an end just past the limit of a random wall (the closest case) or far beyond it
        past = 1e-6 + (1e-9 if rng.random() < 0.5 else rng.uniform(0.0, 3.0))
        b = a + rng.uniform(-1.0, 1.0, 2)
        side = int(rng.integers(4))
        if side == 0:
            b[0] = r - past
        elif side == 1:
            b[0] = w - r + past
        elif side == 2:
            b[1] = r - past
        else:
            b[1] = h - r + past
        assert not world._leader_clear(a, b)
        refused += 1
    assert refused > 300


def test_a_bad_robot_path_does_not_adopt_the_given_rng() -> None:
    world = World(level=1)
    world.reset(np.random.default_rng(0))
    twin = World(level=1)
    twin.reset(np.random.default_rng(0))
    world.step_leader(2.0)
    twin.step_leader(2.0)
    for _ in range(2):  # once without planning needed, once after walking to a plan's end
        with pytest.raises(ValueError, match="finite"):
            world.step_leader(2.0, np.random.default_rng(99), np.full((20, 2), np.nan))
        for _ in range(15):  # several new legs are planned: from the stored generator
            np.testing.assert_array_equal(world.step_leader(2.0)[1], twin.step_leader(2.0)[1])


@pytest.mark.parametrize("level", [1, 2])
def test_the_wall_shortcut_changes_no_leg(level: int) -> None:
    """Refusing legs that end past a wall without a query gives the walk of the plain query."""
    runs = []
    for shortcut in (True, False):
        world = World(level=level)
        world.reset(np.random.default_rng(level))
        leader = world.leader
        calls = [0]
        clear = leader._clear

        def counted(
            a: np.ndarray,
            b: np.ndarray,
            clear: Callable[..., bool] = clear,
            calls: list[int] = calls,
        ) -> bool:
            calls[0] += 1
            return clear(a, b)

        leader._clear = counted
        leader._leg_check = None  # (the Python planner: it asks clear_path)
        if not shortcut:
            leader._wall_lo, leader._wall_x, leader._wall_y = -np.inf, np.inf, np.inf
        pos = np.concatenate([world.step_leader(2.0)[1] for _ in range(300)])
        runs.append((pos, calls[0]))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] < runs[1][1]  # the shortcut saved queries


def test_the_wall_shortcut_refuses_exactly_past_the_documented_limit() -> None:
    world = World(level=0)
    world.reset(np.random.default_rng(0))
    leader = world.leader
    cfg = world.config
    w, h = world.arena
    r = cfg.leader_radius + cfg.leader_margin
    calls = [0]

    def never(a: np.ndarray, b: np.ndarray) -> bool:
        calls[0] += 1
        return False  # refuse, so no leg is added and the leader's end stays put

    leader._clear = never
    sx, sy = leader._end_pos
    for target, axis in ((r, 0), (w - r, 0), (r, 1), (h - r, 1)):
        sign = -1.0 if target == r else 1.0  # past the limit is towards the wall
        for past, queried in ((-1e-3, True), (0.5e-6, True), (2e-6, False), (1.0, False)):
            end = target + sign * past
            start = sx if axis == 0 else sy
            heading = (
                (0.0 if end > start else math.pi)
                if axis == 0
                else math.copysign(0.5 * math.pi, end - start)
            )
            length = abs(end - start)
            before = calls[0]
            assert not leader._try_leg(heading, length, 0.3, "walk", "walk")
            assert (calls[0] > before) is queried, (target, axis, past)


# -- copies and resampling (planning) ---------------------------------------------------------


def test_a_deep_copy_walks_on_exactly_and_shares_nothing_mutable() -> None:
    import copy

    world = World(level=2)
    world.reset(np.random.default_rng(4))
    for _ in range(5):
        world.step_leader(2.0)
    twin = copy.deepcopy(world)
    assert twin.leader._clear.__self__ is twin  # the copy's leg check asks the copy's scene
    legs = [(a, b, p.tolist(), v.tolist(), k) for a, b, p, v, k in world.leader.legs]
    for _ in range(30):
        robot = twin.leader.position + np.array([0.6, 0.0])  # close enough to make it yield
        path = np.tile(robot, (20, 1))
        np.testing.assert_array_equal(
            world.step_leader(2.0, robot_path=path)[1], twin.step_leader(2.0, robot_path=path)[1]
        )
        assert world.leader.waited == twin.leader.waited
    other = copy.deepcopy(world)
    before = [(a, b, p.tolist(), v.tolist(), k) for a, b, p, v, k in world.leader.legs]
    state = world.leader._rng.bit_generator.state
    for _ in range(10):
        other.step_leader(2.0)
    after = [(a, b, p.tolist(), v.tolist(), k) for a, b, p, v, k in world.leader.legs]
    assert before == after and before != legs
    # the copy's compiled planner drew from the copy's generator, not from this one's
    assert world.leader._rng.bit_generator.state == state


def test_a_pickled_leader_plans_from_its_own_generator() -> None:
    """The compiled planner's draw source (addresses of the generator in this process) is not
    pickled: an unpickled world plans with its own generator, exactly as the original does."""
    import pickle

    world = World(level=2)
    world.reset(np.random.default_rng(9))
    for _ in range(5):
        world.step_leader(2.0)
    assert world.leader._draw_source is not None  # (it has planned with the compiled pass)
    twin = pickle.loads(pickle.dumps(world))
    for _ in range(40):
        np.testing.assert_array_equal(world.step_leader(2.0)[1], twin.step_leader(2.0)[1])
    assert twin.leader._rng.bit_generator.state == world.leader._rng.bit_generator.state


def _resampled(seed: int, position: np.ndarray, velocity: np.ndarray, **kw: float) -> World:
    world = World(level=1)
    world.reset(np.random.default_rng(3))
    for _ in range(4):
        world.step_leader(2.0)
    world.resample_leader(position, velocity, np.random.default_rng(seed), **kw)
    return world


def _path(world: World, steps: int) -> np.ndarray:
    return np.concatenate([world.step_leader(2.0)[1] for _ in range(steps)])


def test_resample_starts_from_the_observed_state_and_is_repeatable() -> None:
    ref = World(level=1)
    ref.reset(np.random.default_rng(3))
    for _ in range(4):
        ref.step_leader(2.0)
    t = ref.time
    p = ref.leader.position.copy()
    v = np.array([0.2, -0.1])
    a = _resampled(7, p, v)
    assert a.time == t
    np.testing.assert_array_equal(a.leader.position, p)
    np.testing.assert_allclose(a.leader.velocity, v, rtol=0, atol=1e-15)
    assert not a.leader.is_standing and not a.leader.is_yielding and a.leader.waited == 0.0
    pa = _path(a, 40)
    np.testing.assert_allclose(pa[0], p + 0.1 * v, rtol=0, atol=1e-12)  # walks on with v
    np.testing.assert_array_equal(pa, _path(_resampled(7, p, v), 40))  # same rng: same future
    assert not np.array_equal(pa, _path(_resampled(8, p, v), 40))  # another: another
    # the leader stays clear of obstacles and inside the arena on the redrawn plan
    cfg = a.config
    r = cfg.leader_radius
    assert np.all(pa >= r) and np.all(pa[:, 0] <= cfg.arena_width - r)
    assert np.all(pa[:, 1] <= cfg.arena_height - r)
    for q in pa[::5]:
        assert not a.collides(q, radius=r)


def test_resample_forgets_the_previous_plan() -> None:
    """The redraw depends on the observed state, the time, the scene and the generator only."""
    import copy

    world = World(level=1)
    world.reset(np.random.default_rng(5))
    twin = copy.deepcopy(world)
    world.step_leader(2.0)
    twin.step_leader(2.0, rng=np.random.default_rng(123))  # another plan from here on
    for _ in range(6):
        world.step_leader(2.0)
        twin.step_leader(2.0)
    assert world.time == twin.time
    assert world.leader.legs[-1][0] != twin.leader.legs[-1][0]
    p, v = world.leader.position.copy(), np.array([0.0, 0.25])  # (a free point)
    for w in (world, twin):
        w.resample_leader(p, v, np.random.default_rng(9))
    np.testing.assert_array_equal(_path(world, 30), _path(twin, 30))


def test_resample_standing_pauses_then_turns_from_the_given_heading() -> None:
    ref = World(level=0)
    ref.reset(np.random.default_rng(1))
    p = ref.leader.position.copy()
    cfg = ref.config
    sub = cfg.leader_substep
    for seed in range(8):
        world = World(level=0)
        world.reset(np.random.default_rng(1))
        world.resample_leader(p, np.zeros(2), np.random.default_rng(seed), heading=0.25)
        assert world.leader.is_standing
        legs = world.leader.legs
        assert legs[0][4] == "pause" and legs[0][1] - legs[0][0] >= sub - 1e-12
        assert legs[0][1] - legs[0][0] <= cfg.leader_pause[1]
        for _ in range(20):  # until it walks: its first leg turns from the given heading
            world.step_leader(2.0)
            if not world.leader.is_standing:
                break
        vx, vy = world.leader.velocity.tolist()
        assert math.hypot(vx, vy) >= cfg.leader_speed_min - 1e-12
        turn = math.remainder(math.atan2(vy, vx) - 0.25, 2 * math.pi)
        assert abs(turn) <= min(math.pi, cfg.leader_turn_max * (1 + 15 / 4)) + 1e-12
    # no heading given: drawn, repeatably
    a, b = World(level=0), World(level=0)
    for w in (a, b):
        w.reset(np.random.default_rng(1))
        w.resample_leader(p, np.zeros(2), np.random.default_rng(2))
    np.testing.assert_array_equal(_path(a, 20), _path(b, 20))


def test_resample_stores_the_generator_and_validates() -> None:
    world = World(level=1)
    world.reset(np.random.default_rng(0))
    rng = np.random.default_rng(1)
    p = world.leader.position.copy()
    world.resample_leader(p, np.array([0.1, 0.1]), rng)
    assert world.leader._rng is rng
    for bad_p, bad_v in (
        (np.array([1.0, np.nan]), np.zeros(2)),
        (p, np.array([np.inf, 0.0])),
        (np.zeros(3), np.zeros(2)),
        (p, np.zeros((1, 2))),
    ):
        with pytest.raises(ValueError, match="finite of shape"):
            world.leader.resample(bad_p, bad_v, rng)
    with pytest.raises(ValueError, match="Generator"):
        world.leader.resample(p, np.zeros(2), 3)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="heading"):
        world.leader.resample(p, np.zeros(2), rng, heading=math.nan)

    fresh = Leader(world.config, lambda a, b: True)
    with pytest.raises(ValueError, match="before reset"):
        fresh.resample(p, np.zeros(2), rng)


@pytest.mark.parametrize("level", [0, 2])
def test_the_advance_of_a_caller_equals_advance(level: int) -> None:
    """``Leader._walk_ahead`` + the caller's walk (``walk_ahead``: ``walk_leg`` on one leg,
    else ``walk_legs``) + ``World._leader_walked`` (the env's compiled motion) leave the leader as
    ``World.step_leader`` does, whether the advance stays on its leg, crosses a leg's end or
    plans (the same draws), and hand over to it when the leader yields."""
    import copy

    from trajext_gym.world._leader_kernels import walk_ahead

    base = World(level=level)
    base.reset(np.random.default_rng(level))
    fast = copy.deepcopy(base)
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    far = np.full((20, 2), -50.0)  # a robot path out of the yield reach
    near_every = 7  # every 7th step the robot stands on the leader: it yields
    used = {"one leg": 0, "legs": 0, "planned": 0, "yield": 0}
    for k in range(120):
        robot = far if k % near_every else np.repeat(base.leader.position[None, :], 20, axis=0)
        _, ref = base.step_leader(2.0, rng_a, robot_path=robot)
        end_before = fast.leader._end_t
        t_prev, sub, n, legs, i, reach2 = fast.leader._walk_ahead(2.0, rng_b)
        times, positions = np.empty(n), np.empty((n, 2))
        one_leg = legs[i, 5] > t_prev + n * sub and legs[i, 0] <= t_prev
        k0, k_end, drop = walk_ahead(legs, i, t_prev, sub, robot, reach2, times, positions)
        if k0 == -1:
            fast._leader_walked(rng_b, t_prev, positions, k_end, drop)
            planned = fast.leader._end_t != end_before
            used["planned" if planned else "one leg" if one_leg else "legs"] += 1
        else:
            positions = fast.step_leader(2.0, rng_b, robot_path=robot)[1]
            used["yield"] += 1
        assert positions.tolist() == ref.tolist(), k
        a, b = base.leader, fast.leader
        assert a.time == b.time and a.position.tolist() == b.position.tolist(), k
        assert a.velocity.tolist() == b.velocity.tolist() and a.is_yielding == b.is_yielding, k
        assert a.waited == b.waited and a.history.tolist() == b.history.tolist(), k
        assert a.model == b.model and a._cur == b._cur, k
        assert [(t0, t1, p.tolist(), v.tolist(), kind) for t0, t1, p, v, kind in a.legs] == [
            (t0, t1, p.tolist(), v.tolist(), kind) for t0, t1, p, v, kind in b.legs
        ], k
    assert rng_a.bit_generator.state == rng_b.bit_generator.state
    assert min(used.values()) > 0, used


@pytest.mark.parametrize("level", [0, 1, 2])
def test_every_leg_check_of_an_episode_is_pymunks_verdict(
    level: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every clear-path question the leader asks while walking (planning, reversals, replans
    away from a robot it yields to) gets the compiled check's answer, and that answer is what
    pymunk's thick-segment query says."""
    original = World._leader_clear
    asked = {"clear": 0, "blocked": 0}

    def checked(self: World, a: tuple[float, float], b: tuple[float, float]) -> bool:
        verdict = original(self, a, b)
        r = self.config.leader_radius + self.config.leader_margin
        space = self._scene_space()  # (also while the leader is placed at reset)
        pymunk_says = thick_segment_query(space, tuple(a), tuple(b), r, SCENE) is None
        assert verdict == pymunk_says, (a, b)
        asked["clear" if verdict else "blocked"] += 1
        return verdict

    monkeypatch.setattr(World, "_leader_clear", checked)
    monkeypatch.setattr(Leader, "_plan_compiled", lambda self, t: False)  # (asks clear_path)
    rng = np.random.default_rng(level)
    for seed in range(3):
        world = World(level=level)
        world.reset(np.random.default_rng(seed))
        for k in range(150):
            near = k % 5 == 0  # now and then the robot stands in the leader's way: it yields
            robot = np.repeat((world.leader.position + rng.normal(0, 0.2, 2))[None, :], 20, 0)
            world.step_leader(2.0, robot_path=robot if near else None)
    assert asked["clear"] > 50 and (level == 0 or asked["blocked"] > 10), asked


def _leader_record(leader: Leader) -> tuple[object, ...]:
    """Everything a plan consists of, and the generator's state (an MT19937's key array as
    its bytes)."""
    assert leader._rng is not None
    state = leader._rng.bit_generator.state
    inner = {k: v.tobytes() if isinstance(v, np.ndarray) else v for k, v in state["state"].items()}
    return (
        leader._legs_rows().tobytes(),
        leader._end_pos,
        leader._end_t,
        leader._heading,
        leader._last_move,
        {**state, "state": inner},
        leader.position.tobytes(),
        leader.time,
    )


@pytest.mark.parametrize(
    "level, probs, mix",
    [
        (0, (0.6, 0.25, 0.15), "per_leg"),
        (1, (0.6, 0.25, 0.15), "per_leg"),
        (2, (0.6, 0.25, 0.15), "per_leg"),
        (2, (0.0, 0.0, 1.0), "per_episode"),
        (2, (0.0, 1.0, 0.0), "per_leg"),
    ],
)
def test_the_compiled_planner_plans_the_python_planners_legs(
    level: int, probs: tuple[float, float, float], mix: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The same legs, floats and draws, whether planned by the compiled pass or in Python:
    walking episodes with yields and replans away from the robot, and resampled leaders."""
    counts = {"compiled": 0, "python": 0}
    compiled = Leader._plan_compiled

    def counting(self: Leader, t: float) -> bool:
        done = compiled(self, t)
        counts["compiled" if done else "python"] += 1
        return done

    monkeypatch.setattr(Leader, "_plan_compiled", counting)
    for seed in range(4):
        world = World(level=level, leader_model_probs=probs, leader_mix=mix)
        world.reset(np.random.default_rng(seed))
        fast = world.leader
        slow = copy.deepcopy(fast)
        slow._leg_check = None  # the Python planner
        assert _leader_record(fast) == _leader_record(slow)
        rng = np.random.default_rng(100 + seed)
        for k in range(120):
            robot = None
            if k % 4 == 0:  # the robot stands in the leader's way: it yields, then replans
                robot = np.repeat((fast.position + rng.normal(0, 0.2, 2))[None, :], 20, 0)
            if k % 37 == 36:  # a planner's resample of the hidden state
                draws = np.random.default_rng(k)
                for leader in (fast, slow):
                    leader.resample(
                        leader.position, leader.velocity, copy.deepcopy(draws), heading=0.3
                    )
            a = fast.advance(2.0, robot_path=robot)
            b = slow.advance(2.0, robot_path=robot)
            np.testing.assert_array_equal(a[1], b[1])
            assert _leader_record(fast) == _leader_record(slow), (seed, k)
    assert counts["compiled"] > 50, counts


@pytest.mark.parametrize("bits", ["PCG64", "PCG64 with a buffered half-draw", "MT19937"])
@pytest.mark.parametrize("why", ["unsure", "full"])
def test_a_compiled_pass_that_needs_python_changes_nothing_before_python_plans_it(
    why: str, bits: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Where a leg check is UNSURE (pymunk must answer) or the output rows run out, the
    compiled pass gives up: its draws are taken back (a PCG64 rewinds by ``advance`` and keeps
    its buffered 32-bit half-draw; another bit generator gets its saved state back) and the
    Python planner plans the very legs it would have planned alone."""
    if why == "full":
        monkeypatch.setattr("trajext_gym.world.leader._PLAN_ROWS", 2)
    rng = np.random.Generator(np.random.MT19937(3) if bits == "MT19937" else np.random.PCG64(3))
    if bits.endswith("half-draw"):
        rng.random(dtype=np.float32)  # (a float32 draw leaves half of a 64-bit output buffered)
        assert rng.bit_generator.state["has_uint32"] == 1
    gave_up = [0]
    compiled = Leader._plan_compiled

    def counting(self: Leader, t: float) -> bool:
        done = compiled(self, t)
        gave_up[0] += not done
        return done

    monkeypatch.setattr(Leader, "_plan_compiled", counting)
    world = World(level=2)
    world.reset(rng)
    fast = world.leader
    if why == "unsure":  # every leg within 100 m of a shape is UNSURE
        obs, edges, discs, segments, _ = fast._leg_check
        fast._leg_check = (obs, edges, discs, segments, 100.0)
        fast._plan_consts = (fast._plan_consts[0].copy(), *fast._plan_consts[1:])
        fast._plan_consts[0][P.MARGIN] = 100.0
    slow = copy.deepcopy(fast)
    slow._leg_check = None
    for _ in range(60):
        np.testing.assert_array_equal(fast.advance(2.0)[1], slow.advance(2.0)[1])
        assert _leader_record(fast) == _leader_record(slow)
    assert gave_up[0] > 5
