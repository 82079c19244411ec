"""Speed of the TrajExt environments: random-action steps/s, reset time, CartPole as the yardstick.

    python benchmarks/bench_env.py [--steps 3000] [--repeats 3] [--profile] [--calibrate]
                                   [--breakdown] [--vector [--num-envs 8 64]]
                                   [--ppo [--ppo-steps 8192]] [--interfaces]

Actions are pre-sampled (``Box.sample`` costs more than a CartPole step). Every figure is the
median over ``--repeats`` runs (the machine is shared: timings are noisy). Envs are created with
``gymnasium.make`` (so the TimeLimit / order-enforcing / passive-checker wrappers are included,
as for CartPole); each is warmed up (30 untimed steps: compiled kernels loaded or compiled)
before timing. ``--profile`` prints the cProfile top entries of LeaderFollow-v0's step loop.
``--calibrate`` measures the acceptance region (how far from the anchor a waypoint can be) that
sets the default ``action_scale``. ``--breakdown`` gives the own time of the main callees of a
step (core, world, envs), of the env layer around them and of gymnasium's wrappers.
``--vector`` measures, side by side, env steps/s (one process, one core) of the native vector env
(``make_vec(..., vectorization_mode="vector_entry_point")``) against N single envs in
``SyncVectorEnv`` and Gymnasium's ``CartPoleVectorEnv``, at each ``--num-envs`` N, with the
ratios to one single env measured in the same run. ``--ppo`` measures SB3 PPO training fps
with the ``ppo`` preset (agents/hyperparams/ppo.yml: its hyperparameters, wrappers and
VecNormalize) on the native VecEnv (train.py's default) and on DummyVecEnv, and on CartPole-v1
with the same hyperparameters (``torch.set_num_threads(1)``, no evaluation callbacks; fps per
second of the process's CPU time, the configs interleaved over ``--repeats`` rounds); its last
row is the ceiling: PPO on the native VecEnv's recorded transitions replayed at next to no cost
(the fps no speed-up of the env can pass). ``--interfaces`` measures the cost of the designation
interfaces on LeaderFollow-v0: steps/s of the paper's Box action (random actions), of the masked
grid with BRAKE (``DiscreteWaypoints``, 16 directions x 4 radii: a random index among the masked-in
ones, so one batched mask per step) and of ``PolarWaypoints`` in both modes (random Box(3)
actions: the mask plus one check of the chosen waypoint), with the ratio to the Box action
measured in the same run.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

# this checkout's package, not an installed one (so a worktree benchmarks its own code)
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import trajext_gym


def _step_rate(
    env: gymnasium.Env,  # type: ignore[type-arg]
    actions: list,  # type: ignore[type-arg]
    seed: int,
    time_resets: bool = False,
    clock: Callable[[], float] = time.perf_counter,
) -> float:
    """Steps per second over the pre-sampled ``actions`` (resets on episode end, timed only
    with ``time_resets``, as a vector env's autoresets are) by ``clock``."""
    env.reset(seed=seed)
    elapsed = 0.0
    t = clock()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            if time_resets:
                env.reset()
                continue
            elapsed += clock() - t
            env.reset()
            t = clock()
    elapsed += clock() - t
    return len(actions) / elapsed


def _reset_ms(env: gymnasium.Env, n: int) -> float:  # type: ignore[type-arg]
    t = time.perf_counter()
    for i in range(n):
        env.reset(seed=1000 + i)
    return 1e3 * (time.perf_counter() - t) / n


def _median(f: Callable[[], float], repeats: int) -> tuple[float, float, float]:
    xs = [f() for _ in range(repeats)]
    return statistics.median(xs), min(xs), max(xs)


def calibrate(decisions: int = 200, seed: int = 0) -> None:
    """Extent of the accepted waypoints around the anchor, at rest (STOP) and moving (EXECUTE).

    A probe env with a 2 m action box evaluates an 81 x 81 grid of waypoints at every decision
    of a rollout driven by random accepted actions (and a few rejected ones, to include stops).
    Prints medians of the largest accepted offset forward, backward and sideways [m] and the
    accepted share of the box of the default ``action_scale``.
    """
    from trajext_gym.envs.config import LeaderFollowConfig

    probe_scale = 2.0
    default_scale = LeaderFollowConfig().action_scale
    env = gymnasium.make("TrajExt/LeaderFollowOpen-v0", action_scale=probe_scale).unwrapped
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    g = np.linspace(-1.0, 1.0, 81)  # 5 cm steps
    grid = np.stack([a.ravel() for a in np.meshgrid(g, g)], axis=1)
    metres = probe_scale * grid
    in_box = np.abs(metres).max(axis=1) <= default_scale
    rows: dict[str, list[list[float]]] = {"STOP": [], "EXECUTE": []}
    for _ in range(decisions):
        ok = env.check_waypoints(grid).ok
        if ok.any():
            m = metres[ok]
            rows[env._require().state.name].append(
                [
                    m[:, 0].max(),
                    max(0.0, -m[:, 0].min()),
                    np.abs(m[:, 1]).max(),
                    float((ok & in_box).sum() / in_box.sum()),
                ]
            )
        acts = rng.uniform(-0.25, 0.25, (32, 2))
        good = np.flatnonzero(env.check_waypoints(acts).ok)
        a = acts[good[0]] if good.size and rng.random() > 0.1 else np.array([1.0, 1.0])
        _, _, term, trunc, _ = env.step(a.astype(np.float32))
        if term or trunc:
            env.reset()
    for state, vals in rows.items():
        if not vals:
            continue
        med = np.median(np.asarray(vals), axis=0)
        print(
            f"calibrate {state:7s} ({len(vals):3d} decisions): accepted up to {med[0]:.2f} m ahead, "
            f"{med[1]:.2f} m behind, {med[2]:.2f} m sideways of the anchor; "
            f"{100 * med[3]:.0f}% of the action box (S = {default_scale} m) accepted"
        )


#: The callees ``--breakdown`` times: (module, class, method, label). A callee that no longer
#: exists (renamed by a refactor) is skipped with a note instead of failing the benchmark.
BREAKDOWN_TARGETS: tuple[tuple[str, str, str, str], ...] = (
    # the step's stages (each one compiled call in the common case: trajext_gym/envs/_kernels.py)
    (
        "trajext_gym.envs.leader_follow",
        "LeaderFollowEnv",
        "_designate",
        "decision: designate, solve, check, sweep, jump (envs)",
    ),
    (
        "trajext_gym.core.extender",
        "TrajectoryExtender",
        "_apply",
        "decision applied: state change, commit (core)",
    ),
    (
        "trajext_gym.envs.leader_follow",
        "LeaderFollowEnv",
        "_drive_and_walk",
        "motion: robot path, leader's walk and planning, contact (envs)",
    ),
    (
        "trajext_gym.world.world",
        "World",
        "step_leader",
        "leader's general advance when it yields (world)",
    ),
    (
        "trajext_gym.envs.leader_follow",
        "LeaderFollowEnv",
        "_sense",
        "sensing and the observation (envs)",
    ),
    ("trajext_gym.envs.leader_follow", "LeaderFollowEnv", "_reward_terms", "reward terms (envs)"),
    ("trajext_gym.envs.leader_follow", "LeaderFollowEnv", "_info", "info (envs)"),
)
_ENV_LABEL = "env layer: LeaderFollowEnv.step outside the rows above"
_WRAP_LABEL = "gymnasium wrappers (TimeLimit, OrderEnforcing, PassiveEnvChecker) + loop"
_OVERHEAD_LABEL = "timing wrappers of this breakdown (estimated)"
_REST_LABEL = "env layer and wrappers (the rest)"
_TOTAL_LABEL = "total"
_SUMMARY_LABELS = (_ENV_LABEL, _WRAP_LABEL, _OVERHEAD_LABEL, _REST_LABEL, _TOTAL_LABEL)


class _Timers:
    """``perf_counter`` accumulators of own time per label (nested timed calls are subtracted
    from their caller), and how many timed calls each label made (for the overhead row)."""

    def __init__(self, root: str) -> None:
        self.own: dict[str, float] = {}
        self.children: dict[str, int] = {}  # timed calls made from inside each label
        self._stack: list[str] = [root]
        self._child_time: list[float] = [0.0]

    def wrap(self, fn: Callable[..., Any], label: str) -> Callable[..., Any]:
        own, children, stack, child_time = self.own, self.children, self._stack, self._child_time
        own.setdefault(label, 0.0)

        def timed(*a: Any, **k: Any) -> Any:
            stack.append(label)
            child_time.append(0.0)
            t = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                d = time.perf_counter() - t
                stack.pop()
                own[label] += d - child_time.pop()
                child_time[-1] += d
                parent = stack[-1]
                children[parent] = children.get(parent, 0) + 1

        return timed

    def snapshot(self) -> tuple[dict[str, float], dict[str, int]]:
        return dict(self.own), dict(self.children)

    def restore(self, snap: tuple[dict[str, float], dict[str, int]]) -> None:
        self.own.clear()
        self.own.update(snap[0])
        self.children.clear()
        self.children.update(snap[1])

    def zero(self) -> None:
        for k in self.own:
            self.own[k] = 0.0
        self.children.clear()


def _calibrate_timer(n: int = 20000) -> float:
    """Seconds one timed call adds to its caller's own time (the wrapper, outside the callee)."""

    def noop() -> None:
        return None

    timers = _Timers("calibration")
    wrapped = timers.wrap(noop, "noop")
    best = []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(n):
            noop()
        direct = time.perf_counter() - t
        t = time.perf_counter()
        for _ in range(n):
            wrapped()
        best.append((time.perf_counter() - t - direct - timers.own["noop"]) / n)
        timers.zero()
    return max(0.0, min(best))


def breakdown(steps: int, lidar_rays: int, repeats: int = 3, warmup: int = 30) -> None:
    """Where a LeaderFollow-v0 step's time goes, without profiler overhead.

    The callees of :data:`BREAKDOWN_TARGETS` and ``LeaderFollowEnv.step`` are wrapped with
    ``perf_counter`` accumulators; each row is the callee's *own* time (nested timed callees,
    e.g. the sweep inside the extender inside ``step``, count in their own row only). The env
    layer is ``LeaderFollowEnv.step`` minus the rows (action mapping, extender bookkeeping,
    solver-to-segment glue, reward, info, observation assembly); the wrappers row is the rest
    of the loop (gymnasium's wrappers around the env). The timing wrappers' own cost
    (calibrated on a no-op, charged to the caller) is a row of its own, not in the others. The
    env is warmed up (``warmup`` steps: compiled kernels loaded, or compiled) before timing;
    each figure is the median over ``repeats`` runs of the same episodes. A target that no
    longer exists is skipped with a note.
    """
    import importlib

    from trajext_gym.envs.leader_follow import LeaderFollowEnv

    per_call = _calibrate_timer()
    timers = _Timers(_WRAP_LABEL)
    targets: list[tuple[type, str, str]] = []
    skipped: list[str] = []
    for module, cls_name, name, label in BREAKDOWN_TARGETS:
        cls = getattr(importlib.import_module(module), cls_name, None)
        if not isinstance(cls, type) or not callable(getattr(cls, name, None)):
            skipped.append(f"{module}.{cls_name}.{name}")
            continue
        targets.append((cls, name, label))
    targets.append((LeaderFollowEnv, "step", _ENV_LABEL))
    originals: list[tuple[type, str, Any]] = []  # (class, name, own attribute or None)
    for cls, name, label in targets:
        own_attr = cls.__dict__.get(name)
        originals.append((cls, name, own_attr))
        if isinstance(own_attr, staticmethod):
            setattr(cls, name, staticmethod(timers.wrap(own_attr.__func__, label)))
        else:
            setattr(cls, name, timers.wrap(getattr(cls, name), label))
    try:
        env = gymnasium.make("TrajExt/LeaderFollow-v0", lidar_rays=lidar_rays)
        acts = list(np.random.default_rng(1).uniform(-1, 1, (steps, 2)).astype(np.float32))
        env.reset(seed=0)
        for a in acts[:warmup]:  # load (or compile) the kernels outside the timing
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        runs: list[dict[str, float]] = []  # µs/step per row, one dict per repeat
        for _ in range(repeats):
            env.reset(seed=0)  # the same episodes every repeat
            timers.zero()
            elapsed = 0.0
            t = time.perf_counter()
            for a in acts:
                _, _, term, trunc, _ = env.step(a)
                if term or trunc:
                    elapsed += time.perf_counter() - t
                    snap = timers.snapshot()
                    env.reset()
                    timers.restore(snap)  # resets are not part of the step figures
                    t = time.perf_counter()
            elapsed += time.perf_counter() - t
            inside, children = timers.snapshot()
            overhead = {k: n * per_call for k, n in children.items()}
            env_own = inside.pop(_ENV_LABEL) - overhead.get(_ENV_LABEL, 0.0)
            ovh = sum(overhead.values())
            wrappers = elapsed - sum(inside.values()) - env_own - ovh
            row = dict(inside)
            row.update({_ENV_LABEL: env_own, _WRAP_LABEL: wrappers, _OVERHEAD_LABEL: ovh})
            row[_REST_LABEL] = env_own + wrappers
            row[_TOTAL_LABEL] = elapsed
            runs.append({k: 1e6 * v / steps for k, v in row.items()})
    finally:
        for cls, name, own_attr in originals:
            if own_attr is None:
                delattr(cls, name)  # it was inherited
            else:
                setattr(cls, name, own_attr)
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    lo = {k: min(r[k] for r in runs) for k in runs[0]}
    hi = {k: max(r[k] for r in runs) for k in runs[0]}
    total = med[_TOTAL_LABEL]
    print(
        f"breakdown of a LeaderFollow-v0 step ({steps} random-action steps after {warmup} "
        f"warm-up steps; µs/step, own time of each row, median [min, max] of {repeats}):"
    )
    callees = [k for k in med if k not in _SUMMARY_LABELS]
    callees.sort(key=lambda k: -med[k])
    for label in [*callees, _ENV_LABEL, _WRAP_LABEL, _OVERHEAD_LABEL, _REST_LABEL, _TOTAL_LABEL]:
        share = "" if label == _TOTAL_LABEL else f"  ({100 * med[label] / total:4.1f}%)"
        print(f"  {label:74s} {med[label]:7.1f} [{lo[label]:6.1f}, {hi[label]:6.1f}]{share}")
    print(f"  (each timed call costs ~{1e6 * per_call:.2f} µs, counted in the timing-wrappers row)")
    for name in skipped:
        print(f"  note: {name} no longer exists; its row is skipped (its time is in the env layer)")


def _vector_rate(envs: Any, actions: np.ndarray, seed: int) -> float:
    """Env steps per second (``num_envs`` per vector step) over pre-sampled ``actions``
    ``(steps, num_envs, ...)``, per second of this process's CPU time (per core: the machine
    may be shared); the vector envs autoreset by themselves (timed)."""
    envs.reset(seed=seed)
    t = time.process_time()
    for a in actions:
        envs.step(a)
    return actions.shape[0] * actions.shape[1] / (time.process_time() - t)


def vector(
    num_envs: list[int], steps: int, repeats: int, env_id: str = "TrajExt/LeaderFollow-v0"
) -> None:
    """Native vector env vs SyncVectorEnv vs CartPoleVectorEnv, env steps/s, one process."""
    from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

    rng = np.random.default_rng(0)
    single = gymnasium.make(env_id)
    acts = list(rng.uniform(-1, 1, (steps, 2)).astype(np.float32))
    _step_rate(single, acts[:30], 0)
    cpu = time.process_time
    base, blo, bhi = _median(lambda: _step_rate(single, acts, 0, True, cpu), repeats)
    bare, _, _ = _median(lambda: _step_rate(single, acts, 0, False, cpu), repeats)
    single.close()
    print(
        f"vector envs, env steps per CPU second of one process (one core; median [min, max] "
        f"of {repeats}; "
        f"random actions, autoresets timed); single {env_id} (gymnasium.make, resets timed): "
        f"{base:.0f} [{blo:.0f}, {bhi:.0f}] ({bare:.0f} without its resets)"
    )
    for n in num_envs:
        vsteps = max(steps // n, 20)
        a = rng.uniform(-1, 1, (vsteps, n, 2)).astype(np.float32)
        cart_a = rng.integers(0, 2, (vsteps, n))
        rows: list[tuple[str, Any, np.ndarray]] = [
            (
                "native (vector_entry_point)",
                gymnasium.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point"),
                a,
            ),
            (
                "SyncVectorEnv of gymnasium.make",
                gymnasium.make_vec(env_id, num_envs=n, vectorization_mode="sync"),
                a,
            ),
            ("CartPoleVectorEnv", CartPoleVectorEnv(num_envs=n), cart_a),
        ]
        for name, envs, acts_n in rows:
            _vector_rate(envs, acts_n[: min(5, vsteps)], 0)  # warm-up
            rate, lo, hi = _median(
                lambda envs=envs, acts_n=acts_n: _vector_rate(envs, acts_n, 0), repeats
            )
            print(
                f"  N={n:3d} {name:34s} {rate:10.0f} steps/s [{lo:.0f}, {hi:.0f}]"
                f"  = {rate / base:6.2f} x the single env"
            )
            envs.close()


def _replay_vec_env(venv: Any, steps: int, seed: int) -> Any:
    """A VecEnv that replays ``steps`` vector steps recorded from ``venv`` (under no
    VecNormalize) and ignores its actions: the same spaces, observations, rewards, dones and
    infos as the env gives PPO, at next to no cost. PPO trained on it does all of its own work
    (rollout bookkeeping, VecNormalize, the updates), so its fps is the ceiling that no speed-up
    of the env can pass."""
    from stable_baselines3.common.vec_env import VecEnv

    rng = np.random.default_rng(seed)
    shape = (venv.num_envs, *venv.action_space.shape)
    venv.reset()
    record = [venv.step(rng.normal(0.0, 1.0, shape).astype(np.float32)) for _ in range(steps)]
    first = venv.reset()
    venv.close()

    class ReplayVecEnv(VecEnv):
        def __init__(self) -> None:
            super().__init__(venv.num_envs, venv.observation_space, venv.action_space)
            self._k = 0

        def reset(self) -> Any:
            return first.copy()

        def step_async(self, actions: Any) -> None:
            pass

        def step_wait(self) -> Any:
            obs, rewards, dones, infos = record[self._k % steps]
            self._k += 1
            # VecNormalize writes into the infos of ended envs: give it fresh dicts
            infos = [dict(info) if done else info for info, done in zip(infos, dones, strict=True)]
            return obs.copy(), rewards.copy(), dones.copy(), infos

        def close(self) -> None:
            pass

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return [None] * len(self._get_indices(indices))

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            pass

        def env_method(self, method_name: str, *args: Any, indices: Any = None, **kw: Any) -> Any:
            return [None] * len(self._get_indices(indices))

        def env_is_wrapped(self, wrapper_class: Any, indices: Any = None) -> list[bool]:
            return [False] * len(self._get_indices(indices))

    return ReplayVecEnv()


def ppo_fps(
    timesteps: int, repeats: int = 2, env_id: str = "TrajExt/LeaderFollow-v0", seed: int = 0
) -> None:
    """SB3 PPO fps with the ``ppo`` preset: native VecEnv vs DummyVecEnv vs CartPole-v1, and
    the ceiling: the native VecEnv's transitions replayed at next to no cost."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.training import (
        algo_kwargs,
        make_envs,
        preset_path,
        resolve_hyperparams,
        vecnormalize_kwargs,
    )

    torch.set_num_threads(1)
    hp = resolve_hyperparams(preset_path("ppo"), env_id, "ppo")
    n = int(hp["n_envs"])
    kwargs = algo_kwargs(hp)
    policy = hp.get("policy", "MlpPolicy")

    def normalized(venv: Any) -> Any:  # (the preset's VecNormalize, as make_envs wraps)
        vn = vecnormalize_kwargs(hp)
        return VecNormalize(venv, **vn) if vn is not None else venv

    def cartpole() -> Any:
        return normalized(make_vec_env("CartPole-v1", n_envs=n, seed=seed, vec_env_cls=DummyVecEnv))

    def replay() -> Any:
        native = make_envs(env_id, n, seed, hp, "native")
        inner = native.venv if isinstance(native, VecNormalize) else native
        return normalized(_replay_vec_env(inner, int(hp["n_steps"]) * 4, seed))

    makers = {
        f"{env_id} native VecEnv": lambda: make_envs(env_id, n, seed, hp, "native"),
        f"{env_id} DummyVecEnv": lambda: make_envs(env_id, n, seed, hp, "dummy"),
        "CartPole-v1 DummyVecEnv": cartpole,
        f"{env_id} replayed (env cost ~0)": replay,
    }
    fps: dict[str, list[float]] = {name: [] for name in makers}
    for _ in range(repeats):  # rounds interleave the configs (the load drifts)
        for name, make in makers.items():
            venv = make()  # (the replay row records its transitions here, untimed)
            model = PPO(policy, venv, seed=seed, device="cpu", verbose=0, **kwargs)
            t = time.process_time()
            model.learn(total_timesteps=timesteps)
            fps[name].append(timesteps / (time.process_time() - t))
            venv.close()
    med = {name: statistics.median(v) for name, v in fps.items()}
    cart = fps["CartPole-v1 DummyVecEnv"]
    print(
        f"SB3 PPO training fps per CPU second, preset ppo.yml ({n} envs, n_steps "
        f"{hp['n_steps']}, batch {hp['batch_size']}, {hp['n_epochs']} epochs; {timesteps} "
        f"steps; 1 torch thread; median [min, max] of {repeats} interleaved rounds; the ratio "
        f"to CartPole-v1 is paired by round, its median [min, max]):"
    )
    for name, v in med.items():
        ratios = [a / b for a, b in zip(fps[name], cart, strict=True)]
        print(
            f"  {name:44s} {v:8.0f} fps [{min(fps[name]):.0f}, {max(fps[name]):.0f}]"
            f"  = {statistics.median(ratios):5.2f} [{min(ratios):.2f}, {max(ratios):.2f}]"
            f" of CartPole-v1's"
        )


def interfaces(steps: int, repeats: int) -> None:
    """``--interfaces``: steps/s of each designation interface (module docstring)."""
    from trajext_gym.envs import DiscreteWaypoints, PolarWaypoints

    radii = (0.25, 0.5, 0.75, 1.0)
    rng = np.random.default_rng(0)

    def grid_rate(env: Any) -> float:
        pick = np.random.default_rng(1)
        env.reset(seed=0)
        t = time.perf_counter()
        for _ in range(steps):
            index = int(pick.choice(np.flatnonzero(env.action_masks())))
            _, _, term, trunc, _ = env.step(index)
            if term or trunc:
                env.reset()
        return steps / (time.perf_counter() - t)

    cases: list[tuple[str, Any, Callable[[Any], float]]] = []
    box = gymnasium.make("TrajExt/LeaderFollow-v0")
    box_actions = list(rng.uniform(-1, 1, (steps, 2)).astype(np.float32))
    cases.append(("Box (the paper's waypoint)", box, lambda e: _step_rate(e, box_actions, 0)))
    grid = DiscreteWaypoints(gymnasium.make("TrajExt/LeaderFollow-v0"), radii=radii, brake=True)
    cases.append(("DiscreteWaypoints + mask, BRAKE", grid, grid_rate))
    polar_actions = list(rng.uniform(-1, 1, (steps, 3)).astype(np.float32))
    for mode in ("scaled", "nearest"):
        polar = PolarWaypoints(gymnasium.make("TrajExt/LeaderFollow-v0"), radii=radii, mode=mode)
        cases.append((f"PolarWaypoints ({mode})", polar, lambda e: _step_rate(e, polar_actions, 0)))
    base = 0.0
    for label, env, rate_of in cases:
        rate_of(env)  # warm-up (kernels loaded or compiled)
        rate, lo, hi = _median(lambda env=env, rate_of=rate_of: rate_of(env), repeats)
        base = base or rate
        print(f"{label:34s} {rate:8.0f} steps/s [{lo:.0f}, {hi:.0f}]  {rate / base:.2f} x Box")
        env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=3000, help="steps per measurement")
    parser.add_argument("--resets", type=int, default=100, help="resets per reset measurement")
    parser.add_argument("--repeats", type=int, default=3, help="measurements per figure (median)")
    parser.add_argument("--lidar-rays", type=int, default=32, help="lidar rays of the TrajExt envs")
    parser.add_argument("--profile", action="store_true", help="cProfile LeaderFollow-v0 steps")
    parser.add_argument("--calibrate", action="store_true", help="measure the acceptance region")
    parser.add_argument("--breakdown", action="store_true", help="time the main callees of a step")
    parser.add_argument("--vector", action="store_true", help="native vs sync vs CartPole vector")
    parser.add_argument(
        "--num-envs", type=int, nargs="+", default=[8, 64], help="N of the --vector figures"
    )
    parser.add_argument("--ppo", action="store_true", help="SB3 PPO fps: native/dummy/CartPole")
    parser.add_argument("--ppo-steps", type=int, default=8192, help="PPO steps per --ppo figure")
    parser.add_argument(
        "--interfaces", action="store_true", help="steps/s of Box, masked grid, PolarWaypoints"
    )
    args = parser.parse_args()
    for name in ("steps", "repeats", "ppo_steps"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1")
    if any(n < 1 for n in args.num_envs):
        parser.error("--num-envs values must be >= 1")
    if args.interfaces:
        interfaces(args.steps, args.repeats)
        return
    if args.vector or args.ppo:
        if args.vector:
            vector(args.num_envs, args.steps, args.repeats)
        if args.ppo:
            ppo_fps(args.ppo_steps, args.repeats)
        return
    if args.breakdown:
        breakdown(args.steps, args.lidar_rays, args.repeats)
    if args.calibrate:
        calibrate()
    rng = np.random.default_rng(0)

    cart = gymnasium.make("CartPole-v1")
    cart_actions = [int(a) for a in rng.integers(0, 2, args.steps)]
    cart_rate, lo, hi = _median(lambda: _step_rate(cart, cart_actions, 0), args.repeats)
    print(f"{'CartPole-v1':34s} {cart_rate:10.0f} steps/s  [{lo:.0f}, {hi:.0f}]")
    cart.close()

    for env_id in trajext_gym.ENV_IDS:
        env = gymnasium.make(env_id, lidar_rays=args.lidar_rays)
        acts = rng.uniform(-1, 1, (args.steps, *env.action_space.shape)).astype(np.float32)
        actions = list(acts)
        _step_rate(env, actions[:30], 0)  # warm-up: load (or compile) the kernels untimed
        rate, lo, hi = _median(
            lambda env=env, actions=actions: _step_rate(env, actions, 0), args.repeats
        )
        reset, rlo, rhi = _median(lambda env=env: _reset_ms(env, args.resets), args.repeats)
        print(
            f"{env_id:34s} {rate:10.0f} steps/s  [{lo:.0f}, {hi:.0f}]  "
            f"= 1/{cart_rate / rate:.0f} of CartPole   reset {reset:.2f} ms [{rlo:.2f}, {rhi:.2f}]"
        )
        if args.profile and env_id == "TrajExt/LeaderFollow-v0":
            prof = cProfile.Profile()
            prof.enable()
            _step_rate(env, actions, 1)
            prof.disable()
            out = io.StringIO()
            pstats.Stats(prof, stream=out).sort_stats("cumulative").print_stats(30)
            print(out.getvalue())
        env.close()


if __name__ == "__main__":
    main()
