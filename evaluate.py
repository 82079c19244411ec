"""Benchmark waypoint designators on the same seeded episodes: heuristics vs a learned policy.

Example::

    python evaluate.py --env TrajExt/LeaderFollow-v0 TrajExt/LeaderFollowOpen-v0 --episodes 200 \\
        --model runs/ppo_s0 runs/ppo_s1 runs/ppo_s2 --json docs/results/benchmark.json

Every designator (default ``random pursuit feasible_search``, or ``--designators``; plus one
learned designator per distinct ``designator`` name among the ``--model`` bundles, the bundles
sharing a name being its training seeds) plays the same ``--episodes`` episodes of each ``--env``: episode ``i`` is reset with seed
``10**6 + seed·10**4 + i`` (``agents.cli.eval_seed``: disjoint from the training seeds
``seed + rank`` and the training EvalCallback's ``5·10^5 + seed·10^3``), and stochastic designators
are reseeded with the same number, so a run is repeatable.

Per-episode quantities (then averaged over episodes; ``ci95`` gives a 95% confidence interval of
the mean for each: Student-t, Wilson score for the three rates):

* ``return`` — sum of rewards; ``success`` — ``is_success`` in the final ``info``;
* ``collision`` — any step with ``info["collision"]``; ``lost`` — the episode ended with
  ``info["leader_lost"]``;
* ``restriction_failures`` — steps with ``info["restriction_failed"]`` (rejected waypoints),
  except deliberate brakes; ``brakes`` — rejections the designator asked for on purpose
  (``designator.last_brake``, e.g. a grid policy's BRAKE index);
* ``stops`` — number of times the robot came to rest (rising edges of ``info["stopped"]``);
* ``distance_error`` — mean over steps of ``|info["distance_to_leader"] - follow_distance|`` [m];
* ``decision_ms`` — mean wall-clock time of one designator call [ms] (not repeatable).

A learned designator with several models reports each model (``"seeds"``: its bundle, its
metrics) and the pool of all their episodes (the metrics at the top). Every other designator is
compared with the baseline (``--baseline``, a designator of the run; by default ``pursuit`` when it
runs, else no comparisons) *paired* on the same episodes (``"comparisons"``: the mean return
difference with a bootstrap 95% CI, the fraction of episodes it is better, the verdict
"better"/"worse"/"on par"; across training seeds also the IQM and the probability of
improvement, from rliable: ``agents.stats``).

Models are model bundles (``agents.bundle``): ``--model`` takes a bundle directory or its
``model.zip``, or an RL Baselines3 Zoo run folder or one of its zips (``agents.zoo``: designator
``zoo_<algo>``, its ``config.yml``'s residual ``env_wrapper`` re-applied). ``--rllib`` takes
``train_rllib.py`` run folders or checkpoints (``agents.rllib``; designator ``rllib_<preset>``, its
newest checkpoint acting deterministically).

Bad input is a one-line error before any episode is played or any file written
(``agents.evaluation``): an unknown designator or env id, an env given twice, ``--env-kwargs``
that ``gymnasium.make`` or the env refuses, an incomplete, inconsistent or malformed bundle or Zoo
run, one bundle given twice (however spelled: bundles are compared by content hash), a model that
does not load or an env it was not trained for (every model is loaded for every env first), a
``--baseline`` that is not a designator of the run, and unusable or colliding output paths.

``--json FILE``: one env → one object ``{"env_id", "episodes", "seed", "env_kwargs", "models",
"designators": {NAME: {metrics...}}, "comparisons": {...}}``; several envs → a JSON list of such
objects, in ``--env`` order. ``--plots DIR``: ``<slug>_metrics.png`` (bars with 95% CIs), ``<slug>_episodes.png`` (episode
0 of every designator over the map) and ``<slug>_profiles.png`` (speed and curvature against the
limits), ``<slug>`` being the env id without ``TrajExt/`` and ``-v0``. ``--video DIR``:
``<slug>_<designator>.mp4`` of episode 0 of every designator (the first model of a group),
headless (``agents.video``; needs the ``render`` extra).
"""

from __future__ import annotations

import functools
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.cli import (
    check_env_id,
    eval_seed,
    parse_args,
    parse_env_kwargs,
    run_main,
)
from agents.plots import EpisodeTrace

DEFAULT_DESIGNATORS = ("random", "pursuit", "feasible_search")
PER_EPISODE = (
    "return",
    "length",
    "success",
    "collision",
    "lost",
    "restriction_failures",
    "brakes",
    "stops",
    "distance_error",
    "decision_ms",
)
"""Per-episode quantities; aggregated as below."""
METRIC_OF = {
    "return": "mean_return",
    "length": "mean_length",
    "success": "success_rate",
    "collision": "collision_rate",
    "lost": "lost_rate",
    "restriction_failures": "restriction_failures_per_episode",
    "brakes": "brakes_per_episode",
    "stops": "stops_per_episode",
    "distance_error": "mean_distance_error",
    "decision_ms": "mean_decision_ms",
}


