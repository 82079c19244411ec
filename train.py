"""Train a waypoint designator (Stable-Baselines3 / sb3-contrib) on any registered Gymnasium id.

Example::

    python train.py --env TrajExt/LeaderFollow-v0 --algo ppo --seed 0 --out runs/ppo

``--algo`` is ``ppo``, ``sac`` or ``maskable_ppo`` (``agents.learned.ALGORITHMS``).
Hyperparameters come from a YAML file under ``agents/hyperparams/`` (default: the one named after
the algorithm; ``--hyperparams NAME`` → ``agents/hyperparams/NAME.yml``; a path also works),
RL-Zoo style: the ``default`` block, then the block named after ``--env`` overriding it. Every key
is checked against the algorithm's constructor (name and type) before any work is done. CLI
``--timesteps`` / ``--n-envs`` / ``--normalize`` override the preset.

``OUT/`` receives model bundles (``agents.bundle``: ``model.zip``, ``vecnormalize.pkl`` when
normalised, ``manifest.json`` with the algorithm, env, wrappers, spaces and file hashes):

* ``OUT/`` itself — the final policy (``evaluate.py --model OUT``);
* ``OUT/best/`` — the EvalCallback's best policy; ``eval/evaluations.npz`` its log;
* ``OUT/checkpoints/step_<N>/`` every ``checkpoint_freq`` steps, saved between rollouts, so the
  weights were trained on exactly N steps; each written to a temporary folder and renamed;
* ``config.yml`` (the arguments and resolved hyperparameters), ``tb/`` TensorBoard logs,
  ``summary.json`` (steps, wall time, steps/s, seed).

``--resume`` continues from the newest intact checkpoint (a corrupt one is skipped with a warning)
with every setting, the seed included, from the run's ``config.yml``, towards the same total or a
larger ``--timesteps``; a finished run refuses it otherwise. ``--overwrite`` deletes every file of
an earlier run in OUT first.

Seeds: training env ``rank`` is seeded ``seed + rank``; the EvalCallback env
``5·10^5 + seed·10^3``; ``evaluate.py`` uses ``10^6 + seed·10^4 + i`` (``agents.cli.eval_seed``).
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import json
import shutil
import sys
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from agents.cli import (
    EVAL_CALLBACK_SEED_BASE,
    check_env_id,
    check_out_folder,
    load_run_config,
    package_versions,
    parse_args,
    run_main,
)

HYPERPARAMS_DIR = Path(__file__).resolve().parent / "agents" / "hyperparams"
ALGOS = ("ppo", "sac", "maskable_ppo", "fitted_q", "safety_critic")
OFFLINE_ALGOS = ("fitted_q", "safety_critic")
"""Algorithms fitted by supervised learning on collected episodes (no SB3 learning loop)."""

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
        "discrete",
        "rejection_penalty",
        "pretrain",
        "collect",
        "fit",
    }
)
COLLECT_KEYS = frozenset({"horizon", "gamma", "oracle_mix", "terminal_per_step", "lookahead"})
FIT_KEYS = frozenset({"epochs", "batch_size", "learning_rate", "weight_decay"})
NORMALIZE_KEYS = frozenset({"norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon"})
PRETRAIN_KEYS = frozenset(
    {
        "method",
        "demonstrator",
        "demonstrator_kwargs",
        "episodes",
        "iterations",
        "beta_decay",
        "epochs",
        "batch_size",
        "learning_rate",
    }
)
MERGED_KEYS = ("env_kwargs", "policy_kwargs", "normalize")
_RESERVED = frozenset(
    {"self", "policy", "env", "tensorboard_log", "verbose", "seed", "device", "_init_setup_model"}
)
_SCHEDULES = frozenset({"learning_rate", "clip_range"})
_POSITIVE_INTS = frozenset(
    {"n_steps", "batch_size", "n_epochs", "buffer_size", "gradient_steps", "target_update_interval"}
)
_UNIT_INTERVAL = frozenset({"gamma", "gae_lambda", "tau"})
RUN_FILES = (
    "model.zip",
    "vecnormalize.pkl",
    "manifest.json",
    "config.yml",
    "args.json",
    "summary.json",
)
RUN_DIRS = ("checkpoints", "best", "eval", "tb")
"""What a run writes into OUT; ``--overwrite`` deletes exactly these."""


@dataclass
class TrainArgs:
    """Command-line arguments of ``train.py`` (one typed object; help per field)."""

    env: str = field(default="TrajExt/LeaderFollow-v0", metadata={"help": "registered env id"})
    algo: str | None = field(
        default=None,
        metadata={
            "help": "algorithm (default: the preset name's prefix, e.g. maskable_ppo_x -> "
            "maskable_ppo, else ppo)",
            "choices": list(ALGOS),
        },
    )
    timesteps: int | None = field(
        default=None, metadata={"help": "total env steps (default: the preset's n_timesteps)"}
    )
    n_envs: int | None = field(
        default=None, metadata={"help": "parallel envs (default: the preset's n_envs)"}
    )
    seed: int = field(default=0, metadata={"help": "run seed: env rank r gets seed+r"})
    out: str = field(default="runs/ppo", metadata={"help": "output directory"})
    hyperparams: str | None = field(
        default=None,
        metadata={
            "help": "preset name under agents/hyperparams/ or a YAML path (default: --algo's)"
        },
    )
    name: str | None = field(
        default=None,
        metadata={"help": "designator name in benchmark tables (default: the preset's name)"},
    )
    resume: bool = field(default=False, metadata={"help": "continue from OUT's latest checkpoint"})
    overwrite: bool = field(
        default=False, metadata={"help": "delete an earlier run's files in OUT, then train"}
    )
    vec_env: str = field(
        default="auto",
        metadata={
            "help": "vectorisation: native (the native TrajExt vector env, agents/vec_env.py), "
            "dummy (in process), subproc, or auto (native unless the preset's discrete wrapper "
            "or a non-TrajExt id needs per-env wrappers: then dummy)",
            "choices": ["auto", "native", "dummy", "subproc"],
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
        if self.verbose not in (0, 1, 2):
            raise ValueError(f"--verbose must be 0, 1 or 2, got {self.verbose}")
        if self.resume and self.overwrite:
            raise ValueError("--resume and --overwrite exclude each other")
        if self.name is not None and not self.name.replace("_", "").replace("-", "").isalnum():
            raise ValueError(f"--name must be letters, digits, '_' or '-', got {self.name!r}")
        if self.algo is None:
            stem = Path(self.hyperparams).stem if self.hyperparams else "ppo"
            prefixes = [a for a in ALGOS if stem == a or stem.startswith(a + "_")]
            self.algo = max(prefixes, key=len) if prefixes else "ppo"
        if self.hyperparams is None:
            self.hyperparams = self.algo


# -- hyperparameters -------------------------------------------------------------------------


def preset_path(
    name_or_path: str, folder: Path = HYPERPARAMS_DIR, kind: str = "hyperparameter preset"
) -> Path:
    """``ppo`` → ``agents/hyperparams/ppo.yml`` (or ``folder/ppo.yml``); a ``.yml`` path is
    returned as is."""
    path = Path(name_or_path)
    if path.suffix in (".yml", ".yaml"):
        if not path.is_file():
            raise ValueError(f"hyperparameter file not found: {path}")
        return path
    candidate = folder / f"{name_or_path}.yml"
    if not candidate.is_file():
        known = sorted(p.stem for p in folder.glob("*.yml"))
        raise ValueError(f"unknown {kind} {name_or_path!r}; known: {known}")
    return candidate


def algo_defaults(algo: str) -> dict[str, Any]:
    """Constructor keyword arguments of ``algo`` a preset may set, with their defaults."""
    from agents.learned import algorithm_class

    params = inspect.signature(algorithm_class(algo).__init__).parameters
    return {
        k: p.default
        for k, p in params.items()
        if k not in _RESERVED and p.default is not inspect.Parameter.empty
    }


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _check_value(path: Path, key: str, value: Any, default: Any) -> None:
    """Type/range of one algorithm keyword, judged by the constructor's default."""
    where = f"{path}: {key}"
    if key in _SCHEDULES:
        if isinstance(value, str):
            if not value.startswith("lin_") or not _is_number(_float_or_none(value[4:])):
                raise ValueError(f"{where} must be a number or 'lin_<x>', got {value!r}")
            return
        if not _is_number(value) or not value > 0:
            raise ValueError(f"{where} must be a number > 0 or 'lin_<x>', got {value!r}")
        return
    if key == "policy_kwargs":
        if not isinstance(value, dict):
            raise ValueError(f"{where} must be a mapping, got {value!r}")
        return
    if key == "train_freq":
        ok = (isinstance(value, int) and not isinstance(value, bool) and value > 0) or (
            isinstance(value, list)
            and len(value) == 2
            and isinstance(value[0], int)
            and value[0] > 0
            and value[1] in ("step", "episode")
        )
        if not ok:
            raise ValueError(
                f"{where} must be an int > 0 or [int, 'step'|'episode'], got {value!r}"
            )
        return
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ValueError(f"{where} must be true or false, got {value!r}")
    elif isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{where} must be an int, got {value!r}")
        if key in _POSITIVE_INTS and value <= 0:
            raise ValueError(f"{where} must be > 0, got {value!r}")
        if key == "learning_starts" and value < 0:
            raise ValueError(f"{where} must be >= 0, got {value!r}")
    elif isinstance(default, float):
        if key == "ent_coef" and isinstance(value, str) and value.startswith("auto"):
            return
        if not _is_number(value) or value != value or abs(value) == float("inf"):
            raise ValueError(f"{where} must be a finite number, got {value!r}")
        if key in _UNIT_INTERVAL and not 0 < value <= 1:
            raise ValueError(f"{where} must be in (0, 1], got {value!r}")
        if value < 0:
            raise ValueError(f"{where} must be >= 0, got {value!r}")
    elif isinstance(default, str) and not isinstance(value, str | int | float):
        raise ValueError(f"{where} must be a string or a number, got {value!r}")


