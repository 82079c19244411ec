"""Designators acting in the registered TrajExt environments."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import agents
import trajext_gym  # noqa: F401  (registers the ids)

ENV_IDS = [
    "TrajExt/LeaderFollow-v0",
    "TrajExt/LeaderFollowOpen-v0",
    "TrajExt/LeaderFollowCluttered-v0",
]
HEURISTICS = ["random", "pursuit", "feasible_search"]


def _rollout(env: gym.Env, designator: Any, seed: int, steps: int) -> list[np.ndarray]:
    obs, _ = env.reset(seed=seed)
    designator.reset(seed=seed)
    actions = []
    for _ in range(steps):
        action = designator(obs, env)
        actions.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
    return actions


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("name", HEURISTICS)
@pytest.mark.parametrize("stop_action", [False, True])
def test_heuristic_actions_are_valid(env_id: str, name: str, stop_action: bool) -> None:
    env = gym.make(env_id, stop_action=stop_action)
    designator = agents.make_designator(name, env, seed=0)
    for action in _rollout(env, designator, seed=11, steps=40):
        assert action.dtype == np.float32
        assert action.shape == env.action_space.shape
        assert np.all(np.isfinite(action))
        assert env.action_space.contains(action)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pursuit_reads_the_observation_only(env_id: str) -> None:
    env = gym.make(env_id)
    pursuit = agents.make_designator("pursuit", env)
    obs, _ = env.reset(seed=5)
    for _ in range(15):
        a = pursuit(obs)  # no env: the observation is all it gets
        np.testing.assert_array_equal(a, pursuit(obs.copy(), env))
        obs, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            break


class _RecordingChecks:
    """Wraps ``check_waypoints`` to keep the last batch verdicts the designator saw."""

    def __init__(self, base: Any) -> None:
        self.base = base
        self.original = base.check_waypoints
        self.last_ok: np.ndarray | None = None
        self.last_actions: np.ndarray | None = None

    def __call__(self, actions: np.ndarray) -> Any:
        result = self.original(actions)
        self.last_actions = np.array(actions, copy=True)
        self.last_ok = np.asarray(result.ok, dtype=bool).copy()
        return result


@pytest.mark.parametrize("env_id", ["TrajExt/LeaderFollow-v0", "TrajExt/LeaderFollowCluttered-v0"])
@pytest.mark.parametrize("stop_action", [False, True])
def test_feasible_search_takes_an_accepted_safe_waypoint_when_one_was_in_budget(
    env_id: str, stop_action: bool
) -> None:
    """The rule: an accepted candidate whose predicted leader clearance reaches the contact
    distance + ``leader_margin`` (safe) is taken when one was checked; with accepted but no safe
    ones it brakes at the anchor or takes an accepted one clearer than the anchor; never a
    rejected waypoint while an accepted one was checked."""
    env = gym.make(env_id, stop_action=stop_action)
    base = env.unwrapped
    recorder = _RecordingChecks(base)
    base.check_waypoints = recorder  # instance attribute shadows the method
    search = agents.make_designator("feasible_search", env)
    scene = base.config.world_config
    need = scene.robot_radius + scene.leader_radius + search.search.leader_margin
    obs, _ = env.reset(seed=3)
    search.reset(seed=3)
    checked_with_safe = checked_unsafe_only = rejected_all = 0
    for _ in range(80):
        recorder.last_ok = None
        action = search(obs, env)
        is_stop = stop_action and action[2] > 0
        if recorder.last_ok is not None and recorder.last_ok.any():
            assert recorder.last_actions.shape[0] <= search.search.budget
            same = np.all(recorder.last_actions == action[None, :], axis=1)
            usable = recorder.last_ok & (search.last_clearance >= need)
            if usable.any():
                checked_with_safe += 1
                # a voluntary stop (NONE, stop_action only) or a checked, accepted, safe one
                assert is_stop or (same.any() and usable[same].all())
            else:
                checked_unsafe_only += 1
                anchor = search.decode(obs)["anchor"]
                hold_clear = search.leader_clearance(search.decode(obs), anchor[None, :])[0]
                if not is_stop and search.last_choice >= 0:
                    # not braking: an accepted candidate clearer than the anchor, or the
                    # clearest accepted one when holding at the anchor is itself rejected
                    assert same.any() and recorder.last_ok[same].all()
                    chosen = search.last_clearance[same].max()
                    hold = search.codec.target_to_action(
                        obs, anchor, stop=False if stop_action else None
                    )
                    if base.check_waypoint(hold).ok:
                        assert chosen > hold_clear
                    else:
                        assert chosen == search.last_clearance[recorder.last_ok].max()
            # ... and the env agrees when asked alone
            assert base.check_waypoint(action).ok
        elif recorder.last_ok is not None:
            rejected_all += 1
        obs, _, terminated, truncated, info = env.step(action)
        if recorder.last_ok is not None and recorder.last_ok.any():
            assert not info["restriction_failed"]
        if terminated or truncated:
            obs, _ = env.reset()
    assert checked_with_safe > 40 and checked_with_safe > 4 * rejected_all


def _decoded(
    env: gym.Env, search: Any, leader: tuple[float, float], velocity: tuple[float, float]
) -> dict[str, np.ndarray]:
    """A decoded observation with the anchor at the robot and the leader at ``leader`` [m]."""
    obs, _ = env.reset(seed=0)
    d = search.decode(obs)
    d["anchor"] = np.zeros(2)
    d["leader_position"] = np.asarray(leader, dtype=float)
    d["leader_velocity"] = np.asarray(velocity, dtype=float)
    d["leader_age"] = np.zeros(1)
    return d


def test_leader_clearance_follows_the_predicted_leader() -> None:
    env = gym.make("TrajExt/LeaderFollow-v0")
    search = agents.make_designator("feasible_search", env)
    targets = np.array([[1.8, 0.0], [-1.0, 0.0], [0.0, 0.0]])
    # a standing leader 1 m ahead: stepping 1.8 m straight through it touches it (a sample
    # time falls on it with the default 10 samples), backing off
    # 1 m ends 2 m away, holding stays 1 m away
    d = _decoded(env, search, (1.0, 0.0), (0.0, 0.0))
    np.testing.assert_allclose(search.leader_clearance(d, targets), [0.0, 1.0, 1.0], atol=1e-9)
    # a leader walking at 1 m/s towards the robot from 5 m: the constant-velocity guess puts
    # it nearer during the candidate's span, so holding is less clear than standing still
    c = search.config
    t_end = min(c.m * c.dt, search.search.leader_horizon_cap)
    d = _decoded(env, search, (5.0, 0.0), (-1.0, 0.0))
    hold = search.leader_clearance(d, np.zeros((1, 2)))[0]
    assert hold == pytest.approx(5.0 - t_end)
    away = search.leader_clearance(d, np.array([[-1.0, 0.0]]))[0]
    assert away > hold
    # the check off: every candidate is safe
    off = agents.make_designator(
        "feasible_search", env, params=agents.SearchParams(leader_margin=None)
    )
    assert np.all(np.isinf(off.leader_clearance(d, targets)))


@pytest.mark.parametrize(
    "bad",
    [
        {"leader_margin": -0.1},
        {"leader_samples": 1},
        {"leader_horizon_cap": 0.0},
        {"standstill_slack": -1.0},
    ],
)
def test_search_params_reject_bad_leader_settings(bad: dict[str, float]) -> None:
    name = next(iter(bad))
    with pytest.raises(ValueError, match=name):
        agents.SearchParams(**bad)


def test_feasible_search_brakes_when_no_accepted_waypoint_is_safe() -> None:
    env = gym.make("TrajExt/LeaderFollow-v0")
    base = env.unwrapped
    # a margin of 100 m: no candidate is ever safe
    search = agents.make_designator(
        "feasible_search", env, params=agents.SearchParams(leader_margin=100.0)
    )
    obs, _ = env.reset(seed=5)
    search.reset(seed=5)
    braked = 0
    for _ in range(20):
        action = search(obs, env)
        d = search.decode(obs)
        if search.last_ok.any():
            assert not search.last_safe.any()
            assert base.check_waypoint(action).ok
            hold = search.codec.target_to_action(obs, d["anchor"], stop=None)
            if np.allclose(action, hold):
                braked += 1
            elif base.check_waypoint(hold).ok:
                hold_clear = search.leader_clearance(d, d["anchor"][None, :])[0]
                assert search.last_clearance[search.last_choice] > hold_clear
            else:
                ok_clear = search.last_clearance[search.last_ok]
                assert search.last_clearance[search.last_choice] == ok_clear.max()
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    assert braked > 0


def test_feasible_search_stops_voluntarily_when_nothing_qualifies() -> None:
    env = gym.make("TrajExt/LeaderFollow-v0", stop_action=True)
    base = env.unwrapped
    search = agents.make_designator("feasible_search", env)
    obs, _ = env.reset(seed=4)
    original = base.check_waypoints

    def reject_all(actions: np.ndarray) -> Any:
        result = original(actions)
        result.ok[...] = False
        return result

    base.check_waypoints = reject_all
    action = search(obs, env)
    assert action[2] > 0  # NONE: the stop component
    assert search.last_choice == -1


def test_feasible_search_needs_the_env() -> None:
    env = gym.make("TrajExt/LeaderFollow-v0")
    search = agents.make_designator("feasible_search", env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="needs env="):
        search(obs)


def _mean_return(env: gym.Env, designator: Any, seeds: range) -> tuple[float, float]:
    totals, failures = [], []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        designator.reset(seed=seed)
        total, fails, done = 0.0, 0, False
        while not done:
            obs, r, terminated, truncated, info = env.step(designator(obs, env))
            total += float(r)
            fails += int(info["restriction_failed"])
            done = terminated or truncated
        totals.append(total)
        failures.append(fails)
    return float(np.mean(totals)), float(np.mean(failures))


def test_heuristics_beat_random() -> None:
    env = gym.make("TrajExt/LeaderFollow-v0")
    seeds = range(1000, 1003)
    rand_ret, _ = _mean_return(env, agents.make_designator("random", env, seed=0), seeds)
    pur_ret, pur_fail = _mean_return(env, agents.make_designator("pursuit", env), seeds)
    fs_ret, fs_fail = _mean_return(env, agents.make_designator("feasible_search", env), seeds)
    assert pur_ret > rand_ret
    assert fs_ret > rand_ret
    assert fs_fail <= pur_fail


# -- ppo ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    out = tmp_path_factory.mktemp("ppo")
    venv = VecNormalize(make_vec_env("TrajExt/LeaderFollow-v0", n_envs=1, seed=0))
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=32,
        batch_size=32,
        n_epochs=1,
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [8]},
    )
    model.learn(32)
    from agents.bundle import make_manifest, write_bundle

    manifest = make_manifest(
        algo="ppo",
        designator="tiny",
        env_id="TrajExt/LeaderFollow-v0",
        env_kwargs={},
        wrappers={},
        policy_spaces=venv,
    )
    write_bundle(out / "plain", model, venv, manifest)
    manifest["wrappers"]["residual"] = {"base": "pursuit", "scale": 0.25}
    write_bundle(out / "residual", model, venv, manifest)
    return out / "plain" / "model.zip"


def test_ppo_designator_loads_with_statistics(tiny_model: Path) -> None:
    env = gym.make("TrajExt/LeaderFollow-v0")
    ppo = agents.load_policy(tiny_model, env)
    assert ppo.name == "tiny"
    assert ppo.vecnormalize is not None and not ppo.vecnormalize.training
    for action in _rollout(env, ppo, seed=2, steps=10):
        assert env.action_space.contains(action)
    obs, _ = env.reset(seed=2)
    np.testing.assert_array_equal(ppo(obs), ppo(obs))  # deterministic


def test_ppo_designator_rejects_missing_file_and_wrong_space(
    tiny_model: Path, tmp_path: Path
) -> None:
    env = gym.make("TrajExt/LeaderFollow-v0")
    with pytest.raises(ValueError, match="model not found"):
        agents.load_policy(tmp_path / "none.zip", env)
    other = gym.make("TrajExt/LeaderFollow-v0", lidar_rays=8)
    with pytest.raises(ValueError, match="observation space"):
        agents.load_policy(tiny_model, other)


def test_residual_wrapper_with_zero_correction_is_pursuit() -> None:
    from agents.learned import ResidualActionWrapper

    plain = gym.make("TrajExt/LeaderFollow-v0")
    wrapped = ResidualActionWrapper(gym.make("TrajExt/LeaderFollow-v0"), base="pursuit", scale=0.5)
    pursuit = agents.make_designator("pursuit", plain)
    obs_p, _ = plain.reset(seed=21)
    obs_w, _ = wrapped.reset(seed=21)
    zero = np.zeros(2, dtype=np.float32)
    for _ in range(20):
        np.testing.assert_array_equal(obs_p, obs_w)
        obs_p, r_p, term, trunc, _ = plain.step(pursuit(obs_p))
        obs_w, r_w, _, _, _ = wrapped.step(zero)
        assert r_p == r_w
        if term or trunc:
            break


def test_combine_residual_is_the_numpy_clip_of_the_float64_sum() -> None:
    """The compiled combination gives ``np.clip(base + scale · a, low, high).astype(float32)``
    bit for bit: random rows, single actions, a broadcast correction, and the special values
    (signed zeros at a bound, NaN, infinities, overflow to float32)."""
    from agents.learned import combine_residual

    def numpy_form(b: Any, c: Any, scale: float, box: gym.spaces.Box) -> np.ndarray:
        s = np.asarray(b, dtype=np.float64) + scale * np.asarray(c, dtype=np.float64)
        return np.clip(s, box.low, box.high).astype(np.float32)

    f32 = np.float32
    boxes = [
        gym.spaces.Box(-1.0, 1.0, (2,), f32),
        gym.spaces.Box(np.array([0.0, -0.0, -2.0], f32), np.array([0.0, 3.0, 1e-3], f32)),
        gym.spaces.Box(np.array([-1.0, -0.0], f32), np.array([-0.0, 0.0], f32)),
    ]
    special = np.array([0.0, -0.0, np.nan, np.inf, -np.inf, 1.0, -1.0, 5e-324, 1e-3, 3.4e38, 1e39])
    rng = np.random.default_rng(0)
    checked = 0
    for box in boxes:
        d = box.shape[0]
        cases = [(np.zeros((3, d), f32), 0.5)]
        for _ in range(300):
            n = int(rng.integers(1, 9))
            cases.append(
                (rng.normal(0, 1, (n, d)).astype(f32), rng.normal(0, 2, (n, d)).astype(f32))
            )
            with np.errstate(over="ignore"):  # (1e39 is inf in float32)
                cases.append((rng.choice(special, (n, d)), rng.choice(special, (n, d)).astype(f32)))
            cases.append((rng.normal(0, 1, d).astype(f32), rng.normal(0, 1, d)))
        for b, c in cases:
            for scale in (0.5, 0.3):
                with np.errstate(all="ignore"):
                    got, want = combine_residual(b, c, scale, box), numpy_form(b, c, scale, box)
                assert got.dtype == want.dtype and got.shape == want.shape
                assert got.tobytes() == want.tobytes(), (b, c, scale, box)
                checked += 1
    assert checked == 3 * 2 * 901


def test_residual_wrapper_rejects_search_base_and_bad_scale() -> None:
    from agents.learned import ResidualActionWrapper

    env = gym.make("TrajExt/LeaderFollow-v0")
    with pytest.raises(ValueError, match="obs-only"):
        ResidualActionWrapper(env, base="feasible_search")
    with pytest.raises(ValueError, match="scale"):
        ResidualActionWrapper(env, scale=0.0)


def test_ppo_designator_applies_the_residual_of_its_bundle(tiny_model: Path) -> None:
    env = gym.make("TrajExt/LeaderFollow-v0")
    residual = agents.load_policy(tiny_model.parent.parent / "residual", env)
    plain = agents.load_policy(tiny_model, env)
    pursuit = agents.make_designator("pursuit", env)
    obs, _ = env.reset(seed=8)
    expected = np.clip(pursuit(obs) + 0.25 * plain(obs), -1, 1)
    np.testing.assert_allclose(residual(obs), expected, atol=1e-6)


def test_rejection_penalty_wrapper_charges_exactly_the_rejected_steps() -> None:
    from agents.learned import RejectionPenaltyWrapper, TrainingWrapper

    plain = gym.make("TrajExt/LeaderFollow-v0")
    shaped = TrainingWrapper(None, rejection_penalty=2.5)(gym.make("TrajExt/LeaderFollow-v0"))
    assert isinstance(shaped, RejectionPenaltyWrapper)
    plain.reset(seed=4)
    shaped.reset(seed=4)
    # alternate a far infeasible waypoint (rejected while moving) with a pursuit-like step
    actions = [np.array([0.5, 0.0], np.float32), np.array([1.0, 1.0], np.float32)] * 8
    n_rejected = 0
    for action in actions:
        _, r_p, term, trunc, info = plain.step(action)
        _, r_s, _, _, info_s = shaped.step(action)
        assert info["restriction_failed"] == info_s["restriction_failed"]
        expected = r_p - 2.5 if info["restriction_failed"] else r_p
        assert r_s == pytest.approx(expected, abs=1e-12)
        n_rejected += bool(info["restriction_failed"])
        if term or trunc:
            break
    assert n_rejected > 0


def test_training_wrapper_puts_the_residual_inside_the_penalty() -> None:
    from agents.learned import RejectionPenaltyWrapper, ResidualActionWrapper, TrainingWrapper

    env = TrainingWrapper({"base": "pursuit", "scale": 0.25}, 1.0)(
        gym.make("TrajExt/LeaderFollow-v0")
    )
    assert isinstance(env, RejectionPenaltyWrapper)
    assert isinstance(env.env, ResidualActionWrapper) and env.env.scale == 0.25
    only_residual = TrainingWrapper({"base": "pursuit", "scale": 0.5})(
        gym.make("TrajExt/LeaderFollow-v0")
    )
    assert isinstance(only_residual, ResidualActionWrapper)
    with pytest.raises(ValueError, match="rejection penalty"):
        RejectionPenaltyWrapper(gym.make("TrajExt/LeaderFollow-v0"), -1.0)


# -- pursuit's compiled avoidance scan vs a straightforward numpy reference -----------------------


#: the reference computes the candidate directions with numpy's ufuncs (CPU-dispatched: AVX-512
#: ``arctan2`` differs from the C library's ``atan2`` the kernel calls) and ``np.linalg.norm``
#: (a BLAS dot product): its waypoint may differ from the kernel's by a few ULPs of the scale of
#: ``|anchor| + |step|``, and a candidate whose clearance is within ``_DECISION_EPS`` of the limit may be taken
#: by one and refused by the other. Elsewhere both must make the same choice.
_AVOID_ULPS = 8
_DECISION_EPS = 1e-9  # [m]


def _reference_avoid(
    pursuit: Any, d: dict[str, np.ndarray], target: np.ndarray
) -> tuple[np.ndarray, float]:
    """``PursuitDesignator.avoid`` as plain numpy, one candidate at a time (the pre-kernel
    formulation: lidar points, the anchor's clearance, then each candidate segment's minimum
    distance to the points by projection clamped to the segment), with the smallest distance
    between a tested candidate's clearance and the required one (how close the choice was)."""
    p = pursuit.params
    scene = pursuit.scene
    n_rays = scene.lidar_rays
    ray_ang = 2.0 * np.pi * np.arange(n_rays) / n_rays
    dirs = np.stack((np.cos(ray_ang), np.sin(ray_ang)), axis=1)
    r = d["lidar"]
    hit = r < scene.lidar_range * (1.0 - 1e-6)
    points = r[hit, None] * dirs[hit]
    anchor = d["anchor"]
    step = target - anchor
    length = float(np.linalg.norm(step))
    if points.shape[0] == 0 or length < 1e-9:
        return target, np.inf
    here = float(np.min(np.linalg.norm(points - anchor, axis=1)))
    need = min(scene.robot_radius + p.margin, here - 1e-3)
    n = p.n_dirs
    turns = [0.0]
    for i in range(1, n + 1):
        turns += [float(i), float(-i)]
    ang = np.arctan2(step[1], step[0]) + np.array(turns) * (np.pi / 2) / n
    cos, sin = np.cos(ang), np.sin(ang)
    closest = np.inf
    for scale in (1.0, 0.6, 0.3):
        for k in range(ang.shape[0]):
            end = anchor + scale * length * np.array((cos[k], sin[k]))
            seg = end - anchor
            rel = points - anchor
            u = (rel[:, 0] * seg[0] + rel[:, 1] * seg[1]) / max(seg[0] ** 2 + seg[1] ** 2, 1e-12)
            gap = points - (anchor + np.clip(u, 0.0, 1.0)[:, None] * seg)
            clearance = float(np.min(np.sqrt(gap[:, 0] ** 2 + gap[:, 1] ** 2)))
            closest = min(closest, abs(clearance - need))
            if clearance >= need:
                return end, closest
    return anchor.copy(), closest


