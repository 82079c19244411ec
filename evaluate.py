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

This script parses its arguments and calls ``agents.evaluation`` (the checks, the episodes, the
metrics and comparisons, the table); ``agents.evaluation.evaluate(EvalArgs(...))`` runs the same
evaluation from Python and returns every env's result.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from agents.cli import parse_args, run_main
from agents.evaluation import EvalArgs, evaluate, print_table


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (see the module docstring)."""
    args = parse_args(EvalArgs, __doc__.splitlines()[0], argv)
    for result in evaluate(args):
        print_table(result)
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
