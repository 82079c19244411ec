"""Edge cases of the fast paths: the occupancy grid (the leader's leg check), the kernels'
bounding-circle culls (lidar at the range limit, rays grazing bounding circles, obstacles behind
one another), sweeps and sight lines grazing obstacles, and the vectorised greedy layout
acceptance.

Every fast answer is checked against pymunk or against a direct, independent computation.
"""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from trajext_gym.core import PolySegment
from trajext_gym.world import Obstacle, World
from trajext_gym.world.obstacles import _accept_greedy

L = 5.0  # default lidar range [m]


def _scene(obstacles: list[Obstacle], start: tuple[float, float] = (1.0, 1.0)) -> World:
    world = World(level=1)
    world.reset(np.random.default_rng(0), robot_start=start, obstacles=obstacles)
    return world


def _reference_near(world: World, lo: np.ndarray, hi: np.ndarray, margin: float) -> np.ndarray:
    """Bounding circles within ``margin`` of the box, straight from the obstacle list."""
    out = []
    for ob in world.obstacles:
        c = np.asarray(ob.center)
        gap = np.maximum(np.maximum(lo - c, c - hi), 0.0)
        out.append(math.hypot(*gap) <= ob.bounding_radius + margin)
    return np.array(out, dtype=bool)


# -- occupancy grid ---------------------------------------------------------------------------
_WORLDS = {level: World(level=level) for level in (1, 2)}
for _lvl, _w in _WORLDS.items():
    _w.reset(np.random.default_rng(40 + _lvl))


@given(
    level=st.sampled_from([1, 2]),
    x=st.floats(-3.0, 19.0),
    y=st.floats(-3.0, 19.0),
    w=st.floats(0.0, 3.0),
    h=st.floats(0.0, 3.0),
    margin=st.floats(0.0, 0.8),
)
def test_grid_never_clears_a_box_that_is_near_an_obstacle(
    level: int, x: float, y: float, w: float, h: float, margin: float
) -> None:
    world = _WORLDS[level]
    geom = world.geometry
    lo, hi = np.array([x, y]), np.array([x + w, y + h])
    ref = _reference_near(world, lo, hi, margin)
    if geom.clear_box(x, y, x + w, y + h, margin):
        assert not ref.any()


def test_grid_clears_open_space_and_not_a_touching_box() -> None:
    disc = Obstacle("circle", (8.0, 8.0), 0.0, (1.0, 1.0))  # bounding radius 0.5
    world = _scene([disc])
    geom = world.geometry
    assert geom.clear_box(1.0, 1.0, 2.0, 2.0, 0.2)  # far away: provably clear
    # a box whose right side is 0.2 + 0.5 - 1e-6 from the centre: near for margin 0.2
    x1 = 8.0 - 0.7 + 1e-6
    assert not geom.clear_box(6.0, 7.9, x1, 8.1, 0.2)
    # beyond the grid's margin the grid never answers
    assert not geom.clear_box(1.0, 1.0, 2.0, 2.0, geom._grid_margin + 0.1)
    assert not geom.clear_box(1.0, 1.0, math.inf, 2.0, 0.0)
    with pytest.raises(ValueError, match="grid_margin"):
        type(geom)(world.obstacles, 16.0, 16.0, grid_margin=-1.0)


def test_grid_is_conservative_for_obstacles_at_the_arena_border_and_boxes_outside() -> None:
    # an obstacle touching the border: its grown square sticks out of the arena (clamped cells)
    disc = Obstacle("circle", (0.6, 8.0), 0.0, (1.0, 1.0))
    world = _scene([disc], start=(8.0, 8.0))
    geom = world.geometry
    lo, hi = (
        np.array([-1.0, 7.5]),
        np.array([-0.05, 8.5]),
    )  # entirely outside the arena, 0.15 m away
    assert _reference_near(world, lo, hi, 0.2).any()
    assert not geom.clear_box(-1.0, 7.5, -0.05, 8.5, 0.2)


