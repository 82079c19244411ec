"""Training a waypoint designator with Stable-Baselines3 / sb3-contrib: the library behind
``train.py`` (which parses its arguments into :class:`TrainArgs` and calls :func:`train`).

* :mod:`agents.training.presets` — the hyperparameter presets under ``agents/hyperparams/``:
  resolved for an env id and checked key by key (:func:`resolve_hyperparams`,
  :func:`check_hyperparams`), turned into the algorithm's keyword arguments (:func:`algo_kwargs`).
* :mod:`agents.training.envs` — the training VecEnv (:func:`make_envs`: native, dummy or
  subproc, :func:`resolve_vec_env`) and the EvalCallback's env.
* :mod:`agents.training.trainer` — one run: :func:`prepare` checks everything (a ``--resume``
  against the saved run and its checkpoint) before :func:`train` writes anything.
* :mod:`agents.training.offline` — the imitation warm start and the offline algorithms
  (``fitted_q``, ``safety_critic``).
* :mod:`agents.training.records` — the manifest, versions and ``summary.json`` of a run.

Example::

    from agents.training import TrainArgs, train

    summary = train(TrainArgs(env="TrajExt/LeaderFollow-v0", hyperparams="ppo", out="runs/ppo"))

The run folder's layout, lock and checks live in ``agents.runs``.
"""

from agents.training.envs import check_env_kwargs, make_envs, resolve_vec_env
from agents.training.presets import (
    ALGOS,
    DEFAULT_PRESET,
    HYPERPARAMS_DIR,
    OFFLINE_ALGOS,
    algo_defaults,
    algo_kwargs,
    check_extras,
    check_hyperparams,
    preset_path,
    resolve_hyperparams,
    vecnormalize_kwargs,
)
from agents.training.trainer import TrainArgs, prepare, train

__all__ = [
    "ALGOS",
    "DEFAULT_PRESET",
    "HYPERPARAMS_DIR",
    "OFFLINE_ALGOS",
    "TrainArgs",
    "algo_defaults",
    "algo_kwargs",
    "check_env_kwargs",
    "check_extras",
    "check_hyperparams",
    "make_envs",
    "prepare",
    "preset_path",
    "resolve_hyperparams",
    "resolve_vec_env",
    "train",
    "vecnormalize_kwargs",
]
