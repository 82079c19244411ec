"""The checkpoints of a ``train_rllib.py`` run and reading them back for ``evaluate.py --rllib``.

A run folder ``OUT/`` holds ``checkpoints/iter_<N>/``: an RLlib checkpoint
(``Algorithm.save_to_path``) plus :data:`MANIFEST`, the project's manifest (the fields of an
``agents.bundle`` manifest: env id, env kwargs, env config, wrappers, spaces; plus the iteration
and env steps). The manifest is written last, into a temporary folder that is then renamed, so a
checkpoint with a manifest is complete.

:func:`read_run` locates the newest complete checkpoint of a run (or takes a checkpoint folder),
:class:`RLlibRun` ``.load(env)`` returns its :class:`agents.rllib.RLlibDesignator` and
:func:`add_runs` joins ``--rllib`` runs to the ``--model`` groups of an evaluation.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agents.rllib.cluster import require_ray
from agents.rllib.designator import RLlibDesignator

__all__ = [
    "FORMAT",
    "MANIFEST",
    "RLlibRun",
    "add_runs",
    "checkpoint_dir",
    "checkpoint_dirs",
    "is_rllib_path",
    "read_run",
    "save_checkpoint",
]

MANIFEST = "trajext_manifest.json"
"""The project's manifest in every complete checkpoint folder."""
FORMAT = "trajext-gym-rllib/1"
"""The manifest's ``format`` field."""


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
        """The designator name of the run (its manifest's ``designator``)."""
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
