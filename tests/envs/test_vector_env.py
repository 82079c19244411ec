"""The native vector env (``make_vec(..., vectorization_mode="vector_entry_point")``).

Its episodes must be those of N single envs (``gymnasium.make``) bit for bit, with Gymnasium's
autoreset semantics and info layout: the reference is ``SyncVectorEnv`` over ``gymnasium.make``
envs, built by ``make_vec(..., vectorization_mode="sync")`` with the same seeds and actions.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import trajext_gym
from trajext_gym.envs.vector import LeaderFollowVectorEnv

IDS = list(trajext_gym.ENV_IDS)
#: short episodes with frequent terminations (collisions, a lost leader) and truncations
BUSY: dict[str, Any] = {"collision_check": False, "lost_time": 6.0, "max_episode_steps": 9}


def _actions(steps: int, n: int, dim: int, seed: int) -> np.ndarray:
    """Pre-sampled actions: small (mostly feasible) rows mixed with full-range ones and with
    rows beyond [-1, 1] (the envs clip them)."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(-1.0, 1.0, size=(steps, n, dim)).astype(np.float32)
    u = rng.random((steps, n))
    a[u < 0.6] *= 0.35
    a[u > 0.9] *= 1.8
    return a


def _pair(env_id: str, n: int, mode: AutoresetMode = AutoresetMode.NEXT_STEP, **kw: Any) -> Any:
    native = gymnasium.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kw
    )
    sync = gymnasium.make_vec(
        env_id, num_envs=n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, **kw
    )
    return native, sync


def _same(a: Any, b: Any, what: str) -> None:
    if isinstance(a, np.ndarray) and a.dtype != object:
        assert a.dtype == b.dtype and a.shape == b.shape, what
        assert a.tobytes() == b.tobytes(), what  # bit for bit (also -0.0 vs 0.0)
    else:
        assert data_equivalence(a, b, exact=True), what


def _run_both(native: Any, sync: Any, actions: np.ndarray, seed: int) -> dict[str, int]:
    """Step both with the same actions; assert every output equal; count the episode ends."""
    counts = {"terminated": 0, "truncated": 0, "autoreset_steps": 0}
    on, infn = native.reset(seed=seed)
    os_, infs = sync.reset(seed=seed)
    _same(on, os_, "reset obs")
    _same(infn, infs, "reset info")
    prev_done = np.zeros(native.num_envs, dtype=bool)
    for k, a in enumerate(actions):
        out_n = native.step(a)
        out_s = sync.step(a)
        for name, x, y in zip(
            ("obs", "reward", "terminated", "truncated", "info"), out_n, out_s, strict=True
        ):
            _same(x, y, f"step {k} {name}")
        _, r, te, tr, _ = out_n
        if native.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP:
            # the step after an end is the reset: reward 0, not done
            assert np.all(r[prev_done] == 0.0) and not np.any((te | tr)[prev_done])
            counts["autoreset_steps"] += int(prev_done.sum())
        prev_done = te | tr
        counts["terminated"] += int(te.sum())
        counts["truncated"] += int((tr & ~te).sum())
    return counts


@pytest.mark.parametrize("env_id", IDS)
def test_native_matches_sync_vector_env_bit_for_bit_across_autoresets(env_id: str) -> None:
    n = 4
    native, sync = _pair(env_id, n, **BUSY)
    assert isinstance(native, LeaderFollowVectorEnv) and isinstance(sync, SyncVectorEnv)
    counts = _run_both(native, sync, _actions(40, n, 2, seed=1), seed=11)
    assert counts["terminated"] >= 1 and counts["truncated"] >= 1
    assert counts["autoreset_steps"] >= 2
    native.close()
    sync.close()


