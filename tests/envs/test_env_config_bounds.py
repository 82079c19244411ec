"""Hostile configs and actions: every bad value is a one-line ValueError naming the field.

Covers the type of every int field (no float/bool leak), the documented upper (and lower)
bounds that keep a reset cheap, the solver's parameters, cross-field contradictions, the reward
weights (the reward stays finite), the action checks, and a hypothesis fuzz test over random
fields and random bad values.
"""

from __future__ import annotations

import math
import tracemalloc
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trajext_gym.envs import LeaderFollowConfig, LeaderFollowEnv, RewardWeights
from trajext_gym.envs.reward import unweighted_terms, weighted_terms
from trajext_gym.world import WorldConfig

ID = "TrajExt/LeaderFollow-v0"


def _refused(names: tuple[str, ...], **kwargs: Any) -> str:
    """``gymnasium.make(ID, **kwargs)`` must raise a one-line ValueError naming every name."""
    with pytest.raises(ValueError) as info:
        gymnasium.make(ID, **kwargs)
    msg = str(info.value)
    assert "\n" not in msg, msg
    for name in names:
        assert name in msg, (name, msg)
    return msg


# -- int fields: no float / bool / str leak ------------------------------------------------------
@pytest.mark.parametrize("level", [1.0, 0.0, 2.0, np.float64(1.0), True, False, "1", None, [1]])
def test_a_level_that_is_not_an_int_names_level(level: Any) -> None:
    _refused(("level",), level=level)
    with pytest.raises(ValueError, match="level"):
        LeaderFollowConfig(level=level)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("n", 5.0),
        ("n", True),
        ("m", 2.0),
        ("m", False),
        ("lidar_rays", 32.0),
        ("lidar_rays", True),
        ("num_obstacles", (0, 10.0, 26)),
        ("num_obstacles", (0, True, 26)),
        ("placement_attempts", 60.0),
        ("leader_history", 50.0),
        ("sweep_min_chords", True),
        ("sweep_max_chords", 64.0),
    ],
)
def test_int_fields_refuse_floats_and_bools(field: str, value: Any) -> None:
    _refused((field,), **{field: value})


def test_numpy_scalars_are_accepted_and_stored_as_python_numbers() -> None:
    cfg = LeaderFollowConfig.from_kwargs(
        level=np.int64(2), n=np.int32(5), dt=np.float32(2.0), lidar_rays=np.int64(16)
    )
    assert type(cfg.level) is int and cfg.level == 2
    assert type(cfg.n) is int and type(cfg.dt) is float
    assert type(cfg.world_config.lidar_rays) is int and cfg.world_config.level == 2


# -- upper (and lower) bounds: nothing explodes the work ------------------------------------------
@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("arena_width", 1e9),
        ("arena_height", 101.0),
        ("arena_width", 10**400),  # (an int too large for a float)
        ("leader_substep", 1e-9),
        ("num_obstacles", (0, 10**9, 26)),
        ("placement_attempts", 10**6),
        ("lidar_rays", 10**7),
        ("leader_history", 10**9),
        ("sweep_max_chords", 10**9),
        ("wall_thickness", 1e6),
        ("lidar_range", 1e9),
        ("dt", 200.0),
        ("dt", 1e-9),
        ("n", 10**12),
        ("m", 10**6),
        ("v_max", 1e9),
        ("c_max", 1e300),
        ("sight_range", 1e300),
        ("lost_time", 1e300),
        ("track_sigma", 1e-300),
    ],
)
def test_sizes_and_time_steps_are_bounded(field: str, value: Any) -> None:
    _refused((field,), **{field: value})


def test_tiny_legs_are_refused_naming_the_leg_and_the_substep() -> None:
    # 1e-9 m legs would be planned by the million per step
    _refused(("leader_leg_length", "leader_substep"), leader_leg_length=(1e-9, 1e-9))
    _refused(("leader_reverse_length", "leader_substep"), leader_reverse_length=(1e-6, 1.0))


def test_substeps_per_step_are_capped() -> None:
    # 0.001 s substeps are fine for dt = 1 s (1000 per step), not for dt = 2 s
    gymnasium.make(ID, dt=1.0, leader_substep=0.001, lost_time=20.0).close()
    _refused(("dt", "leader_substep", "1000"), dt=2.0, leader_substep=0.001)


