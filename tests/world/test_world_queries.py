"""Vectorised queries against pymunk: lidar, line of sight, collides, the collision sweep, and
their edge cases (range limits, grazing passes, obstacles behind one another, scene changes)."""

import math

import numpy as np
import pymunk
import pytest

from trajext_gym.core import PolySegment
from trajext_gym.world import Obstacle, World
from trajext_gym.world.obstacles import CAT_OBSTACLE, CAT_WALL

SCENE = pymunk.ShapeFilter(mask=CAT_OBSTACLE | CAT_WALL)


def _world(level: int, seed: int) -> World:
    world = World(level=level)
    world.reset(np.random.default_rng(seed))
    return world


def _free_points(
    world: World, rng: np.random.Generator, n: int, clearance: float = 1e-3
) -> np.ndarray:
    w, h = world.arena
    out = []
    while len(out) < n:
        p = rng.uniform([0.0, 0.0], [w, h])
        info = world.space.point_query_nearest(tuple(p), clearance, SCENE)
        if info is None:
            out.append(p)
    return np.array(out)


def _box_world(**kw: object) -> World:
    world = World(level=1, **kw)
    box = Obstacle("box", (8.0, 8.0), 0.3, (1.0, 0.6))
    wall = Obstacle("wall", (4.0, 12.0), 1.0, (3.0, 0.2))
    disc = Obstacle("circle", (12.0, 4.0), 0.0, (1.0, 1.0))
    world.reset(np.random.default_rng(0), robot_start=(2.0, 2.0), obstacles=[box, wall, disc])
    return world


@pytest.mark.parametrize("level", [0, 1, 2])
def test_numpy_lidar_equals_pymunk(level: int) -> None:
    for seed in range(3):
        world = _world(level, seed)
        rng = np.random.default_rng(100 + seed)
        for p in _free_points(world, rng, 40):
            heading = float(rng.uniform(-math.pi, math.pi))
            fast = world.lidar(p, heading)
            ref = world.lidar_pymunk(p, heading)
            assert fast.shape == (world.config.lidar_rays,)
            np.testing.assert_allclose(fast, ref, rtol=0.0, atol=1e-6)


def test_lidar_sees_a_known_box_and_the_walls() -> None:
    world = _box_world()
    # robot at (6, 8) facing +x: the box (rotated 0.3 rad, 1.0 x 0.6) is ahead; ray 0 hits its face
    # by hand, in the box frame the ray leaves (-2 cos 0.3, 2 sin 0.3) at angle -0.3 and meets
    # the face x = -0.5 (half width) after 2 - 0.5 / cos 0.3 m, at |y| = sin 0.3 * 0.5 / cos 0.3
    # = 0.155 < 0.3 (half height): inside the face
    ranges = world.lidar((6.0, 8.0), 0.0)
    assert ranges[0] == pytest.approx(2.0 - 0.5 / math.cos(0.3), abs=1e-9)
    # facing -x from near the left wall: ray 0 reaches the wall at x = 0
    r = world.lidar((1.0, 6.5), math.pi)
    assert r[0] == pytest.approx(1.0, abs=1e-9)
    # nothing within range straight up from the bottom-right area
    assert world.lidar((14.0, 1.0), math.pi / 2)[0] == pytest.approx(world.config.lidar_range)


@pytest.mark.parametrize("level", [1, 2])
def test_line_of_sight_matches_pymunk(level: int) -> None:
    world = _world(level, 1)
    rng = np.random.default_rng(7)
    pts = _free_points(world, rng, 200)
    blocked = 0
    for a, b in zip(pts[::2], pts[1::2], strict=True):
        fast = world.line_of_sight(a, b)
        assert fast == world.line_of_sight_pymunk(a, b)
        blocked += not fast
    assert 0 < blocked < 100  # both outcomes exercised


