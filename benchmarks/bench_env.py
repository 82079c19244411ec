"""Speed of the TrajExt environments: random-action steps/s, reset time, CartPole as the yardstick.

    python benchmarks/bench_env.py [--steps 3000] [--repeats 3] [--profile] [--calibrate]
                                   [--breakdown]

Actions are pre-sampled (``Box.sample`` costs more than a CartPole step). Every figure is the
median over ``--repeats`` runs (the machine is shared: timings are noisy). Envs are created with
``gymnasium.make`` (so the TimeLimit / order-enforcing / passive-checker wrappers are included,
as for CartPole). ``--profile`` prints the cProfile top entries of LeaderFollow-v0's step loop. ``--calibrate``
measures the acceptance region (how far from the anchor a waypoint can be) that sets the default
``action_scale``. ``--breakdown`` times the main callees of a step (core, world, envs).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import statistics
import time
from collections.abc import Callable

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


def breakdown(steps: int, lidar_rays: int) -> None:
    """Where a LeaderFollow-v0 step's time goes, without profiler overhead.

    The main callees are wrapped with ``perf_counter`` accumulators (a wrapper costs ~0.3 µs);
    the rest is the env layer itself (action mapping, bookkeeping, reward, info, wrappers).
    """
    from trajext_gym.core.restrictions import Restrictions
    from trajext_gym.core.solver import ExtensionSolver
    from trajext_gym.envs.observation import ObservationCodec
    from trajext_gym.world.world import World

    targets = [
        (Restrictions, "check", "Restrictions.check (core)"),
        (ExtensionSolver, "next_segment", "ExtensionSolver.next_segment (core)"),
        (ExtensionSolver, "restart_segment", "ExtensionSolver.restart_segment (core)"),
        (World, "validator", "World.validator = sweep (world)"),
        (World, "lidar", "World.lidar (world)"),
        (World, "line_of_sight", "World.line_of_sight (world)"),
        (World, "step_leader", "World.step_leader (world)"),
        (World, "leader_contact", "World.leader_contact (world)"),
        (ObservationCodec, "encode", "ObservationCodec.encode (envs)"),
    ]
    totals = {label: 0.0 for _, _, label in targets}
    originals = []
    for cls, name, label in targets:
        fn = getattr(cls, name)
        originals.append((cls, name, fn))

        def timed(*a, _fn=fn, _label=label, **k):  # type: ignore[no-untyped-def]
            t = time.perf_counter()
            try:
                return _fn(*a, **k)
            finally:
                totals[_label] += time.perf_counter() - t

        setattr(cls, name, timed)
    try:
        env = gymnasium.make("TrajExt/LeaderFollow-v0", lidar_rays=lidar_rays)
        acts = list(np.random.default_rng(1).uniform(-1, 1, (steps, 2)).astype(np.float32))
        env.reset(seed=0)
        for k in totals:
            totals[k] = 0.0
        elapsed = 0.0
        t = time.perf_counter()
        for a in acts:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                elapsed += time.perf_counter() - t
                before = dict(totals)
                env.reset()
                totals.update(before)  # resets are not part of the step figures
                t = time.perf_counter()
        elapsed += time.perf_counter() - t
        inside = dict(totals)
    finally:
        for cls, name, fn in originals:
            setattr(cls, name, fn)
    per = 1e6 / steps
    print(f"breakdown of a LeaderFollow-v0 step ({steps} random-action steps, µs/step):")
    accounted = 0.0
    for label, sec in sorted(inside.items(), key=lambda kv: -kv[1]):
        accounted += sec
        print(f"  {label:42s} {sec * per:7.1f}  ({100 * sec / elapsed:4.1f}%)")
    rest = elapsed - accounted
    print(
        f"  {'env layer and wrappers (the rest)':42s} {rest * per:7.1f}  ({100 * rest / elapsed:4.1f}%)"
    )
    print(f"  {'total':42s} {elapsed * per:7.1f}")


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
        breakdown(args.steps, args.lidar_rays)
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
