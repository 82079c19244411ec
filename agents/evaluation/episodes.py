"""Playing the seeded episodes of an evaluation.

* :func:`run_episode` plays one episode reset with a seed and returns its per-episode
  quantities (:data:`agents.evaluation.PER_EPISODE`), optionally filling an
  :class:`agents.plots.EpisodeTrace` for the figures.
* :func:`evaluate_env` plays every designator and every model group of a run on one env, episode
  ``i`` reset with ``agents.cli.eval_seed(seed, i)`` for every one of them, and returns the env's
  result (metrics, comparisons with the baseline) with the traces of episode 0.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from agents.cli import eval_seed
from agents.evaluation.metrics import PER_EPISODE, aggregate, compare
from agents.plots import EpisodeTrace

if TYPE_CHECKING:
    from agents.evaluation.evaluator import EvalArgs

__all__ = ["evaluate_env", "run_episode"]


def _follow_distance(env: Any) -> float:
    """The env's ``config.follow_distance`` (``ValueError`` for an env that has none)."""
    config = getattr(env.unwrapped, "config", None)
    if config is None or not hasattr(config, "follow_distance"):
        raise ValueError(f"{env.spec.id if env.spec else env}: not a TrajExt leader-follow env")
    return float(config.follow_distance)


@dataclass
class _Tally:
    """The running counts of one episode, turned into its per-episode quantities by :meth:`row`."""

    follow: float
    total: float = 0.0
    steps: int = 0
    failures: int = 0
    brakes: int = 0
    stops: int = 0
    collision: bool = False
    err_sum: float = 0.0
    decision_s: float = 0.0
    was_stopped: bool = False
    success: bool = False
    lost: bool = False

    def add(self, reward: float, info: dict[str, Any], designator: Any) -> None:
        """Count one step: its reward and what its ``info`` reports."""
        self.total += float(reward)
        self.steps += 1
        if info["restriction_failed"]:  # a deliberate brake (a designated rejection) apart
            braked = bool(getattr(designator, "last_brake", False))
            self.brakes += int(braked)
            self.failures += int(not braked)
        stopped = bool(info["stopped"])
        self.stops += int(stopped and not self.was_stopped)
        self.was_stopped = stopped
        self.collision = self.collision or bool(info["collision"])
        self.err_sum += abs(float(info["distance_to_leader"]) - self.follow)

    def row(self) -> dict[str, float]:
        """The episode's per-episode quantities (keys :data:`agents.evaluation.PER_EPISODE`)."""
        return {
            "return": self.total,
            "length": float(self.steps),
            "success": float(self.success),
            "collision": float(self.collision),
            "lost": float(self.lost),
            "restriction_failures": float(self.failures),
            "brakes": float(self.brakes),
            "stops": float(self.stops),
            "distance_error": self.err_sum / self.steps,
            "decision_ms": 1e3 * self.decision_s / self.steps,
        }


def run_episode(
    env: Any, designator: Any, seed: int, trace: EpisodeTrace | None = None
) -> dict[str, float]:
    """Play one episode reset with ``seed``; return its per-episode quantities.

    Args:
        env: the environment (``gymnasium.make`` result).
        designator: a :class:`agents.base.Designator`; reseeded with ``seed``.
        seed: reset seed of the episode.
        trace: when given, filled with the robot/leader path and the designated waypoints
            (read from ``env.unwrapped`` for plotting only; the designator never sees it).
    """
    from agents import plots

    tally = _Tally(_follow_distance(env))
    obs, info = env.reset(seed=seed)
    designator.reset(seed=seed)
    if trace is not None:
        plots.start_trace(env, trace)
    while True:
        t0 = time.perf_counter()
        action = designator(obs, env)
        tally.decision_s += time.perf_counter() - t0
        obs, reward, terminated, truncated, info = env.step(action)
        tally.add(reward, info, designator)
        if trace is not None:
            key = "rejected" if info["restriction_failed"] else "accepted"
            getattr(trace, key).append([float(v) for v in info["waypoint"]])
            plots.record_step(env, trace, info)
        if terminated or truncated:
            tally.success = bool(info["is_success"])
            tally.lost = bool(info["leader_lost"])
            break
    if trace is not None:
        plots.finish_trace(env, trace)
    return tally.row()


def _play(
    env: Any, designator: Any, args: EvalArgs, progress: Any, task: Any, trace_to: Any = None
) -> dict[str, list[float]]:
    """Per-episode quantities of ``designator`` over the run's episodes (``eval_seed``)."""
    per: dict[str, list[float]] = {k: [] for k in PER_EPISODE}
    for i in range(args.episodes):
        trace = EpisodeTrace() if (i == 0 and trace_to is not None) else None
        row = run_episode(env, designator, eval_seed(args.seed, i), trace)
        for k, v in row.items():
            per[k].append(v)
        if trace is not None:
            trace_to(trace)
        if progress is not None:
            progress.advance(task)
    return per


def _play_group(
    env: Any,
    name: str,
    group: list[Any],
    policies: list[Any],
    args: EvalArgs,
    progress: Any,
    traces: dict[str, EpisodeTrace],
    task: Any,
) -> dict[str, Any]:
    """The metrics of a model group: every seed's (``"seeds"``) and, at the top, the pool of
    all their episodes; episode 0 of its first model goes to ``traces`` with ``--plots``."""
    seeds: list[dict[str, Any]] = []
    pooled: dict[str, list[float]] = {k: [] for k in PER_EPISODE}
    for k, (bundle, policy) in enumerate(zip(group, policies, strict=True)):
        keep = functools.partial(traces.__setitem__, name) if (args.plots and k == 0) else None
        per = _play(env, policy, args, progress, task, keep)
        for key, values in per.items():
            pooled[key].extend(values)
        seeds.append({"model": str(bundle.location), **aggregate(per)})
    metrics = aggregate(pooled)  # its "returns": every seed's episodes, seed after seed
    metrics["seeds"] = seeds
    return metrics


def evaluate_env(
    env_id: str,
    env: Any,
    args: EvalArgs,
    models: dict[str, list[Any]],
    policies: dict[str, list[Any]],
    progress: Any = None,
    task: Any = None,
) -> tuple[dict[str, Any], dict[str, EpisodeTrace]]:
    """Evaluate every designator of ``args`` and every model group on ``env`` (``env_id``).

    ``policies[name]`` are the loaded designators of ``models[name]``'s bundles (for this env:
    ``agents.evaluation.load_policies``). Returns (result, traces); ``result["comparisons"]``
    compares each designator with ``args.baseline`` (paired on the same episodes), if any.
    """
    from agents import make_designator

    result: dict[str, Any] = {
        "env_id": env_id,
        "episodes": args.episodes,
        "seed": args.seed,
        "env_kwargs": args.parsed_env_kwargs(),
        "models": {name: [str(b.location) for b in group] for name, group in models.items()},
        "designators": {},
    }
    traces: dict[str, EpisodeTrace] = {}
    assert args.designators is not None
    for name in args.designators:
        designator = make_designator(name, env, seed=eval_seed(args.seed, 0))
        keep = functools.partial(traces.__setitem__, name) if args.plots else None
        result["designators"][name] = aggregate(_play(env, designator, args, progress, task, keep))
    for name, group in models.items():
        result["designators"][name] = _play_group(
            env, name, group, policies[name], args, progress, traces, task
        )
    result["comparisons"] = compare(result["designators"], args.baseline)
    return result, traces