def test_line_of_sight_blocked_by_box() -> None:
    world = _box_world()
    assert not world.line_of_sight((6.0, 8.0), (10.0, 8.0))
    assert not world.line_of_sight_pymunk((6.0, 8.0), (10.0, 8.0))
    assert world.line_of_sight((6.0, 10.0), (10.0, 10.0))
    assert world.line_of_sight((6.0, 6.0), (10.0, 6.0))


@pytest.mark.parametrize("level", [1, 2])
def test_collides_matches_pymunk(level: int) -> None:
    world = _world(level, 2)
    rng = np.random.default_rng(3)
    w, h = world.arena
    hits = 0
    for p in rng.uniform([0.0, 0.0], [w, h], size=(400, 2)):
        fast = world.collides(p, 0.3)
        assert fast == world.collides_pymunk(p, 0.3)
        hits += fast
    assert 0 < hits < 400


def _line(
    a: tuple[float, float], b: tuple[float, float], t0: float = 0.0, duration: float = 4.0
) -> PolySegment:
    pa, pb = np.asarray(a), np.asarray(b)
    return PolySegment(t0, duration, np.stack([pa, (pb - pa) / duration]))


def test_sweep_finds_a_straight_segment_through_a_box() -> None:
    world = _box_world()
    seg = _line((5.0, 8.0), (11.0, 8.0), t0=10.0)  # 1.5 m/s, through the box at (8, 8)
    hit = world.sweep(seg)
    assert hit is not None and hit.what == "box" and hit.obstacle == 0
    # the box's nearest corner along y = 8 is at x > 7.4: the disc (r = 0.2) touches after x = 7.2
    # and before the centre reaches the box's centre
    assert 10.0 <= hit.t <= 10.0 + (8.0 - 5.0) / 1.5
    # the true first contact: the disc's edge reaches the box's nearest point
    first, _ = _dense_first_contact(world, seg, world.robot_radius)
    assert math.isfinite(first)
    assert hit.t <= first <= hit.t + seg.duration / world.config.sweep_min_chords
    ref = world.sweep_pymunk(seg)
    assert ref is not None and (ref.t, ref.what, ref.obstacle) == (hit.t, hit.what, hit.obstacle)
    assert world.validator(seg) == ("collision",)


def test_sweep_passes_a_clear_segment_and_respects_the_interval() -> None:
    world = _box_world()
    clear = _line((5.0, 10.0), (11.0, 10.0))
    assert world.sweep(clear) is None
    assert world.sweep_pymunk(clear) is None
    assert world.validator(clear) == ()
    through = _line((5.0, 8.0), (11.0, 8.0))
    assert world.sweep(through, 0.0, 0.5) is None  # x in [5, 5.75]: before the box
    with pytest.raises(ValueError, match="interval"):
        world.sweep(through, 1.0, 0.5)
    with pytest.raises(ValueError, match="interval"):
        world.sweep(through, 0.0, 5.0)


def test_sweep_hits_the_arena_wall() -> None:
    world = _box_world()
    seg = _line((1.0, 5.0), (-1.0, 5.0))
    hit = world.sweep(seg)
    assert hit is not None and hit.what == "arena" and hit.obstacle == -1
    # the disc touches x = 0 when its centre reaches x = 0.2, i.e. at t = 1.6 s; the reported
    # time is no later, and no earlier than the start of the chord holding that contact
    assert 1.6 - seg.duration / world.config.sweep_min_chords <= hit.t <= 1.6 + 1e-9


def _random_segments(world: World, rng: np.random.Generator, n: int) -> list[PolySegment]:
    segs = []
    starts = _free_points(world, rng, n, clearance=world.robot_radius + 0.01)
    for p in starts:
        c = np.zeros((6, 2))
        c[0] = p
        c[1] = rng.normal(0.0, 0.2, 2)
        c[2] = rng.normal(0.0, 0.05, 2)
        c[3] = rng.normal(0.0, 0.02, 2)
        c[4] = rng.normal(0.0, 0.004, 2)
        c[5] = rng.normal(0.0, 0.0005, 2)
        segs.append(PolySegment(0.0, 4.0, c))
    return segs


