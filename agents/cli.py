"""Shared plumbing of ``train.py`` and ``evaluate.py``: typed arguments, errors, seeds.

* :func:`build_parser` turns a dataclass into an ``argparse`` parser (CleanRL style: one typed
  argument object, one ``--flag`` per field, the field's ``metadata["help"]`` as its help line).
* :func:`run_main` runs a script's ``main`` so that bad input (``ValueError``) exits with status 2
  and a one-line message on stderr, no traceback.
* The seed scheme keeps training and evaluation episodes disjoint (see :func:`eval_seed`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import types
import typing
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn, TypeVar

__all__ = [
    "EVAL_CALLBACK_SEED_BASE",
    "EVAL_SEED_BASE",
    "PRETRAIN_SEED_BASE",
    "build_parser",
    "check_creatable",
    "check_env_id",
    "eval_seed",
    "load_run_config",
    "package_versions",
    "parse_args",
    "parse_env_kwargs",
    "run_main",
]

T = TypeVar("T")

EVAL_SEED_BASE = 10**6
"""Evaluation episode i of run seed s is reset with ``10**6 + s * 10**4 + i`` (``i < 10**4``)."""
EVAL_CALLBACK_SEED_BASE = 5 * 10**5
"""``train.py``'s EvalCallback environment is seeded with ``5 * 10**5 + s * 10**3``."""
PRETRAIN_SEED_BASE = 7 * 10**5
"""``train.py``'s behaviour-cloning demonstrations: episode i of run seed s is reset with
``7 * 10**5 + s * 10**3 + i``."""


def eval_seed(seed: int, episode: int) -> int:
    """Reset seed of evaluation episode ``episode`` for run seed ``seed``.

    Training environments use seeds ``seed + rank`` (``rank < n_envs``, SB3 ``make_vec_env``) and
    the training EvalCallback ``5·10^5 + seed·10^3``; evaluation uses ``10^6 + seed·10^4 + i``, so
    the three never meet for ``0 <= seed < 50`` and ``n_envs < 1000``, ``i < 10^4``.

    Raises:
        ValueError: negative seed or episode, or ``episode >= 10**4``.
    """
    if seed < 0 or episode < 0:
        raise ValueError(f"seed and episode must be >= 0, got seed={seed}, episode={episode}")
    if episode >= 10**4:
        raise ValueError(f"at most 10**4 evaluation episodes per seed, got episode {episode}")
    return EVAL_SEED_BASE + seed * 10**4 + episode


class _OneLineParser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (no usage dump) with exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _unwrap_optional(tp: Any) -> tuple[Any, bool]:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0], True
    return tp, False


def build_parser(cls: type[Any], description: str) -> argparse.ArgumentParser:
    """An ``argparse`` parser with one ``--kebab-case`` option per field of dataclass ``cls``.

    Supported field types: ``int``, ``float``, ``str``, ``bool`` (``--x/--no-x``), ``X | None``
    and ``list[X]`` (``nargs="+"``). ``metadata["help"]`` is the help line and
    ``metadata["choices"]`` restricts the values.
    """
    parser = _OneLineParser(description=description)
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp, _optional = _unwrap_optional(hints[f.name])
        flag = "--" + f.name.replace("_", "-")
        default = f.default if f.default is not dataclasses.MISSING else None
        if f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        text = f.metadata.get("help", "")
        if default is not None and tp is not bool:
            text += f" (default: {' '.join(map(str, default)) if isinstance(default, list) else default})"
        elif tp is bool and default is not None:
            text += f" (default: {'on' if default else 'off'})"
        kwargs: dict[str, Any] = {"help": text, "default": default}
        if "choices" in f.metadata:
            kwargs["choices"] = f.metadata["choices"]
        if tp is bool:
            kwargs["action"] = argparse.BooleanOptionalAction
        elif typing.get_origin(tp) is list:
            (inner,) = typing.get_args(tp)
            kwargs.update(type=inner, nargs="+")
        else:
            kwargs["type"] = tp
        parser.add_argument(flag, dest=f.name, **kwargs)
    return parser