def test_native_matches_single_envs_with_the_default_config() -> None:
    """Seeds s..s+N-1 and the registered time limit: env i is ``gymnasium.make`` with s+i."""
    n, seed = 3, 5
    native = gymnasium.make_vec("TrajExt/LeaderFollow-v0", num_envs=n)  # default mode: native
    assert isinstance(native, LeaderFollowVectorEnv)
    assert native.max_episode_steps == 200
    singles = [gymnasium.make("TrajExt/LeaderFollow-v0") for _ in range(n)]
    obs, _ = native.reset(seed=seed)
    for i, env in enumerate(singles):
        o, _ = env.reset(seed=seed + i)
        assert o.tobytes() == obs[i].tobytes()
    done = [False] * n
    for a in _actions(40, n, 2, seed=2):
        obs, r, te, tr, info = native.step(a)
        for i, env in enumerate(singles):
            if done[i]:  # NEXT_STEP: this step reset env i (seedless, as SyncVectorEnv does)
                o, _ = env.reset()
                assert o.tobytes() == obs[i].tobytes() and r[i] == 0.0 and not (te[i] or tr[i])
                done[i] = False
                continue
            o, ri, tei, tri, inf = env.step(a[i])
            assert o.tobytes() == obs[i].tobytes() and ri == r[i] and tei == te[i]
            assert tri == tr[i]
            assert inf["rewards"] == {k: info["rewards"][k][i] for k in inf["rewards"]}
            np.testing.assert_array_equal(inf["violation_mask"], info["violation_mask"][i])
            assert info["violation_mask"].shape == (n, len(inf["violation_mask"]))
            assert info["violation_mask"].dtype == np.bool_
            done[i] = tei or tri
    native.close()


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP])
def test_same_step_autoreset_matches_sync_vector_env(mode: AutoresetMode) -> None:
    native, sync = _pair("TrajExt/LeaderFollowCluttered-v0", 3, mode, **BUSY)
    assert native.metadata["autoreset_mode"] is mode
    counts = _run_both(native, sync, _actions(30, 3, 2, seed=3), seed=0)
    assert counts["terminated"] + counts["truncated"] >= 2


def test_disabled_autoreset_uses_reset_mask_like_sync_vector_env() -> None:
    n = 3
    native, sync = _pair("TrajExt/LeaderFollow-v0", n, AutoresetMode.DISABLED, **BUSY)
    native.reset(seed=4)
    sync.reset(seed=4)
    ends = 0
    for k, a in enumerate(_actions(30, n, 2, seed=4)):
        out_n, out_s = native.step(a), sync.step(a)
        for x, y in zip(out_n, out_s, strict=True):
            _same(x, y, f"step {k}")
        done = out_n[2] | out_n[3]
        if done.any():
            ends += int(done.sum())
            with pytest.raises(ValueError, match="DISABLED"):
                native.step(a)  # an ended env must be reset first; nothing moved
            for x, y in zip(
                native.reset(options={"reset_mask": done}),
                sync.reset(options={"reset_mask": done.copy()}),
                strict=True,
            ):
                _same(x, y, f"reset after step {k}")
    assert ends >= 1


def test_stop_action_and_m3_configs_match_sync() -> None:
    for kw in ({"stop_action": True}, {"m": 3}):
        native, sync = _pair("TrajExt/LeaderFollow-v0", 2, **kw, **BUSY)
        dim = native.single_action_space.shape[0]
        _run_both(native, sync, _actions(20, 2, dim, seed=6), seed=9)


@pytest.mark.parametrize("env_id", IDS)
def test_make_vec_each_id(env_id: str) -> None:
    envs = gymnasium.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    assert isinstance(envs, LeaderFollowVectorEnv)
    assert envs.config.level == trajext_gym.ENV_IDS[env_id]
    assert envs.spec is not None and envs.spec.id == env_id
    assert envs.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert envs.observation_space.shape == (2, *envs.single_observation_space.shape)
    assert envs.action_space.shape == (2, 2)
    obs, info = envs.reset(seed=0)
    assert envs.observation_space.contains(obs)
    assert info["_t"].all() and set(info["rewards"]) >= {"alive", "_alive"}
    obs, r, te, tr, info = envs.step(envs.action_space.sample())
    assert envs.observation_space.contains(obs)
    assert r.dtype == np.float64 and te.dtype == tr.dtype == np.bool_
    envs.close()
    assert envs.closed