def _dense_first_contact(
    world: World, seg: PolySegment, radius: float, num: int = 4001
) -> tuple[float, float]:
    """(first time the disc touches anything on a dense grid or inf, min clearance) by pymunk."""
    ts, ps = seg.sample(num)
    w, h = world.arena
    first = math.inf
    min_clear = math.inf
    space = world.space
    for t, p in zip(ts, ps, strict=True):
        wall = min(p[0], w - p[0], p[1], h - p[1])
        info = space.point_query_nearest(tuple(p), 10.0, pymunk.ShapeFilter(mask=CAT_OBSTACLE))
        d = min(wall, info.distance if info is not None else math.inf)
        min_clear = min(min_clear, d)
        if d <= radius and first == math.inf:
            first = float(t)
    return first, min_clear


@pytest.mark.parametrize("level", [1, 2])
def test_sweep_never_misses_a_contact(level: int) -> None:
    world = _world(level, 4)
    rng = np.random.default_rng(level)
    r = world.robot_radius
    tol = world.config.sweep_tolerance
    n_hits = 0
    for seg in _random_segments(world, rng, 60):
        hit = world.sweep(seg)
        first, min_clear = _dense_first_contact(world, seg, r)
        speed = float(np.abs(np.linalg.norm(seg.velocity(seg.sample(200)[0]), axis=1)).max())
        slack = speed * seg.duration / 4000  # dense grid spacing in metres
        if math.isfinite(first):
            assert hit is not None, "missed contact"
            assert hit.t <= first + 1e-9
        if hit is not None:
            n_hits += 1
            assert min_clear <= r + tol + slack
        ref = world.sweep_pymunk(seg)
        assert (ref is None) == (hit is None)
        if hit is not None and ref is not None:
            assert ref.t == hit.t
    assert 0 < n_hits < 60


def test_sweep_batch_and_validate_batch_agree_with_single_sweeps() -> None:
    world = _world(2, 5)
    segs = _random_segments(world, np.random.default_rng(9), 30)
    coeffs = np.stack([s.coeffs for s in segs])
    t = world.sweep_batch(coeffs, 0.0, 4.0)
    single = [world.sweep(s) for s in segs]
    assert [math.isfinite(x) for x in t] == [h is not None for h in single]
    verdicts = world.validate_batch(coeffs, 0.0, 4.0)
    assert verdicts == [("collision",) if h is not None else () for h in single]
    # the validator (the extender's per-candidate test) answers as the full sweep, also for
    # segments starting at a later time (its interval is t_end - t0, not the duration)
    later = [PolySegment(7.3 + 0.1 * i, s.duration, s.coeffs) for i, s in enumerate(segs)]
    for s in segs + later:
        assert world.validator(s) == (("collision",) if world.sweep(s) is not None else ())
    with pytest.raises(ValueError, match="PolySegment"):
        world.validator(coeffs[0])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="coeffs"):
        world.sweep_batch(np.zeros((3, 6)), 0.0, 4.0)
    with pytest.raises(ValueError, match="duration"):
        world.sweep_batch(coeffs, 0.0, -1.0)


def test_robot_standing_inside_an_obstacle_is_a_collision() -> None:
    world = _box_world()
    hold = PolySegment.hold((8.0, 8.0), 0.0, 2.0)
    hit = world.sweep(hold)
    assert hit is not None and hit.t == 0.0 and hit.what == "box"
    assert world.sweep(PolySegment.hold((6.0, 6.0), 0.0, 2.0)) is None


def test_set_robot_moves_the_pymunk_body() -> None:
    world = _box_world()
    world.set_robot((3.0, 3.5))
    assert world.robot_position.tolist() == [3.0, 3.5]
    body_positions = [tuple(b.position) for b in world.space.bodies]
    assert (3.0, 3.5) in body_positions
    with pytest.raises(ValueError, match="robot position"):
        world.set_robot((1.0, math.inf))
    assert world.robot_position.tolist() == [3.0, 3.5]


