"""What a ``train.py`` run records besides its model: the manifest fields of its bundles
(:func:`run_manifest`), the package versions in its ``config.yml`` (:func:`run_versions`) and
the fields of its ``summary.json`` (:func:`run_summary`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from agents.cli import package_versions

if TYPE_CHECKING:
    from agents.training.trainer import TrainArgs


def run_versions() -> dict[str, str]:
    """The versions of the packages a run's results depend on."""
    return package_versions("gymnasium", "stable_baselines3", "torch")


def run_manifest(args: TrainArgs, hp: dict[str, Any], spaces: Any) -> dict[str, Any]:
    """The manifest fields of every bundle of this run (``agents.bundle``); ``spaces`` has the
    policy's observation and action spaces (the training env, or the model)."""
    from agents.bundle import make_manifest

    return make_manifest(
        algo=str(args.algo),
        designator=args.name or Path(str(args.hyperparams)).stem,
        env_id=args.env,
        env_kwargs=hp["env_kwargs"],
        wrappers=hp,
        policy_spaces=spaces,
        seed=args.seed,
        versions=run_versions(),
    )


def run_summary(
    args: TrainArgs,
    manifest: dict[str, Any],
    model: Any,
    resumed_from: int | None,
    wall: float,
    n_envs: int,
) -> dict[str, Any]:
    """``summary.json``: env, algorithm, designator, steps (and the step a resume started
    from), wall time, steps/s of this session, env count and seed."""
    trained = int(model.num_timesteps) - (resumed_from or 0)
    return {
        "env_id": args.env,
        "algo": args.algo,
        "designator": manifest["designator"],
        "num_timesteps": int(model.num_timesteps),
        "resumed_from": resumed_from,
        "wall_time_s": round(wall, 2),
        "steps_per_s": round(trained / wall, 1) if wall > 0 else None,
        "n_envs": n_envs,
        "seed": args.seed,
    }
