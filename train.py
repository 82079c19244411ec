"""Train a waypoint designator (Stable-Baselines3 / sb3-contrib) on any registered Gymnasium id.

Example::

    python train.py --env TrajExt/LeaderFollow-v0 --algo ppo --seed 0 --out runs/ppo

``--algo`` is ``ppo``, ``sac`` or ``maskable_ppo`` (``agents.learned.ALGORITHMS``).
Hyperparameters come from a YAML file under ``agents/hyperparams/`` (default: the one named after
the algorithm, and with neither flag ``maskable_ppo_brake_fast``: MaskablePPO with a BRAKE for
1M steps plus a learned shield in ``OUT/shield/``, about 10 minutes on 2 cores; ``--hyperparams
NAME`` → ``agents/hyperparams/NAME.yml``; a path also works),
RL-Zoo style: the ``default`` block, then the block named after ``--env`` overriding it. Every key
is checked against the algorithm's constructor (name and type) before any work is done. CLI
``--timesteps`` / ``--n-envs`` / ``--normalize`` override the preset.

``OUT/`` receives model bundles (``agents.bundle``: ``model.zip``, ``vecnormalize.pkl`` when
normalised, ``manifest.json`` with the algorithm, env, wrappers, spaces and file hashes):

* ``OUT/`` itself — the final policy (``evaluate.py --model OUT``);
* ``OUT/best/`` — the EvalCallback's best policy; ``eval/evaluations.npz`` its log;
* ``OUT/checkpoints/step_<N>/`` every ``checkpoint_freq`` steps, saved between rollouts, so the
  weights were trained on exactly N steps; each built in a hidden folder and renamed. An
  off-policy algorithm's (SAC's) checkpoints and final bundle also hold its replay buffer
  (``replay_buffer.pkl``);
* ``OUT/shield/`` — with a ``shield:`` block in the preset (MaskablePPO with a BRAKE index): the
  final policy with a learned shield (``agents.shield``), fitted after training on episodes of
  the final policy; ``summary.json`` records its wall time;
* ``config.yml`` (``script: train.py``, the arguments and resolved hyperparameters),
  ``tb/`` TensorBoard logs, ``summary.json`` (steps, wall time, steps/s, seed).

The run folder's layout, lock and checks live in ``agents.runs``. A training holds an exclusive
lock on OUT (``OUT/.train.lock``, with its pid): a second one on the same OUT is refused.

``--resume`` continues from the newest intact checkpoint (a corrupt one is skipped with a warning)
with every setting, the seed included, from the run's ``config.yml``, checked as strictly as a
fresh preset and against what the checkpoint holds; a flag that contradicts the saved run is
refused. It goes on towards the saved step target or a larger ``--timesteps``, which is recorded
in ``config.yml`` before training continues. The EvalCallback continues the run's evaluation
history, so ``best/`` is replaced only by a model better than every earlier evaluation.
``--overwrite`` deletes the files an earlier train.py run wrote in OUT, once everything else has
been checked (the model is built first); a folder that holds no train.py run is left alone.

Every refusal is one line on stderr (exit status 2), before anything is written or deleted.

Seeds: training env ``rank`` is seeded ``seed + rank``; the EvalCallback env
``5·10^5 + seed·10^3``; ``evaluate.py`` uses ``10^6 + seed·10^4 + i`` (``agents.cli.eval_seed``).

This script parses its arguments and calls ``agents.training`` (presets, environments, the run,
the offline algorithms); ``agents.training.train(TrainArgs(...))`` runs the same job from Python.
"""

from __future__ import annotations

import json
import sys
import warnings
from collections.abc import Sequence

from agents.cli import parse_args, run_main
from agents.training import TrainArgs, train


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (see the module docstring)."""
    args = parse_args(TrainArgs, __doc__.splitlines()[0], argv)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*get_wrapper_attr.*")
        summary = train(args)
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