def test_lidar_in_a_large_arena_with_far_walls() -> None:
    """Every primitive out of range: all rays report the maximum range, as pymunk does."""
    world = World(level=1, arena_width=60.0, arena_height=60.0, num_obstacles=(0, 1, 1))
    world.reset(
        np.random.default_rng(0),
        robot_start=(30.0, 30.0),
        obstacles=[Obstacle("circle", (5.0, 5.0), 0.0, (1.0, 1.0))],
    )
    ranges = world.lidar((30.0, 30.0), 0.0)
    np.testing.assert_array_equal(
        ranges, np.full(world.config.lidar_rays, world.config.lidar_range)
    )
    np.testing.assert_allclose(ranges, world.lidar_pymunk((30.0, 30.0), 0.0), atol=1e-6)


L = 5.0  # default lidar range [m]


def _scene(obstacles: list[Obstacle], start: tuple[float, float] = (1.0, 1.0)) -> World:
    world = World(level=1)
    world.reset(np.random.default_rng(0), robot_start=start, obstacles=obstacles)
    return world


# -- edge cases: lidar at the range limit -----------------------------------------------------------------
@pytest.mark.parametrize("delta", [-1e-3, 1e-3])
@pytest.mark.parametrize("kind", ["circle", "box", "wall"])
def test_lidar_obstacle_just_inside_or_outside_the_range(kind: str, delta: float) -> None:
    """Ray 0 from (3, 8) along +x meets the obstacle's near side at L + delta."""
    near_side = 3.0 + L + delta
    if kind == "circle":
        ob = Obstacle("circle", (near_side + 0.5, 8.0), 0.0, (1.0, 1.0))
    elif kind == "box":
        ob = Obstacle("box", (near_side + 0.3, 8.0), 0.0, (0.6, 0.6))
    else:  # a wall pointing away from the robot: its round end cap is met first
        ob = Obstacle("wall", (near_side + 0.1 + 1.0, 8.0), 0.0, (2.0, 0.2))
    world = _scene([ob])
    ranges = world.lidar((3.0, 8.0), 0.0)
    expected = L + delta if delta < 0 else L
    assert ranges[0] == pytest.approx(expected, abs=1e-9)
    np.testing.assert_allclose(ranges, world.lidar_pymunk((3.0, 8.0), 0.0), rtol=0.0, atol=1e-6)


def test_lidar_rays_grazing_bounding_circles_and_far_ends_agree_with_pymunk() -> None:
    """Obstacles whose bounding circles reach into the range while the obstacles themselves
    barely do (or do not), seen from many positions and headings around them."""
    obstacles = [
        Obstacle("box", (9.0, 8.0), math.pi / 4, (1.2, 1.2)),  # corner pointing at the robot
        Obstacle("wall", (12.5, 11.0), 0.6, (4.0, 0.2)),  # only an end within reach
        Obstacle("circle", (4.0, 13.6), 0.0, (1.0, 1.0)),
        Obstacle("wall", (3.0, 3.0), -0.3, (3.5, 0.3)),
    ]
    world = _scene(obstacles, start=(5.0, 8.0))
    rng = np.random.default_rng(5)
    n = 0
    for ring in (4.0, 5.0, 5.6, 6.2):  # distances around the range from the box's centre
        for phi in np.linspace(0.0, 2.0 * math.pi, 9, endpoint=False):
            p = np.array([9.0 + ring * math.cos(phi), 8.0 + ring * math.sin(phi)])
            if not (0.05 < p[0] < 15.95 and 0.05 < p[1] < 15.95) or world.clearance(p) <= 1e-3:
                continue
            heading = float(rng.uniform(-math.pi, math.pi))
            np.testing.assert_allclose(
                world.lidar(p, heading), world.lidar_pymunk(p, heading), rtol=0.0, atol=1e-6
            )
            n += 1
    assert n > 20


