"""RLlib (Ray) side of the project: env creator, PPO config, run checkpoints, the ``rllib`` designator.

Ray is imported lazily, inside the functions that need it, so this module imports without Ray
(``train_rllib.py`` checks its inputs before Ray starts).

* :func:`make_env` is the env creator registered with ``ray.tune.registry.register_env``: it
  imports ``trajext_gym`` in the env-runner process (a bare id is unknown there), makes
  ``gym.make(env_id, **env_kwargs)`` and applies the training-time wrappers of the preset
  (``agents.learned.TrainingWrapper``: residual on pursuit, rejection penalty).
* :func:`build_config` turns a resolved ``train_rllib.py`` preset into a ``PPOConfig`` (new API
  stack).
* A run folder ``OUT/`` holds ``checkpoints/iter_<N>/``: an RLlib checkpoint
  (``Algorithm.save_to_path``) plus :data:`MANIFEST`, the project's manifest (the fields of an
  ``agents.bundle`` manifest: env id, env kwargs, env config, wrappers, spaces; plus the
  iteration and env steps). The manifest is written last, into a temporary folder that is then
  renamed, so a checkpoint with a manifest is complete.
* :func:`read_run` locates the newest complete checkpoint of a run (or takes a checkpoint
  folder) and :class:`RLlibRun` ``.load(env)`` returns an :class:`RLlibDesignator`: the
  checkpoint's RLModule acting deterministically (the mode of its action distribution), clipped
  into the env's box like RLlib's env runners do, then composed with the residual base when the
  run was trained as a residual. ``evaluate.py --rllib`` uses it, so an RLlib policy plays the
  same seeded episodes as every other designator.

An RLlib checkpoint is pickled code: load checkpoints only from a trusted source.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.base import BaseDesignator

__all__ = [
    "ENV_NAME",
    "MANIFEST",
    "RAY_MISSING",
    "RLlibDesignator",
    "RLlibRun",
    "add_runs",
    "build_config",
    "checkpoint_dirs",
    "is_rllib_path",
    "make_env",
    "read_run",
    "require_ray",
    "save_checkpoint",
]

ENV_NAME = "trajext_rllib"
"""Name under which :func:`make_env` is registered with Tune (``env_config`` holds the id)."""
MANIFEST = "trajext_manifest.json"
FORMAT = "trajext-gym-rllib/1"
RAY_MISSING = (
    "Ray is not installed in this Python ({python}): install the extra "
    "(pip install 'trajext-gym[ray]') or run `make setup-ray` and use .venv-ray/bin/python"
)
RLLIB_KEYS: dict[str, type | tuple[type, ...]] = {
    "lr": float,
    "gamma": float,
    "lambda_": float,
    "clip_param": float,
    "vf_clip_param": float,
    "entropy_coeff": float,
    "vf_loss_coeff": float,
    "kl_coeff": float,
    "kl_target": float,
    "grad_clip": float,
    "use_kl_loss": bool,
    "num_epochs": int,
    "minibatch_size": int,
    "train_batch_size_per_learner": int,
}
"""``PPOConfig.training`` keywords a preset may set, with their type."""
MODEL_KEYS: dict[str, type | tuple[type, ...]] = {
    "fcnet_hiddens": list,
    "fcnet_activation": str,
    "vf_share_layers": bool,
}
"""``DefaultModelConfig`` fields a preset's ``model`` block may set."""


def require_ray() -> None:
    """``ValueError`` (one line naming the extra and ``make setup-ray``) when Ray is missing."""
    import importlib.util
    import sys

    if importlib.util.find_spec("ray") is None or importlib.util.find_spec("ray.rllib") is None:
        raise ValueError(RAY_MISSING.format(python=sys.executable))


def parse_address(address: str) -> tuple[str, int] | None:
    """``HOST:PORT`` / ``ray://HOST:PORT`` → (host, port); ``auto`` → None; else ValueError."""
    if address == "auto":
        return None
    rest = address.removeprefix("ray://")
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"--address must be HOST:PORT, ray://HOST:PORT or auto, got {address!r}")
    return host, int(port)


