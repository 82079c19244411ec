"""Speed of the TrajExt environments: random-action steps/s, reset time, CartPole as the yardstick.

    python benchmarks/bench_env.py [--steps 3000] [--repeats 3] [--profile] [--calibrate]
                                   [--breakdown]

Actions are pre-sampled (``Box.sample`` costs more than a CartPole step). Every figure is the
median over ``--repeats`` runs (the machine is shared: timings are noisy). Envs are created with
``gymnasium.make`` (so the TimeLimit / order-enforcing / passive-checker wrappers are included,
as for CartPole); each is warmed up (30 untimed steps: compiled kernels loaded or compiled)
before timing. ``--profile`` prints the cProfile top entries of LeaderFollow-v0's step loop.
``--calibrate`` measures the acceptance region (how far from the anchor a waypoint can be) that
sets the default ``action_scale``. ``--breakdown`` gives the own time of the main callees of a
step (core, world, envs), of the env layer around them and of gymnasium's wrappers.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import statistics
import time
from collections.abc import Callable
from typing import Any

import gymnasium
import numpy as np

import trajext_gym


def _step_rate(env: gymnasium.Env, actions: list, seed: int) -> float:  # type: ignore[type-arg]
    """Steps per second over the pre-sampled ``actions`` (resets on episode end, not timed)."""
    env.reset(seed=seed)
    elapsed = 0.0
    t = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            elapsed += time.perf_counter() - t
            env.reset()
            t = time.perf_counter()
    elapsed += time.perf_counter() - t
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
    ("trajext_gym.core.restrictions", "Restrictions", "check", "Restrictions.check (core)"),
    (
        "trajext_gym.core.solver",
        "ExtensionSolver",
        "next_segment",
        "ExtensionSolver.next_segment (core)",
    ),
    (
        "trajext_gym.core.solver",
        "ExtensionSolver",
        "restart_segment",
        "ExtensionSolver.restart_segment (core)",
    ),
    ("trajext_gym.world.world", "World", "validator", "World.validator = sweep (world)"),
    ("trajext_gym.world.world", "World", "lidar", "World.lidar (world)"),
    ("trajext_gym.world.world", "World", "line_of_sight", "World.line_of_sight (world)"),
    ("trajext_gym.world.world", "World", "step_leader", "World.step_leader (world)"),
    ("trajext_gym.world.world", "World", "leader_times", "World.leader_times (world)"),
    ("trajext_gym.world.world", "World", "leader_contact", "World.leader_contact (world)"),
    ("trajext_gym.world.world", "World", "set_robot", "World.set_robot (world)"),
    (
        "trajext_gym.envs.observation",
        "ObservationCodec",
        "encode",
        "ObservationCodec.encode (envs)",
    ),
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=3000, help="steps per measurement")
    parser.add_argument("--resets", type=int, default=100, help="resets per reset measurement")
    parser.add_argument("--repeats", type=int, default=3, help="measurements per figure (median)")
    parser.add_argument("--lidar-rays", type=int, default=32, help="lidar rays of the TrajExt envs")
    parser.add_argument("--profile", action="store_true", help="cProfile LeaderFollow-v0 steps")
    parser.add_argument("--calibrate", action="store_true", help="measure the acceptance region")
    parser.add_argument("--breakdown", action="store_true", help="time the main callees of a step")
    args = parser.parse_args()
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