def test_the_largest_accepted_scene_resets_in_modest_memory() -> None:
    """Every size at (or near) its upper bound at once: a reset stays in modest memory and the
    env still steps (its time is a benchmark figure, not a unit test: ~0.25 s measured)."""
    env = gymnasium.make(
        "TrajExt/LeaderFollowCluttered-v0",
        arena_width=100.0,
        arena_height=100.0,
        num_obstacles=(200, 200, 200),
        placement_attempts=1000,
        lidar_rays=1024,
        lidar_range=math.hypot(100.0, 100.0),
        leader_history=100_000,
        sweep_min_chords=1024,
        sweep_max_chords=1024,
        n=15,
        m=8,
        dt=0.1,
        objective="min-jerk",
    )
    env.reset(seed=0)  # (compiled kernels loaded)
    tracemalloc.start()
    try:
        for seed in (1, 2):
            env.reset(seed=seed)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(env.unwrapped.world.obstacles) == 200
    assert peak < 300e6, peak  # measured ~75 MB
    obs, reward, *_ = env.step(np.zeros(2, dtype=np.float32))
    assert np.all(np.isfinite(obs)) and math.isfinite(float(reward))
    env.close()


def test_bounds_are_inclusive_where_documented() -> None:
    cfg = LeaderFollowConfig.from_kwargs(
        arena_width=100.0, lidar_rays=1024, placement_attempts=1000, n=15, objective="min-jerk"
    )
    assert cfg.world_config.arena_width == 100.0 and cfg.n == 15
    LeaderFollowConfig.from_kwargs(dt=60.0, lost_time=60.0, n=5, m=1)
    LeaderFollowConfig.from_kwargs(reward={"collision": 1e6, "leader_lost": 1e6})


# -- the solver's parameters ----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "field"), [({"dt": 200.0}, "dt"), ({"dt": 1e-9}, "dt"), ({"n": 10**12}, "n")]
)
def test_solver_parameters_are_checked_before_the_solver_is_built(
    kwargs: dict[str, Any], field: str
) -> None:
    msg = _refused((field,), **kwargs)
    assert "linearly dependent" not in msg and "too big" not in msg


def test_a_solver_failure_names_all_its_fields() -> None:
    # within every range, but the degree-13 rows over a 16 s segment are numerically dependent
    msg = _refused(
        ("dt=2.0 s", "n=13", "m=8", "objective='min-jerk'", "continuity='C1'"),
        n=13,
        m=8,
        objective="min-jerk",
    )
    assert "linearly dependent" in msg


# -- cross-field contradictions ---------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "names"),
    [
        ({"sight_range": 0.5}, ("sight_range", "robot_start_distance")),
        (
            {"robot_start_distance": 3.0, "lost_distance": 2.0},
            ("lost_distance", "robot_start_distance"),
        ),
        ({"follow_distance": 2.0, "sight_range": 1.5}, ("sight_range", "follow_distance")),
        ({"follow_distance": 7.0}, ("lost_distance", "follow_distance")),
        ({"robot_start_distance": 0.4}, ("robot_start_distance", "robot_radius", "leader_radius")),
        ({"v_curv": 0.4}, ("v_curv", "v_max")),
        ({"lost_time": 1.0}, ("lost_time", "dt")),
        ({"lidar_range": 30.0}, ("lidar_range", "arena_width", "arena_height")),
        ({"track_sigma": 6.0}, ("track_sigma", "lost_distance", "follow_distance")),
        ({"success_tolerance": 5.0}, ("success_tolerance", "lost_distance", "follow_distance")),
    ],
)
def test_contradicting_fields_are_refused_naming_both(
    kwargs: dict[str, Any], names: tuple[str, ...]
) -> None:
    _refused(names, **kwargs)