def _check_avoid_against_reference(
    pursuit: Any, d: dict[str, np.ndarray], target: np.ndarray
) -> str:
    """The kernel's waypoint is the reference's within :data:`_AVOID_ULPS` ULPs of
    ``|anchor| + |step|``, with the same outcome, unless the reference's choice was within
    :data:`_DECISION_EPS` of a clearance limit (then ``"near"``)."""
    got = pursuit.avoid(d, target)
    want, closest = _reference_avoid(pursuit, d, target)
    assert got.dtype == np.float64 and got.shape == (2,)
    if closest < _DECISION_EPS:
        return "near"
    scale = float(np.max(np.abs(d["anchor"]))) + float(np.max(np.abs(target - d["anchor"])))
    # (candidates lie far more than a few ULPs apart: closeness means the same candidate)
    assert np.all(np.abs(got - want) <= _AVOID_ULPS * np.spacing(scale)), (got, want)
    if np.array_equal(want, d["anchor"]):
        assert np.array_equal(got, d["anchor"])
        return "held"
    return "kept" if np.allclose(want, target, rtol=0.0, atol=1e-12) else "turned"


@given(
    anchor=st.tuples(*[st.floats(-0.3, 0.3)] * 2),
    step=st.tuples(*[st.floats(-0.8, 0.8)] * 2),
    ranges=st.lists(st.floats(0.05, 6.0), min_size=32, max_size=32),
)
@settings(max_examples=300, deadline=None)
def test_pursuit_avoid_equals_the_numpy_reference_within_ulps(
    anchor: tuple[float, float], step: tuple[float, float], ranges: list[float]
) -> None:
    env = gym.make("TrajExt/LeaderFollow-v0")
    pursuit = agents.make_designator("pursuit", env)
    d = pursuit.decode(env.observation_space.sample())
    d["anchor"] = np.asarray(anchor, dtype=float)
    d["lidar"] = np.minimum(np.asarray(ranges, dtype=float), pursuit.scene.lidar_range)
    _check_avoid_against_reference(pursuit, d, d["anchor"] + np.asarray(step))