def _float_or_none(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def resolve_hyperparams(path: Path, env_id: str, algo: str) -> dict[str, Any]:
    """The preset's ``default`` block overridden by its ``env_id`` block, validated for ``algo``.

    Dict-valued keys (``env_kwargs``, ``policy_kwargs``, ``normalize``) merge key by key.

    Raises:
        ValueError: unreadable YAML, no ``default`` mapping, an unknown key, a wrongly typed or
            out-of-range value — one line naming the file and the key.
    """
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise ValueError(f"{path}: not valid YAML{at} ({problem})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot be read ({exc})") from None
    if not isinstance(data, dict) or "default" not in data:
        raise ValueError(f"{path}: a hyperparameter file needs a top-level 'default' block")
    for block in ("default", env_id):
        if data.get(block) is not None and not isinstance(data[block], dict):
            raise ValueError(f"{path}: block {block!r} must be a mapping, got {data[block]!r}")
    resolved = copy.deepcopy(data["default"] or {})
    override = copy.deepcopy(data.get(env_id) or {})
    for key, value in override.items():
        if key in MERGED_KEYS and isinstance(value, dict) and isinstance(resolved.get(key), dict):
            resolved[key] = {**resolved[key], **value}
        else:
            resolved[key] = value
    defaults = algo_defaults(algo)
    unknown = sorted(set(resolved) - EXTRA_KEYS - set(defaults))
    if unknown:
        raise ValueError(f"{path}: unknown hyperparameter key(s) {unknown} for {algo}")
    for key, value in resolved.items():
        if key in defaults:
            _check_value(path, key, value, defaults[key])
    resolved.setdefault("policy", "MlpPolicy")
    resolved.setdefault("normalize", False)
    resolved.setdefault("env_kwargs", {})
    resolved.setdefault("eval_freq", 10_000)
    resolved.setdefault("eval_episodes", 5)
    resolved.setdefault("checkpoint_freq", 10_000)
    _check_extras(path, resolved, algo)
    return resolved


def _check_extras(path: Path, hp: dict[str, Any], algo: str) -> None:
    """The project's own preset keys (see ``agents/hyperparams/ppo.yml``)."""
    if not isinstance(hp["policy"], str):
        raise ValueError(f"{path}: policy must be a policy name, got {hp['policy']!r}")
    for key in ("n_timesteps", "n_envs", "eval_episodes", "checkpoint_freq"):
        least = 0 if key == "n_timesteps" and hp.get("pretrain") else 1  # (imitation only)
        if key in hp and (
            isinstance(hp[key], bool) or not isinstance(hp[key], int) or hp[key] < least
        ):
            raise ValueError(f"{path}: {key} must be an int >= {least}, got {hp[key]!r}")
    if (
        isinstance(hp["eval_freq"], bool)
        or not isinstance(hp["eval_freq"], int)
        or hp["eval_freq"] < 0
    ):
        raise ValueError(f"{path}: eval_freq must be an int >= 0, got {hp['eval_freq']!r}")
    normalize = hp["normalize"]
    if isinstance(normalize, dict):
        bad = sorted(set(normalize) - NORMALIZE_KEYS)
        if bad:
            raise ValueError(
                f"{path}: unknown normalize key(s) {bad}; known {sorted(NORMALIZE_KEYS)}"
            )
    elif not isinstance(normalize, bool):
        raise ValueError(f"{path}: normalize must be a bool or a mapping, got {normalize!r}")
    if not isinstance(hp["env_kwargs"], dict):
        raise ValueError(f"{path}: env_kwargs must be a mapping, got {hp['env_kwargs']!r}")
    residual = hp.get("residual")
    if residual is not None and residual is not False:
        if not isinstance(residual, dict) or set(residual) - {"base", "scale"}:
            raise ValueError(f"{path}: residual must be false or {{base: NAME, scale: S}}")
        if algo == "maskable_ppo":
            raise ValueError(f"{path}: residual needs a continuous action ({algo} is discrete)")
    discrete = hp.get("discrete")
    if discrete is not None and discrete is not False:
        if not isinstance(discrete, dict):
            raise ValueError(
                f"{path}: discrete must be false or a mapping of DiscreteWaypoints args"
            )
        if residual:
            raise ValueError(f"{path}: residual and discrete exclude each other")
    if algo == "maskable_ppo" and not discrete:
        raise ValueError(
            f"{path}: maskable_ppo needs a 'discrete' block (the masked waypoint grid)"
        )
    if algo in OFFLINE_ALGOS and not (isinstance(discrete, dict) and "base" in discrete):
        raise ValueError(f"{path}: {algo} needs a 'discrete' block with a 'base' designator")
    if algo not in ("maskable_ppo", *OFFLINE_ALGOS) and discrete:
        raise ValueError(f"{path}: 'discrete' needs --algo maskable_ppo (the mask), not {algo}")
    for block, known in (("collect", COLLECT_KEYS), ("fit", FIT_KEYS)):
        value = hp.get(block)
        if value is None:
            continue
        if algo not in OFFLINE_ALGOS:
            raise ValueError(f"{path}: '{block}' is a block of {OFFLINE_ALGOS}, not of {algo}")
        if not isinstance(value, dict) or set(value) - known:
            raise ValueError(f"{path}: {block} must be a mapping with keys {sorted(known)}")
        for key, v in value.items():
            if not _is_number(v) or not v > 0:
                raise ValueError(f"{path}: {block}.{key} must be a number > 0, got {v!r}")
    penalty = hp.get("rejection_penalty", 0.0)
    if not _is_number(penalty) or not 0 <= penalty < float("inf"):
        raise ValueError(f"{path}: rejection_penalty must be a number >= 0, got {penalty!r}")
    pretrain = hp.get("pretrain")
    if pretrain is not None and pretrain is not False:
        if not isinstance(pretrain, dict) or set(pretrain) - PRETRAIN_KEYS:
            raise ValueError(
                f"{path}: pretrain must be false or a mapping with keys {sorted(PRETRAIN_KEYS)}"
            )
        if residual:
            raise ValueError(f"{path}: pretrain clones a designator; a residual starts as one")
        if pretrain.get("method", "bc") not in ("bc", "dagger"):
            raise ValueError(
                f"{path}: pretrain.method must be bc or dagger, got {pretrain['method']!r}"
            )
        for key in ("episodes", "iterations", "epochs", "batch_size"):
            value = pretrain.get(key, 1)
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise ValueError(f"{path}: pretrain.{key} must be an int > 0, got {value!r}")
        decay = pretrain.get("beta_decay", 0.5)
        if not _is_number(decay) or not 0.0 <= decay <= 1.0:
            raise ValueError(f"{path}: pretrain.beta_decay must be in [0, 1], got {decay!r}")
        _check_demonstrator(path, pretrain)
        rounds = pretrain.get("iterations", 1) if pretrain.get("method") == "dagger" else 1
        if rounds * pretrain.get("episodes", 50) > 1000:
            raise ValueError(
                f"{path}: pretrain plays iterations x episodes <= 1000 episodes (its seed block)"
            )


def _wrapper(hp: dict[str, Any]) -> dict[str, Any]:
    """make_vec_env keyword arguments applying the run's training-time wrappers, if any."""
    residual = hp.get("residual") or None
    discrete = hp.get("discrete") or None
    penalty = float(hp.get("rejection_penalty") or 0.0)
    if not residual and not discrete and penalty == 0:
        return {}
    from agents.learned import TrainingWrapper

    return {"wrapper_class": TrainingWrapper(residual, penalty, discrete)}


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
        start = float(value[4:])
        return lambda progress_remaining: progress_remaining * start
    return float(value)


def algo_kwargs(hp: dict[str, Any]) -> dict[str, Any]:
    """Constructor keyword arguments of the algorithm from resolved hyperparameters."""
    kwargs = {k: v for k, v in hp.items() if k not in EXTRA_KEYS}
    if "policy_kwargs" in kwargs:
        pk = dict(kwargs["policy_kwargs"])
        if isinstance(pk.get("activation_fn"), str):
            pk["activation_fn"] = _activation(pk["activation_fn"])
        kwargs["policy_kwargs"] = pk
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    for name in _SCHEDULES:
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


def check_env_kwargs(env_id: str, hp: dict[str, Any]) -> None:
    """Build one env (and its training wrappers) in this process, so that a bad ``env_kwargs``
    key is a one-line error here instead of a dead subprocess worker."""
    import gymnasium as gym

    try:
        env = gym.make(env_id, **dict(hp["env_kwargs"]))
    except (ValueError, TypeError) as exc:
        raise ValueError(f"env_kwargs rejected by {env_id}: {exc}") from None
    try:
        wrapper = _wrapper(hp).get("wrapper_class")
        if wrapper is not None:
            env = wrapper(env)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"training wrappers rejected: {exc}") from None
    finally:
        env.close()