@pytest.mark.parametrize("far_first", [False, True])
def test_lidar_nearer_obstacle_wins_whatever_the_order(far_first: bool) -> None:
    """Ray 0 from (3, 8) along +x meets a disc at 1.5 m, then a box at 3 m (both in reach); a
    disc behind the robot is in reach but not on any forward ray's way."""
    near = Obstacle("circle", (5.0, 8.0), 0.0, (1.0, 1.0))  # near side at x = 4.5
    far = Obstacle("box", (6.5, 8.0), 0.0, (1.0, 3.0))  # near face at x = 6
    behind = Obstacle("circle", (1.5, 8.0), 0.0, (0.6, 0.6))
    obstacles = [far, behind, near] if far_first else [near, behind, far]
    world = _scene(obstacles, start=(3.0, 12.0))
    ranges = world.lidar((3.0, 8.0), 0.0)
    assert ranges[0] == pytest.approx(1.5, abs=1e-12)
    assert ranges[16] == pytest.approx(1.5 - 0.3, abs=1e-12)  # ray 16 points back at "behind"
    np.testing.assert_allclose(ranges, world.lidar_pymunk((3.0, 8.0), 0.0), rtol=0.0, atol=1e-6)


# -- sweeps and sight lines grazing an obstacle -----------------------------------------------------
@pytest.mark.parametrize("offset", [-2e-3, 2e-3, 0.05, 0.4])
@pytest.mark.parametrize("bend", [0.0, 0.02])
def test_sweep_passing_a_disc_at_the_contact_distance(offset: float, bend: float) -> None:
    """A pass whose closest approach is about robot_radius + offset from the disc (straight, or
    slightly curved so the chords' radius inflation is at work): the bounding-circle cull may
    not skip it, the verdicts match pymunk, the batch and the exact contact distance."""
    disc = Obstacle("circle", (8.0, 8.0), 0.0, (1.0, 1.0))
    world = _scene([disc])
    r, tol = world.robot_radius, world.config.sweep_tolerance
    y = 8.0 + 0.5 + r + offset
    c = np.array(
        [[6.0, y + 2.0 * bend], [1.0, -2.0 * bend], [0.0, 0.5 * bend]]
    )  # closest at t = 2, x = 8
    seg = PolySegment(0.0, 4.0, c)
    assert seg.position(2.0)[1] == pytest.approx(y)
    hit = world.sweep(seg)
    ref = world.sweep_pymunk(seg)
    assert (hit is None) == (ref is None)
    if offset < 0:
        assert hit is not None and hit.what == "circle"
    if offset > tol:  # the radius inflation never exceeds sweep_tolerance
        assert hit is None
    assert world.sweep_batch(seg.coeffs[None], 0.0, 4.0)[0] == (math.inf if hit is None else hit.t)


@pytest.mark.parametrize("offset", [-1e-4, 1e-4])
def test_line_of_sight_grazing_a_box(offset: float) -> None:
    box = Obstacle("box", (8.0, 8.0), 0.0, (1.0, 1.0))  # top face at y = 8.5
    world = _scene([box])
    a, b = (7.0, 8.5 + offset), (9.0, 8.5 + offset)
    assert world.line_of_sight(a, b) == world.line_of_sight_pymunk(a, b) == (offset > 0)
    assert world.line_of_sight((2.0, 2.0), (2.5, 2.2))  # well clear of the box


