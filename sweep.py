"""Sweep the SB3 trainer with Ray Tune: seeds × presets × env ids, one ``train.py`` run per trial.

Example (a local Ray bound to 127.0.0.1; 3 seeds × 2 presets on one env = 6 trials)::

    .venv-ray/bin/python sweep.py --env TrajExt/LeaderFollow-v0 --hyperparams ppo ppo_plain \\
        --seeds 0 1 2 --out runs/sweep

Each trial calls ``agents.training.train(TrainArgs(...))`` in its Ray worker and writes the
``train.py`` run-folder layout (model bundle, ``best/``, ``checkpoints/``, ``config.yml``, ``tb/``,
``summary.json``) into ``OUT/<env>/<preset>/seed<k>`` (``<env>`` is the id with ``/`` replaced by
``_``). Trials ask for ``--cpus-per-trial`` CPUs each, so Ray runs as many at once as the cluster
has CPUs. ``--address HOST:PORT`` (or ``auto``) runs them on an existing cluster, whose nodes need
this project installed at the same path and ``OUT`` on a filesystem every node shares.

When the sweep ends, ``OUT/sweep.json`` and ``OUT/sweep.csv`` list every trial (env, preset,
seed, run folder, status, steps, wall time, steps/s) and ``OUT/models_<env>.txt`` the finished
run folders of each env, one per line, so the multi-seed benchmark is::

    .venv/bin/python evaluate.py --env TrajExt/LeaderFollow-v0 --episodes 200 \\
        --model $(cat runs/sweep/models_TrajExt_LeaderFollow-v0.txt) --json results.json

(presets become designators, their seeds pooled). ``--resume`` continues an interrupted sweep:
Tune's experiment (``OUT/_tune/``) is restored (``Tuner.restore``, errored and unfinished trials
run again), a trial whose run folder holds a finished run of the asked budget is skipped, and an
interrupted one continues from its newest checkpoint (``train.py --resume``).

This script parses its arguments and calls ``agents.training.sweep``;
``agents.training.sweep.sweep(SweepArgs(...))`` runs the same sweep from Python.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from agents.cli import parse_args, run_main
from agents.training.sweep import SweepArgs, sweep


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (see the module docstring); status 1 when a trial failed."""
    args = parse_args(SweepArgs, __doc__.splitlines()[0], argv)
    rows = sweep(args)
    return 0 if all(r["status"] == "finished" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(run_main(main))
