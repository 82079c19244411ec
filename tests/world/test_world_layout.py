"""Layouts per level: reproducible from the seed, obstacle counts, clear starts (pymunk checks);
the compiled layout and geometry tables give the floats of their numpy and per-obstacle forms."""

import math

import numpy as np
import pymunk
import pytest

from trajext_gym.world import World
from trajext_gym.world.config import OBSTACLE_KINDS, WorldConfig
from trajext_gym.world.obstacles import CAT_OBSTACLE, CAT_WALL, Geometry, Obstacle, generate_layout

SCENE = pymunk.ShapeFilter(mask=CAT_OBSTACLE | CAT_WALL)


def _scene_signature(world: World) -> tuple:
    shapes = []
    for s in world.space.shapes:
        if isinstance(s, pymunk.Poly):
            shapes.append(("poly", tuple(tuple(v) for v in s.get_vertices())))
        elif isinstance(s, pymunk.Segment):
            shapes.append(("seg", tuple(s.a), tuple(s.b), s.radius))
        else:
            shapes.append(("circle", tuple(s.offset), s.radius, tuple(s.body.position)))
    return tuple(shapes)


def _run(seed: int, level: int, steps: int = 30) -> tuple:
    world = World(level=level)
    world.reset(np.random.default_rng(seed))
    path = [world.step_leader(2.0)[1].copy() for _ in range(steps)]
    return _scene_signature(world), world.robot_position.tobytes(), np.concatenate(path).tobytes()


@pytest.mark.parametrize("level", [0, 1, 2])
def test_same_seed_same_world_bit_for_bit(level: int) -> None:
    assert _run(11, level) == _run(11, level)


@pytest.mark.parametrize("level", [1, 2])
def test_different_seeds_differ(level: int) -> None:
    a, b = _run(1, level, 5), _run(2, level, 5)
    assert a[0] != b[0]
    assert a[2] != b[2]


def test_obstacle_counts_by_level() -> None:
    for seed in range(6):
        counts = []
        for level in (0, 1, 2):
            world = World(level=level)
            world.reset(np.random.default_rng(seed))
            counts.append(len(world.obstacles))
        assert counts[0] == 0
        assert counts[1] > 0
        assert counts[2] > counts[1]


@pytest.mark.parametrize("level", [1, 2])
def test_obstacles_keep_the_gap(level: int) -> None:
    world = World(level=level)
    gap = world.config.obstacle_gap[level]
    w, h = world.arena
    for seed in range(5):
        world.reset(np.random.default_rng(seed))
        obs = world.obstacles
        for i, a in enumerate(obs):
            r = a.bounding_radius
            assert gap + r <= a.center[0] <= w - gap - r
            assert gap + r <= a.center[1] <= h - gap - r
            for b in obs[i + 1 :]:
                assert math.dist(a.center, b.center) >= r + b.bounding_radius + gap


@pytest.mark.parametrize("level", [0, 1, 2])
def test_robot_and_leader_start_clear(level: int) -> None:
    world = World(level=level)
    cfg = world.config
    for seed in range(8):
        world.reset(np.random.default_rng(seed))
        space = world.space
        r = world.robot_position
        lp = world.leader.position
        # pymunk as the judge: nothing within the robot radius + clearance
        assert (
            space.point_query_nearest(
                tuple(r), cfg.robot_radius + cfg.robot_start_clearance - 1e-9, SCENE
            )
            is None
        )
        assert (
            space.point_query_nearest(
                tuple(lp), cfg.leader_radius + cfg.leader_margin - 1e-9, SCENE
            )
            is None
        )
        assert math.dist(r, lp) == pytest.approx(cfg.robot_start_distance)
        assert world.line_of_sight(r, lp)
        assert not world.collides(r)