# -- lidar at the range limit -----------------------------------------------------------------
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
def _line(a: tuple[float, float], b: tuple[float, float], duration: float = 4.0) -> PolySegment:
    pa, pb = np.asarray(a), np.asarray(b)
    return PolySegment(0.0, duration, np.stack([pa, (pb - pa) / duration]))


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


# -- layout acceptance --------------------------------------------------------------------------
def _greedy_reference(
    xs: list[float], ys: list[float], rb: list[float], fits: list[bool], gap: float, wanted: int
) -> list[int]:
    """The greedy scan as specified: accept j if hypot(...) >= (rb_j + gap) + rb_i for all accepted."""
    acc: list[int] = []
    for j in range(len(xs)):
        if not fits[j]:
            continue
        if all(math.hypot(xs[j] - xs[i], ys[j] - ys[i]) >= (rb[j] + gap) + rb[i] for i in acc):
            acc.append(j)
            if len(acc) >= wanted:
                break
    return acc


@given(
    pts=st.lists(
        st.tuples(
            st.integers(0, 12), st.integers(0, 12), st.sampled_from([0.5, 1.0, 1.5]), st.booleans()
        ),
        min_size=1,
        max_size=300,
    ),
    gap=st.sampled_from([0.5, 1.0, 2.0]),
    wanted=st.integers(1, 40),
)
def test_vectorised_acceptance_equals_the_greedy_scan(
    pts: list[tuple[int, int, float, bool]], gap: float, wanted: int
) -> None:
    """Integer coordinates and binary radii put many pairs exactly on the threshold (3-4-5
    triangles, equal sums), where only math.hypot decides."""
    xs = [float(p[0]) for p in pts]
    ys = [float(p[1]) for p in pts]
    rb = [p[2] for p in pts]
    fits = [p[3] or i % 3 == 0 for i, p in enumerate(pts)]
    got = _accept_greedy(np.array(xs), np.array(ys), np.array(rb), np.array(fits), gap, wanted)
    assert got == _greedy_reference(xs, ys, rb, fits, gap, wanted)


def test_vectorised_acceptance_on_generated_candidates() -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        n = 1500
        xs, ys = rng.uniform(0.0, 16.0, n), rng.uniform(0.0, 16.0, n)
        rb = rng.uniform(0.2, 1.2, n)
        fits = rng.random(n) < 0.95
        got = _accept_greedy(xs, ys, rb, fits, 0.9, 26)
        assert got == _greedy_reference(
            xs.tolist(), ys.tolist(), rb.tolist(), fits.tolist(), 0.9, 26
        )
        assert len(got) > 5


@pytest.mark.parametrize("level", [1, 2])
def test_leader_leg_check_agrees_with_the_pymunk_query(level: int) -> None:
    """The grid shortcut of the leader's leg check answers exactly as the thick-segment query
    (the source of truth), on legs in the open, along the walls and through clutter."""
    import pymunk

    from trajext_gym.world.obstacles import CAT_OBSTACLE, CAT_WALL, thick_segment_query

    world = _WORLDS[level]
    cfg = world.config
    r = cfg.leader_radius + cfg.leader_margin
    scene = pymunk.ShapeFilter(mask=CAT_OBSTACLE | CAT_WALL)
    rng = np.random.default_rng(level)
    shortcut = blocked = 0
    for _ in range(300):
        a = rng.uniform(0.0, 16.0, 2)
        b = a + rng.uniform(-2.5, 2.5, 2)
        ref = thick_segment_query(world.space, tuple(a), tuple(b), r, scene) is None
        assert world._leader_clear(a, b) == ref
        blocked += not ref
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        shortcut += bool(
            lo.min() > r
            and hi.max() < 16.0 - r
            and world.geometry.clear_box(lo[0], lo[1], hi[0], hi[1], r + 1e-6)
        )
    assert 0 < blocked < 300 and shortcut > 0  # both answers and the shortcut exercised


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