def test_the_start_is_consistent_with_the_sensing_and_the_loss_rule() -> None:
    """The accepted limit cases: the robot starts seeing the leader and is not lost at once."""
    env = gymnasium.make(ID, sight_range=1.0, robot_start_distance=1.0, follow_distance=1.0)
    _, info = env.reset(seed=0)
    assert info["leader_visible"] and info["distance_to_leader"] == pytest.approx(1.0)
    env.close()
    env = gymnasium.make(ID, robot_start_distance=3.0, lost_distance=4.0)
    env.reset(seed=0)
    *_, info = env.step(np.zeros(2, dtype=np.float32))
    assert not info["leader_lost"]
    env.close()


# -- reward weights -----------------------------------------------------------------------------------
def test_huge_reward_weights_are_refused() -> None:
    _refused(("reward.alive",), reward={"alive": 1e308, "tracking": 1e308})
    _refused(("reward.collision",), reward={"collision": 1e7})
    _refused(("reward.stop",), reward={"stop": float("inf")})
    with pytest.raises(ValueError, match=r"reward\.tracking"):
        RewardWeights(tracking=True)  # type: ignore[arg-type]


def test_the_reward_is_finite_with_every_weight_at_its_bound() -> None:
    big = RewardWeights(
        alive=1e6,
        tracking=1e6,
        rejection=3e5,
        stop=3e5,
        smoothness=3e5,
        collision=1e6,
        leader_lost=1e6,
    )
    cfg = LeaderFollowConfig(reward=big)
    for flags in np.ndindex(2, 2, 2, 2, 2):
        rejected, at_rest, standing, collision, lost = (bool(f) for f in flags)
        for distance in (0.0, cfg.follow_distance, cfg.lost_distance, 1e300):
            for jump in (0.0, 1.0, 1e300, math.inf):
                raw = unweighted_terms(
                    cfg,
                    distance=distance,
                    rejected=rejected,
                    at_rest=at_rest,
                    leader_standing=standing,
                    accel_jump=jump,
                    collision=collision,
                    leader_lost=lost,
                )
                assert all(-1.0 <= v <= 1.0 for v in raw.values()), raw
                terms = weighted_terms(raw, cfg.reward)
                assert all(math.isfinite(v) for v in terms.values()), terms
                assert math.isfinite(sum(terms.values()))
    env = gymnasium.make(ID, config=cfg)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(40):
        _, reward, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        assert math.isfinite(float(reward)) and all(map(math.isfinite, info["rewards"].values()))
        if term or trunc:
            env.reset()
    env.close()


# -- actions ---------------------------------------------------------------------------------------------
class _BadArray:
    def __array__(self, *args: Any, **kwargs: Any) -> np.ndarray:
        raise RuntimeError("no array\nfor you")


_BAD_ACTIONS = [
    {"x": 0.1, "y": 0.2},
    [0.1 + 0.2j, 0.0],
    np.array([0.1, 0.2], dtype=complex),
    np.array([0.1 + 0j, 0.2 + 0j]),  # (complex with zero imaginary parts too)
    ["0.5", "0.1"],
    np.array(["0.5", "0.1"]),
    [b"0.5", b"0.1"],
    [object(), object()],
    object(),
    None,
    "0.5 0.1",
    b"ab",
    [True, False],
    (np.bool_(True), 0.1),
    np.array([True, False]),
    [0.1, [0.2]],
    {0.1, 0.2},
    [None, 0.1],
    _BadArray(),
    [_BadArray(), 0.1],
    (x for x in (0.1, 0.2)),
    [10**400, 0.0],
    np.array(["2020-01-01", "2020-01-02"], dtype="datetime64[D]"),
]


@pytest.mark.parametrize("bad", _BAD_ACTIONS, ids=lambda a: type(a).__name__)
def test_an_action_that_is_not_a_real_numeric_array_is_a_value_error(
    make_env: Any, bad: Any
) -> None:
    env, twin = make_env(seed=5), make_env(seed=5)
    good = np.array([0.3, 0.1], dtype=np.float32)
    env.step(good)
    twin.step(good)
    for call in (env.step, env.check_waypoint, env.action_to_waypoint):
        with pytest.raises(ValueError, match="action") as info:
            call(bad)
        assert "\n" not in str(info.value), str(info.value)
    # nothing changed: both envs continue identically
    for _ in range(3):
        assert data_equivalence(env.step(good), twin.step(good), exact=True)