def test_check_waypoints_is_each_env_s_what_if_and_changes_nothing() -> None:
    n, k = 3, 16
    native = LeaderFollowVectorEnv(num_envs=n, level=1)
    twin = LeaderFollowVectorEnv(num_envs=n, level=1)
    native.reset(seed=7)
    twin.reset(seed=7)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (n, k, 2))
    for step_actions in _actions(5, n, 2, seed=7):
        checks = native.check_waypoints(acts)
        assert len(checks) == n
        for i, c in enumerate(checks):
            ref = native.envs[i].check_waypoints(acts[i])
            assert np.array_equal(c.ok, ref.ok) and np.array_equal(c.waypoints, ref.waypoints)
            assert np.array_equal(c.violation_mask, ref.violation_mask)
        # the query changed nothing: the twin (never queried) steps identically
        for x, y in zip(native.step(step_actions), twin.step(step_actions), strict=True):
            _same(x, y, "after check_waypoints")
    # a candidate check_waypoints accepts is accepted by step
    checks = native.check_waypoints(acts)
    pick = np.stack([acts[i][int(np.argmax(c.ok))] for i, c in enumerate(checks)])
    _, _, _, _, info = native.step(pick.astype(np.float32))
    for i, c in enumerate(checks):
        if c.ok.any():
            assert info["accepted"][i] or info["coasting"][i]


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        (np.zeros((3, 2), np.float32), r"shape \(2, 2\)"),
        (np.zeros((2, 3), np.float32), r"shape \(2, 2\)"),
        (np.array([[0.0, np.nan], [0.0, 0.0]], np.float32), r"finite; rows \[0\]"),
        (np.array([[0.0, 0.0], [np.inf, 0.0]]), r"finite; rows \[1\]"),
        (np.zeros((2, 2), bool), "booleans"),
        ("0.5", "str"),
        (None, "NoneType"),
        ([[0.0, 0.1], [0.2]], "numeric array"),
    ],
)
def test_bad_actions_raise_one_line_and_change_nothing(bad: Any, match: str) -> None:
    native = LeaderFollowVectorEnv(num_envs=2, level=1, max_episode_steps=200)
    twin = LeaderFollowVectorEnv(num_envs=2, level=1, max_episode_steps=200)
    native.reset(seed=1)
    twin.reset(seed=1)
    a = _actions(3, 2, 2, seed=1)
    native.step(a[0])
    twin.step(a[0])
    with pytest.raises(ValueError, match=match) as exc:
        native.step(bad)
    assert "\n" not in str(exc.value)
    for x, y in zip(native.step(a[1]), twin.step(a[1]), strict=True):
        _same(x, y, "after a refused action")


#: action dtypes the single env accepts (it converts them to float64 first), beyond float32/64
_REAL_DTYPES = [
    np.dtype(np.float16),
    np.dtype(">f8"),
    np.dtype(">f4"),
    np.dtype(np.longdouble),
    np.dtype(np.int8),
    np.dtype(">i4"),
    np.dtype(np.uint16),
    np.dtype(np.int64),
]


@pytest.mark.parametrize("dtype", _REAL_DTYPES, ids=str)
def test_every_real_dtype_the_single_env_accepts_steps_as_its_float64_actions(
    dtype: np.dtype,
) -> None:
    """Actions of any real dtype give SyncVectorEnv's episode (single envs fed the same
    arrays) and the episode of the same values as native float64 actions."""
    n = 3
    a = _actions(12, n, 2, seed=8)
    if dtype.kind in "iu":
        # small integers, some beyond [-1, 1] (clipped)
        a = np.round(np.abs(a) * 2.0 if dtype.kind == "u" else a * 2.0)
    typed = a.astype(dtype)
    assert typed.dtype == dtype and typed.dtype != np.float64
    native, sync = _pair("TrajExt/LeaderFollow-v0", n, **BUSY)
    _run_both(native, sync, typed, seed=21)
    as_f64 = gymnasium.make_vec(
        "TrajExt/LeaderFollow-v0", num_envs=n, vectorization_mode="vector_entry_point", **BUSY
    )
    native.reset(seed=21)
    as_f64.reset(seed=21)
    for k in range(len(typed)):
        for x, y in zip(
            native.step(typed[k]), as_f64.step(typed[k].astype(np.float64)), strict=True
        ):
            _same(x, y, f"step {k} ({dtype} vs float64)")


