"""Benchmarking designators on the same seeded episodes: the library behind ``evaluate.py``
(which parses its arguments into :class:`EvalArgs`, calls :func:`evaluate` and prints each env's
table with :func:`print_table`).

* :mod:`agents.evaluation.evaluator` — one run: :class:`EvalArgs` and :func:`evaluate` (checks,
  model loading, the episodes of every env, ``--json`` / ``--plots`` / ``--video``).
* :mod:`agents.evaluation.checks` — the checks made before any episode is played or any file
  written (env kwargs, bundles given twice, the baseline, output paths, every model loading).
* :mod:`agents.evaluation.episodes` — :func:`run_episode` and :func:`evaluate_env` (every
  designator and model group on one env, the paired comparisons).
* :mod:`agents.evaluation.metrics` — :func:`aggregate` (means with Student-t / Wilson 95%
  intervals) and :func:`compare` (paired with the baseline, ``agents.stats``).
* :mod:`agents.evaluation.report` — :func:`print_table`.

Example::

    from agents.evaluation import EvalArgs, evaluate

    results = evaluate(EvalArgs(designators=["pursuit", "random"], episodes=20))
"""

from agents.evaluation.checks import (
    DEFAULT_BASELINE,
    check_outputs,
    close_all,
    load_policies,
    make_envs,
    read_models,
    resolve_baseline,
)
from agents.evaluation.episodes import evaluate_env, run_episode
from agents.evaluation.evaluator import DEFAULT_DESIGNATORS, EvalArgs, evaluate
from agents.evaluation.metrics import (
    METRIC_OF,
    NON_NEGATIVE,
    PER_EPISODE,
    RATES,
    aggregate,
    compare,
    mean_ci95,
    wilson_ci95,
)
from agents.evaluation.report import print_table

__all__ = [
    "DEFAULT_BASELINE",
    "DEFAULT_DESIGNATORS",
    "METRIC_OF",
    "NON_NEGATIVE",
    "PER_EPISODE",
    "RATES",
    "EvalArgs",
    "aggregate",
    "check_outputs",
    "close_all",
    "compare",
    "evaluate",
    "evaluate_env",
    "load_policies",
    "make_envs",
    "mean_ci95",
    "print_table",
    "read_models",
    "resolve_baseline",
    "run_episode",
    "wilson_ci95",
]