def test_pursuit_avoid_equals_the_reference_on_random_and_recorded_scenes() -> None:
    """Random cluttered scenes (every outcome: kept, turned or shortened, held) and the decoded
    observations of a Cluttered rollout give the reference's waypoint (within ULPs)."""
    env = gym.make("TrajExt/LeaderFollowCluttered-v0")
    pursuit = agents.make_designator("pursuit", env)
    rng = np.random.default_rng(7)
    d = pursuit.decode(env.reset(seed=0)[0])
    outcomes: dict[str, int] = {"kept": 0, "turned": 0, "held": 0, "near": 0}
    for _ in range(3000):
        d["anchor"] = rng.uniform(-0.3, 0.3, 2)
        lidar = np.full(32, pursuit.scene.lidar_range)
        n_hit = int(rng.integers(0, 33))
        lidar[rng.choice(32, n_hit, replace=False)] = rng.uniform(0.1, 1.5, n_hit)
        d["lidar"] = lidar
        target = d["anchor"] + rng.uniform(-0.8, 0.8, 2)
        outcomes[_check_avoid_against_reference(pursuit, d, target)] += 1
    assert min(outcomes[k] for k in ("kept", "turned", "held")) > 50, outcomes
    assert outcomes["near"] < 10, outcomes
    obs, _ = env.reset(seed=2)
    for _ in range(300):
        d = pursuit.decode(obs)
        shaped = pursuit.shape_step(d, pursuit.pursuit_target(d))
        _check_avoid_against_reference(pursuit, d, shaped)
        obs, _, terminated, truncated, _ = env.step(pursuit(obs))
        if terminated or truncated:
            obs, _ = env.reset()


