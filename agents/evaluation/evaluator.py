"""One evaluation run: :class:`EvalArgs` (the command line of ``evaluate.py``) and
:func:`evaluate`, which checks every input, loads every model for every env, plays the episodes
and writes ``--json`` / ``--plots`` / ``--video`` after each env.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.cli import check_env_id, parse_env_kwargs
from agents.evaluation import checks
from agents.evaluation.episodes import evaluate_env

__all__ = ["DEFAULT_DESIGNATORS", "EvalArgs", "evaluate"]

DEFAULT_DESIGNATORS = ("random", "pursuit", "feasible_search")
"""The designators of a run without ``--designators``."""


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


def evaluate(args: EvalArgs) -> list[dict[str, Any]]:
    """Run the evaluation of ``args``: every env's result, in ``--env`` order.

    Every input is checked, and every model loaded for every env, before any episode is played
    or any file written (a one-line ``ValueError``); ``args.baseline`` is set to the resolved
    baseline. The envs are closed at the end, also after an error.
    """
    kwargs, models = _check_inputs(args)
    envs = checks.make_envs(args.env, kwargs)
    try:
        policies = checks.load_policies(models, envs, args.seed)
        return _run_envs(args, envs, models, policies)
    finally:
        checks.close_all(envs.values())


def _check_inputs(args: EvalArgs) -> tuple[dict[str, Any], dict[str, list[Any]]]:
    """The checks that need no env: designators, env ids, env kwargs, the models (``--model``
    bundles, ``--rllib`` runs: name → bundles), the baseline and the output paths."""
    from agents import REGISTRY

    assert args.designators is not None
    unknown = [d for d in args.designators if d not in REGISTRY]
    if unknown:
        raise ValueError(f"unknown designator(s) {unknown}; known: {sorted(REGISTRY)}")
    for env_id in args.env:
        check_env_id(env_id)
    kwargs = args.parsed_env_kwargs()
    models = checks.read_models(args.model)
    if args.rllib:  # RLlib checkpoints (agents.rllib) join the learned designators
        from agents.rllib import add_runs

        models = add_runs(models, args.rllib)
    clash = sorted(set(models) & set(args.designators))
    if clash:
        raise ValueError(f"model designator name(s) {clash} clash with --designators")
    names = [*args.designators, *models]
    args.baseline = checks.resolve_baseline(args.baseline, names)
    checks.check_outputs(args.json, args.plots, args.video, args.env, names)
    return kwargs, models


def _run_envs(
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
    """``results`` as JSON: the single object for one env, else the list."""
    path.parent.mkdir(parents=True, exist_ok=True)
    payload: Any = results[0] if n_envs == 1 else results
    path.write_text(json.dumps(payload, indent=2))