@dataclass
class RayClusterArgs:
    """The Ray options of ``train_rllib.py`` and ``sweep.py`` (their argument dataclasses
    inherit them; :meth:`check_cluster` is called by their ``__post_init__``)."""

    address: str | None = field(
        default=None,
        metadata={
            "help": "existing Ray cluster HOST:PORT, ray://HOST:PORT or auto "
            "(default: start a local Ray bound to 127.0.0.1)"
        },
    )
    num_cpus: int | None = field(
        default=None, metadata={"help": "CPUs of the local Ray (default: all; not with --address)"}
    )

    def check_cluster(self) -> None:
        """One-line ``ValueError`` for a bad ``--address`` or ``--num-cpus`` or both given."""
        if self.num_cpus is not None and self.num_cpus <= 0:
            raise ValueError(f"--num-cpus must be > 0, got {self.num_cpus}")
        if self.address is not None and self.num_cpus is not None:
            raise ValueError(
                "--num-cpus sizes a local Ray; an existing cluster (--address) has its own"
            )
        if self.address is not None:
            parse_address(self.address)


def make_env(config: Any) -> Any:
    """Env creator for ``register_env``: ``config`` holds ``env_id``, ``env_kwargs``,
    ``residual`` and ``rejection_penalty`` (the training-time wrappers)."""
    import gymnasium as gym

    import trajext_gym  # noqa: F401  (registers the ids in this env-runner process)
    from agents.learned import TrainingWrapper

    env = gym.make(str(config["env_id"]), **dict(config.get("env_kwargs") or {}))
    residual = config.get("residual") or None
    penalty = float(config.get("rejection_penalty") or 0.0)
    return TrainingWrapper(residual, penalty)(env)


def env_config(env_id: str, hp: dict[str, Any]) -> dict[str, Any]:
    """The ``env_config`` of :func:`make_env` for a resolved preset."""
    return {
        "env_id": env_id,
        "env_kwargs": dict(hp.get("env_kwargs") or {}),
        "residual": hp.get("residual") or None,
        "rejection_penalty": float(hp.get("rejection_penalty") or 0.0),
    }