@pytest.mark.parametrize(
    "bad",
    [
        [[True, 0.5], [0.0, 0.0]],
        [[np.bool_(False), 0.5], [0.0, 0.0]],
        [np.array([True, False]), np.array([0.1, 0.2])],
        ((0.1, np.array(True)), (0.0, 0.0)),
        np.zeros((2, 2), np.complex128),
        np.zeros((2, 2), object),
        np.zeros((2, 2), "datetime64[s]"),
        np.zeros((2, 2), "timedelta64[s]"),
        np.zeros((2, 2), "V8"),
        np.full((2, 2), "0.5"),
        np.full((2, 2), b"0.5"),
    ],
    ids=lambda b: type(b).__name__ + (f"-{b.dtype}" if isinstance(b, np.ndarray) else ""),
)
def test_vector_refuses_what_the_single_env_refuses(bad: Any) -> None:
    single = gymnasium.make("TrajExt/LeaderFollow-v0")
    single.reset(seed=1)
    with pytest.raises(ValueError, match="real-valued numeric array"):
        single.step(bad[0])
    native = LeaderFollowVectorEnv(num_envs=2, level=1, max_episode_steps=200)
    twin = LeaderFollowVectorEnv(num_envs=2, level=1, max_episode_steps=200)
    native.reset(seed=1)
    twin.reset(seed=1)
    with pytest.raises(ValueError, match="real-valued numeric array") as exc:
        native.step(bad)
    assert "\n" not in str(exc.value)
    a = _actions(1, 2, 2, seed=1)[0]
    for x, y in zip(native.step(a), twin.step(a), strict=True):
        _same(x, y, "after a refused action")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"num_envs": 0}, "num_envs"),
        ({"num_envs": True}, "num_envs"),
        ({"num_envs": 2, "not_a_key": 1}, "not_a_key"),
        ({"num_envs": 2, "dt": -1.0}, "dt"),
        ({"num_envs": 2, "render_mode": "human"}, "render_mode"),
        ({"num_envs": 2, "max_episode_steps": 0}, "max_episode_steps"),
        ({"num_envs": 2, "autoreset_mode": "sometimes"}, "autoreset_mode"),
    ],
)
def test_bad_construction_raises_one_line(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match) as exc:
        LeaderFollowVectorEnv(**kwargs)
    assert "\n" not in str(exc.value)


def test_bad_reset_arguments_and_step_before_reset() -> None:
    envs = LeaderFollowVectorEnv(num_envs=2)
    with pytest.raises(gymnasium.error.ResetNeeded):
        envs.step(np.zeros((2, 2), np.float32))
    for seed, match in (([1], "2 entries"), ([1, "a"], "ints"), (-1, ">= 0"), (1.5, "seed")):
        with pytest.raises(ValueError, match=match):
            envs.reset(seed=seed)
    with pytest.raises(ValueError, match="reset_mask"):
        envs.reset(options={"other": 1})
    with pytest.raises(ValueError, match="first reset"):
        envs.reset(options={"reset_mask": np.array([True, False])})
    obs, _ = envs.reset(seed=[3, None])
    with pytest.raises(ValueError, match="shape"):
        envs.check_waypoints(np.zeros((3, 4, 2)))
    single, _ = gymnasium.make("TrajExt/LeaderFollow-v0").reset(seed=3)
    assert obs[0].tobytes() == single.tobytes()


def test_render_rgb_array_gives_one_frame_per_env() -> None:
    pytest.importorskip("pygame")
    envs = gymnasium.make_vec("TrajExt/LeaderFollowOpen-v0", num_envs=2, render_mode="rgb_array")
    envs.reset(seed=0)
    frames = envs.render()
    assert isinstance(frames, tuple) and len(frames) == 2
    assert frames[0].ndim == 3 and frames[0].dtype == np.uint8
    envs.close()


def test_call_get_attr_and_set_attr_are_sync_vector_env_s() -> None:
    n = 3
    native, sync = _pair("TrajExt/LeaderFollow-v0", n)
    native.reset(seed=4)
    sync.reset(seed=4)
    a = _actions(3, n, 2, seed=4)
    for row in a:
        native.step(row)
        sync.step(row)
    for args in ([0.3, -0.2], [0.0, 0.0]):
        got, ref = native.call("check_waypoint", args), sync.call("check_waypoint", args)
        assert len(got) == n
        for g, r in zip(got, ref, strict=True):
            assert (g.ok, g.violations) == (r.ok, r.violations)
            assert g.waypoint.tobytes() == r.waypoint.tobytes()
        _same(native.call("action_to_waypoint", args), sync.call("action_to_waypoint", args), "")
    assert native.get_attr("config") == sync.get_attr("config")
    _same(native.get_attr("robot_position"), sync.get_attr("robot_position"), "attribute")
    native.set_attr("render_mode", "rgb_array")
    assert native.get_attr("render_mode") == ("rgb_array",) * n
    native.set_attr("render_mode", [None, "rgb_array", None])
    assert native.get_attr("render_mode") == (None, "rgb_array", None)
    # the stepping after these queries is unchanged: the envs still match the sync ones
    native.set_attr("render_mode", None)
    for x, y in zip(native.step(a[0]), sync.step(a[0]), strict=True):
        _same(x, y, "after call/get_attr/set_attr")