def test_accepted_action_forms_still_give_the_same_floats(make_env: Any) -> None:
    env: LeaderFollowEnv = make_env()
    ref = env._clip_values(np.array([0.25, -3.0]))
    for form in (
        [0.25, -3.0],
        (0.25, -3.0),
        [np.float32(0.25), np.int64(-3)],
        np.array([0.25, -3.0], dtype=np.float32),
        np.array([0.25, -3.0], dtype=np.float16),
    ):
        assert env._clip_values(form) == ref == [0.25, -1.0]
    assert env._clip_values(np.array([1, 0], dtype=np.int8)) == [1.0, 0.0]


# -- fuzz: random bad values for random fields -------------------------------------------------------
_WRONG_TYPES = st.sampled_from(
    ["1", "", None, [1.0], {}, {"a": 1}, 1 + 2j, b"1", np.array([1.0, 2.0]), object()]
)
_NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])
_HUGE = st.sampled_from([1e12, 1e100, 1e308, 10**12, 10**400])
_NEGATIVE = st.floats(max_value=-1e-9, allow_nan=False, allow_infinity=False) | st.integers(
    max_value=-1
)
_TINY = st.floats(min_value=1e-300, max_value=1e-7)
_BOOLS = st.sampled_from([True, False, np.bool_(True)])

_REAL = "real"  # a real number; negative, huge, non-finite and non-numbers are bad
_INT = "int"  # an int; also floats and bools are bad
# fields where a tiny positive value is bad too (a lower bound, or a contradiction it causes)
_TINY_BAD = {
    "dt",
    "track_sigma",
    "leader_substep",
    "arena_width",
    "arena_height",
    "follow_distance",
    "lost_distance",
    "lost_time",
    "sight_range",
    "v_max",
    "robot_start_distance",
    "leader_speed_max",
}
_ENV_FIELDS: dict[str, str] = {
    "dt": _REAL,
    "m": _INT,
    "n": _INT,
    "v_max": _REAL,
    "c_max": _REAL,
    "v_curv": _REAL,
    "omega_max": _REAL,
    "action_scale": _REAL,
    "sight_range": _REAL,
    "follow_distance": _REAL,
    "track_sigma": _REAL,
    "lost_distance": _REAL,
    "lost_time": _REAL,
    "success_tolerance": _REAL,
}
_WORLD_FIELDS: dict[str, str] = {
    "arena_width": _REAL,
    "arena_height": _REAL,
    "wall_thickness": _REAL,
    "placement_attempts": _INT,
    "robot_radius": _REAL,
    "robot_start_distance": _REAL,
    "robot_start_clearance": _REAL,
    "leader_radius": _REAL,
    "leader_margin": _REAL,
    "leader_speed_min": _REAL,
    "leader_speed_max": _REAL,
    "leader_turn_max": _REAL,
    "leader_substep": _REAL,
    "leader_history": _INT,
    "leader_yield_margin": _REAL,
    "leader_yield_patience": _REAL,
    "lidar_rays": _INT,
    "lidar_range": _REAL,
    "sweep_tolerance": _REAL,
    "sweep_min_chords": _INT,
    "sweep_max_chords": _INT,
}
# sequence fields: (defaults, kind of the entries)
_WORLD_TUPLES: dict[str, tuple[tuple[Any, ...], str]] = {
    "num_obstacles": ((0, 10, 26), _INT),
    "obstacle_gap": ((1.5, 1.5, 0.9), _REAL),
    "obstacle_kind_probs": ((0.5, 0.25, 0.25), _REAL),
    "box_size": ((0.4, 1.6), _REAL),
    "wall_length": ((1.5, 4.0), _REAL),
    "wall_width": ((0.1, 0.3), _REAL),
    "circle_radius": ((0.2, 0.7), _REAL),
    "leader_leg_length": ((1.0, 4.0), _REAL),
    "leader_pause": ((2.0, 6.0), _REAL),
    "leader_reverse_length": ((0.8, 2.5), _REAL),
    "leader_model_probs": ((0.5, 0.3, 0.2), _REAL),
}
_CHOICES: dict[str, tuple[str, ...]] = {
    "objective": ("min-norm", "min-acceleration", "min-jerk"),
    "continuity": ("C1", "C2"),
    "leader_mix": ("per_leg", "per_episode"),
}
_REWARD_FIELDS = (
    "alive",
    "tracking",
    "rejection",
    "stop",
    "smoothness",
    "collision",
    "leader_lost",
)


