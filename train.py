"""Train a PPO waypoint designator (Stable-Baselines3) on any registered Gymnasium id.

Example::

    python train.py --env TrajExt/LeaderFollow-v0 --hyperparams ppo --seed 0 --out runs/ppo

Hyperparameters come from a YAML file under ``agents/hyperparams/`` (``--hyperparams ppo`` →
``agents/hyperparams/ppo.yml``; a path also works), RL-Zoo style: the ``default`` block, then the
block named after ``--env`` overriding it. CLI ``--timesteps`` / ``--n-envs`` / ``--normalize``
override the preset.

``OUT/`` receives:

* ``model.zip`` (+ ``vecnormalize.pkl`` when observations/rewards are normalised) — the final
  policy, loadable with ``agents.learned.load_ppo``;
* ``config.yml`` — the arguments and the resolved hyperparameters (also ``args.json``);
* ``checkpoints/rl_model_<N>_steps.zip`` (+ ``rl_model_vecnormalize_<N>_steps.pkl``) every
  ``checkpoint_freq`` steps; ``--resume`` continues from the latest one with the step counter going
  on (``reset_num_timesteps=False``) towards the same ``--timesteps`` total, using the run's saved
  ``config.yml``;
* ``best/best_model.zip`` (+ ``best/vecnormalize.pkl``) from the EvalCallback, ``eval/`` its
  ``evaluations.npz``; ``tb/`` TensorBoard logs; ``summary.json`` (steps, wall time, steps/s).

Seeds: training env ``rank`` is seeded ``seed + rank``; the EvalCallback env
``5·10^5 + seed·10^3``; ``evaluate.py`` uses ``10^6 + seed·10^4 + i`` (``agents.cli.eval_seed``).
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import json
import platform
import re
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from agents.cli import EVAL_CALLBACK_SEED_BASE, check_env_id, parse_args, run_main

HYPERPARAMS_DIR = Path(__file__).resolve().parent / "agents" / "hyperparams"

EXTRA_KEYS = frozenset(
    {
        "policy",
        "n_timesteps",
        "n_envs",
        "normalize",
        "env_kwargs",
        "eval_freq",
        "eval_episodes",
        "checkpoint_freq",
        "residual",
        "rejection_penalty",
    }
)
NORMALIZE_KEYS = frozenset({"norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon"})
MERGED_KEYS = ("env_kwargs", "policy_kwargs", "normalize")
_RESERVED_PPO = frozenset(
    {"self", "policy", "env", "tensorboard_log", "verbose", "seed", "device", "_init_setup_model"}
)
_CHECKPOINT = re.compile(r"^rl_model_(\d+)_steps\.zip$")


@dataclass
class TrainArgs:
    """Command-line arguments of ``train.py`` (one typed object; help per field)."""

    env: str = field(default="TrajExt/LeaderFollow-v0", metadata={"help": "registered env id"})
    timesteps: int | None = field(
        default=None, metadata={"help": "total env steps (default: the preset's n_timesteps)"}
    )
    n_envs: int | None = field(
        default=None, metadata={"help": "parallel envs (default: the preset's n_envs)"}
    )
    seed: int = field(default=0, metadata={"help": "run seed: env rank r gets seed+r"})
    out: str = field(default="runs/ppo", metadata={"help": "output directory"})
    hyperparams: str = field(
        default="ppo",
        metadata={"help": "preset name under agents/hyperparams/ (ppo, demo) or a YAML path"},
    )
    resume: bool = field(default=False, metadata={"help": "continue from OUT's latest checkpoint"})
    overwrite: bool = field(
        default=False,
        metadata={"help": "allow a fresh run in an OUT that already holds checkpoints"},
    )
    vec_env: str = field(
        default="dummy",
        metadata={
            "help": "vectorisation: dummy (in process) or subproc",
            "choices": ["dummy", "subproc"],
        },
    )
    normalize: bool | None = field(
        default=None, metadata={"help": "VecNormalize on/off (default: the preset's)"}
    )
    checkpoint_freq: int | None = field(
        default=None, metadata={"help": "checkpoint period in env steps (default: preset)"}
    )
    eval_freq: int | None = field(
        default=None,
        metadata={"help": "EvalCallback period in env steps, 0 = off (default: preset)"},
    )
    threads: int = field(default=1, metadata={"help": "torch.set_num_threads"})
    progress_bar: bool = field(default=True, metadata={"help": "show SB3's progress bar"})
    verbose: int = field(default=0, metadata={"help": "SB3 verbosity (0, 1, 2)"})

    def __post_init__(self) -> None:
        for name in ("timesteps", "n_envs", "checkpoint_freq"):
            value = getattr(self, name)
            if value is not None and value <= 0:
                raise ValueError(f"--{name.replace('_', '-')} must be > 0, got {value}")
        if self.eval_freq is not None and self.eval_freq < 0:
            raise ValueError(f"--eval-freq must be >= 0, got {self.eval_freq}")
        if self.seed < 0:
            raise ValueError(f"--seed must be >= 0, got {self.seed}")
        if self.threads <= 0:
            raise ValueError(f"--threads must be > 0, got {self.threads}")
        if self.resume and self.overwrite:
            raise ValueError("--resume and --overwrite exclude each other")


# -- hyperparameters -------------------------------------------------------------------------


def preset_path(name_or_path: str) -> Path:
    """``ppo`` → ``agents/hyperparams/ppo.yml``; an existing path is returned as is."""
    path = Path(name_or_path)
    if path.suffix in (".yml", ".yaml"):
        if not path.is_file():
            raise ValueError(f"hyperparameter file not found: {path}")
        return path
    candidate = HYPERPARAMS_DIR / f"{name_or_path}.yml"
    if not candidate.is_file():
        known = sorted(p.stem for p in HYPERPARAMS_DIR.glob("*.yml"))
        raise ValueError(f"unknown hyperparameter preset {name_or_path!r}; known: {known}")
    return candidate


def _ppo_keys() -> frozenset[str]:
    from stable_baselines3 import PPO

    return frozenset(inspect.signature(PPO.__init__).parameters) - _RESERVED_PPO


def resolve_hyperparams(path: Path, env_id: str) -> dict[str, Any]:
    """The preset's ``default`` block overridden by its ``env_id`` block, validated.

    Dict-valued keys (``env_kwargs``, ``policy_kwargs``, ``normalize``) merge key by key.

    Raises:
        ValueError: no ``default`` block, an unknown key, or a bad value.
    """
    data = yaml.safe_load(path.read_text())
    if not isinstance(data, dict) or "default" not in data:
        raise ValueError(f"{path}: a hyperparameter file needs a top-level 'default' block")
    resolved = copy.deepcopy(data["default"] or {})
    override = copy.deepcopy(data.get(env_id) or {})
    for key, value in override.items():
        if key in MERGED_KEYS and isinstance(value, dict) and isinstance(resolved.get(key), dict):
            resolved[key] = {**resolved[key], **value}
        else:
            resolved[key] = value
    unknown = sorted(set(resolved) - EXTRA_KEYS - _ppo_keys())
    if unknown:
        raise ValueError(f"{path}: unknown hyperparameter key(s) {unknown}")
    resolved.setdefault("policy", "MlpPolicy")
    resolved.setdefault("normalize", False)
    resolved.setdefault("env_kwargs", {})
    resolved.setdefault("eval_freq", 10_000)
    resolved.setdefault("eval_episodes", 5)
    resolved.setdefault("checkpoint_freq", 10_000)
    normalize = resolved["normalize"]
    if isinstance(normalize, dict):
        bad = sorted(set(normalize) - NORMALIZE_KEYS)
        if bad:
            raise ValueError(
                f"{path}: unknown normalize key(s) {bad}; known {sorted(NORMALIZE_KEYS)}"
            )
    elif not isinstance(normalize, bool):
        raise ValueError(f"{path}: normalize must be a bool or a dict, got {normalize!r}")
    if not isinstance(resolved["env_kwargs"], dict):
        raise ValueError(f"{path}: env_kwargs must be a mapping")
    residual = resolved.get("residual")
    if residual is not None and residual is not False:
        if not isinstance(residual, dict) or set(residual) - {"base", "scale"}:
            raise ValueError(f"{path}: residual must be false or {{base: NAME, scale: S}}")
    penalty = resolved.get("rejection_penalty", 0.0)
    if isinstance(penalty, bool) or not isinstance(penalty, int | float) or not penalty >= 0:
        raise ValueError(f"{path}: rejection_penalty must be a number >= 0, got {penalty!r}")
    return resolved


def _wrapper(hp: dict[str, Any]) -> dict[str, Any]:
    """make_vec_env keyword arguments applying the residual wrapper and the training-only
    rejection penalty (``agents.learned.TrainingWrapper``), if configured."""
    residual = hp.get("residual")
    penalty = float(hp.get("rejection_penalty") or 0.0)
    if not residual and penalty == 0:
        return {}
    from agents.learned import TrainingWrapper

    return {"wrapper_class": TrainingWrapper(residual or None, penalty)}


def _activation(name: str) -> Any:
    from torch import nn

    table: dict[str, Any] = {
        "tanh": nn.Tanh,
        "relu": nn.ReLU,
        "elu": nn.ELU,
        "leaky_relu": nn.LeakyReLU,
    }
    try:
        return table[name]
    except KeyError:
        raise ValueError(f"unknown activation_fn {name!r}; known: {sorted(table)}") from None


def _schedule(value: Any, name: str) -> Any:
    """A float, or ``"lin_<x>"``: linear decay from x to 0 over training (RL-Zoo notation)."""
    if isinstance(value, str):
        if not value.startswith("lin_"):
            raise ValueError(f"{name} must be a number or 'lin_<x>', got {value!r}")
        start = float(value[4:])
        return lambda progress_remaining: progress_remaining * start
    return float(value)


def ppo_kwargs(hp: dict[str, Any]) -> dict[str, Any]:
    """Constructor keyword arguments of PPO from resolved hyperparameters."""
    kwargs = {k: v for k, v in hp.items() if k not in EXTRA_KEYS}
    if "policy_kwargs" in kwargs:
        pk = dict(kwargs["policy_kwargs"])
        if isinstance(pk.get("activation_fn"), str):
            pk["activation_fn"] = _activation(pk["activation_fn"])
        kwargs["policy_kwargs"] = pk
    for name in ("learning_rate", "clip_range"):
        if name in kwargs:
            kwargs[name] = _schedule(kwargs[name], name)
    return kwargs


# -- environments and callbacks ---------------------------------------------------------------


def _vecnormalize_kwargs(hp: dict[str, Any]) -> dict[str, Any] | None:
    normalize = hp["normalize"]
    if normalize is False:
        return None
    kwargs = dict(normalize) if isinstance(normalize, dict) else {}
    kwargs.setdefault("gamma", float(hp.get("gamma", 0.99)))
    return kwargs


def make_envs(env_id: str, n_envs: int, seed: int, hp: dict[str, Any], vec_env: str) -> Any:
    """The (possibly VecNormalize-wrapped) training VecEnv: ranks seeded ``seed + rank``."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    import trajext_gym  # noqa: F401  (registration in this process; subprocesses import it too)

    cls: dict[str, type[Any]] = {"dummy": DummyVecEnv, "subproc": SubprocVecEnv}
    # worker processes start fresh: "module:id" makes gymnasium import trajext_gym there first
    make_id = f"trajext_gym:{env_id}" if vec_env == "subproc" and ":" not in env_id else env_id
    venv = make_vec_env(
        make_id,
        n_envs=n_envs,
        seed=seed,
        env_kwargs=dict(hp["env_kwargs"]),
        vec_env_cls=cls[vec_env],
        **_wrapper(hp),
        monitor_kwargs={"info_keywords": ("is_success",)}
        if env_id.startswith("TrajExt/")
        else None,
    )
    vn = _vecnormalize_kwargs(hp)
    return VecNormalize(venv, **vn) if vn is not None else venv