def test_call_and_set_attr_refuse_bad_names_and_change_nothing() -> None:
    native = LeaderFollowVectorEnv(num_envs=2, level=1)
    native.reset(seed=0)
    before = native.get_attr("render_mode")
    with pytest.raises(AttributeError, match="no attribute 'not_there'"):
        native.call("not_there")
    with pytest.raises(AttributeError, match="no attribute 'typo_mode'"):
        native.set_attr("typo_mode", 1)
    assert not any(hasattr(env, "typo_mode") for env in native.envs)
    with pytest.raises(ValueError, match="needs 2 values"):
        native.set_attr("render_mode", ["rgb_array"])
    assert native.get_attr("render_mode") == before
    for name in ("step", "reset", "set_state", "close"):
        with pytest.raises(ValueError, match=f"call\\('{name}'\\) would move") as exc:
            native.call(name, np.zeros(2, np.float32))
        assert "\n" not in str(exc.value)
    with pytest.raises(ValueError, match="must be a str"):
        native.get_attr(3)  # type: ignore[arg-type]


#: core attributes set_attr may change (the cores read them live, or nothing reads them)
_SETTABLE = {"np_random", "render_mode", "spec"}


def _public_names(env: Any) -> list[str]:
    return sorted(n for n in dir(env) if not n.startswith("_"))


def test_set_attr_refuses_what_the_cores_would_not_honour_and_changes_nothing() -> None:
    native = LeaderFollowVectorEnv(num_envs=2, level=1)
    twin = LeaderFollowVectorEnv(num_envs=2, level=1)
    native.reset(seed=2)
    twin.reset(seed=2)
    other = LeaderFollowVectorEnv(num_envs=1, level=1, v_max=0.5).config
    config_before = native.get_attr("config")
    with pytest.raises(ValueError, match=r"set_attr\(.config.\) refused: .*not be honoured") as exc:
        native.set_attr("config", other)
    assert "\n" not in str(exc.value)
    assert native.get_attr("config") == config_before and other not in config_before
    # every public attribute of the cores is either settable or refused, even set to itself
    core = native.envs[0]
    refused = [n for n in _public_names(core) if n not in _SETTABLE]
    assert {"config", "solver", "restrictions", "world", "codec", "action_space"} <= set(refused)
    for name in refused:
        before = [vars(env).get(name, "absent") for env in native.envs]
        with pytest.raises(ValueError, match=f"set_attr\\('{name}'\\) refused") as exc:
            native.set_attr(name, getattr(core, name))
        assert "\n" not in str(exc.value)
        assert [vars(env).get(name, "absent") for env in native.envs] == before, name
    a = _actions(3, 2, 2, seed=2)
    for row in a:
        for x, y in zip(native.step(row), twin.step(row), strict=True):
            _same(x, y, "after refused set_attr")


def test_set_attr_render_mode_and_np_random_are_honoured_like_sync() -> None:
    pytest.importorskip("pygame")
    n = 2
    native, sync = _pair("TrajExt/LeaderFollowOpen-v0", n, render_mode="rgb_array")
    native.reset(seed=6)
    sync.reset(seed=6)
    assert all(f is not None for f in native.render())  # (the cores built their renderers)
    native.set_attr("render_mode", None)
    assert native.get_attr("render_mode") == (None, None)
    with pytest.warns(UserWarning, match="render_mode"):
        assert native.envs[0].render() is None
    native.set_attr("render_mode", "rgb_array")
    assert all(f is not None and f.ndim == 3 for f in native.render())
    with pytest.raises(ValueError, match="render_mode"):
        native.set_attr("render_mode", "video")
    with pytest.raises(ValueError, match="np_random"):
        native.set_attr("np_random", 3)
    assert native.get_attr("render_mode") == ("rgb_array",) * n
    gens = [np.random.default_rng(100 + i) for i in range(n)]
    native.set_attr("np_random", gens)
    sync.set_attr("np_random", [np.random.default_rng(100 + i) for i in range(n)])
    assert native.get_attr("np_random") == tuple(gens)
    for k, row in enumerate(_actions(25, n, 2, seed=6)):
        for x, y in zip(native.step(row), sync.step(row), strict=True):
            _same(x, y, f"step {k} after set_attr('np_random')")


