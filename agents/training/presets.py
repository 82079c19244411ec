"""The hyperparameter presets of ``train.py``: where they live, how a preset is resolved and
checked, and what it becomes (the algorithm's keyword arguments, VecNormalize's settings).

A preset is a YAML file under ``agents/hyperparams/`` (:func:`preset_path`), RL-Zoo style: the
``default`` block, then the block named after the env id overriding it
(:func:`resolve_hyperparams`). Every key is checked before any work is done
(:func:`check_hyperparams`): the algorithm's constructor keywords by name and type, the project's
own keys (:data:`EXTRA_KEYS`) by :func:`check_extras`. Each refusal is a ``ValueError`` of one
line naming the file and the key.
"""

from __future__ import annotations

import copy
import inspect
from pathlib import Path
from typing import Any

import yaml

HYPERPARAMS_DIR = Path(__file__).resolve().parents[1] / "hyperparams"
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
        "polar",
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
    check_extras(where, resolved, algo)
    return resolved


def check_extras(path: Path | str, hp: dict[str, Any], algo: str) -> None:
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
    """``shield:`` (``agents.shield.SETTINGS``) needs a BRAKE of the policy's own: a MaskablePPO
    grid with ``brake: true``, or a ``polar`` action (ppo, sac)."""
    from agents.shield import check_settings

    grid = algo == "maskable_ppo" and (hp.get("discrete") or {}).get("brake") is True
    if not grid and not (algo in ("ppo", "sac") and hp.get("polar")):
        raise ValueError(
            f"{path}: shield needs --algo maskable_ppo with discrete.brake: true or --algo "
            "ppo/sac with polar (its action is the policy's BRAKE)"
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
    _check_polar(path, hp, algo)
    if algo == "safety_critic" and discrete.get("include_none", True) is not True:
        raise ValueError(
            f"{path}: safety_critic needs discrete.include_none: true (NONE is its recovery "
            f"action), got {discrete['include_none']!r}"
        )


def _check_polar(path: Path | str, hp: dict[str, Any], algo: str) -> None:
    """``polar`` (``PolarWaypoints`` settings, or true for its defaults): ppo or sac, alone."""
    polar = hp.get("polar")
    if polar is None or polar is False:
        return
    if polar is True:
        polar = {}
    keys = ("n_directions", "radii", "mode", "brake_threshold")
    if not isinstance(polar, dict) or set(polar) - set(keys):
        raise ValueError(f"{path}: polar must be true or a mapping with keys {', '.join(keys)}")
    import inspect

    from trajext_gym.envs import PolarWaypoints

    # explicit settings, which the bundle's manifest records ({} would read as "no polar");
    # their values are checked by PolarWaypoints itself when the probe env is built
    params = inspect.signature(PolarWaypoints).parameters
    defaults = {k: params[k].default for k in keys}
    hp["polar"] = {**defaults, "radii": list(defaults["radii"]), **polar}
    if algo not in ("ppo", "sac"):
        raise ValueError(f"{path}: polar is a continuous action (ppo or sac), not {algo}")
    if hp.get("residual") or hp.get("discrete"):
        raise ValueError(f"{path}: polar excludes residual and discrete")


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
    """The imitation warm start block (see :func:`agents.training.offline.warm_start`)."""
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


def vecnormalize_kwargs(hp: dict[str, Any]) -> dict[str, Any] | None:
    """VecNormalize keyword arguments of the run (its ``gamma`` the algorithm's), or None when
    the preset does not normalise."""
    normalize = hp["normalize"]
    if normalize is False:
        return None
    kwargs = dict(normalize) if isinstance(normalize, dict) else {}
    kwargs.setdefault("gamma", float(hp.get("gamma", 0.99)))
    return kwargs
