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
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import json
import sys
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from agents import runs
from agents.cli import (
    EVAL_CALLBACK_SEED_BASE,
    check_env_id,
    package_versions,
    parse_args,
    run_main,
)

HYPERPARAMS_DIR = Path(__file__).resolve().parent / "agents" / "hyperparams"
DEFAULT_PRESET = "maskable_ppo_brake_fast"
"""The preset of a run given neither ``--algo`` nor ``--hyperparams``: from scratch in about 10
minutes on 2 cores, a policy with a learned shield that beats pursuit (``docs/results``)."""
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
        "shield",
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
SPACES = ("observation_space", "action_space")
RESUME_KEEPS = tuple(
    "algo hyperparams seed name vec_env n_envs normalize checkpoint_freq eval_freq".split()
)
"""Flags that ``--resume`` takes from the saved run: given, they must repeat its setting."""


@dataclass
class TrainArgs:
    """Command-line arguments of ``train.py`` (one typed object; help per field)."""

    env: str = field(default="TrajExt/LeaderFollow-v0", metadata={"help": "registered env id"})
    algo: str | None = field(
        default=None,
        metadata={
            "help": "algorithm (default: the preset name's prefix, e.g. maskable_ppo_x -> "
            "maskable_ppo, else ppo; with no --hyperparams either: maskable_ppo)",
            "choices": list(ALGOS),
        },
    )
    timesteps: int | None = field(
        default=None, metadata={"help": "total env steps (default: the preset's n_timesteps)"}
    )
    n_envs: int | None = field(
        default=None, metadata={"help": "parallel envs (default: the preset's n_envs)"}
    )
    seed: int | None = field(
        default=None, metadata={"help": "run seed: env rank r gets seed+r (default: 0)"}
    )
    out: str = field(default="runs/train", metadata={"help": "output directory"})
    hyperparams: str | None = field(
        default=None,
        metadata={
            "help": "preset name under agents/hyperparams/ or a YAML path (default: --algo's; "
            f"with no --algo either: {DEFAULT_PRESET})"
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
        if self.seed is not None and self.seed < 0:
            raise ValueError(f"--seed must be >= 0, got {self.seed}")
        if self.threads <= 0:
            raise ValueError(f"--threads must be > 0, got {self.threads}")
        if self.verbose not in (0, 1, 2):
            raise ValueError(f"--verbose must be 0, 1 or 2, got {self.verbose}")
        if self.resume and self.overwrite:
            raise ValueError("--resume and --overwrite exclude each other")
        if self.name is not None and not self.name.replace("_", "").replace("-", "").isalnum():
            raise ValueError(f"--name must be letters, digits, '_' or '-', got {self.name!r}")
        if self.resume:
            return  # algo, preset and seed are the saved run's (prepare checks any given here)
        if self.seed is None:
            self.seed = 0
        if self.algo is None and self.hyperparams is None:
            self.hyperparams = DEFAULT_PRESET
        if self.algo is None:
            stem = Path(str(self.hyperparams)).stem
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


def _check_value(path: Path | str, key: str, value: Any, default: Any) -> None:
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
        _check_policy_kwargs(where, value)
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
        if not _is_number(value) or value != value or abs(value) == float("inf"):
            raise ValueError(f"{where} must be a finite number, got {value!r}")
        if key in _UNIT_INTERVAL and not 0 < value <= 1:
            raise ValueError(f"{where} must be in (0, 1], got {value!r}")
        if value < 0:
            raise ValueError(f"{where} must be >= 0, got {value!r}")
    elif key == "ent_coef":  # a string default: SAC-style, "auto" learns the coefficient
        auto = isinstance(value, str) and (
            value == "auto" or (value.startswith("auto_") and (_float_or_none(value[5:]) or 0) > 0)
        )
        if not auto and not (_is_number(value) and 0 <= value < float("inf")):
            raise ValueError(f"{where} must be 'auto', 'auto_<x>' (x > 0) or >= 0, got {value!r}")
    elif isinstance(default, str) and not isinstance(value, str | int | float):
        raise ValueError(f"{where} must be a string or a number, got {value!r}")


def _check_policy_kwargs(where: str, value: Any) -> None:
    """A mapping; its ``net_arch`` a list of layer widths (ints > 0) or a mapping of such lists
    per network (``pi``, ``vf``, ``qf``); its ``activation_fn`` a known name."""
    if not isinstance(value, dict):
        raise ValueError(f"{where} must be a mapping, got {value!r}")
    arch = value.get("net_arch", [])

    def widths(layers: Any) -> bool:
        return isinstance(layers, list) and all(
            isinstance(w, int) and not isinstance(w, bool) and w > 0 for w in layers
        )

    nets = arch if isinstance(arch, dict) else {"": arch}
    if set(nets) - {"", "pi", "vf", "qf"} or not all(widths(v) for v in nets.values()):
        raise ValueError(
            f"{where}.net_arch must be a list of layer widths (ints > 0) or a mapping of such "
            f"lists for pi, vf, qf; got {arch!r}"
        )
    if isinstance(value.get("activation_fn", "tanh"), str):
        _activation(value.get("activation_fn", "tanh"), where)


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
    return check_hyperparams(path, resolved, algo)


def check_hyperparams(where: Path | str, hp: dict[str, Any], algo: str) -> dict[str, Any]:
    """``hp`` (a preset's resolved block, or a saved run's ``hyperparams``) checked for ``algo``
    (every key known, each value's type and range), with the project's defaults filled in.

    Raises:
        ValueError: one line naming ``where`` and the key.
    """
    resolved = dict(hp)
    defaults = algo_defaults(algo)
    unknown = sorted(set(resolved) - EXTRA_KEYS - set(defaults))
    if unknown:
        raise ValueError(f"{where}: unknown hyperparameter key(s) {unknown} for {algo}")
    for key, value in resolved.items():
        if key in defaults:
            _check_value(where, key, value, defaults[key])
    resolved.setdefault("policy", "MlpPolicy")
    resolved.setdefault("normalize", False)
    resolved.setdefault("env_kwargs", {})
    resolved.setdefault("eval_freq", 10_000)
    resolved.setdefault("eval_episodes", 5)
    resolved.setdefault("checkpoint_freq", 10_000)
    _check_extras(where, resolved, algo)
    return resolved


def _check_extras(path: Path | str, hp: dict[str, Any], algo: str) -> None:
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
    penalty = hp.get("rejection_penalty", 0.0)
    if not _is_number(penalty) or not 0 <= penalty < float("inf"):
        raise ValueError(f"{path}: rejection_penalty must be a number >= 0, got {penalty!r}")
    _check_wrappers(path, hp, algo)
    _check_offline_blocks(path, hp, algo)
    _check_pretrain(path, hp)
    if "shield" in hp:
        _check_shield(path, hp, algo)


def _check_shield(path: Path | str, hp: dict[str, Any], algo: str) -> None:
    """``shield:`` (``agents.shield.SETTINGS``) needs a MaskablePPO grid with ``brake: true``."""
    from agents.shield import check_settings

    if algo != "maskable_ppo" or (hp.get("discrete") or {}).get("brake") is not True:
        raise ValueError(
            f"{path}: shield needs --algo maskable_ppo with discrete.brake: true (its action is "
            "the grid's BRAKE index)"
        )
    hp["shield"] = check_settings(str(path), hp["shield"])


def _check_wrappers(path: Path | str, hp: dict[str, Any], algo: str) -> None:
    """``residual`` and ``discrete``, and which algorithms they go with."""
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
    if algo == "safety_critic" and discrete.get("include_none", True) is not True:
        raise ValueError(
            f"{path}: safety_critic needs discrete.include_none: true (NONE is its recovery "
            f"action), got {discrete['include_none']!r}"
        )


def _check_offline_blocks(path: Path | str, hp: dict[str, Any], algo: str) -> None:
    """``collect`` and ``fit``: blocks of the offline algorithms only."""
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


def _check_pretrain(path: Path | str, hp: dict[str, Any]) -> None:
    """The imitation warm start block (see :func:`_pretrain`)."""
    pretrain = hp.get("pretrain")
    if pretrain is None or pretrain is False:
        return
    if not isinstance(pretrain, dict) or set(pretrain) - PRETRAIN_KEYS:
        raise ValueError(
            f"{path}: pretrain must be false or a mapping with keys {sorted(PRETRAIN_KEYS)}"
        )
    if hp.get("residual"):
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


def _activation(name: str, where: str = "policy_kwargs") -> Any:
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
        raise ValueError(
            f"{where}: unknown activation_fn {name!r}; known: {sorted(table)}"
        ) from None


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


def _probe_env(env_id: str, hp: dict[str, Any]) -> Any:
    """One env with the run's training wrappers, built in this process (``ValueError`` naming a
    bad ``env_kwargs`` key or wrapper setting)."""
    import gymnasium as gym

    try:
        env = gym.make(env_id, **dict(hp["env_kwargs"]))
    except (ValueError, TypeError) as exc:
        raise ValueError(f"env_kwargs rejected by {env_id}: {exc}") from None
    try:
        wrapper = _wrapper(hp).get("wrapper_class")
        return wrapper(env) if wrapper is not None else env
    except (ValueError, TypeError) as exc:
        env.close()
        raise ValueError(f"training wrappers rejected: {exc}") from None


def check_env_kwargs(env_id: str, hp: dict[str, Any]) -> None:
    """Build one env (and its training wrappers) in this process, so that a bad ``env_kwargs``
    key is a one-line error here instead of a dead subprocess worker."""
    _probe_env(env_id, hp).close()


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


def _off_policy(algo: str) -> bool:
    """Whether ``algo`` learns from a replay buffer (saved with its checkpoints)."""
    if algo in OFFLINE_ALGOS:
        return False
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    from agents.learned import algorithm_class

    return issubclass(algorithm_class(algo), OffPolicyAlgorithm)


def _eval_env(args: TrainArgs, hp: dict[str, Any], normalized: bool) -> Any:
    """The EvalCallback's env, built like the training env (so that SB3's statistics sync walks
    the same wrappers); its VecNormalize statistics are copied from training before each
    evaluation (SB3's sync), never updated by it."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    eval_seed = EVAL_CALLBACK_SEED_BASE + int(args.seed or 0) * 10**3
    if resolve_vec_env(args.env, hp, args.vec_env) == "native":
        from agents.vec_env import make_native_vec_env

        env = make_native_vec_env(
            args.env,
            1,
            eval_seed,
            dict(hp["env_kwargs"]),
            residual=hp.get("residual") or None,
            rejection_penalty=float(hp.get("rejection_penalty") or 0.0),
        )
    else:
        env = make_vec_env(
            args.env, n_envs=1, seed=eval_seed, env_kwargs=dict(hp["env_kwargs"]), **_wrapper(hp)
        )
    return VecNormalize(env, training=False, norm_reward=False) if normalized else env


def _callbacks(
    args: TrainArgs,
    hp: dict[str, Any],
    train_env: Any,
    manifest: dict[str, Any],
    resumed_from: int | None,
) -> list[Any]:
    """Checkpoints, and (``eval_freq > 0``) the EvalCallback with its ``best/`` bundle; on a
    resume it continues the run's evaluation history (``agents.runs.restore_evaluations``)."""
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize

    out = Path(args.out)
    stats = train_env if isinstance(train_env, VecNormalize) else None
    freq = int(hp["checkpoint_freq"])
    checkpoint = runs.checkpoint_callback(out, freq, stats, manifest, _off_policy(str(args.algo)))
    if int(hp["eval_freq"]) <= 0:
        return [checkpoint]
    eval_cls: Any = EvalCallback
    if args.algo == "maskable_ppo":
        from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback

        eval_cls = MaskableEvalCallback
    evaluation = eval_cls(
        _eval_env(args, hp, stats is not None),
        n_eval_episodes=int(hp["eval_episodes"]),
        eval_freq=max(int(hp["eval_freq"]) // int(hp["n_envs"]), 1),
        best_model_save_path=None,
        log_path=str(out / "eval"),
        deterministic=True,
        callback_on_new_best=runs.best_callback(out / "best", stats, manifest),
        verbose=0,
    )
    if resumed_from is not None:
        try:
            runs.restore_evaluations(evaluation, out / "eval" / "evaluations.npz", resumed_from)
        except ValueError:
            evaluation.eval_env.close()
            raise
    return [checkpoint, evaluation]


def _versions() -> dict[str, str]:
    return package_versions("gymnasium", "stable_baselines3", "torch")


def _manifest(args: TrainArgs, hp: dict[str, Any], spaces: Any) -> dict[str, Any]:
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
        versions=_versions(),
    )


# -- validation ---------------------------------------------------------------------------------


def prepare(args: TrainArgs) -> tuple[TrainArgs, dict[str, Any], Any]:
    """Validate everything before any work: env id, preset (or the saved run), env kwargs, OUT.

    Returns the run's arguments (from OUT/config.yml on --resume), its resolved hyperparameters
    and, on --resume, the checkpoint bundle to continue from (else None).
    """
    check_env_id(args.env)
    if args.resume:
        return _prepare_resume(args, Path(args.out))
    hp = resolve_hyperparams(preset_path(str(args.hyperparams)), args.env, str(args.algo))
    overrides: dict[str, Any] = {
        "n_timesteps": args.timesteps,
        "n_envs": args.n_envs,
        "normalize": args.normalize,
        "checkpoint_freq": args.checkpoint_freq,
        "eval_freq": args.eval_freq,
    }
    hp.update({k: v for k, v in overrides.items() if v is not None})
    _check_run(args, hp, "preset or CLI")
    runs.check_out_folder(Path(args.out), args.overwrite)
    return args, hp, None


def _check_run(args: TrainArgs, hp: dict[str, Any], source: str) -> None:
    """Step and env counts, the env kwargs and wrappers (one env is built), the vectorisation."""
    for key in ("n_timesteps", "n_envs"):
        least = 0 if key == "n_timesteps" and hp.get("pretrain") else 1  # (imitation only)
        value = hp.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise ValueError(f"{key} must be an int >= {least} ({source}), got {value!r}")
    check_env_kwargs(args.env, hp)
    resolve_vec_env(args.env, hp, args.vec_env)  # an impossible --vec-env native fails here


def _prepare_resume(args: TrainArgs, out: Path) -> tuple[TrainArgs, dict[str, Any], Any]:
    """``--resume``: the saved run's arguments and hyperparameters, checked as strictly as a
    fresh run's and against its newest intact checkpoint; the step target."""
    runs.check_writable(out)
    config = runs.read_config(out)
    where = str(out / runs.CONFIG)
    saved = runs.dataclass_from_mapping(TrainArgs, config["args"], f"{where}: args")
    if saved.env != args.env:
        raise ValueError(f"--resume: {out} was trained on {saved.env!r}, not {args.env!r}")
    if saved.algo in OFFLINE_ALGOS:
        raise ValueError(f"--resume: a {saved.algo} run is not resumable; train it again")
    hp = dict(config["hyperparams"])
    _check_resume_flags(args, saved, hp, out)
    latest = runs.latest_good_checkpoint(out, _off_policy)
    if latest is None:
        raise ValueError(f"--resume: no intact checkpoint in {out / 'checkpoints'}")
    steps, checkpoint = latest
    runs.check_manifest_matches({"algo": saved.algo}, checkpoint, where, ("algo",))
    hp = check_hyperparams(where, hp, str(saved.algo))
    _check_run(saved, hp, where)
    probe = _probe_env(saved.env, hp)
    try:
        expected = {**_manifest(saved, hp, probe), "normalize": hp["normalize"] is not False}
    finally:
        probe.close()
    fields = ("designator", "env_id", "env_kwargs", "wrappers", "normalize", "seed")
    runs.check_manifest_matches(expected, checkpoint, where, (*fields, *SPACES))
    target = runs.resume_target(out, args.timesteps or int(hp["n_timesteps"]), steps)
    run_args = dataclasses.replace(
        saved, out=args.out, resume=True, overwrite=False, timesteps=target,
        threads=args.threads, progress_bar=args.progress_bar, verbose=args.verbose,
    )  # fmt: skip
    return run_args, {**hp, "n_timesteps": target}, checkpoint


def _check_resume_flags(args: TrainArgs, saved: TrainArgs, hp: dict[str, Any], out: Path) -> None:
    """Refuse :data:`RESUME_KEEPS` flags given with ``--resume`` that differ from the run's."""
    have = {
        "algo": saved.algo,
        "hyperparams": saved.hyperparams,
        "seed": saved.seed,
        "name": saved.name or Path(str(saved.hyperparams)).stem,
        "vec_env": saved.vec_env,
        "n_envs": hp.get("n_envs"),
        "normalize": hp.get("normalize") not in (False, None),
        "checkpoint_freq": hp.get("checkpoint_freq"),
        "eval_freq": hp.get("eval_freq"),
    }
    unset = {f.name: f.default for f in dataclasses.fields(TrainArgs)}
    given = {k: getattr(args, k) for k in RESUME_KEEPS if getattr(args, k) != unset[k]}
    runs.check_kept_settings(given, have, out)


# -- training -----------------------------------------------------------------------------------


def train(args: TrainArgs) -> dict[str, Any]:
    """Run one training job; returns the summary written to ``OUT/summary.json``.

    Everything is checked first (:func:`prepare`, then the model is built), then the run folder
    is locked and checked again under the lock (``agents.runs.fresh_run``), and only then is
    anything deleted (``--overwrite``) or written.
    """
    import torch

    torch.set_num_threads(args.threads)
    if args.resume:
        return _train_resumed(args)
    args, hp, _ = prepare(args)
    if args.algo in OFFLINE_ALGOS:
        return _train_offline(args, hp)
    out = Path(args.out)
    venv = make_envs(args.env, int(hp["n_envs"]), int(args.seed or 0), hp, args.vec_env)
    try:
        model = _new_model(args, hp, venv)
        with runs.fresh_run(out, args.overwrite, dataclasses.asdict(args), hp, _versions()):
            pretrain_s = 0.0
            if hp.get("pretrain"):
                t_pretrain = time.perf_counter()
                _pretrain(model, args, hp, out)
                pretrain_s = time.perf_counter() - t_pretrain
            return _learn(args, hp, model, venv, pretrain_s)
    finally:
        venv.close()


def _train_resumed(args: TrainArgs) -> dict[str, Any]:
    """``--resume``: under the run's lock, the checks of :func:`prepare`, then training on from
    the newest intact checkpoint."""
    out = Path(args.out)
    runs.check_writable(out)
    runs.read_config(out)  # a folder that holds no train.py run gets no lock file
    with runs.run_lock(out):
        args, hp, checkpoint = prepare(args)
        venv = make_envs(args.env, int(hp["n_envs"]), int(args.seed or 0), hp, args.vec_env)
        try:
            model, venv = _load_model(args, hp, venv, checkpoint)
            return _learn(args, hp, model, venv, 0.0)
        finally:
            venv.close()


def _new_model(args: TrainArgs, hp: dict[str, Any], venv: Any) -> Any:
    """The algorithm built on the training env: its constructor's checks run before anything in
    OUT is touched."""
    from agents.learned import algorithm_class

    cls = algorithm_class(str(args.algo))
    try:
        return cls(
            hp["policy"],
            venv,
            seed=args.seed,
            device="cpu",
            verbose=args.verbose,
            tensorboard_log=str(Path(args.out) / "tb"),
            **algo_kwargs(hp),
        )
    except (AssertionError, ValueError, TypeError, KeyError, RuntimeError) as exc:
        raise ValueError(f"hyperparameters rejected by {cls.__name__}: {exc}") from None


def _load_model(args: TrainArgs, hp: dict[str, Any], venv: Any, checkpoint: Any) -> tuple[Any, Any]:
    """The checkpoint's model on the training env, with its statistics and (off-policy) replay
    buffer; its settings must be the run's ``config.yml`` ones. Returns it and the env."""
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.learned import algorithm_class

    out = Path(args.out)
    where = str(out / runs.CONFIG)
    if checkpoint.vecnormalize_path is not None:
        venv = VecNormalize.load(str(checkpoint.vecnormalize_path), venv.venv)
    try:  # SB3 refuses other spaces
        model = algorithm_class(str(args.algo)).load(
            checkpoint.model_path, env=venv, device="cpu", tensorboard_log=str(out / "tb")
        )
    except (ValueError, KeyError) as exc:
        raise ValueError(
            f"--resume: {where} does not match the checkpoint {checkpoint.directory} ({exc})"
        ) from None
    kwargs = algo_kwargs(hp)
    settings = {k: hp[k] for k in algo_defaults(str(args.algo)) if k in hp}
    if "policy_kwargs" in kwargs:
        settings["policy_kwargs"] = kwargs["policy_kwargs"]
    runs.check_model_settings(model, settings, where)
    if _off_policy(str(args.algo)):
        model.load_replay_buffer(checkpoint.directory / runs.REPLAY_BUFFER)
    model.set_random_seed(int(args.seed or 0) + int(checkpoint.manifest["num_timesteps"]))
    return model, venv


def _learn(
    args: TrainArgs, hp: dict[str, Any], model: Any, venv: Any, pretrain_s: float
) -> dict[str, Any]:
    """Train ``model`` to the run's step target, then write the final bundle (with the replay
    buffer, off-policy) and ``summary.json``; on a resume the new target is recorded first."""
    from stable_baselines3.common.vec_env import VecNormalize

    out = Path(args.out)
    total = int(hp["n_timesteps"])
    resumed_from = int(model.num_timesteps) if args.resume else None
    manifest = _manifest(args, hp, venv)
    callbacks = _callbacks(args, hp, venv, manifest, resumed_from)
    if args.resume:
        (out / "summary.json").unlink(missing_ok=True)
        runs.set_target(out, total)
    remaining = max(total - model.num_timesteps, 0)
    start = time.perf_counter()
    if remaining > 0:
        model.learn(
            total_timesteps=remaining,
            callback=callbacks,
            reset_num_timesteps=not args.resume,
            progress_bar=args.progress_bar,
            tb_log_name=str(args.algo),
        )
    wall = time.perf_counter() - start
    stats = venv if isinstance(venv, VecNormalize) else None
    runs.write_final(out, model, stats, manifest, _off_policy(str(args.algo)))
    summary = _summary(args, manifest, model, resumed_from, wall, int(hp["n_envs"]))
    summary["pretrain_wall_time_s"] = round(pretrain_s, 2)
    if hp.get("shield"):
        from agents.shield import fit_shield

        report = fit_shield(out, out / runs.SHIELD_DIR, seed=int(args.seed or 0), **hp["shield"])
        summary["shield_wall_time_s"] = round(float(report["wall_time_s"]), 2)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _summary(
    args: TrainArgs,
    manifest: dict[str, Any],
    model: Any,
    resumed_from: int | None,
    wall: float,
    n_envs: int,
) -> dict[str, Any]:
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


# -- imitation warm start and offline algorithms -------------------------------------------


def _check_demonstrator(path: Path | str, pretrain: dict[str, Any]) -> None:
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


def _train_offline(args: TrainArgs, hp: dict[str, Any]) -> dict[str, Any]:
    """``--algo fitted_q`` / ``safety_critic``: data from episodes reset with seeds
    ``PRETRAIN_SEED_BASE + seed·10^3 + i`` until ``n_timesteps`` decisions, then a supervised fit
    (``agents.fitted_q`` / ``agents.safety_critic``); the bundle goes to ``OUT/`` and
    ``OUT/best/`` alike (there is no model selection). The model is built before OUT is
    touched."""
    import gymnasium as gym

    from agents.bundle import write_bundle
    from agents.learned import discrete_wrapper

    out = Path(args.out)
    env = gym.make(args.env, **dict(hp["env_kwargs"]))
    try:
        grid = discrete_wrapper(env, **dict(hp["discrete"]))
        model = _offline_model(args, hp, env, grid)
        with runs.fresh_run(out, args.overwrite, dataclasses.asdict(args), hp, _versions()):
            start = time.perf_counter()
            fit = _fit_fitted_q if args.algo == "fitted_q" else _fit_safety_critic
            record = fit(args, hp, env, grid, model)
            wall = time.perf_counter() - start
            manifest = _manifest(args, hp, model)
            write_bundle(out, model, None, manifest)
            write_bundle(out / "best", model, None, manifest)
            (out / "fit.json").write_text(json.dumps(record, default=float))
            summary = _summary(args, manifest, model, None, wall, 1)
            (out / "summary.json").write_text(json.dumps(summary, indent=2))
            return summary
    finally:
        env.close()


def _offline_model(args: TrainArgs, hp: dict[str, Any], env: Any, grid: Any) -> Any:
    """The unfitted FittedQ / SafetyCritic on the env's observation and ``grid``'s actions."""
    from agents.fitted_q import FittedQ
    from agents.safety_critic import SafetyCritic

    kwargs = _offline_kwargs(str(args.algo), hp)
    n, base = int(grid.action_space.n), grid.base_index
    try:
        if args.algo == "fitted_q":
            return FittedQ(env.observation_space, n, base, seed=args.seed, **kwargs)
        return SafetyCritic(
            env.observation_space, n, base, grid.none_index, seed=args.seed, **kwargs
        )
    except (ValueError, TypeError) as exc:
        raise ValueError(f"hyperparameters rejected by {args.algo}: {exc}") from None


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


def _fit_fitted_q(args: TrainArgs, hp: dict[str, Any], env: Any, grid: Any, model: Any) -> Any:
    import numpy as np

    from agents.cli import PRETRAIN_SEED_BASE
    from agents.fitted_q import QTargets, collect_q_targets, fit_q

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
    history = fit_q(model, data, seed=args.seed, **_fit_settings(hp, 60, 1e-5))
    return {"episodes": episode, **history}


def _fit_safety_critic(args: TrainArgs, hp: dict[str, Any], env: Any, grid: Any, model: Any) -> Any:
    import numpy as np

    from agents import make_designator
    from agents.cli import PRETRAIN_SEED_BASE
    from agents.safety_critic import RiskLabels, collect_risk_labels, fit_risk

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
    history = fit_risk(model, data, seed=args.seed, **_fit_settings(hp, 25, 1e-4))
    return {"episodes": episode, "positives": int(data.labels.sum()), **history}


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