def test_line_of_sight_past_a_bounding_circle_and_through_it() -> None:
    """Diagonal sight lines whose box contains a disc (so the grid cannot decide) while the line
    itself passes the disc's bounding circle, or crosses it and the disc, or crosses only the
    bounding circle of a rotated box (its corner region): verdicts as pymunk's."""
    disc = Obstacle("circle", (8.0, 8.0), 0.0, (1.0, 1.0))
    box = Obstacle("box", (4.0, 12.0), math.pi / 4, (1.0, 1.0))  # bounding radius 0.707
    world = _scene([disc, box])
    cases = [
        ((6.0, 9.0), (9.0, 12.0), True),  # passes 0.5 + ~0.2 above the disc
        ((6.0, 6.0), (10.0, 10.0), False),  # through the disc's centre
        ((7.0, 8.5), (9.0, 8.5), False),  # tangent to the disc (touching blocks)
    ]
    # parallel to the box's upper-right edge (0.5 m from its centre), 0.6 m out (inside the
    # bounding circle, clear of the box) and 0.45 m out (through the box)
    n, u = np.array([1.0, 1.0]) / math.sqrt(2.0), np.array([1.0, -1.0]) / math.sqrt(2.0)
    for off, expected in ((0.6, True), (0.45, False)):
        p = np.array([4.0, 12.0]) + off * n
        cases.append((tuple(p - 0.4 * u), tuple(p + 0.4 * u), expected))
    for a, b, expected in cases:
        assert world.line_of_sight(a, b) == world.line_of_sight_pymunk(a, b) == expected, (a, b)
        assert world.line_of_sight(b, a) == expected


def test_leader_contact_touching_and_empty() -> None:
    world = _scene([])
    reach = world.config.robot_radius + world.config.leader_radius
    lp = world.leader.position
    assert world.leader_contact(lp + np.array([reach, 0.0]))  # touching counts
    assert not world.leader_contact(lp + np.array([reach + 1e-9, 0.0]))
    assert not world.leader_contact(np.zeros((0, 2)), np.zeros((0, 2)))
    with pytest.raises(ValueError, match="leader_positions"):
        world.leader_contact(np.zeros((3, 2)), np.zeros((2, 2)))


# -- queries follow the scene ------------------------------------------------------------------------
_LAYOUT_A = [Obstacle("circle", (5.0, 3.0), 0.0, (1.0, 1.0))]
_LAYOUT_B = [Obstacle("circle", (3.0, 5.5), 0.0, (1.0, 1.0))]


def test_queries_answer_for_the_current_scene_and_return_fresh_arrays() -> None:
    """After a reset to another layout the lidar and the sight line see the new obstacles (as a
    fresh world does, bit for bit); a returned lidar array is the caller's."""
    world = _scene(_LAYOUT_A)
    p, a, b = (3.0, 3.0), (3.0, 3.0), (7.0, 3.0)  # a -> b crosses the disc of layout A only
    first = world.lidar(p, 0.3)
    first[:] = -1.0  # the caller's array: changing it changes no later answer
    assert world.lidar(p, 0.3).tobytes() == _scene(_LAYOUT_A).lidar(p, 0.3).tobytes()
    assert world.line_of_sight(a, b) is False
    world.reset(np.random.default_rng(0), robot_start=(1.0, 1.0), obstacles=_LAYOUT_B)
    assert world.lidar(p, 0.3).tobytes() == _scene(_LAYOUT_B).lidar(p, 0.3).tobytes()
    assert world.line_of_sight(a, b) is True
    assert world.line_of_sight(a, b) == world.line_of_sight_pymunk(a, b)


def _grazing_legs(world: World, rng: np.random.Generator, r: float, n: int) -> np.ndarray:
    """Legs ``(n, 4)`` from free starts: random ones, and legs passing an obstacle's surface or
    an arena wall at ``r`` plus a tiny offset (either side), as the leader's clear-path query
    meets them."""
    geom = world.geometry
    w, h = world.arena
    starts = _free_points(world, rng, n, clearance=r + 1e-3)
    legs = []
    for k, a in enumerate(starts):
        heading = rng.uniform(-math.pi, math.pi)
        length = rng.uniform(0.5, 6.0)
        b = a + length * np.array([math.cos(heading), math.sin(heading)])
        if k % 2:  # end the leg where the moving disc just touches the nearest thing
            d, _ = geom.clearance(b[None, :])
            b = b + (d[0] - r + rng.choice([-1e-6, 1e-6, -1e-10, 1e-10])) * (a - b) / max(
                np.linalg.norm(a - b), 1e-9
            )
        b = np.clip(b, 1e-3, [w - 1e-3, h - 1e-3])
        legs.append([*a, *b])
    # legs starting beside a wall's extension and moving into its rounded end, where
    # Chipmunk reports no contact, and legs at shallow angles to the arena walls
    for ob in world.obstacles:
        if ob.kind != "wall":
            continue
        p, q = ob.vertices
        u = (q - p) / np.linalg.norm(q - p)
        normal = np.array([-u[1], u[0]])
        for _ in range(10):
            side = rng.uniform(-1.0, 1.0) * (ob.radius + r)
            a = q + rng.uniform(0.6, 2.0) * u + side * normal
            b = q + rng.uniform(-0.5, 0.3) * u + (side + rng.normal(0.0, 0.05)) * normal
            legs.append([*a, *b])
    for _ in range(20):
        y = r + rng.uniform(0.0, 0.2)
        x0 = rng.uniform(1.0, w - 1.0)
        legs.append([x0, y + rng.uniform(0.05, 0.3), x0 + rng.uniform(-4.0, 4.0), y - 0.1])
    return np.array(legs)


