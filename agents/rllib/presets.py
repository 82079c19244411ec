"""The RLlib PPO presets under ``agents/hyperparams/rllib/``: found by name, resolved for an env
id and checked key by key before Ray starts (:func:`preset_path`, :func:`resolve_preset`)."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml

from agents.rllib.config import MODEL_KEYS, RLLIB_KEYS

__all__ = ["PRESETS_DIR", "PROJECT_KEYS", "preset_path", "resolve_preset"]

PRESETS_DIR = Path(__file__).resolve().parents[1] / "hyperparams" / "rllib"
"""Where ``--hyperparams NAME`` finds ``NAME.yml``."""
PROJECT_KEYS = frozenset(
    {
        "n_timesteps",
        "env_kwargs",
        "residual",
        "rejection_penalty",
        "checkpoint_freq",
        "num_env_runners",
        "envs_per_runner",
        "rollout_fragment_length",
        "model",
    }
)
"""The preset keys that are the project's, not ``PPOConfig.training`` keywords."""


def preset_path(name_or_path: str) -> Path:
    """``ppo`` → ``agents/hyperparams/rllib/ppo.yml``; a ``.yml`` path is returned as is."""
    from agents import training

    return training.preset_path(name_or_path, PRESETS_DIR, "RLlib preset")


def _type_ok(value: Any, kind: Any) -> bool:
    """``value`` is of ``kind`` (an int is a float; a bool is neither)."""
    if kind is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, kind)


def resolve_preset(path: Path, env_id: str) -> dict[str, Any]:
    """The preset's ``default`` block overridden by its ``env_id`` block, validated.

    ``env_kwargs`` and ``model`` merge key by key. The project keys (``residual``,
    ``rejection_penalty``, ``n_timesteps``, ``checkpoint_freq``, ``env_kwargs``) are checked by
    ``train.py``'s own validation (``agents.training.check_extras``).

    Raises:
        ValueError: unreadable YAML, no ``default`` block, an unknown key, a wrong type — one
            line naming the file and the key.
    """
    from agents.training import check_extras

    hp = _merged_blocks(path, env_id)
    _check_training_keys(path, hp)
    _check_model(path, hp)
    _check_runners(path, hp)
    hp.setdefault("env_kwargs", {})
    hp.setdefault("checkpoint_freq", 10)
    hp.setdefault("n_timesteps", 100_000)
    hp.setdefault("num_env_runners", 2)
    hp.setdefault("envs_per_runner", 1)
    # train.py's checks of the shared project keys (its SB3-only keys get neutral values)
    check_extras(path, {"policy": "MlpPolicy", "eval_freq": 0, "normalize": False, **hp}, "ppo")
    return hp


def _merged_blocks(path: Path, env_id: str) -> dict[str, Any]:
    """The preset file's ``default`` block with its ``env_id`` block merged in."""
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({type(exc).__name__})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot be read ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("default"), dict):
        raise ValueError(f"{path}: a preset needs a top-level 'default' mapping")
    override = data.get(env_id) or {}
    if not isinstance(override, dict):
        raise ValueError(f"{path}: block {env_id!r} must be a mapping, got {override!r}")
    hp: dict[str, Any] = copy.deepcopy(data["default"])
    for key, value in copy.deepcopy(override).items():
        if key in ("env_kwargs", "model") and isinstance(value, dict):
            hp[key] = {**(hp.get(key) or {}), **value}
        else:
            hp[key] = value
    return hp


def _check_training_keys(path: Path, hp: dict[str, Any]) -> None:
    """Every key known, and the ``PPOConfig.training`` ones of their type and range."""
    unknown = sorted(set(hp) - PROJECT_KEYS - set(RLLIB_KEYS))
    if unknown:
        known = sorted(PROJECT_KEYS | set(RLLIB_KEYS))
        raise ValueError(f"{path}: unknown key(s) {unknown} for RLlib PPO; known: {known}")
    for key, kind in RLLIB_KEYS.items():
        if key in hp and not _type_ok(hp[key], kind):
            raise ValueError(f"{path}: {key} must be {kind.__name__}, got {hp[key]!r}")  # type: ignore[union-attr]
    for key in ("gamma", "lambda_"):
        if key in hp and not 0 < hp[key] <= 1:
            raise ValueError(f"{path}: {key} must be in (0, 1], got {hp[key]!r}")
    for key in ("num_epochs", "minibatch_size", "train_batch_size_per_learner"):
        if key in hp and hp[key] <= 0:
            raise ValueError(f"{path}: {key} must be > 0, got {hp[key]!r}")


def _check_model(path: Path, hp: dict[str, Any]) -> None:
    """The ``model`` block: ``DefaultModelConfig`` fields of their type."""
    model = hp.get("model") or {}
    if not isinstance(model, dict) or set(model) - set(MODEL_KEYS):
        raise ValueError(f"{path}: model must be a mapping with keys {sorted(MODEL_KEYS)}")
    for key, kind in MODEL_KEYS.items():
        if key in model and not _type_ok(model[key], kind):
            raise ValueError(f"{path}: model.{key} must be {kind.__name__}, got {model[key]!r}")  # type: ignore[union-attr]
    hidden = model.get("fcnet_hiddens", [])
    if not all(_type_ok(h, int) and h > 0 for h in hidden):
        raise ValueError(f"{path}: model.fcnet_hiddens must be ints > 0, got {hidden!r}")


def _check_runners(path: Path, hp: dict[str, Any]) -> None:
    """The env-runner keys: counts and the rollout fragment length."""
    for key in ("num_env_runners", "envs_per_runner"):
        if key in hp and (not _type_ok(hp[key], int) or hp[key] < (key == "envs_per_runner")):
            raise ValueError(f"{path}: {key} must be an int >= {int(key == 'envs_per_runner')}")
    fragment = hp.get("rollout_fragment_length", "auto")
    if fragment != "auto" and not (_type_ok(fragment, int) and fragment > 0):
        raise ValueError(f"{path}: rollout_fragment_length must be auto or an int > 0")
