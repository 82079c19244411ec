"""The run folder of ``train.py``: what marks it, who may write it, what ``--overwrite`` deletes,
and what a resume reads back.

* ``config.yml`` — :func:`write_config` / :func:`read_config`: ``script: train.py`` (the marker
  that makes the folder a train.py run), ``args``, ``hyperparams`` and ``versions``, nothing
  else; :func:`set_target` records a resumed run's new step target in it before training goes on.
* ``.train.lock`` — :func:`run_lock`: an exclusive, non-blocking ``fcntl.flock`` held for the
  whole training, holding the trainer's pid; a second training on the folder is refused naming it.
* :func:`check_out_folder` refuses a folder that cannot be made or written, or that holds a run
  without ``--overwrite``, or (with it) holds no train.py run; :func:`clear_run` deletes only
  what train.py writes (:data:`RUN_FILES`, :data:`RUN_CONTENT`), leaving anything else in place.
* ``checkpoints/step_<N>/`` — bundles (``agents.bundle``) plus, for an off-policy algorithm, the
  replay buffer (:data:`REPLAY_BUFFER`, SB3's ``save_replay_buffer``), each built in a hidden
  folder and renamed into place (:func:`write_checkpoint`, :func:`checkpoint_callback`);
  :func:`latest_good_checkpoint` picks the newest intact one to resume from.
* ``shield/`` — with a preset's ``shield:`` block, the final policy with a learned shield
  (``agents.shield.fit_shield``), written after the final bundle;
* ``eval/evaluations.npz`` — :func:`restore_evaluations` loads an earlier run's history into a
  fresh SB3 ``EvalCallback`` so that a resume appends to it and replaces ``best/`` only with a
  better model than any the history records.
* :func:`check_manifest_matches` and :func:`check_model_settings` compare a saved configuration
  with what its checkpoint holds; :func:`dataclass_from_mapping` reads saved arguments as
  strictly as the command line.

Every refusal is a one-line ``ValueError``.
"""

from __future__ import annotations

import dataclasses
import fcntl
import json
import os
import shutil
import sys
import tempfile
import types
import typing
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

import yaml

from agents.bundle import MANIFEST, MODEL, SHIELD, VECNORMALIZE, Bundle, read_bundle, write_bundle
from agents.cli import check_creatable

__all__ = [
    "CONFIG",
    "LOCK",
    "REPLAY_BUFFER",
    "SCRIPT",
    "SHIELD_DIR",
    "best_callback",
    "check_kept_settings",
    "check_manifest_matches",
    "check_model_settings",
    "check_out_folder",
    "check_writable",
    "checkpoint_callback",
    "checkpoint_dir",
    "checkpoints",
    "clear_run",
    "dataclass_from_mapping",
    "finished_steps",
    "fresh_run",
    "latest_good_checkpoint",
    "read_config",
    "restore_evaluations",
    "resume_target",
    "run_lock",
    "save_replay_buffer",
    "set_target",
    "write_checkpoint",
    "write_config",
    "write_final",
]

T = TypeVar("T")

SCRIPT = "train.py"
CONFIG = "config.yml"
LOCK = ".train.lock"
REPLAY_BUFFER = "replay_buffer.pkl"
SHIELD_DIR = "shield"
"""``OUT/shield/``: the final policy with a learned shield, when the preset has ``shield:``."""
CONFIG_KEYS = ("script", "args", "hyperparams", "versions")
_BUNDLE_FILES = (MODEL, VECNORMALIZE, MANIFEST, REPLAY_BUFFER)
RUN_FILES = (*_BUNDLE_FILES, CONFIG, "summary.json", "pretrain.json", "fit.json")
"""The files train.py writes at the top of a run folder (and their ``.<name>.tmp`` forms)."""
RUN_CONTENT = {
    "checkpoints": ("step_*", ".step_*.tmp"),
    "best": (*_BUNDLE_FILES, *(f".{name}.tmp" for name in _BUNDLE_FILES)),
    "eval": ("evaluations.npz",),
    SHIELD_DIR: (
        MODEL,
        VECNORMALIZE,
        MANIFEST,
        SHIELD,
        "shield.json",
        *(f".{name}.tmp" for name in (MODEL, VECNORMALIZE, MANIFEST)),
        f".{SHIELD}.tmp.zip",
    ),
    "tb": ("*_[0-9]*",),
}
"""What train.py writes inside each of its sub-folders (glob patterns); each folder is removed
by :func:`clear_run` when nothing else is left in it."""
EVALUATION_KEYS = ("timesteps", "results", "ep_lengths", "successes")


