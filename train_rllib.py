"""Train a waypoint designator with RLlib PPO (Ray, new API stack) on any registered Gymnasium id.

Example (a local Ray bound to 127.0.0.1, 2 env-runner actors with 4 envs each)::

    .venv-ray/bin/python train_rllib.py --env TrajExt/LeaderFollow-v0 --hyperparams ppo \\
        --num-env-runners 2 --envs-per-runner 4 --iterations 50 --out runs/rllib_ppo

``--address HOST:PORT`` (or ``auto``) joins an existing cluster instead (``ray start --head``);
the env runners are then placed on its nodes, which need this project installed (``pip install
'trajext-gym[ray]'``, the same versions). Ray lives in its own venv: ``make setup-ray``.

Hyperparameters come from ``agents/hyperparams/rllib/NAME.yml`` (``--hyperparams NAME``, or a
YAML path): the ``default`` block overridden by the block named after ``--env``, every key checked
for name and type before Ray starts (see ``ppo.yml`` there). ``env_kwargs``, ``residual`` (the
residual on pursuit, ``agents.learned.ResidualActionWrapper``) and ``rejection_penalty`` (the
training-only ``RejectionPenaltyWrapper``) mean what they mean for ``train.py`` and are applied
in the env creator (``agents.rllib.make_env``) on every env runner.

Training stops after ``--iterations`` iterations or ``--timesteps`` env steps (default: the
preset's ``n_timesteps``), whichever comes first. ``OUT/`` receives:

* ``checkpoints/iter_<N>/`` every ``checkpoint_freq`` iterations and at the end: an RLlib
  checkpoint plus ``trajext_manifest.json`` (``agents.rllib``), written in one rename;
  ``evaluate.py --rllib OUT`` plays its newest checkpoint as a designator;
* ``config.yml`` (arguments and resolved preset), ``progress.csv`` (one row per iteration),
  ``tb/`` (TensorBoard: every numeric result of every iteration), ``summary.json``.

``--resume`` continues from the newest complete checkpoint with the run's saved settings (seed
included) towards a larger ``--iterations`` / ``--timesteps``; ``--num-env-runners``,
``--envs-per-runner`` and ``--address`` may change on resume. Seeds: RLlib seeds env runner
``i``'s envs from ``--seed`` (``config.debugging(seed=...)``); with several env runners the
sample order depends on actor timing, so RLlib runs are repeatable in distribution, not bit for
bit (``train.py`` is).

This script parses its arguments and calls ``agents.rllib`` (presets, Ray, the run, the
checkpoints); ``agents.rllib.train(RLlibArgs(...))`` runs the same job from Python.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence

from agents.cli import parse_args, run_main
from agents.rllib import RLlibArgs, train


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (see the module docstring)."""
    args = parse_args(RLlibArgs, __doc__.splitlines()[0], argv)
    summary = train(args)
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