def _bad_scalar(kind: str, tiny_bad: bool) -> st.SearchStrategy[Any]:
    options = [_WRONG_TYPES, _NON_FINITE, _HUGE, _NEGATIVE, _BOOLS]
    if kind == _INT:
        options.append(st.floats(min_value=1.0, max_value=100.0))  # a float, even if whole
    if tiny_bad:
        options.append(_TINY)
    return st.one_of(*options)


@st.composite
def _bad_config(draw: st.DrawFn, world_only: bool = False) -> tuple[dict[str, Any], str]:
    """``(kwargs, name)``: one field set to a bad value; the error must mention ``name``.

    ``world_only``: only :class:`WorldConfig` fields (kwargs for ``WorldConfig(**kwargs)``).
    """
    groups = ["world", "tuple", "choice", "level"]
    if not world_only:
        groups += ["env", "bool", "reward"]
    group = draw(st.sampled_from(groups))
    if group in ("env", "world"):
        fields = _ENV_FIELDS if group == "env" else _WORLD_FIELDS
        name = draw(st.sampled_from(sorted(fields)))
        value = draw(_bad_scalar(fields[name], name in _TINY_BAD))
        if name == "omega_max" and value is None:
            value = -1.0  # (None is valid there: it disables the limit)
        kwargs = {name: value}
        if group == "world" and not world_only and draw(st.booleans()):
            kwargs = {"world": {name: value}}  # the same through a world dict
        return kwargs, name
    if group == "tuple":
        name = draw(st.sampled_from(sorted(_WORLD_TUPLES)))
        default, kind = _WORLD_TUPLES[name]
        how = draw(st.sampled_from(["entry", "length", "type"]))
        if how == "entry":
            i = draw(st.integers(0, len(default) - 1))
            bad = draw(_bad_scalar(kind, False))
            return {name: (*default[:i], bad, *default[i + 1 :])}, name
        if how == "length":
            n = draw(st.sampled_from([0, 1, len(default) + 1]))
            return {name: (default * 2)[:n]}, name
        return {name: draw(st.sampled_from([None, 1.0, "ab", {"a": 1}, object()]))}, name
    if group == "choice":
        name = draw(st.sampled_from(["leader_mix"] if world_only else sorted(_CHOICES)))
        value = draw(
            st.text(max_size=12).filter(lambda s: s not in _CHOICES[name])
            | _WRONG_TYPES
            | _HUGE
            | _BOOLS
        )
        return {name: value}, name
    if group == "bool":
        name = draw(st.sampled_from(["stop_action", "collision_check"]))
        value = draw(st.sampled_from([0, 1, 1.0, "True", None, np.bool_(True), [True]]))
        return {name: value}, name
    if group == "level":
        value = draw(
            st.sampled_from([1.0, 0.0, 2.0, 3, -1, True, False, "1", None, np.float64(1)])
            | _NON_FINITE
            | _HUGE
        )
        return {"level": value}, "level"
    name = draw(st.sampled_from(_REWARD_FIELDS))
    return {"reward": {name: draw(_bad_scalar(_REAL, False))}}, name


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=_bad_config(), via_make=st.booleans())
def test_fuzz_bad_values_always_give_a_value_error_naming_the_field(
    case: tuple[dict[str, Any], str], via_make: bool
) -> None:
    kwargs, name = case
    with pytest.raises(ValueError) as info:
        if via_make:
            gymnasium.make(ID, **kwargs)
        else:
            LeaderFollowConfig.from_kwargs(**kwargs)
    msg = str(info.value)
    assert name in msg, (kwargs, msg)
    assert "\n" not in msg, msg


@settings(max_examples=100, deadline=None)
@given(case=_bad_config(world_only=True))
def test_fuzz_world_config_alone(case: tuple[dict[str, Any], str]) -> None:
    kwargs, name = case
    with pytest.raises(ValueError) as info:
        WorldConfig(**kwargs)
    msg = str(info.value)
    assert name in msg, (kwargs, msg)
    assert "\n" not in msg, msg