# -- config.yml and the lock ----------------------------------------------------------------


def _parse_config(path: Path) -> dict[str, Any]:
    try:
        config = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        problem = getattr(exc, "problem", None) or exc
        raise ValueError(f"{path} is not a readable YAML file ({problem})") from None
    if not isinstance(config, dict) or config.get("script") != SCRIPT:
        raise ValueError(f"{path} was not written by {SCRIPT} (it has no 'script: {SCRIPT}' line)")
    return config


def read_config(out: Path) -> dict[str, Any]:
    """``OUT/config.yml`` of a train.py run (``--resume``): the marker, then exactly
    :data:`CONFIG_KEYS`, ``args``/``hyperparams``/``versions`` mappings."""
    path = out / CONFIG
    if not path.is_file():
        raise ValueError(f"--resume: {path} not found (nothing to resume)")
    config = _parse_config(path)
    unknown = sorted(set(config) - set(CONFIG_KEYS))
    if unknown:
        raise ValueError(f"--resume: {path}: unknown key(s) {unknown}; known {list(CONFIG_KEYS)}")
    for key in CONFIG_KEYS[1:]:
        if not isinstance(config.get(key), dict):
            raise ValueError(f"--resume: {path}: {key} must be a mapping, got {config.get(key)!r}")
    return config