def build_config(
    env_id: str,
    hp: dict[str, Any],
    *,
    seed: int,
    num_env_runners: int,
    envs_per_runner: int,
) -> Any:
    """A ``PPOConfig`` (new API stack, one local learner) for a resolved preset."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.tune.registry import register_env

    register_env(ENV_NAME, make_env)
    training = {k: hp[k] for k in RLLIB_KEYS if k in hp}
    fragment = hp.get("rollout_fragment_length", "auto")
    config = (
        PPOConfig()
        .environment(ENV_NAME, env_config=env_config(env_id, hp))
        .env_runners(
            num_env_runners=num_env_runners,
            num_envs_per_env_runner=envs_per_runner,
            num_cpus_per_env_runner=1,
            rollout_fragment_length=fragment,
        )
        .learners(num_learners=0)
        .training(**training)
        .rl_module(model_config=DefaultModelConfig(**dict(hp.get("model") or {})))
        .debugging(seed=seed)
    )
    return config


# -- checkpoints ------------------------------------------------------------------------------


def checkpoint_dir(out: Path, iteration: int) -> Path:
    """``OUT/checkpoints/iter_<N>``: the checkpoint after iteration N."""
    return out / "checkpoints" / f"iter_{iteration:06d}"


def checkpoint_dirs(out: Path) -> list[tuple[int, Path]]:
    """Complete checkpoints (with a manifest) of a run, newest first."""
    found = []
    for p in (Path(out) / "checkpoints").glob("iter_*"):
        tail = p.name[len("iter_") :]
        if p.is_dir() and tail.isdigit() and (p / MANIFEST).is_file():
            found.append((int(tail), p))
    return sorted(found, reverse=True)


def save_checkpoint(algo: Any, out: Path, manifest: dict[str, Any]) -> Path:
    """Save ``algo`` as ``OUT/checkpoints/iter_<N>`` in one rename; the manifest comes last."""
    final = checkpoint_dir(out, int(manifest["iteration"]))
    tmp = final.parent / f".{final.name}.tmp"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.parent.mkdir(parents=True, exist_ok=True)
    algo.save_to_path(str(tmp.resolve()))
    (tmp / MANIFEST).write_text(json.dumps({"format": FORMAT, **manifest}, indent=2, default=str))
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    return final


def is_rllib_path(path: str | Path) -> bool:
    """True for a ``train_rllib.py`` run folder or one of its checkpoints."""
    p = Path(path)
    return (p / MANIFEST).is_file() or bool(checkpoint_dirs(p))


@dataclass(frozen=True)
class RLlibRun:
    """A complete RLlib checkpoint of a ``train_rllib.py`` run, with the project's manifest.

    Duck-types :class:`agents.bundle.Bundle` for ``evaluate.py`` (``directory``, ``manifest``,
    ``name``; ``agents.bundle.check_env_matches`` accepts it).
    """

    directory: Path
    manifest: dict[str, Any]

    @property
    def name(self) -> str:
        return str(self.manifest["designator"])

    @property
    def location(self) -> Path:
        """The path :func:`read_run` reads back as this same checkpoint."""
        return self.directory

    def load(self, env: Any, *, seed: int | None = None) -> RLlibDesignator:
        """The designator of this checkpoint acting in ``env`` (checked against the manifest)."""
        from agents.bundle import check_env_matches

        check_env_matches(self, env)  # type: ignore[arg-type]
        return RLlibDesignator(self, env)


def read_run(path: str | Path) -> RLlibRun:
    """The checkpoint at ``path`` (a checkpoint folder, or a run folder → its newest one).

    Raises:
        ValueError: no checkpoint with a manifest there, or an unreadable manifest.
    """
    p = Path(path)
    if not p.exists():
        raise ValueError(f"RLlib checkpoint not found: {p}")
    if not (p / MANIFEST).is_file():
        found = checkpoint_dirs(p)
        if not found:
            raise ValueError(
                f"{p}: not a train_rllib.py run or checkpoint (no {MANIFEST} and no complete "
                "checkpoints/iter_* folder)"
            )
        p = found[0][1]
    try:
        manifest = json.loads((p / MANIFEST).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{p / MANIFEST}: unreadable manifest ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise ValueError(f"{p / MANIFEST}: not a {FORMAT} manifest")
    return RLlibRun(p, manifest)


def add_runs(models: dict[str, list[Any]], paths: list[str]) -> dict[str, list[Any]]:
    """``models`` (designator name → bundles) plus the RLlib runs at ``paths`` grouped by name.

    Raises:
        ValueError: Ray missing, a path that is not a run or checkpoint, a name already taken by
            a model bundle, or the same checkpoint twice.
    """
    require_ray()
    merged = {name: list(group) for name, group in models.items()}
    seen: set[Path] = set()
    for path in paths:
        run = read_run(path)
        if run.name in models:
            raise ValueError(f"RLlib designator {run.name!r} ({path}) clashes with a --model name")
        if run.directory.resolve() in seen:
            raise ValueError(f"--rllib names checkpoint {run.directory} twice")
        seen.add(run.directory.resolve())
        merged.setdefault(run.name, []).append(run)
    return merged


class RLlibDesignator(BaseDesignator):
    """An RLlib checkpoint's RLModule as a designator (``agents.base.Designator`` protocol).

    The action is the mode of the module's inference action distribution, unsquashed and clipped
    into the env's box (``unsquash_action``, what RLlib's env runners feed the env), composed with the residual base designator when
    the run was trained through ``ResidualActionWrapper``. Deterministic: same observation →
    same action.
    """

    def __init__(self, run: RLlibRun, env: Any) -> None:
        super().__init__(env.action_space)
        import torch
        from ray.rllib.core import (
            COMPONENT_LEARNER,
            COMPONENT_LEARNER_GROUP,
            COMPONENT_RL_MODULE,
            DEFAULT_MODULE_ID,
        )
        from ray.rllib.core.rl_module.rl_module import RLModule

        from agents.base import make_designator

        path = (
            run.directory
            / COMPONENT_LEARNER_GROUP
            / COMPONENT_LEARNER
            / COMPONENT_RL_MODULE
            / DEFAULT_MODULE_ID
        )
        try:
            self.module = RLModule.from_checkpoint(str(path.resolve()))
        except Exception as exc:
            raise ValueError(f"{run.directory}: cannot load the RLModule ({exc})") from None
        self.module.eval()
        self._torch = torch
        self._dist_cls = self.module.get_inference_action_dist_cls()
        self.name = run.name
        residual = run.manifest["wrappers"].get("residual")
        self.residual_base = make_designator(residual["base"], env) if residual else None
        self.residual_scale = float(residual["scale"]) if residual else 0.0

    def reset(self, seed: int | None = None) -> None:
        if self.residual_base is not None:
            self.residual_base.reset(seed=seed)

    def act(self, obs: Any, env: Any = None) -> np.ndarray:
        from ray.rllib.core.columns import Columns
        from ray.rllib.utils.spaces.space_utils import unsquash_action

        from agents.learned import combine_residual

        torch = self._torch
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32)[None, :])
        with torch.no_grad():
            out = self.module.forward_inference({Columns.OBS: x})
            dist = self._dist_cls.from_logits(out[Columns.ACTION_DIST_INPUTS])
            raw = dist.to_deterministic().sample()[0].numpy()
        box = self.action_space
        a = np.asarray(unsquash_action(raw, box), dtype=np.float32)  # as the env runners do
        if self.residual_base is not None:
            return combine_residual(self.residual_base(obs), a, self.residual_scale, box)
        return a