@dataclass
class EvalArgs:
    """Command-line arguments of ``evaluate.py`` (one typed object; help per field)."""

    env: list[str] = field(
        default_factory=lambda: ["TrajExt/LeaderFollow-v0"],
        metadata={"help": "one or more registered env ids"},
    )
    episodes: int = field(default=50, metadata={"help": "episodes per designator and env"})
    seed: int = field(default=0, metadata={"help": "run seed (episode i: 10**6 + seed*10**4 + i)"})
    model: list[str] | None = field(
        default=None,
        metadata={
            "help": "model bundles (train.py OUT dirs or their model.zip) or RL Zoo run "
            "folders; one per seed"
        },
    )
    rllib: list[str] | None = field(
        default=None,
        metadata={"help": "RLlib runs (train_rllib.py OUT dirs or checkpoints); one per seed"},
    )
    designators: list[str] | None = field(
        default=None,
        metadata={"help": "registered designators (default: random pursuit feasible_search)"},
    )
    baseline: str | None = field(
        default=None,
        metadata={
            "help": "designator every other one is compared with; must be in the run "
            "(default: pursuit, when it runs)"
        },
    )
    env_kwargs: str | None = field(
        default=None, metadata={"help": "JSON object of gymnasium.make kwargs for every env"}
    )
    json: str | None = field(default=None, metadata={"help": "write the metrics JSON here"})
    plots: str | None = field(default=None, metadata={"help": "write PNG figures to this dir"})
    video: str | None = field(
        default=None, metadata={"help": "write an MP4 of episode 0 of every designator here"}
    )
    progress_bar: bool = field(default=True, metadata={"help": "show a progress bar"})

    def __post_init__(self) -> None:
        if self.episodes <= 0:
            raise ValueError(f"--episodes must be > 0, got {self.episodes}")
        if self.episodes > 10**4:
            raise ValueError(f"--episodes must be <= 10**4, got {self.episodes}")
        if self.seed < 0:
            raise ValueError(f"--seed must be >= 0, got {self.seed}")
        for path in self.model or []:
            if not Path(path).exists():
                raise ValueError(f"--model not found: {path}")
        if self.model is not None and len(set(self.model)) != len(self.model):
            raise ValueError(f"--model has duplicates: {self.model}")
        if self.designators is None:
            self.designators = list(DEFAULT_DESIGNATORS)
        if len(set(self.designators)) != len(self.designators):
            raise ValueError(f"--designators has duplicates: {self.designators}")
        if len(set(self.env)) != len(self.env):
            raise ValueError(f"--env has duplicates: {self.env}")

    def parsed_env_kwargs(self) -> dict[str, Any]:
        """``--env-kwargs`` as a dict (``ValueError`` if it is not a JSON object)."""
        return parse_env_kwargs(self.env_kwargs)


# -- statistics -----------------------------------------------------------------------------------


_Z975 = 1.959963984540054
"""0.975 quantile of the standard normal."""


def t_quantile_975(df: int) -> float:
    """The 0.975 quantile of Student's t with ``df`` degrees of freedom (``scipy.stats.t``)."""
    from scipy import stats

    if df < 1:
        raise ValueError(f"df must be >= 1, got {df}")
    return float(stats.t.ppf(0.975, df))


def mean_ci95(values: Sequence[float]) -> tuple[float, float, float, float]:
    """``(mean, std, ci_low, ci_high)``: sample std (ddof=1) and the t-interval of the mean.

    With one value the interval degenerates to the value itself.
    """
    x = np.asarray(values, dtype=np.float64)
    mean = float(np.mean(x))
    if x.size < 2:
        return mean, 0.0, mean, mean
    std = float(np.std(x, ddof=1))
    half = t_quantile_975(x.size - 1) * std / math.sqrt(x.size)
    return mean, std, mean - half, mean + half


def wilson_ci95(successes: float, n: int) -> tuple[float, float]:
    """Wilson score 95% interval of a binomial proportion (stays inside [0, 1])."""
    if n <= 0:
        raise ValueError(f"n must be > 0, got {n}")
    z = _Z975
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


RATES = frozenset({"success", "collision", "lost"})
"""Per-episode indicators: their CI is Wilson's; other non-negative counts clip the CI at 0."""
NON_NEGATIVE = frozenset(
    {"length", "restriction_failures", "brakes", "stops", "distance_error", "decision_ms"}
)