@pytest.mark.parametrize("name", ["_step_clipped", "_ext", "_require", "__class__", "_np_random"])
def test_call_get_attr_and_set_attr_take_public_names_only(name: str) -> None:
    native = LeaderFollowVectorEnv(num_envs=2, level=1)
    twin = LeaderFollowVectorEnv(num_envs=2, level=1)
    native.reset(seed=3)
    twin.reset(seed=3)
    assert hasattr(native.envs[0], name)
    for attempt in (
        lambda: native.call(name, [0.5, 0.5]),
        lambda: native.get_attr(name),
        lambda: native.set_attr(name, None),
    ):
        with pytest.raises(ValueError, match=f"'{name}' is private") as exc:
            attempt()
        assert "\n" not in str(exc.value)
    # nor through the cores' wrapper-attribute helpers
    for method, args in (("get_wrapper_attr", (name,)), ("set_wrapper_attr", (name, None))):
        with pytest.raises(ValueError, match=f"call\\('{method}'\\)"):
            native.call(method, *args)
    assert native.envs[0]._ext is not None
    for row in _actions(3, 2, 2, seed=3):
        for x, y in zip(native.step(row), twin.step(row), strict=True):
            _same(x, y, "after refused private names")


_ARR = np.arange(2.0)
#: lists of 3 env infos (None: the env gave none) in the shapes a vector step can meet
_INFO_CASES: dict[str, list[Any]] = {
    "same keys, nested": [
        {"a": 1.0, "s": "x", "m": np.array([True, False]), "r": {"u": 0.5, "v": -1.0}},
        {"a": 2.0, "s": "yy", "m": np.array([False, False]), "r": {"u": 1.5, "v": 0.0}},
        {"a": -0.0, "s": "", "m": np.array([True, True]), "r": {"u": 2.5, "v": 1.0}},
    ],
    "same keys, another order": [
        {"a": 1, "b": True},
        {"b": False, "a": 2},
        {"a": 3, "b": True},
    ],
    "as many keys, not the same": [
        {"a": 1.0, "b": 2.0},
        {"a": 3.0, "c": 4.0},
        {"b": 5.0, "a": 6.0},
    ],
    "one key": [{"t": 0.5}, {"t": 1.5}, {"t": 2.5}],
    "an env without info": [{"a": 1.0}, None, {"a": 3.0}],
    "empty dicts": [{}, {}, {}],
    "final_obs and objects": [
        {"final_obs": _ARR, "final_info": {"k": (1, 2)}, "a": np.float32(1.0)},
        {"final_obs": _ARR + 1, "final_info": {"k": ()}, "a": np.float32(2.0)},
        {"final_obs": _ARR + 2, "final_info": {"k": (3,)}, "a": np.float32(3.0)},
    ],
    "a key missing in one env": [{"a": 1.0, "b": 1.0}, {"a": 2.0}, {"a": 3.0, "b": 3.0}],
}


@pytest.mark.parametrize("case", list(_INFO_CASES))
def test_batched_info_is_gymnasium_s_add_info_env_by_env(case: str) -> None:
    """The vector info is what ``VectorEnv._add_info`` builds env by env (SyncVectorEnv's
    rule), keys and masks in the same order, for every shape of info list."""
    envs = LeaderFollowVectorEnv(num_envs=3)
    infos = _INFO_CASES[case]
    ref: dict[str, Any] = {}
    for i, info in enumerate(infos):
        if info is not None:
            ref = envs._add_info(ref, info, i)
    got = envs._batch_infos(infos)
    assert list(got) == list(ref)
    assert data_equivalence(got, ref, exact=True)