def _write_atomically(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_config(
    out: Path, args: dict[str, Any], hyperparams: dict[str, Any], versions: dict[str, str]
) -> None:
    """Write ``OUT/config.yml`` (with the train.py marker) in one rename."""
    config = {"script": SCRIPT, "args": args, "hyperparams": hyperparams, "versions": versions}
    _write_atomically(out / CONFIG, yaml.safe_dump(config, sort_keys=False))


def set_target(out: Path, total: int) -> None:
    """Record ``total`` as the run's step target (``args.timesteps`` and
    ``hyperparams.n_timesteps``), so that a later plain ``--resume`` goes on towards it."""
    config = read_config(out)
    config["args"]["timesteps"] = total
    config["hyperparams"]["n_timesteps"] = total
    _write_atomically(out / CONFIG, yaml.safe_dump(config, sort_keys=False))


@contextmanager
def run_lock(out: Path) -> Iterator[None]:
    """Hold an exclusive lock on the run folder ``out`` (created if need be) while the block
    runs; the lock file holds this process's pid meanwhile.

    Raises:
        ValueError: another process holds it (naming the folder and that process's pid), or the
            lock file cannot be made.
    """
    path = out / LOCK
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise ValueError(f"--out: cannot make the lock file {path} ({exc.strerror})") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            raise ValueError(
                f"{out} is in use by another training (pid {holder} holds {path}); wait for it "
                "to end or pick another --out"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        try:
            yield
        finally:
            os.ftruncate(fd, 0)
    finally:
        os.close(fd)


@contextmanager
def fresh_run(
    out: Path,
    overwrite: bool,
    args: dict[str, Any],
    hyperparams: dict[str, Any],
    versions: dict[str, str],
) -> Iterator[None]:
    """Start a new run in ``out`` for the block: lock it, check it again under the lock (it may
    have changed since the unlocked check), clear an earlier run when ``overwrite``, write the
    config."""
    with run_lock(out):
        check_out_folder(out, overwrite)
        if overwrite:
            clear_run(out)
        write_config(out, args, hyperparams, versions)
        yield


# -- the folder before a fresh run ------------------------------------------------------------


def check_writable(out: Path, flag: str = "--out") -> None:
    """``out`` is a directory, or can be made, in a place this process can write to (probed by
    making and removing a temporary folder in its nearest existing ancestor)."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"{flag} {out} is a file, not a directory")
    check_creatable(out, flag)
    parent = next(p for p in (out, *out.parents) if p.exists())
    try:
        tempfile.TemporaryDirectory(dir=parent).cleanup()
    except OSError as exc:
        raise ValueError(f"{flag}: {parent} is not writable ({exc.strerror})") from None


def _not_a_run(out: Path) -> str | None:
    """Why ``out`` holds no train.py run, or None when it holds one."""
    path = out / CONFIG
    if not path.is_file():
        return f"no {CONFIG}"
    try:
        _parse_config(path)
    except ValueError as exc:
        return str(exc)
    return None


def check_out_folder(out: Path, overwrite: bool) -> None:
    """Refuse, before any work, an ``out`` that cannot be written; one that holds a run
    (``config.yml`` or ``checkpoints/``) unless ``overwrite``; and, with ``overwrite``, a
    non-empty one that holds no train.py run (nothing there is deleted)."""
    check_writable(out)
    if not out.is_dir() or not any(p.name != LOCK for p in out.iterdir()):
        return
    why_not = _not_a_run(out)
    some_run = (out / CONFIG).exists() or (out / "checkpoints").exists()
    if not overwrite and why_not is None:
        raise ValueError(f"{out} already holds a run: pass --resume or --overwrite")
    if not overwrite and some_run:
        raise ValueError(f"{out} holds a run of another program ({why_not}): pick another --out")
    if overwrite and why_not is not None:
        raise ValueError(
            f"--overwrite: {out} is not empty and holds no {SCRIPT} run ({why_not}); "
            "refusing to delete anything there"
        )


def clear_run(out: Path) -> None:
    """Delete what an earlier train.py run wrote into ``out``: :data:`RUN_FILES` (and their
    temporaries) at the top, the :data:`RUN_CONTENT` of its sub-folders, each sub-folder once
    it is empty. Anything else stays."""
    for name in RUN_FILES:
        (out / name).unlink(missing_ok=True)
        (out / f".{name}.tmp").unlink(missing_ok=True)
    for folder, patterns in RUN_CONTENT.items():
        if not (out / folder).is_dir():
            continue
        for pattern in patterns:
            for path in (out / folder).glob(pattern):
                if path.is_dir() and not path.is_symlink():
                    shutil.rmtree(path)
                else:
                    path.unlink()
        if not any((out / folder).iterdir()):
            (out / folder).rmdir()


# -- checkpoints ------------------------------------------------------------------------------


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


def latest_good_checkpoint(
    out: Path, off_policy: Callable[[str], bool]
) -> tuple[int, Bundle] | None:
    """The newest intact bundle of a run to resume from: the final one (``OUT/``) or a
    checkpoint, with its replay buffer when ``off_policy(its manifest's algo)``; a corrupt or
    incomplete one is skipped with a warning naming it."""
    candidates = checkpoints(out)
    if (out / MANIFEST).is_file():
        try:
            candidates.append((int(json.loads((out / MANIFEST).read_text())["num_timesteps"]), out))
        except (OSError, ValueError, KeyError, TypeError):
            candidates.append((-1, out))  # unreadable: read_bundle below says why
    for _, path in sorted(candidates, key=lambda c: c[0], reverse=True):
        try:
            bundle = read_bundle(path)
            if off_policy(bundle.manifest["algo"]) and not (path / REPLAY_BUFFER).is_file():
                raise ValueError(f"no {REPLAY_BUFFER}, which an off-policy run resumes with")
        except ValueError as exc:
            print(f"warning: skipping checkpoint {path} ({exc})", file=sys.stderr)
            continue
        return int(bundle.manifest["num_timesteps"]), bundle
    return None


def save_replay_buffer(model: Any, folder: Path) -> None:
    """``model``'s replay buffer as ``folder/replay_buffer.pkl``, written and renamed."""
    tmp = folder / f".{REPLAY_BUFFER}.tmp"
    with open(tmp, "wb") as f:
        model.save_replay_buffer(f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, folder / REPLAY_BUFFER)


def write_checkpoint(
    out: Path, model: Any, stats: Any, manifest: dict[str, Any], replay: bool
) -> Path:
    """``checkpoint_dir(out, model.num_timesteps)``: the bundle (and the replay buffer when
    ``replay``) built in a hidden folder, then renamed into place."""
    final = checkpoint_dir(out, int(model.num_timesteps))
    tmp = final.with_name(f".{final.name}.tmp")
    if tmp.exists():
        shutil.rmtree(tmp)
    write_bundle(tmp, model, stats, manifest)
    if replay:
        save_replay_buffer(model, tmp)
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    return final


def write_final(out: Path, model: Any, stats: Any, manifest: dict[str, Any], replay: bool) -> None:
    """The final bundle in ``out`` (and the replay buffer when ``replay``). The old buffer goes
    first, so that an interrupted save never pairs a new bundle with an old buffer."""
    if replay:
        (out / REPLAY_BUFFER).unlink(missing_ok=True)
    write_bundle(out, model, stats, manifest)
    if replay:
        save_replay_buffer(model, out)


def checkpoint_callback(
    out: Path, freq: int, stats: Any, manifest: dict[str, Any], replay: bool
) -> Any:
    """SB3 callback: every ``freq`` steps, between rollouts (so the weights hold exactly
    ``num_timesteps`` steps of training), :func:`write_checkpoint`."""
    from stable_baselines3.common.callbacks import BaseCallback

    class BundleCheckpoint(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.last = 0

        def _on_training_start(self) -> None:
            self.last = self.num_timesteps

        def _on_rollout_start(self) -> None:
            if self.num_timesteps - self.last >= freq:
                self.last = self.num_timesteps
                write_checkpoint(out, self.model, stats, manifest, replay)

        def _on_step(self) -> bool:
            return True

    return BundleCheckpoint()


def best_callback(folder: Path, stats: Any, manifest: dict[str, Any]) -> Any:
    """SB3 ``callback_on_new_best``: the new best model as a bundle in ``folder``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class SaveBestBundle(BaseCallback):
        def _on_step(self) -> bool:
            write_bundle(folder, self.model, stats, manifest)
            return True

    return SaveBestBundle()


def finished_steps(out: Path) -> int | None:
    """Steps of a finished run (its summary.json), or None."""
    summary = out / "summary.json"
    if not summary.is_file():
        return None
    try:
        return int(json.loads(summary.read_text())["num_timesteps"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


# -- what a resume reads back -----------------------------------------------------------------


def _read_evaluations(path: Path) -> dict[str, Any]:
    """The arrays of an SB3 ``evaluations.npz``, their keys and row counts checked."""
    import zipfile

    import numpy as np

    try:
        with np.load(path, allow_pickle=False) as data:
            saved = {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise ValueError(f"--resume: {path} is not a readable evaluation log ({exc})") from None
    unknown = sorted(set(saved) - set(EVALUATION_KEYS))
    missing = [k for k in EVALUATION_KEYS[:3] if k not in saved]
    if unknown or missing:
        raise ValueError(f"--resume: {path}: unknown key(s) {unknown}, missing key(s) {missing}")
    rows = len(saved["timesteps"])
    if saved["timesteps"].ndim != 1 or any(
        v.ndim != 2 or len(v) != rows for k, v in saved.items() if k != "timesteps"
    ):
        shapes = {k: v.shape for k, v in saved.items()}
        raise ValueError(f"--resume: {path}: arrays of other shapes than an SB3 log's ({shapes})")
    return saved


def restore_evaluations(callback: Any, path: Path, upto: int) -> None:
    """Load an earlier run's ``evaluations.npz`` into a new SB3 ``EvalCallback`` (its every
    array), so that its log goes on from there.

    Rows after step ``upto`` (the checkpoint resumed from) are dropped from the log: the weights
    they scored are not the ones training continues. ``best_mean_reward`` is the best mean of
    every row, dropped ones included, since ``best/`` may hold any of those models.
    """
    if not path.is_file():
        return
    saved = _read_evaluations(path)
    if len(saved["timesteps"]) == 0:
        return
    keep = saved["timesteps"] <= upto
    callback.evaluations_timesteps = saved["timesteps"][keep].tolist()
    callback.evaluations_results = saved["results"][keep].tolist()
    callback.evaluations_length = saved["ep_lengths"][keep].tolist()
    if "successes" in saved:
        callback.evaluations_successes = saved["successes"][keep].tolist()
    callback.best_mean_reward = float(saved["results"].mean(axis=1).max())


def check_kept_settings(given: dict[str, Any], have: dict[str, Any], out: Path) -> None:
    """Refuse flags ``given`` with ``--resume`` (name → value) whose value is not the saved
    run's (``have``): one line naming each, with the run's value."""
    differ = [
        f"--{name.replace('_', '-')} {value!r} (the run's: {have[name]!r})"
        for name, value in given.items()
        if value != have[name]
    ]
    if differ:
        raise ValueError(
            f"--resume: {', '.join(differ)} contradict the run in {out} (a resumed run keeps "
            "its settings; drop them, or train a new run)"
        )


def resume_target(out: Path, target: int, steps: int) -> int:
    """``target`` when it lies above the ``steps`` the run holds already; else the refusal
    (naming a finished run as such)."""
    if target > steps:
        return target
    if finished_steps(out) == steps:
        raise ValueError(
            f"--resume: {out} has finished ({steps} steps); pass --timesteps > {steps} to go on"
        )
    raise ValueError(
        f"--resume: {out} holds {steps} trained steps already, the target is {target}; "
        f"pass --timesteps > {steps} to go on"
    )


def _short(value: Any) -> str:
    text = json.dumps(value, default=str)
    return text if len(text) <= 60 else text[:57] + "..."


def check_manifest_matches(
    expected: dict[str, Any], bundle: Bundle, where: str, fields: tuple[str, ...]
) -> None:
    """The checkpoint ``bundle``'s manifest has ``expected``'s value (JSON-compared) in each of
    ``fields``; else one line naming every field that differs."""
    norm = lambda v: json.loads(json.dumps(v, default=str))  # noqa: E731
    differ = [
        f"{k}: {_short(expected[k])} there, {_short(bundle.manifest.get(k))} in the checkpoint"
        for k in fields
        if norm(expected[k]) != norm(bundle.manifest.get(k))
    ]
    if differ:
        raise ValueError(
            f"--resume: {where} does not match the checkpoint {bundle.directory} "
            f"({'; '.join(differ)})"
        )


def check_model_settings(model: Any, settings: dict[str, Any], where: str) -> None:
    """Every plain setting (a number, string or bool) of ``settings`` equals the loaded SB3
    ``model``'s attribute of that name, where the model keeps one as plain as well, and each
    ``policy_kwargs`` entry equals the model's."""
    plain = (bool, int, float, str)
    differ = [
        f"{k} {value!r} there, {getattr(model, k)!r} in the checkpoint"
        for k, value in settings.items()
        if isinstance(value, plain)
        and isinstance(getattr(model, k, None), plain)
        and getattr(model, k) != value
    ]
    stored = getattr(model, "policy_kwargs", {})
    differ += [
        f"policy_kwargs.{k} {value!r} there, {stored.get(k)!r} in the checkpoint"
        for k, value in settings.get("policy_kwargs", {}).items()
        if stored.get(k) != value
    ]
    if differ:
        raise ValueError(
            f"--resume: {where} does not match the checkpoint's model ({'; '.join(differ)})"
        )


def _type_ok(value: Any, tp: Any) -> bool:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        return any(_type_ok(value, t) for t in typing.get_args(tp))
    if tp is type(None):
        return value is None
    if tp is bool:
        return isinstance(value, bool)
    if tp is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if tp is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    return isinstance(value, tp)


def dataclass_from_mapping(cls: type[T], mapping: dict[str, Any], where: str) -> T:
    """An instance of dataclass ``cls`` from a saved mapping, checked like the command line:
    no unknown key, each value of its field's type and among its ``metadata["choices"]``, then
    ``cls``'s own checks (missing keys take their defaults)."""
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(mapping) - set(fields))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}")
    hints = typing.get_type_hints(cls)
    for name, value in mapping.items():
        if not _type_ok(value, hints[name]):
            kind = getattr(hints[name], "__name__", str(hints[name]))
            raise ValueError(f"{where}.{name} must be of type {kind}, got {value!r}")
        choices = fields[name].metadata.get("choices")
        if choices is not None and value is not None and value not in choices:
            raise ValueError(f"{where}.{name} must be one of {choices}, got {value!r}")
    try:
        return cls(**mapping)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{where}: {exc}") from None