def aggregate(per_episode: dict[str, list[float]]) -> dict[str, Any]:
    """Metrics of one designator from its per-episode quantities (keys :data:`PER_EPISODE`).

    ``ci95`` holds a 95% interval per metric: Student-t for means (clipped at 0 for
    non-negative quantities), Wilson for the rates.
    """
    metrics: dict[str, Any] = {}
    ci: dict[str, list[float]] = {}
    for key in PER_EPISODE:
        mean, std, lo, hi = mean_ci95(per_episode[key])
        if key in RATES:
            lo, hi = wilson_ci95(sum(per_episode[key]), len(per_episode[key]))
        elif key in NON_NEGATIVE:
            lo = max(lo, 0.0)
        lo, hi = min(lo, mean), max(hi, mean)  # guard against rounding at p = 0 or 1
        metrics[METRIC_OF[key]] = mean
        ci[METRIC_OF[key]] = [lo, hi]
        if key == "return":
            metrics["std_return"] = std
            metrics["ci95_return"] = [lo, hi]
    metrics["ci95"] = ci
    metrics["returns"] = [float(v) for v in per_episode["return"]]
    return metrics


# -- episodes -------------------------------------------------------------------------------------


def _follow_distance(env: Any) -> float:
    config = getattr(env.unwrapped, "config", None)
    if config is None or not hasattr(config, "follow_distance"):
        raise ValueError(f"{env.spec.id if env.spec else env}: not a TrajExt leader-follow env")
    return float(config.follow_distance)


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

    follow = _follow_distance(env)
    obs, info = env.reset(seed=seed)
    designator.reset(seed=seed)
    if trace is not None:
        plots.start_trace(env, trace)
    total, steps, failures, brakes, stops, collision = 0.0, 0, 0, 0, 0, False
    err_sum, decision_s, was_stopped, success, lost = 0.0, 0.0, False, False, False
    while True:
        t0 = time.perf_counter()
        action = designator(obs, env)
        decision_s += time.perf_counter() - t0
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        steps += 1
        if info["restriction_failed"]:  # a deliberate brake (a designated rejection) apart
            braked = bool(getattr(designator, "last_brake", False))
            brakes += int(braked)
            failures += int(not braked)
        stopped = bool(info["stopped"])
        stops += int(stopped and not was_stopped)
        was_stopped = stopped
        collision = collision or bool(info["collision"])
        err_sum += abs(float(info["distance_to_leader"]) - follow)
        if trace is not None:
            key = "rejected" if info["restriction_failed"] else "accepted"
            getattr(trace, key).append([float(v) for v in info["waypoint"]])
            plots.record_step(env, trace, info)
        if terminated or truncated:
            success = bool(info["is_success"])
            lost = bool(info["leader_lost"])
            break
    if trace is not None:
        plots.finish_trace(env, trace)
    return {
        "return": total,
        "length": float(steps),
        "success": float(success),
        "collision": float(collision),
        "lost": float(lost),
        "restriction_failures": float(failures),
        "brakes": float(brakes),
        "stops": float(stops),
        "distance_error": err_sum / steps,
        "decision_ms": 1e3 * decision_s / steps,
    }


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
        seeds: list[dict[str, Any]] = []
        pooled: dict[str, list[float]] = {k: [] for k in PER_EPISODE}
        for k, (bundle, policy) in enumerate(zip(group, policies[name], strict=True)):
            keep = functools.partial(traces.__setitem__, name) if (args.plots and k == 0) else None
            per = _play(env, policy, args, progress, task, keep)
            for key, values in per.items():
                pooled[key].extend(values)
            seeds.append({"model": str(bundle.location), **aggregate(per)})
        metrics = aggregate(pooled)  # its "returns": every seed's episodes, seed after seed
        metrics["seeds"] = seeds
        result["designators"][name] = metrics
    result["comparisons"] = compare(result["designators"], args.baseline)
    return result, traces


def _returns_matrix(metrics: dict[str, Any]) -> np.ndarray:
    """A designator's returns as (seeds, episodes): one row for a single run."""
    rows = [s["returns"] for s in metrics["seeds"]] if "seeds" in metrics else [metrics["returns"]]
    return np.asarray(rows, dtype=np.float64)


def compare(designators: dict[str, Any], baseline: str | None) -> dict[str, Any]:
    """Each designator against ``baseline`` on the same episodes (``agents.stats``); ``{}``
    without a baseline."""
    from agents import stats

    if baseline is None:
        return {}
    base = _returns_matrix(designators[baseline])[0]
    out: dict[str, Any] = {}
    for name, metrics in designators.items():
        if name == baseline:
            continue
        x = _returns_matrix(metrics)
        entry = {
            "baseline": baseline,
            "paired_difference": stats.paired_difference(x, base).to_dict(),
            "probability_of_improvement": stats.probability_of_improvement(
                x, base[None, :]
            ).to_dict(),
        }
        if x.shape[0] > 1:
            entry["over_seeds"] = stats.aggregate_over_seeds(x)
        out[name] = entry
    return out