def parse_args(cls: type[T], description: str, argv: Sequence[str] | None = None) -> T:
    """Parse ``argv`` into an instance of dataclass ``cls`` (its ``__post_init__`` validates)."""
    ns = build_parser(cls, description).parse_args(argv)
    return cls(**vars(ns))


def check_creatable(folder: Path, flag: str) -> None:
    """``folder`` exists as a writable directory or can be made (no file on its path)."""
    for parent in (folder, *folder.parents):
        if parent.exists():
            if not parent.is_dir():
                raise ValueError(f"{flag}: {parent} is a file, so {folder} cannot be a directory")
            if not os.access(parent, os.W_OK):
                raise ValueError(f"{flag}: {parent} is not writable")
            return


def package_versions(*packages: str) -> dict[str, str]:
    """Python's, trajext_gym's and each named package's version (recorded with every run)."""
    import importlib

    versions = {"python": platform.python_version()}
    for name in ("trajext_gym", *packages):
        versions[name] = str(importlib.import_module(name).__version__)
    return versions


def load_run_config(out: Path, script: str) -> dict[str, Any]:
    """``OUT/config.yml`` of an earlier run of ``script`` (``--resume``), checked."""
    import yaml

    saved = out / "config.yml"
    if not saved.is_file():
        raise ValueError(f"--resume: {saved} not found (nothing to resume)")
    try:
        config = yaml.safe_load(saved.read_text())
        if not isinstance(config["args"], dict) or not isinstance(config["hyperparams"], dict):
            raise TypeError("args and hyperparams must be mappings")
    except (yaml.YAMLError, TypeError, KeyError) as exc:
        raise ValueError(f"--resume: {saved} is not a {script} config ({exc})") from None
    return dict(config)


def check_out_folder(out: Path, overwrite: bool, script: str) -> None:
    """Refuse to train into ``out`` when it holds a run (``config.yml`` or ``checkpoints/``)
    and ``overwrite`` is off, or when ``overwrite`` is on but the non-empty ``out`` holds no run
    of ``script`` (nothing there is deleted): one-line ``ValueError``s."""
    if out.is_dir() and any(out.iterdir()):
        is_run = (out / "config.yml").is_file() or (out / "checkpoints").is_dir()
        if not overwrite and is_run:
            raise ValueError(f"{out} already holds a run: pass --resume or --overwrite")
        if overwrite and not is_run:
            raise ValueError(
                f"--overwrite: {out} is not empty and holds no {script} run (no config.yml); "
                "refusing to delete anything there"
            )


def parse_env_kwargs(text: str | None) -> dict[str, Any]:
    """``--env-kwargs`` as a dict: ``{}`` for None (``ValueError`` unless a JSON object)."""
    if text is None:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"--env-kwargs is not valid JSON: {exc}") from None
    if not isinstance(value, dict):
        raise ValueError("--env-kwargs must be a JSON object")
    return value


def check_env_id(env_id: str) -> None:
    """Raise ``ValueError`` unless ``env_id`` is registered (after ``import trajext_gym``)."""
    import gymnasium as gym

    import trajext_gym  # noqa: F401  (registers the TrajExt ids)

    try:
        gym.spec(env_id)
    except gym.error.Error as exc:
        raise ValueError(f"unknown environment id {env_id!r} ({exc})") from None


def run_main(main: Callable[[Sequence[str] | None], int], argv: Sequence[str] | None = None) -> int:
    """Call ``main(argv)``; a ``ValueError``/``FileNotFoundError`` becomes ``error: ...`` + status 2."""
    try:
        return main(argv)
    except (ValueError, FileNotFoundError) as exc:
        msg = " ".join(str(exc).split())
        print(f"{sys.argv[0]}: error: {msg}", file=sys.stderr)
        return 2