def resolve_vec_env(env_id: str, hp: dict[str, Any], vec_env: str) -> str:
    """``--vec-env auto`` → ``native`` for a TrajExt id without a ``discrete`` preset block (the
    discrete grid wraps each env), else ``dummy``; an explicit ``native`` it cannot serve is a
    ``ValueError``."""
    import trajext_gym

    blocker = (
        f"env {env_id!r} is not a TrajExt id"
        if env_id not in trajext_gym.ENV_IDS
        else "the preset's discrete wrapper acts per env"
        if hp.get("discrete")
        else None
    )
    if vec_env == "auto":
        return "dummy" if blocker else "native"
    if vec_env == "native" and blocker:
        raise ValueError(f"--vec-env native: {blocker}; use dummy or subproc")
    return vec_env


def make_envs(env_id: str, n_envs: int, seed: int, hp: dict[str, Any], vec_env: str) -> Any:
    """The (possibly VecNormalize-wrapped) training VecEnv: ranks seeded ``seed + rank``."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    import trajext_gym  # noqa: F401  (registration in this process; subprocesses import it too)

    vec_env = resolve_vec_env(env_id, hp, vec_env)
    if vec_env == "native":  # the same episodes as "dummy", stepped by the native vector env
        from agents.vec_env import make_native_vec_env

        native = make_native_vec_env(
            env_id,
            n_envs,
            seed,
            dict(hp["env_kwargs"]),
            residual=hp.get("residual") or None,
            rejection_penalty=float(hp.get("rejection_penalty") or 0.0),
        )
        vn = _vecnormalize_kwargs(hp)
        return VecNormalize(native, **vn) if vn is not None else native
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


def checkpoint_dir(out: Path, steps: int) -> Path:
    """``OUT/checkpoints/step_<N>``: the bundle of the weights trained on exactly N steps."""
    return out / "checkpoints" / f"step_{steps:010d}"


def checkpoints(out: Path) -> list[tuple[int, Path]]:
    """Checkpoint bundles of a run, newest first (temporary folders of a save are ignored)."""
    found = []
    for p in (out / "checkpoints").glob("step_*"):
        tail = p.name[len("step_") :]
        if p.is_dir() and tail.isdigit():
            found.append((int(tail), p))
    return sorted(found, reverse=True)


def latest_good_checkpoint(out: Path) -> tuple[int, Path] | None:
    """The newest intact bundle of a run to resume from: the final one (``OUT/``) or a
    checkpoint; a corrupt one is skipped with a warning naming it."""
    from agents.bundle import read_bundle

    candidates = checkpoints(out)
    try:
        final = read_bundle(out)
        candidates.append((int(final.manifest["num_timesteps"]), out))
    except ValueError:
        pass  # no final bundle yet (or an interrupted one): the checkpoints decide
    for steps, path in sorted(candidates, key=lambda c: c[0], reverse=True):
        try:
            read_bundle(path)
        except ValueError as exc:
            print(f"warning: skipping checkpoint {path} ({exc})", file=sys.stderr)
            continue
        return steps, path
    return None


def _callbacks(
    args: TrainArgs,
    hp: dict[str, Any],
    out: Path,
    n_envs: int,
    train_env: Any,
    manifest: dict[str, Any],
) -> list[Any]:
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.bundle import write_bundle, write_bundle_dir

    stats = train_env if isinstance(train_env, VecNormalize) else None

    class BundleCheckpoint(BaseCallback):
        """Every ``freq`` steps, between rollouts (so the weights hold exactly
        ``num_timesteps`` steps of training), saves a checkpoint bundle in one rename."""

        def __init__(self, freq: int) -> None:
            super().__init__()
            self.freq = freq
            self.last = 0

        def _on_training_start(self) -> None:
            self.last = self.num_timesteps

        def _on_rollout_start(self) -> None:
            if self.num_timesteps - self.last >= self.freq:
                self.last = self.num_timesteps
                write_bundle_dir(
                    out / "checkpoints",
                    checkpoint_dir(out, self.num_timesteps).name,
                    self.model,
                    stats,
                    manifest,
                )

        def _on_step(self) -> bool:
            return True

    class SaveBestBundle(BaseCallback):
        """On a new best evaluation: the best model as a bundle in ``OUT/best/``."""

        def _on_step(self) -> bool:
            write_bundle(out / "best", self.model, stats, manifest)
            return True

    callbacks: list[Any] = [BundleCheckpoint(int(hp["checkpoint_freq"]))]
    if int(hp["eval_freq"]) > 0:
        eval_seed = EVAL_CALLBACK_SEED_BASE + args.seed * 10**3
        if resolve_vec_env(args.env, hp, args.vec_env) == "native":
            # built like the training env, so that SB3's statistics sync walks the same wrappers
            from agents.vec_env import make_native_vec_env

            eval_env = make_native_vec_env(
                args.env,
                1,
                eval_seed,
                dict(hp["env_kwargs"]),
                residual=hp.get("residual") or None,
                rejection_penalty=float(hp.get("rejection_penalty") or 0.0),
            )
        else:
            eval_env = make_vec_env(
                args.env,
                n_envs=1,
                seed=eval_seed,
                env_kwargs=dict(hp["env_kwargs"]),
                **_wrapper(hp),
            )
        if stats is not None:
            # statistics are copied from the training env before every evaluation (SB3 sync)
            eval_env = VecNormalize(eval_env, training=False, norm_reward=False)
        eval_cls: Any = EvalCallback
        if args.algo == "maskable_ppo":
            from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback

            eval_cls = MaskableEvalCallback
        callbacks.append(
            eval_cls(
                eval_env,
                n_eval_episodes=int(hp["eval_episodes"]),
                eval_freq=max(int(hp["eval_freq"]) // n_envs, 1),
                best_model_save_path=None,
                log_path=str(out / "eval"),
                deterministic=True,
                callback_on_new_best=SaveBestBundle(),
                verbose=0,
            )
        )
    return callbacks


def _versions() -> dict[str, str]:
    return package_versions("gymnasium", "stable_baselines3", "torch")


def _manifest(args: TrainArgs, hp: dict[str, Any], venv: Any) -> dict[str, Any]:
    """The manifest fields of every bundle of this run (``agents.bundle``)."""
    from agents.bundle import make_manifest

    return make_manifest(
        algo=args.algo,
        designator=args.name or Path(str(args.hyperparams)).stem,
        env_id=args.env,
        env_kwargs=hp["env_kwargs"],
        wrappers=hp,
        policy_spaces=venv,
        seed=args.seed,
        versions=_versions(),
    )


# -- main ---------------------------------------------------------------------------------------


def prepare(args: TrainArgs) -> tuple[TrainArgs, dict[str, Any]]:
    """Validate everything before any work: env id, preset, env kwargs, OUT; returns the run's
    arguments (from OUT/config.yml on --resume) and resolved hyperparameters."""
    check_env_id(args.env)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a directory")
    if args.resume:
        config = load_run_config(out, "train.py")
        saved = config["args"]
        if saved["env"] != args.env:
            raise ValueError(f"--resume: {out} was trained on {saved['env']!r}, not {args.env!r}")
        run_args = dataclasses.replace(
            TrainArgs(**{k: v for k, v in saved.items() if k in TrainArgs.__dataclass_fields__}),
            out=args.out,  # the folder may have been moved since
            resume=True,
            overwrite=False,
            progress_bar=args.progress_bar,
            verbose=args.verbose,
            timesteps=args.timesteps,
        )
        hp = dict(config["hyperparams"])
        done = _finished_steps(out)
        target = args.timesteps if args.timesteps is not None else int(hp["n_timesteps"])
        if done is not None and target <= done:
            raise ValueError(
                f"--resume: {out} has finished ({done} steps); pass --timesteps > {done} to go on"
            )
        hp["n_timesteps"] = target
        return run_args, hp
    hp = resolve_hyperparams(preset_path(str(args.hyperparams)), args.env, args.algo)
    overrides: dict[str, Any] = {
        "n_timesteps": args.timesteps,
        "n_envs": args.n_envs,
        "normalize": args.normalize,
        "checkpoint_freq": args.checkpoint_freq,
        "eval_freq": args.eval_freq,
    }
    hp.update({k: v for k, v in overrides.items() if v is not None})
    for key in ("n_timesteps", "n_envs"):
        least = 0 if key == "n_timesteps" and hp.get("pretrain") else 1  # (imitation only)
        if not isinstance(hp.get(key), int) or hp[key] < least:
            raise ValueError(
                f"{key} must be an int >= {least} (preset or CLI), got {hp.get(key)!r}"
            )
    check_env_kwargs(args.env, hp)
    resolve_vec_env(args.env, hp, args.vec_env)  # an impossible --vec-env native fails here
    check_out_folder(out, args.overwrite, "train.py")
    return args, hp


def _finished_steps(out: Path) -> int | None:
    """Steps of a finished run (its summary.json), or None."""
    summary = out / "summary.json"
    if not summary.is_file():
        return None
    try:
        return int(json.loads(summary.read_text())["num_timesteps"])
    except (ValueError, KeyError, TypeError):
        return None


def clear_run(out: Path) -> None:
    """Delete every file an earlier run wrote into ``out`` (:data:`RUN_FILES`, :data:`RUN_DIRS`)."""
    for name in RUN_FILES:
        (out / name).unlink(missing_ok=True)
    for name in RUN_DIRS:
        if (out / name).exists():
            shutil.rmtree(out / name)


def train(args: TrainArgs) -> dict[str, Any]:
    """Run one training job; returns the summary written to ``OUT/summary.json``."""
    import torch

    from agents.bundle import write_bundle
    from agents.learned import algorithm_class

    args, hp = prepare(args)
    out = Path(args.out)
    torch.set_num_threads(args.threads)
    if args.algo in OFFLINE_ALGOS:
        return _train_offline(args, hp, out)
    total = int(hp["n_timesteps"])
    n_envs = int(hp["n_envs"])
    cls = algorithm_class(args.algo)

    if args.overwrite:
        clear_run(out)
    out.mkdir(parents=True, exist_ok=True)
    venv = make_envs(args.env, n_envs, args.seed, hp, args.vec_env)
    resumed_from: int | None = None
    pretrain_s = 0.0
    if args.resume:
        latest = latest_good_checkpoint(out)
        if latest is None:
            venv.close()
            raise ValueError(f"--resume: no intact checkpoint in {out / 'checkpoints'}")
        steps, path = latest
        from stable_baselines3.common.vec_env import VecNormalize

        from agents.bundle import read_bundle

        bundle = read_bundle(path)
        if bundle.vecnormalize_path is not None:
            venv = VecNormalize.load(str(bundle.vecnormalize_path), venv.venv)
        model = cls.load(bundle.model_path, env=venv, device="cpu", tensorboard_log=str(out / "tb"))
        model.set_random_seed(args.seed + steps)
        resumed_from = int(model.num_timesteps)
        (out / "summary.json").unlink(missing_ok=True)
    else:
        try:
            model = cls(
                hp["policy"],
                venv,
                seed=args.seed,
                device="cpu",
                verbose=args.verbose,
                tensorboard_log=str(out / "tb"),
                **algo_kwargs(hp),
            )
        except (AssertionError, ValueError, TypeError, KeyError) as exc:
            venv.close()
            raise ValueError(f"hyperparameters rejected by {cls.__name__}: {exc}") from None
        config = {"args": dataclasses.asdict(args), "hyperparams": hp, "versions": _versions()}
        (out / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False))
        if hp.get("pretrain"):
            t_pretrain = time.perf_counter()
            _pretrain(model, args, hp, out)
            pretrain_s = time.perf_counter() - t_pretrain
    manifest = _manifest(args, hp, venv)
    remaining = max(total - model.num_timesteps, 0)
    start = time.perf_counter()
    if remaining > 0:
        model.learn(
            total_timesteps=remaining,
            callback=_callbacks(args, hp, out, n_envs, venv, manifest),
            reset_num_timesteps=not args.resume,
            progress_bar=args.progress_bar,
            tb_log_name=args.algo,
        )
    wall = time.perf_counter() - start
    from stable_baselines3.common.vec_env import VecNormalize

    write_bundle(out, model, venv if isinstance(venv, VecNormalize) else None, manifest)
    venv.close()
    trained = int(model.num_timesteps) - (resumed_from or 0)
    summary = {
        "env_id": args.env,
        "algo": args.algo,
        "designator": manifest["designator"],
        "num_timesteps": int(model.num_timesteps),
        "resumed_from": resumed_from,
        "wall_time_s": round(wall, 2),
        "pretrain_wall_time_s": round(pretrain_s, 2),
        "steps_per_s": round(trained / wall, 1) if wall > 0 else None,
        "n_envs": n_envs,
        "seed": args.seed,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _check_demonstrator(path: Path, pretrain: dict[str, Any]) -> None:
    """``pretrain.demonstrator`` is a registered designator; ``demonstrator_kwargs`` its
    keyword arguments (for ``planner``/``oracle``: ``{params: {PlannerParams fields}}``)."""
    from agents import REGISTRY, PlannerParams

    name = pretrain.get("demonstrator", "pursuit")
    if name not in REGISTRY:
        raise ValueError(f"{path}: pretrain.demonstrator {name!r} is not one of {sorted(REGISTRY)}")
    kwargs = pretrain.get("demonstrator_kwargs", {})
    if not isinstance(kwargs, dict):
        raise ValueError(f"{path}: pretrain.demonstrator_kwargs must be a mapping, got {kwargs!r}")
    if name in ("planner", "oracle"):
        if set(kwargs) - {"params"}:
            raise ValueError(f"{path}: pretrain.demonstrator_kwargs of {name} takes only params")
        params = kwargs.get("params", {})
        fields = set(PlannerParams.__dataclass_fields__)
        if not isinstance(params, dict) or set(params) - fields:
            raise ValueError(
                f"{path}: pretrain.demonstrator_kwargs.params must be a mapping of "
                f"PlannerParams fields {sorted(fields)}, got {params!r}"
            )
        try:
            PlannerParams(**params)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{path}: pretrain.demonstrator_kwargs.params: {exc}") from None
    elif kwargs:
        raise ValueError(f"{path}: pretrain.demonstrator_kwargs is for planner/oracle only")


def _pretrain(model: Any, args: TrainArgs, hp: dict[str, Any], out: Path) -> None:
    """Imitation warm start (``pretrain`` preset block, ``agents.imitation``): behaviour cloning
    of a designator's episodes (``method: bc``) or DAgger with it as the expert (``method:
    dagger``, ``iterations`` rounds), on seeds ``PRETRAIN_SEED_BASE + seed·10^3 + i``; policy and
    critic are fitted, the history goes to ``OUT/pretrain.json``."""
    import gymnasium as gym

    from agents import make_designator
    from agents.cli import PRETRAIN_SEED_BASE
    from agents.imitation import collect_demonstrations, dagger, pretrain

    spec = dict(hp["pretrain"])
    env = gym.make(args.env, **dict(hp["env_kwargs"]))
    wrapper = None
    if hp.get("discrete"):
        from agents.learned import discrete_wrapper

        discrete = dict(hp["discrete"])
        wrapper = lambda e: discrete_wrapper(e, **discrete)  # noqa: E731
    expert = make_designator(
        str(spec.get("demonstrator", "pursuit")), env, **dict(spec.get("demonstrator_kwargs", {}))
    )
    seed0 = PRETRAIN_SEED_BASE + args.seed * 10**3
    fit = {
        "epochs": int(spec.get("epochs", 50)),
        "batch_size": int(spec.get("batch_size", 256)),
        "lr": float(spec.get("learning_rate", 1e-3)),
        "seed": args.seed,
    }
    episodes = int(spec.get("episodes", 50))
    if spec.get("method", "bc") == "dagger":
        iterations = int(spec.get("iterations", 5))
        record = dagger(
            model, env, expert, iterations=iterations, episodes=episodes, seed0=seed0,
            wrapper=wrapper, beta_decay=float(spec.get("beta_decay", 0.5)), **fit,
        )  # fmt: skip
    else:
        demos = collect_demonstrations(env, expert, episodes, seed0, wrapper=wrapper)
        record = {"steps": demos.n_steps, "history": pretrain(model, demos, **fit)}
    env.close()
    record = {
        "method": spec.get("method", "bc"),
        "demonstrator": spec.get("demonstrator", "pursuit"),
        **record,
    }
    (out / "pretrain.json").write_text(json.dumps(record, default=float))


def _train_offline(args: TrainArgs, hp: dict[str, Any], out: Path) -> dict[str, Any]:
    """``--algo fitted_q`` / ``safety_critic``: data from episodes reset with seeds
    ``PRETRAIN_SEED_BASE + seed·10^3 + i`` until ``n_timesteps`` decisions, then a supervised fit
    (``agents.fitted_q`` / ``agents.safety_critic``); the bundle goes to ``OUT/`` and
    ``OUT/best/`` alike (there is no model selection)."""
    import gymnasium as gym

    from agents.bundle import make_manifest, write_bundle
    from agents.learned import discrete_wrapper

    if args.resume:
        raise ValueError(f"--resume: a {args.algo} run is not resumable; train it again")
    if args.overwrite:
        clear_run(out)
    out.mkdir(parents=True, exist_ok=True)
    config = {"args": dataclasses.asdict(args), "hyperparams": hp, "versions": _versions()}
    (out / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False))
    env = gym.make(args.env, **dict(hp["env_kwargs"]))
    grid = discrete_wrapper(env, **dict(hp["discrete"]))
    start = time.perf_counter()
    fit_model = _fit_fitted_q if args.algo == "fitted_q" else _fit_safety_critic
    model, record = fit_model(args, hp, env, grid)
    wall = time.perf_counter() - start
    manifest = make_manifest(
        algo=args.algo,
        designator=args.name or Path(str(args.hyperparams)).stem,
        env_id=args.env,
        env_kwargs=hp["env_kwargs"],
        wrappers=hp,
        policy_spaces=model,
        seed=args.seed,
        versions=_versions(),
    )
    env.close()
    write_bundle(out, model, None, manifest)
    write_bundle(out / "best", model, None, manifest)
    (out / "fit.json").write_text(json.dumps(record, default=float))
    summary = {
        "env_id": args.env,
        "algo": args.algo,
        "designator": manifest["designator"],
        "num_timesteps": int(model.num_timesteps),
        "resumed_from": None,
        "wall_time_s": round(wall, 2),
        "steps_per_s": round(model.num_timesteps / wall, 1) if wall > 0 else None,
        "n_envs": 1,
        "seed": args.seed,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _offline_kwargs(algo: str, hp: dict[str, Any]) -> dict[str, Any]:
    kwargs = {k: hp[k] for k in algo_defaults(algo) if k in hp}
    if "hidden" in kwargs:
        kwargs["hidden"] = tuple(kwargs["hidden"])
    return kwargs


def _fit_settings(hp: dict[str, Any], epochs: int, weight_decay: float) -> dict[str, Any]:
    fit = dict(hp.get("fit") or {})
    return {
        "epochs": int(fit.get("epochs", epochs)),
        "batch_size": int(fit.get("batch_size", 256)),
        "lr": float(fit.get("learning_rate", 1e-3)),
        "weight_decay": float(fit.get("weight_decay", weight_decay)),
    }


def _fit_fitted_q(args: TrainArgs, hp: dict[str, Any], env: Any, grid: Any) -> tuple[Any, Any]:
    import numpy as np

    from agents.cli import PRETRAIN_SEED_BASE
    from agents.fitted_q import FittedQ, QTargets, collect_q_targets, fit_q

    collect = dict(hp.get("collect") or {})
    parts, states, episode = [], 0, 0
    while states < int(hp["n_timesteps"]) and episode < 1000:
        part, _ = collect_q_targets(
            env, grid, episodes=1, seed0=PRETRAIN_SEED_BASE + args.seed * 10**3 + episode,
            horizon=int(collect.get("horizon", 8)), gamma=float(collect.get("gamma", 0.95)),
            oracle_mix=float(collect.get("oracle_mix", 0.5)),
            terminal_per_step=float(collect.get("terminal_per_step", 1.0)),
            seed=args.seed * 10**3 + episode,
        )  # fmt: skip
        parts.append(part)
        states += len(part)
        episode += 1
    data = QTargets(
        np.concatenate([p.obs for p in parts]), np.concatenate([p.values for p in parts])
    )
    model = FittedQ(
        env.observation_space,
        int(grid.action_space.n),
        grid.base_index,
        seed=args.seed,
        **_offline_kwargs("fitted_q", hp),
    )
    history = fit_q(model, data, seed=args.seed, **_fit_settings(hp, 60, 1e-5))
    return model, {"episodes": episode, **history}


def _fit_safety_critic(args: TrainArgs, hp: dict[str, Any], env: Any, grid: Any) -> tuple[Any, Any]:
    import numpy as np

    from agents import make_designator
    from agents.cli import PRETRAIN_SEED_BASE
    from agents.safety_critic import RiskLabels, SafetyCritic, collect_risk_labels, fit_risk

    collect = dict(hp.get("collect") or {})
    base = make_designator(str(hp["discrete"]["base"]), env)
    parts, states, episode = [], 0, 0
    while states < int(hp["n_timesteps"]) and episode < 1000:
        part = collect_risk_labels(
            env, base, episodes=1, seed0=PRETRAIN_SEED_BASE + args.seed * 10**3 + episode,
            lookahead=int(collect.get("lookahead", 2)),
        )  # fmt: skip
        parts.append(part)
        states += len(part)
        episode += 1
    data = RiskLabels(
        np.concatenate([p.obs for p in parts]), np.concatenate([p.labels for p in parts])
    )
    if grid.none_index is None:
        raise ValueError("safety_critic needs discrete.include_none: true (its recovery action)")
    model = SafetyCritic(
        env.observation_space,
        int(grid.action_space.n),
        grid.base_index,
        grid.none_index,
        seed=args.seed,
        **_offline_kwargs("safety_critic", hp),
    )
    history = fit_risk(model, data, seed=args.seed, **_fit_settings(hp, 25, 1e-4))
    return model, {"episodes": episode, "positives": int(data.labels.sum()), **history}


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