def test_robot_start_given_is_used() -> None:
    world = World(level=0)
    world.reset(np.random.default_rng(0), robot_start=(3.0, 4.0))
    assert world.robot_position.tolist() == [3.0, 4.0]
    assert math.dist(world.robot_position, world.leader.position) == pytest.approx(
        world.config.robot_start_distance
    )


def test_world_does_not_import_gymnasium_or_renderers() -> None:
    import subprocess
    import sys

    code = (
        "import sys, trajext_gym.world; "
        "print(','.join(m for m in ('gymnasium', 'torch', 'pygame', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


# -- the compiled layout and tables against the numpy and per-obstacle formulations ----------
def _reference_layout(config: WorldConfig, rng: np.random.Generator) -> list[Obstacle]:
    """``generate_layout`` as numpy arrays and a Python greedy scan (its formulation before
    the candidates moved into the kernel ``layout_rows``)."""
    wanted = config.obstacles_wanted
    if wanted == 0:
        return []
    u = rng.random((config.placement_attempts * wanted, 6))
    kind = np.minimum(
        np.searchsorted(np.cumsum(config.obstacle_kind_probs), u[:, 0], side="right"), 2
    )

    def lerp(bounds: tuple[float, float], x: np.ndarray) -> np.ndarray:
        return bounds[0] + (bounds[1] - bounds[0]) * x

    is_box, is_wall = kind == 0, kind == 1
    a = np.where(
        is_box,
        lerp(config.box_size, u[:, 1]),
        np.where(
            is_wall, lerp(config.wall_length, u[:, 1]), 2.0 * lerp(config.circle_radius, u[:, 1])
        ),
    )
    b = np.where(
        is_box,
        lerp(config.box_size, u[:, 2]),
        np.where(is_wall, lerp(config.wall_width, u[:, 2]), a),
    )
    angle = np.where(kind == 2, 0.0, math.pi * u[:, 3])
    rb = np.where(is_box, 0.5 * np.hypot(a, b), np.where(is_wall, 0.5 * (a + b), 0.5 * a))
    lo = rb + config.gap
    xs = lo + (config.arena_width - 2.0 * lo) * u[:, 4]
    ys = lo + (config.arena_height - 2.0 * lo) * u[:, 5]
    fits = (config.arena_width - lo >= lo) & (config.arena_height - lo >= lo)
    accepted: list[int] = []
    for j in range(u.shape[0]):
        if len(accepted) == wanted:
            break
        if fits[j] and all(
            math.hypot(xs[j] - xs[i], ys[j] - ys[i]) >= lo[j] + rb[i] for i in accepted
        ):
            accepted.append(j)
    return [
        Obstacle(
            OBSTACLE_KINDS[int(kind[j])],
            (float(xs[j]), float(ys[j])),
            float(angle[j]),
            (float(a[j]), float(b[j])),
        )
        for j in accepted
    ]


_LAYOUT_CONFIGS = [
    {"level": 0},
    {"level": 1},
    {"level": 2},
    {"level": 2, "obstacle_kind_probs": (0.0, 1.0, 0.0)},
    {"level": 1, "obstacle_kind_probs": (0.0, 0.0, 1.0), "num_obstacles": (0, 40, 40)},
    {"level": 2, "obstacle_kind_probs": (1.0, 0.0, 0.0), "box_size": (3.0, 9.0)},
]


@pytest.mark.parametrize("kwargs", _LAYOUT_CONFIGS)
def test_layout_kernel_gives_the_numpy_formulations_obstacles(kwargs: dict) -> None:
    config = WorldConfig(**kwargs)
    kinds = set()
    for seed in range(150):
        got = generate_layout(config, np.random.default_rng(seed))
        want = _reference_layout(config, np.random.default_rng(seed))
        assert got == want, (kwargs, seed)
        kinds.update(ob.kind for ob in got)
    if config.obstacles_wanted:  # (the configs reach every kind)
        assert kinds == {
            k for k, p in zip(OBSTACLE_KINDS, config.obstacle_kind_probs, strict=True) if p > 0
        }


def _reference_tables(obstacles: list[Obstacle]) -> tuple[np.ndarray, ...]:
    """``Geometry``'s tables built obstacle by obstacle from ``Obstacle.vertices``, ``.radius``
    and ``.bounding_radius`` (its formulation before ``geometry_tables``)."""

    def edge(p: np.ndarray, q: np.ndarray, r: float, idx: int) -> list[float]:
        a0, a1, b0, b1 = float(p[0]), float(p[1]), float(q[0]), float(q[1])
        e0, e1 = b0 - a0, b1 - a1
        length = math.hypot(e0, e1)
        return [
            a0,
            a1,
            e1,
            -e0,
            a0 * e1 + a1 * -e0,
            -a1,
            a0,
            e0 / length,
            e1 / length,
            length,
            r,
            idx,
        ]

    obs, edges, discs = [], [], []
    for i, ob in enumerate(obstacles):
        cx, cy = float(ob.center[0]), float(ob.center[1])
        e0 = len(edges)
        if ob.kind == "box":
            vs = ob.vertices
            edges += [edge(vs[j], vs[(j + 1) % 4], 0.0, i) for j in range(4)]
            shape = [
                0.0,
                cx,
                cy,
                math.cos(ob.angle),
                math.sin(ob.angle),
                0.5 * ob.size[0],
                0.5 * ob.size[1],
            ]
            disc = [0.0] * 6
        elif ob.kind == "wall":
            p, q = ob.vertices
            r = ob.radius
            edges += [edge(p, q, r, i), edge(q, p, r, i)]
            dx, dy = float(q[0] - p[0]), float(q[1] - p[1])
            shape = [1.0, float(p[0]), float(p[1]), dx, dy, r, 1.0 / (dx * dx + dy * dy)]
            disc = [float(p[0]), float(p[1]), float(q[0]), float(q[1]), r, 2.0]
        else:
            shape = [2.0, cx, cy, ob.radius, 0.0, 0.0, 0.0]
            disc = [cx, cy, 0.0, 0.0, ob.radius, 1.0]
        obs.append([cx, cy, ob.bounding_radius + 1e-9, *shape, e0, len(edges)])
        discs.append(disc)
    return (
        np.asarray(obs, dtype=np.float64).reshape(-1, 12),
        np.asarray(edges, dtype=np.float64).reshape(-1, 12),
        np.asarray(discs, dtype=np.float64).reshape(-1, 6),
        np.asarray([ob.center for ob in obstacles], dtype=np.float64).reshape(-1, 2),
        np.asarray([ob.bounding_radius for ob in obstacles], dtype=np.float64),
    )


def test_geometry_tables_are_the_obstacles_floats() -> None:
    scenes = [
        [],
        [
            Obstacle("box", (3, 4), 1, (2, 1)),
            Obstacle("wall", (5, 5), 0, (3, 1)),
            Obstacle("circle", (1, 1), 0, (2, 2)),
        ],
        [
            Obstacle("wall", (2.5, 7.25), -2.0, (0.75, 0.2)),
            Obstacle("box", (9.0, 1.5), math.pi, (0.4, 3.0)),
        ],
    ]
    for kwargs in _LAYOUT_CONFIGS[1:4]:
        config = WorldConfig(**kwargs)
        scenes += [generate_layout(config, np.random.default_rng(s)) for s in range(60)]
    for obstacles in scenes:
        g = Geometry(obstacles, 20.0, 20.0)
        got = (g._obs, g._edges, g._discs, g.bound_c, g.bound_r)
        for name, x, y in zip(
            ("obs", "edges", "discs", "bound_c", "bound_r"),
            got,
            _reference_tables(obstacles),
            strict=True,
        ):
            assert x.dtype == y.dtype and x.shape == y.shape, (name, obstacles)
            assert x.tobytes() == y.tobytes(), (name, obstacles)