def print_table(result: dict[str, Any]) -> None:
    """A rich table of one env's metrics (mean ± 95% CI half-width for the return)."""
    from rich.console import Console
    from rich.table import Table

    table = Table(
        title=f"{result['env_id']} — {result['episodes']} episodes, seed {result['seed']} "
        "(learned designators: all training seeds pooled)"
    )
    for col in (
        "designator",
        "return (95% CI)",
        "success",
        "collision",
        "lost",
        "rejections/ep",
        "brakes/ep",
        "stops/ep",
        "dist. err [m]",
        "ms/decision",
        "Δ return vs baseline (95% CI)",
        "P(better)",
    ):
        table.add_column(col, justify="right" if col != "designator" else "left")
    comparisons = result.get("comparisons", {})
    for name, m in result["designators"].items():
        diff = comparisons.get(name, {}).get("paired_difference")
        delta = (
            f"{diff['mean']:+.1f} [{diff['ci'][0]:+.1f}, {diff['ci'][1]:+.1f}] {diff['verdict']}"
            if diff
            else "baseline"
            if comparisons
            else ""
        )
        poi = comparisons.get(name, {}).get("probability_of_improvement")
        table.add_row(*_cells(name, m), delta, f"{poi['probability']:.2f}" if poi else "")
        for k, seed in enumerate(m.get("seeds", [])):
            table.add_row(*_cells(f"  {name} model {k}", seed), "", "")
    console = Console() if sys.stdout.isatty() else Console(width=200)
    console.print(table)


def _cells(label: str, m: dict[str, Any]) -> list[str]:
    """A table row's label and metric cells (the comparison cells aside)."""
    lo, hi = m["ci95_return"]
    return [
        label,
        f"{m['mean_return']:.1f} [{lo:.1f}, {hi:.1f}]",
        *(
            f"{m[key]:.2f}"
            for key in (
                "success_rate",
                "collision_rate",
                "lost_rate",
                "restriction_failures_per_episode",
                "brakes_per_episode",
                "stops_per_episode",
                "mean_distance_error",
                "mean_decision_ms",
            )
        ),
    ]


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (see the module docstring)."""
    from agents import REGISTRY, evaluation

    args = parse_args(EvalArgs, __doc__.splitlines()[0], argv)
    assert args.designators is not None
    unknown = [d for d in args.designators if d not in REGISTRY]
    if unknown:
        raise ValueError(f"unknown designator(s) {unknown}; known: {sorted(REGISTRY)}")
    for env_id in args.env:
        check_env_id(env_id)
    kwargs = args.parsed_env_kwargs()
    models = evaluation.read_models(args.model)
    if args.rllib:  # RLlib checkpoints (agents.rllib) join the learned designators
        from agents.rllib import add_runs

        models = add_runs(models, args.rllib)
    clash = sorted(set(models) & set(args.designators))
    if clash:
        raise ValueError(f"model designator name(s) {clash} clash with --designators")
    names = [*args.designators, *models]
    args.baseline = evaluation.resolve_baseline(args.baseline, names)
    evaluation.check_outputs(args.json, args.plots, args.video, args.env, names)
    envs = evaluation.make_envs(args.env, kwargs)
    try:
        policies = evaluation.load_policies(models, envs, args.seed)
        results = _run(args, envs, models, policies)
    finally:
        evaluation.close_all(envs.values())
    for result in results:
        print_table(result)
    return 0


def _run(
    args: EvalArgs,
    envs: dict[str, Any],
    models: dict[str, list[Any]],
    policies: dict[str, dict[str, list[Any]]],
) -> list[dict[str, Any]]:
    """Every env's result, each written (``--json``, ``--plots``, ``--video``) once it is done."""
    from rich.progress import Progress

    assert args.designators is not None
    results: list[dict[str, Any]] = []
    n_runs = len(args.designators) + sum(len(g) for g in models.values())
    with Progress(disable=not args.progress_bar, transient=True) as progress:
        task = progress.add_task("episodes", total=len(envs) * n_runs * args.episodes)
        for env_id, env in envs.items():
            result, traces = evaluate_env(
                env_id, env, args, models, policies[env_id], progress, task
            )
            results.append(result)
            if args.json:  # rewritten after every env: a later failure loses nothing
                _write_json(Path(args.json), results, len(envs))
            if args.plots:
                from agents import plots

                plots.write_all(Path(args.plots), result, traces, env)
            if args.video:
                from agents.video import evaluation_videos

                kw = args.parsed_env_kwargs()
                evaluation_videos(args.video, env_id, kw, args.designators, models, args.seed)
    return results


def _write_json(path: Path, results: list[dict[str, Any]], n_envs: int) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    payload: Any = results[0] if n_envs == 1 else results
    path.write_text(json.dumps(payload, indent=2))


if __name__ == "__main__":
    sys.exit(run_main(main))
