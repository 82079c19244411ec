"""RLlib (Ray) side of the project: the library behind ``train_rllib.py`` (which parses its
arguments into :class:`RLlibArgs` and calls :func:`train`) and ``evaluate.py --rllib``.

Ray is imported lazily, inside the functions that need it, so this package imports without Ray
(``train_rllib.py`` checks its inputs before Ray starts).

* :mod:`agents.rllib.cluster` — Ray itself: :func:`require_ray`, the ``--address`` /
  ``--num-cpus`` options (:class:`RayClusterArgs`), :func:`init_ray`.
* :mod:`agents.rllib.presets` — the presets under ``agents/hyperparams/rllib/``
  (:func:`preset_path`, :func:`resolve_preset`: every key checked for name and type).
* :mod:`agents.rllib.config` — :func:`make_env`, the env creator registered with
  ``ray.tune.registry.register_env`` (the training-time wrappers of the preset), and
  :func:`build_config`, the ``PPOConfig`` (new API stack) of a resolved preset.
* :mod:`agents.rllib.trainer` — one run: :func:`prepare` (every check that needs no Ray,
  ``--resume``'s included) and :func:`train` (``progress.csv``, ``tb/``, checkpoints,
  ``summary.json``).
* :mod:`agents.rllib.checkpoints` — ``OUT/checkpoints/iter_<N>/``: an RLlib checkpoint plus
  :data:`MANIFEST`, the project's manifest, written in one rename (:func:`save_checkpoint`);
  :func:`read_run` finds the newest complete one and :class:`RLlibRun` ``.load(env)`` returns
  its :class:`RLlibDesignator`.
* :mod:`agents.rllib.designator` — :class:`RLlibDesignator`: the checkpoint's RLModule acting
  deterministically (the mode of its action distribution), clipped into the env's box like
  RLlib's env runners do, then composed with the residual base when the run was trained as a
  residual. ``evaluate.py --rllib`` uses it, so an RLlib policy plays the same seeded episodes
  as every other designator.

Example::

    from agents.rllib import RLlibArgs, train

    summary = train(RLlibArgs(hyperparams="tiny", iterations=2, out="runs/rllib_tiny"))

An RLlib checkpoint is pickled code: load checkpoints only from a trusted source.
"""

from agents.rllib.checkpoints import (
    FORMAT,
    MANIFEST,
    RLlibRun,
    add_runs,
    checkpoint_dir,
    checkpoint_dirs,
    is_rllib_path,
    read_run,
    save_checkpoint,
)
from agents.rllib.cluster import (
    RAY_MISSING,
    RayClusterArgs,
    check_reachable,
    init_ray,
    parse_address,
    require_ray,
)
from agents.rllib.config import (
    ENV_NAME,
    MODEL_KEYS,
    RLLIB_KEYS,
    build_config,
    env_config,
    make_env,
)
from agents.rllib.designator import RLlibDesignator
from agents.rllib.presets import PRESETS_DIR, PROJECT_KEYS, preset_path, resolve_preset
from agents.rllib.trainer import (
    PROGRESS_COLUMNS,
    RUN_DIRS,
    RUN_FILES,
    RLlibArgs,
    env_runner_nodes,
    prepare,
    train,
)

__all__ = [
    "ENV_NAME",
    "FORMAT",
    "MANIFEST",
    "MODEL_KEYS",
    "PRESETS_DIR",
    "PROGRESS_COLUMNS",
    "PROJECT_KEYS",
    "RAY_MISSING",
    "RLLIB_KEYS",
    "RUN_DIRS",
    "RUN_FILES",
    "RLlibArgs",
    "RLlibDesignator",
    "RLlibRun",
    "RayClusterArgs",
    "add_runs",
    "build_config",
    "check_reachable",
    "checkpoint_dir",
    "checkpoint_dirs",
    "env_config",
    "env_runner_nodes",
    "init_ray",
    "is_rllib_path",
    "make_env",
    "parse_address",
    "prepare",
    "preset_path",
    "read_run",
    "require_ray",
    "resolve_preset",
    "save_checkpoint",
    "train",
]