def _latest_checkpoint(ckpt_dir: Path) -> tuple[Path, int] | None:
    found = [
        (p, int(m.group(1)))
        for p in ckpt_dir.glob("rl_model_*_steps.zip")
        if (m := _CHECKPOINT.match(p.name)) is not None
    ]
    return max(found, key=lambda item: item[1]) if found else None


def _callbacks(
    args: TrainArgs, hp: dict[str, Any], out: Path, n_envs: int, train_env: Any
) -> list[Any]:
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    class SaveVecNormalize(BaseCallback):
        """Saves the training VecNormalize statistics next to a new best model."""

        def __init__(self, path: Path) -> None:
            super().__init__()
            self.path = path

        def _on_step(self) -> bool:
            if isinstance(train_env, VecNormalize):
                train_env.save(str(self.path))
            return True

    callbacks: list[Any] = [
        CheckpointCallback(
            save_freq=max(int(hp["checkpoint_freq"]) // n_envs, 1),
            save_path=str(out / "checkpoints"),
            name_prefix="rl_model",
            save_vecnormalize=True,
        )
    ]
    if int(hp["eval_freq"]) > 0:
        eval_env = make_vec_env(
            args.env,
            n_envs=1,
            seed=EVAL_CALLBACK_SEED_BASE + args.seed * 10**3,
            env_kwargs=dict(hp["env_kwargs"]),
            **_wrapper(hp),
        )
        if isinstance(train_env, VecNormalize):
            # statistics are copied from the training env before every evaluation (SB3 sync)
            eval_env = VecNormalize(eval_env, training=False, norm_reward=False)
        callbacks.append(
            EvalCallback(
                eval_env,
                n_eval_episodes=int(hp["eval_episodes"]),
                eval_freq=max(int(hp["eval_freq"]) // n_envs, 1),
                best_model_save_path=str(out / "best"),
                log_path=str(out / "eval"),
                deterministic=True,
                callback_on_new_best=SaveVecNormalize(out / "best" / "vecnormalize.pkl"),
                verbose=0,
            )
        )
    return callbacks


def _versions() -> dict[str, str]:
    import gymnasium
    import stable_baselines3
    import torch

    return {
        "python": platform.python_version(),
        "gymnasium": gymnasium.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": str(torch.__version__),
    }


# -- main ---------------------------------------------------------------------------------------


def _config_for(args: TrainArgs, out: Path) -> dict[str, Any]:
    """The run's hyperparameters: from OUT/config.yml on --resume, else from the preset + CLI."""
    if args.resume:
        saved = out / "config.yml"
        if not saved.is_file():
            raise ValueError(f"--resume: {saved} not found (nothing to resume)")
        config = yaml.safe_load(saved.read_text())
        if config["args"]["env"] != args.env:
            raise ValueError(
                f"--resume: {out} was trained on {config['args']['env']!r}, not {args.env!r}"
            )
        return dict(config["hyperparams"])
    hp = resolve_hyperparams(preset_path(args.hyperparams), args.env)
    overrides: dict[str, Any] = {
        "n_timesteps": args.timesteps,
        "n_envs": args.n_envs,
        "normalize": args.normalize,
        "checkpoint_freq": args.checkpoint_freq,
        "eval_freq": args.eval_freq,
    }
    hp.update({k: v for k, v in overrides.items() if v is not None})
    for key in ("n_timesteps", "n_envs"):
        if not isinstance(hp.get(key), int) or hp[key] <= 0:
            raise ValueError(f"{key} must be a positive int (preset or CLI), got {hp.get(key)!r}")
    return hp


def train(args: TrainArgs) -> dict[str, Any]:
    """Run one training job; returns the summary written to ``OUT/summary.json``."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    check_env_id(args.env)
    out = Path(args.out)
    ckpt_dir = out / "checkpoints"
    hp = _config_for(args, out)
    if not args.resume and not args.overwrite and _latest_checkpoint(ckpt_dir) is not None:
        raise ValueError(f"{out} already holds checkpoints: pass --resume or --overwrite")
    if args.resume and args.timesteps is not None:
        hp["n_timesteps"] = args.timesteps
    total = int(hp["n_timesteps"])
    n_envs = int(hp["n_envs"])
    torch.set_num_threads(args.threads)

    out.mkdir(parents=True, exist_ok=True)
    if args.overwrite:
        for stale in ckpt_dir.glob("rl_model_*"):
            stale.unlink()
    config = {"args": dataclasses.asdict(args), "hyperparams": hp, "versions": _versions()}
    if not args.resume:
        (out / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False))
    (out / "args.json").write_text(json.dumps(dataclasses.asdict(args), indent=2))

    venv = make_envs(args.env, n_envs, args.seed, hp, args.vec_env)
    resumed_from: int | None = None
    if args.resume:
        latest = _latest_checkpoint(ckpt_dir)
        if latest is None:
            raise ValueError(f"--resume: no checkpoint in {ckpt_dir}")
        path, steps = latest
        stats = ckpt_dir / f"rl_model_vecnormalize_{steps}_steps.pkl"
        if isinstance(venv, VecNormalize):
            if not stats.is_file():
                raise ValueError(f"--resume: {stats} missing for checkpoint {path.name}")
            venv = VecNormalize.load(str(stats), venv.venv)
        model = PPO.load(path, env=venv, device="cpu", tensorboard_log=str(out / "tb"))
        model.set_random_seed(args.seed + steps)
        resumed_from = model.num_timesteps
    else:
        model = PPO(
            hp["policy"],
            venv,
            seed=args.seed,
            device="cpu",
            verbose=args.verbose,
            tensorboard_log=str(out / "tb"),
            **ppo_kwargs(hp),
        )
    remaining = max(total - model.num_timesteps, 0)
    start = time.perf_counter()
    if remaining > 0:
        model.learn(
            total_timesteps=remaining,
            callback=_callbacks(args, hp, out, n_envs, venv),
            reset_num_timesteps=not args.resume,
            progress_bar=args.progress_bar,
            tb_log_name="ppo",
        )
    wall = time.perf_counter() - start
    model.save(out / "model.zip")
    if isinstance(venv, VecNormalize):
        venv.save(str(out / "vecnormalize.pkl"))
    venv.close()
    trained = int(model.num_timesteps) - (resumed_from or 0)
    summary = {
        "env_id": args.env,
        "num_timesteps": int(model.num_timesteps),
        "resumed_from": resumed_from,
        "wall_time_s": round(wall, 2),
        "steps_per_s": round(trained / wall, 1) if wall > 0 else None,
        "n_envs": n_envs,
        "seed": args.seed,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (see the module docstring)."""
    args = parse_args(TrainArgs, __doc__.splitlines()[0], argv)
    summary = train(args)
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