# -- pursuit: compiled stages, batches, and the actions recorded before the kernels ----------------

_PURSUIT_REFERENCE = Path(__file__).parent / "data" / "pursuit_reference.npz"
_REFERENCE_LEVELS = {
    "open": "TrajExt/LeaderFollowOpen-v0",
    "default": "TrajExt/LeaderFollow-v0",
    "cluttered": "TrajExt/LeaderFollowCluttered-v0",
}


@pytest.mark.parametrize("level", sorted(_REFERENCE_LEVELS))
def test_pursuit_reproduces_the_actions_recorded_with_the_numpy_implementation(level: str) -> None:
    """200 observations per level (pursuit rollouts mixed with random actions) and the actions
    the numpy implementation gave for them before its stages were compiled (``pursuit_rows``):
    the same bits, one by one and as one batch."""
    ref = np.load(_PURSUIT_REFERENCE)
    obs, want = ref[f"{level}_obs"], ref[f"{level}_actions"]
    env = gym.make(_REFERENCE_LEVELS[level])
    pursuit = agents.make_designator("pursuit", env)
    single = np.stack([pursuit(o) for o in obs])
    assert single.tobytes() == want.tobytes()
    assert pursuit.act_batch(obs).tobytes() == want.tobytes()


@pytest.mark.parametrize("stop_action", [False, True])
def test_pursuit_act_batch_rows_equal_single_decisions_and_stages(stop_action: bool) -> None:
    """Every row of a batch is the single observation's action and the staged path's (decode,
    designate, ``target_to_action``); each stage (target, shaped, avoided) batched equals its
    single call; bad batches are one-line errors."""
    env = gym.make("TrajExt/LeaderFollowCluttered-v0", stop_action=stop_action)
    pursuit = agents.make_designator("pursuit", env)
    rng = np.random.default_rng(3)
    obs_rows = []
    obs, _ = env.reset(seed=5)
    for _ in range(120):
        obs_rows.append(obs)
        a = pursuit(obs) if rng.random() < 0.6 else env.action_space.sample()
        obs, _, term, trunc, _ = env.step(a)
        if term or trunc:
            obs, _ = env.reset()
    batch = np.stack(obs_rows)
    actions = pursuit.act_batch(batch)
    assert actions.dtype == np.float32 and actions.shape == (len(batch), env.action_space.shape[0])
    for o, a in zip(batch, actions, strict=True):
        assert pursuit(o).tobytes() == a.tobytes()
    d = pursuit.decode(batch)
    target = pursuit.pursuit_target(d)
    shaped = pursuit.shape_step(d, target)
    avoided = pursuit.avoid(d, shaped)
    assert avoided.tobytes() == pursuit.designate(d).tobytes()
    # the fused action kernel is the staged path's action (decode, designate, target_to_action)
    assert actions.tobytes() == pursuit._action(d, avoided).tobytes()
    for i in range(0, len(batch), 7):
        di = pursuit.decode(batch[i])
        assert pursuit.pursuit_target(di).tobytes() == target[i].tobytes()
        assert pursuit.shape_step(di, target[i]).tobytes() == shaped[i].tobytes()
        assert pursuit.avoid(di, shaped[i]).tobytes() == avoided[i].tobytes()
    with pytest.raises(ValueError, match="shape \\(N, obs_dim\\)"):
        pursuit.act_batch(batch[0])
    env.close()


def test_validate_actions_names_the_bad_row() -> None:
    from agents.base import validate_actions

    space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    ok = np.zeros((3, 2))
    assert validate_actions(ok, space).dtype == np.float32
    with pytest.raises(ValueError, match="row 1"):
        validate_actions(np.array([[0.0, 0.0], [np.nan, 0.0], [0.0, 0.0]]), space)
    with pytest.raises(ValueError, match="row 2 outside"):
        validate_actions(np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 1.5]]), space)
    with pytest.raises(ValueError, match=r"non-finite action .* in row 2"):  # before any range
        validate_actions(np.array([[0.0, 1.5], [0.0, 0.0], [-np.inf, 0.0]]), space)
    with pytest.raises(ValueError, match="shape"):
        validate_actions(np.zeros((3, 3)), space)