@pytest.mark.parametrize("level", [1, 2])
def test_thick_segment_verdict_agrees_with_pymunk(level: int) -> None:
    """Wherever the compiled leg check decides (CLEAR or BLOCKED), pymunk's thick-segment query
    gives that answer; it leaves only legs within its margin of a contact to pymunk."""
    from trajext_gym.world._kernels import BLOCKED, CLEAR, UNSURE, thick_segment_verdict
    from trajext_gym.world.obstacles import thick_segment_query

    counts = {CLEAR: 0, BLOCKED: 0, UNSURE: 0}
    blind = 0
    for seed in range(3):
        world = _world(level, seed)
        cfg = world.config
        r = cfg.leader_radius + cfg.leader_margin
        tables = (*world.geometry._kernel_tables, world._segments)
        for ax, ay, bx, by in _grazing_legs(world, np.random.default_rng(seed), r, 300).tolist():
            v = thick_segment_verdict(*tables, ax, ay, bx, by, r, 1e-7)
            counts[v] += 1
            if v != UNSURE:
                hit = thick_segment_query(world.space, (ax, ay), (bx, by), r, SCENE)
                assert (hit is None) == (v == CLEAR), (seed, ax, ay, bx, by, v)
            if v == CLEAR:
                line = np.linspace([ax, ay], [bx, by], 400)
                blind += bool(world.geometry.clearance(line)[0].min() < r - 1e-3)
    assert counts[CLEAR] > 100 and counts[BLOCKED] > 100, counts
    assert counts[UNSURE] < 0.05 * sum(counts.values()), counts
    assert blind > 0  # CLEAR where the disc does meet a wall's end: Chipmunk's blind spot


def test_pymunk_space_is_built_on_first_use_and_answers_for_the_scene() -> None:
    """An env's episode never needs pymunk (the leader's leg check is compiled): the space is
    built only when asked for, with the bodies where the leader and the robot are, and a reset
    drops it."""
    import gymnasium as gym

    import trajext_gym  # noqa: F401  (registers the ids)

    env = gym.make("TrajExt/LeaderFollowCluttered-v0")
    env.reset(seed=3)
    env.action_space.seed(3)
    for _ in range(60):
        _, _, te, tr, _ = env.step(env.action_space.sample())
        if te or tr:
            env.reset()
    world = env.unwrapped.world
    assert vars(world)["_space"] is None
    space = world.space
    assert world.space is space and vars(world)["_space"] is space
    assert tuple(world._leader_body.position) == tuple(world.leader.position)
    assert tuple(world._robot_body.position) == tuple(world.robot_position)
    rng = np.random.default_rng(1)
    hits = 0
    for p in rng.uniform(0.0, world.arena, (200, 2)):
        assert world.collides(p) == world.collides_pymunk(p)
        hits += world.collides(p)
    assert 0 < hits < 200
    env.reset(seed=4)
    assert vars(world)["_space"] is None and world.space is not space
    env.close()
