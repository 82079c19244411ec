"""Model bundles: one self-describing unit per trained policy (final, best, each checkpoint).

A bundle is a directory holding

* ``model.zip`` — the Stable-Baselines3 model (weights and optimiser state);
* ``vecnormalize.pkl`` — the ``VecNormalize`` statistics, present exactly when the run normalised
  observations;
* ``shield.zip`` — present exactly when the manifest's ``wrappers.shield`` is set: a learned risk
  model (``agents.safety_critic.RiskModel``) that makes a discrete policy with a BRAKE index
  brake when the predicted risk of contact exceeds the shield's threshold (``agents.shield``);
* ``manifest.json`` — what the policy is: the algorithm, the designator name, the env id and the
  keyword arguments it was trained with, the training-time wrappers (residual base, discrete
  waypoint grid, rejection penalty), the observation/action spaces, the step count of the weights,
  package versions, the SHA-256 of every other file of the bundle, and ``manifest_sha256``: the
  SHA-256 of the manifest's own canonical JSON (:func:`manifest_hash`: every field but this one,
  keys sorted, no whitespace, ASCII), so an edited manifest (a changed residual scale, say) is
  refused like an edited file. That hash covers the file hashes too, so it names the bundle's
  whole content (:attr:`Bundle.content_hash`).

``train.py`` writes ``OUT/`` (final), ``OUT/best/`` (EvalCallback's best) and
``OUT/checkpoints/step_<N>/`` as bundles. The manifest is written last and every file is written
to a temporary name first and then renamed, so an interrupted save leaves a bundle whose manifest
is missing or whose hashes do not match: :func:`read_bundle` refuses it, and ``--resume`` skips it.

An RL Baselines3 Zoo run folder (``rl_zoo3.train``'s ``<log>/<algo>/<env>_<n>/``, or one of its
model zips) is read as a bundle too: :func:`read_bundle` hands it to ``agents.zoo.read_zoo_run``,
which builds the manifest from the run's ``config.yml`` and ``args.yml`` (designator
``zoo_<algo>``; its ``env_wrapper`` residual is re-applied in evaluation).

:func:`read_bundle` checks every manifest field's type and shape (:func:`check_manifest`: an
unknown field or key is an error, as is a missing one) and refuses a ``vecnormalize.pkl`` that
the manifest does not list.

**A bundle is code**: SB3 zips and ``vecnormalize.pkl`` are unpickled on load. :func:`read_bundle`
checks the manifest's hashes before anything is unpickled, which catches corrupt, edited and
mixed-up files, not malice (anyone can recompute a hash): load bundles only from a trusted
source. A Zoo run has no hashes to check.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "FORMAT",
    "MANIFEST",
    "MANIFEST_HASH",
    "MODEL",
    "SHIELD",
    "VECNORMALIZE",
    "Bundle",
    "check_env_matches",
    "check_manifest",
    "make_manifest",
    "manifest_hash",
    "read_bundle",
    "space_dict",
    "write_bundle",
]

FORMAT = "trajext-gym-bundle/2"
"""The manifest format; ``/1`` manifests had no ``manifest_sha256``."""
MANIFEST = "manifest.json"
MANIFEST_HASH = "manifest_sha256"
MODEL = "model.zip"
VECNORMALIZE = "vecnormalize.pkl"
SHIELD = "shield.zip"
REQUIRED = (
    "format",
    "algo",
    "designator",
    "env_id",
    "env_kwargs",
    "env_config",
    "wrappers",
    "normalize",
    "observation_space",
    "action_space",
    "env_action_space",
    "num_timesteps",
    "files",
    "seed",
    "versions",
)
"""Every field of a manifest but :data:`MANIFEST_HASH`, which :func:`write_bundle` adds."""
ROBOT_WORLD_FIELDS = ("robot_radius", "lidar_rays", "lidar_range")
"""World fields that shape what the policy sees or how the robot moves; the other world fields
(obstacles, leader behaviour) may differ between training and evaluation (transfer)."""


def sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def manifest_hash(manifest: dict[str, Any]) -> str:
    """Hex SHA-256 of ``manifest``'s canonical JSON without its :data:`MANIFEST_HASH` field
    (keys sorted, no whitespace, ASCII): what ``manifest_sha256`` holds."""
    body = {k: v for k, v in manifest.items() if k != MANIFEST_HASH}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True, default=str)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def space_dict(space: Any) -> dict[str, Any]:
    """JSON form of a Box or Discrete space (type, shape, bounds or n)."""
    import gymnasium as gym
    import numpy as np

    if isinstance(space, gym.spaces.Box):
        return {
            "type": "Box",
            "shape": list(space.shape),
            "low": np.asarray(space.low, dtype=np.float64).ravel().tolist(),
            "high": np.asarray(space.high, dtype=np.float64).ravel().tolist(),
        }
    if isinstance(space, gym.spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n)}
    raise ValueError(f"unsupported space for a bundle: {space}")


@dataclass(frozen=True)
class Bundle:
    """A verified bundle on disk: its directory, manifest, and the files to load.

    ``model_file`` / ``stats_file`` name the files when they are not ``directory``'s
    :data:`MODEL` / :data:`VECNORMALIZE` (an RL Zoo run), and ``source`` is the path it was read
    from (a Zoo run's folder or one of its zips), which :func:`read_bundle` reads back the same.
    """

    directory: Path
    manifest: dict[str, Any]
    model_file: Path | None = None
    stats_file: Path | None = None
    source: Path | None = None

    @property
    def model_path(self) -> Path:
        return self.model_file or self.directory / MODEL

    @property
    def vecnormalize_path(self) -> Path | None:
        if not self.manifest["normalize"]:
            return None
        return self.stats_file or self.directory / VECNORMALIZE

    @property
    def shield_path(self) -> Path | None:
        """The shield's risk model (:data:`SHIELD`), or None when the bundle has no shield."""
        if self.manifest["wrappers"].get("shield") is None:
            return None
        return self.directory / SHIELD

    @property
    def location(self) -> Path:
        """The path to pass to :func:`read_bundle` (or ``load_policy``) for this same bundle."""
        return self.source or self.directory

    @property
    def name(self) -> str:
        """The designator name the benchmark reports (``manifest["designator"]``)."""
        return str(self.manifest["designator"])

    @property
    def content_hash(self) -> str:
        """:func:`manifest_hash` of the manifest: it covers every file's SHA-256, so two bundles
        (or two spellings of one) with the same content hash are the same policy."""
        return manifest_hash(self.manifest)


def _replace_atomically(tmp: Path, final: Path) -> None:
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, final)


def write_bundle(
    directory: str | Path,
    model: Any,
    vecnormalize: Any,
    manifest: dict[str, Any],
    shield: Any = None,
) -> Path:
    """Save ``model`` (+ ``vecnormalize`` statistics, if not None; + a ``shield`` risk model, if
    not None, as :data:`SHIELD`) as a bundle in ``directory``.

    ``manifest`` holds every :data:`REQUIRED` field except ``format``, ``normalize``, ``files``
    and ``num_timesteps``, which are filled in here, as is :data:`MANIFEST_HASH`. Each file is
    written under a temporary name and renamed; the manifest comes last. Returns the directory.
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    (out / MANIFEST).unlink(missing_ok=True)  # a half-replaced bundle must not look complete
    files: dict[str, str] = {}
    tmp_model = out / f".{MODEL}.tmp"
    model.save(tmp_model)
    # SB3 appends ".zip" when the name lacks it
    if not tmp_model.is_file() and tmp_model.with_suffix(".tmp.zip").is_file():
        tmp_model.with_suffix(".tmp.zip").rename(tmp_model)
    _replace_atomically(tmp_model, out / MODEL)
    files[MODEL] = sha256(out / MODEL)
    if vecnormalize is not None:
        tmp_stats = out / f".{VECNORMALIZE}.tmp"
        vecnormalize.save(str(tmp_stats))
        _replace_atomically(tmp_stats, out / VECNORMALIZE)
        files[VECNORMALIZE] = sha256(out / VECNORMALIZE)
    else:
        (out / VECNORMALIZE).unlink(missing_ok=True)
    if shield is not None:
        tmp_shield = out / f".{SHIELD}.tmp.zip"
        shield.save(tmp_shield)
        _replace_atomically(tmp_shield, out / SHIELD)
        files[SHIELD] = sha256(out / SHIELD)
    else:
        (out / SHIELD).unlink(missing_ok=True)
    full = {
        "format": FORMAT,
        **manifest,
        "normalize": vecnormalize is not None,
        "num_timesteps": int(model.num_timesteps),
        "files": files,
    }
    missing = [k for k in REQUIRED if k not in full]
    if missing:
        raise ValueError(f"bundle manifest lacks {missing}")
    full = json.loads(json.dumps(full, default=str))  # hashed as it will be read back
    full[MANIFEST_HASH] = manifest_hash(full)
    tmp_manifest = out / f".{MANIFEST}.tmp"
    tmp_manifest.write_text(json.dumps(full, indent=2))
    _replace_atomically(tmp_manifest, out / MANIFEST)
    return out


def write_bundle_dir(
    parent: Path, name: str, model: Any, vecnormalize: Any, manifest: dict[str, Any]
) -> Path:
    """Write a bundle as ``parent/name`` in one rename (checkpoints): built in a hidden temporary
    directory, then moved into place; an existing ``parent/name`` is replaced."""
    tmp = parent / f".{name}.tmp"
    if tmp.exists():
        shutil.rmtree(tmp)
    write_bundle(tmp, model, vecnormalize, manifest)
    final = parent / name
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    return final


def make_manifest(
    *,
    algo: str,
    designator: str,
    env_id: str,
    env_kwargs: dict[str, Any],
    wrappers: dict[str, Any],
    policy_spaces: Any,
    seed: int | None = None,
    versions: dict[str, str] | None = None,
) -> dict[str, Any]:
    """The manifest fields of a policy trained on ``gym.make(env_id, **env_kwargs)`` through
    ``wrappers`` (``residual`` / ``discrete`` / ``rejection_penalty``); ``policy_spaces`` is
    anything with the policy's ``observation_space`` and ``action_space`` (the training VecEnv)."""
    import gymnasium as gym

    probe = gym.make(env_id, **dict(env_kwargs))
    try:
        env_config = probe.unwrapped.config.to_dict()
        env_action_space = space_dict(probe.unwrapped.action_space)
    finally:
        probe.close()
    return {
        "algo": algo,
        "designator": designator,
        "env_id": env_id,
        "env_kwargs": dict(env_kwargs),
        "env_config": env_config,
        "wrappers": {
            "residual": wrappers.get("residual") or None,
            "discrete": wrappers.get("discrete") or None,
            "rejection_penalty": float(wrappers.get("rejection_penalty") or 0.0),
            **({"polar": dict(wrappers["polar"])} if wrappers.get("polar") else {}),
        },
        "observation_space": space_dict(policy_spaces.observation_space),
        "action_space": space_dict(policy_spaces.action_space),
        "env_action_space": env_action_space,
        "seed": seed,
        "versions": versions or {},
    }


def read_bundle(path: str | Path) -> Bundle:
    """Locate and verify the bundle of ``path`` (its directory, or its ``model.zip``), or read
    an RL Zoo run folder or one of its zips (``agents.zoo.read_zoo_run``).

    Nothing is unpickled here. Raises ``ValueError`` naming the problem in one line: no manifest
    (not a bundle — e.g. a ``model.zip`` copied out of its folder), an unreadable manifest, a
    malformed, missing or unknown field (:func:`check_manifest`), a manifest whose content
    differs from its ``manifest_sha256``, a missing file, a file whose SHA-256 differs from the
    manifest's, statistics present/absent against the manifest's ``normalize``, or a
    ``vecnormalize.pkl`` the manifest does not list; for a Zoo run, what ``read_zoo_run``
    refuses.
    """
    p = Path(path)
    if not p.exists():
        raise ValueError(f"model not found: {p}")
    directory = p if p.is_dir() else p.parent
    if not (directory / MANIFEST).is_file():
        from agents.zoo import find_zoo_run, read_zoo_run

        if find_zoo_run(p) is not None:
            return read_zoo_run(p)
    if p.is_file() and p.name != MODEL:
        raise ValueError(f"{p}: a bundle's model file is named {MODEL}; pass the bundle directory")
    manifest_path = directory / MANIFEST
    if not manifest_path.is_file():
        raise ValueError(
            f"{directory}: no {MANIFEST}, so this is not a complete model bundle (train.py writes "
            f"{MODEL}, {MANIFEST} and, when normalised, {VECNORMALIZE} together; a {MODEL} alone "
            f"cannot say how it was trained)."
        )
    manifest = _read_manifest(manifest_path)
    files = manifest["files"]
    if not manifest["normalize"] and (directory / VECNORMALIZE).exists():
        raise ValueError(
            f"{directory}: {VECNORMALIZE} is there but the manifest does not list it "
            "(normalize=false): statistics of another run? remove it or re-save the bundle"
        )
    if SHIELD not in files and (directory / SHIELD).exists():
        raise ValueError(
            f"{directory}: {SHIELD} is there but the manifest does not list it (no "
            "wrappers.shield): a shield of another bundle? remove it or rebuild the shield"
        )
    for name, digest in files.items():
        f = directory / name
        if not f.is_file():
            raise ValueError(f"{directory}: bundle file {name} is missing (manifest lists it)")
        if sha256(f) != digest:
            raise ValueError(
                f"{f}: content differs from the manifest's SHA-256 (corrupt, or from another run)"
            )
    return Bundle(directory, manifest)


def _read_manifest(manifest_path: Path) -> dict[str, Any]:
    """The parsed manifest, its fields checked (:func:`check_manifest`) and its own hash."""
    try:
        manifest = json.loads(manifest_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{manifest_path}: unreadable manifest ({exc})") from None
    if isinstance(manifest, dict) and manifest.get("format") == "trajext-gym-bundle/1":
        raise ValueError(
            f"{manifest_path}: a trajext-gym-bundle/1 manifest (no {MANIFEST_HASH}, so its own "
            f"content is unverified); this version reads {FORMAT}: re-save the bundle"
        )
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise ValueError(f"{manifest_path}: not a {FORMAT} manifest")
    check_manifest(manifest, str(manifest_path))
    if manifest_hash(manifest) != manifest[MANIFEST_HASH]:
        raise ValueError(
            f"{manifest_path}: content differs from its {MANIFEST_HASH} (the manifest was "
            "edited, or is corrupt)"
        )
    return manifest


# -- manifest schema --------------------------------------------------------------------------

_HEX64 = re.compile(r"[0-9a-f]{64}")
RESIDUAL_KEYS = ("base", "scale")
DISCRETE_KEYS = ("base", "n_directions", "radii", "include_none", "brake")
POLAR_KEYS = ("n_directions", "radii", "mode", "brake_threshold")


def _bad(where: str, field: str, want: str, got: Any) -> ValueError:
    text = json.dumps(got, default=str)
    text = text if len(text) <= 60 else text[:57] + "..."
    return ValueError(f"{where}: manifest field {field} must be {want}, got {text}")


def _is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _is_real(x: Any) -> bool:
    """A finite JSON number (bools excluded)."""
    return _is_int(x) or (isinstance(x, float) and math.isfinite(x))


def _is_name(x: Any) -> bool:
    """A non-empty name usable in file names: no path separator, control character or leading
    dot (designator names end up in ``--video`` file names)."""
    return (
        isinstance(x, str)
        and x != ""
        and not x.startswith(".")
        and not any(c in "/\\" or not c.isprintable() for c in x)
    )


def _check_keys(
    where: str, field: str, value: Any, required: Sequence[str], optional: Sequence[str] = ()
) -> None:
    """``value`` is a mapping with every ``required`` key and no key outside ``optional``."""
    if not isinstance(value, dict):
        raise _bad(where, field, f"a mapping of {sorted({*required, *optional})}", value)
    missing = sorted(set(required) - set(value))
    unknown = sorted(set(value) - set(required) - set(optional))
    if missing:
        raise ValueError(f"{where}: manifest field {field} lacks key(s) {missing}")
    if unknown:
        raise ValueError(
            f"{where}: manifest field {field} has unknown key(s) {unknown} "
            f"(known: {sorted({*required, *optional})})"
        )


def check_manifest(m: dict[str, Any], where: str) -> None:
    """Refuse a manifest whose fields are missing, unknown, or of the wrong type or shape.

    Raises:
        ValueError: one line, naming the field (``where`` first: the manifest's path).
    """
    from agents.learned import ALGORITHMS

    missing = [k for k in (*REQUIRED, MANIFEST_HASH) if k not in m]
    if missing:
        raise ValueError(f"{where}: manifest lacks field(s) {missing}")
    unknown = sorted(set(m) - {*REQUIRED, MANIFEST_HASH})
    if unknown:
        raise ValueError(f"{where}: manifest has unknown field(s) {unknown}")
    if not (isinstance(m[MANIFEST_HASH], str) and _HEX64.fullmatch(m[MANIFEST_HASH])):
        raise _bad(where, MANIFEST_HASH, "a hex SHA-256", m[MANIFEST_HASH])
    if not isinstance(m["algo"], str) or m["algo"] not in ALGORITHMS:
        raise _bad(where, "algo", f"one of {sorted(ALGORITHMS)}", m["algo"])
    if not _is_name(m["designator"]):
        raise _bad(where, "designator", "a name (no '/', no leading '.')", m["designator"])
    if not (isinstance(m["env_id"], str) and m["env_id"]):
        raise _bad(where, "env_id", "an env id", m["env_id"])
    if not isinstance(m["normalize"], bool):
        raise _bad(where, "normalize", "true or false", m["normalize"])
    if not (_is_int(m["num_timesteps"]) and m["num_timesteps"] >= 0):
        raise _bad(where, "num_timesteps", "an int >= 0", m["num_timesteps"])
    if m["seed"] is not None and not _is_int(m["seed"]):
        raise _bad(where, "seed", "an int or null", m["seed"])
    versions = m["versions"]
    if not (isinstance(versions, dict) and all(isinstance(v, str) for v in versions.values())):
        raise _bad(where, "versions", "a mapping of package names to versions", versions)
    for field in ("observation_space", "action_space", "env_action_space"):
        _check_space(where, field, m[field])
    _check_wrappers(where, m["wrappers"], m["action_space"]["type"])
    _check_env(where, m["env_kwargs"], m["env_config"])
    _check_files(where, m["files"], m["normalize"], m["wrappers"].get("shield") is not None)


def _check_space(where: str, field: str, space: Any) -> None:
    """A :func:`space_dict`: ``Discrete`` with ``n >= 1``, or ``Box`` with a shape of ints >= 1
    and ``low <= high`` lists of that many numbers (infinite bounds allowed, NaN not)."""
    if not isinstance(space, dict) or space.get("type") not in ("Box", "Discrete"):
        raise _bad(where, field, 'a space {"type": "Box" or "Discrete", ...}', space)
    if space["type"] == "Discrete":
        _check_keys(where, field, space, ("type", "n"))
        if not (_is_int(space["n"]) and space["n"] >= 1):
            raise _bad(where, f"{field}.n", "an int >= 1", space["n"])
        return
    _check_keys(where, field, space, ("type", "shape", "low", "high"))
    shape = space["shape"]
    if not (isinstance(shape, list) and shape and all(_is_int(d) and d >= 1 for d in shape)):
        raise _bad(where, f"{field}.shape", "a non-empty list of ints >= 1", shape)
    size = math.prod(shape)
    for key in ("low", "high"):
        bound = space[key]
        ok = isinstance(bound, list) and len(bound) == size
        if not (ok and all(_is_int(v) or (isinstance(v, float) and v == v) for v in bound)):
            raise _bad(where, f"{field}.{key}", f"a list of {size} numbers (shape {shape})", bound)
    if any(lo > hi for lo, hi in zip(space["low"], space["high"], strict=True)):
        raise ValueError(f"{where}: manifest field {field} has low > high")


def _check_wrappers(where: str, w: Any, action_type: str) -> None:
    """``{residual, discrete, rejection_penalty, shield?}``: residual null or ``{base?, scale?}``,
    discrete null or ``DiscreteWaypoints`` / ``ResidualWaypointChoice`` settings, penalty >= 0,
    shield (:func:`_check_shield`) only on a grid with a BRAKE index."""
    _check_keys(
        where, "wrappers", w, ("residual", "discrete", "rejection_penalty"), ("shield", "polar")
    )
    residual, discrete, penalty = w["residual"], w["discrete"], w["rejection_penalty"]
    if not (_is_real(penalty) and penalty >= 0):
        raise _bad(where, "wrappers.rejection_penalty", "a number >= 0", penalty)
    if residual is not None:
        _check_keys(where, "wrappers.residual", residual, (), RESIDUAL_KEYS)
        if not residual or not _is_name(residual.get("base", "pursuit")):
            raise _bad(where, "wrappers.residual", "null or {base: NAME, scale: S}", residual)
        scale = residual.get("scale", 0.5)
        if not (_is_real(scale) and scale > 0):
            raise _bad(where, "wrappers.residual.scale", "a number > 0", scale)
    if discrete is not None:
        _check_keys(where, "wrappers.discrete", discrete, (), DISCRETE_KEYS)
        radii = discrete.get("radii", [1.0])
        checks = {
            "base": _is_name(discrete.get("base", "pursuit")),
            "n_directions": _is_int(discrete.get("n_directions", 1)),
            "radii": isinstance(radii, list) and radii and all(_is_real(r) for r in radii),
            "include_none": isinstance(discrete.get("include_none", True), bool),
            "brake": isinstance(discrete.get("brake", False), bool),
        }
        bad = [k for k, ok in checks.items() if not ok]
        if not discrete or bad:
            key = f"wrappers.discrete{'.' + bad[0] if bad else ''}"
            raise _bad(where, key, "DiscreteWaypoints settings of their types", discrete)
        if "brake" in discrete and "base" in discrete:
            raise ValueError(f"{where}: manifest field wrappers.discrete: brake needs no base")
    if residual is not None and discrete is not None:
        raise ValueError(f"{where}: manifest wrappers.residual and .discrete exclude each other")
    if (discrete is not None) != (action_type == "Discrete"):
        raise ValueError(
            f"{where}: manifest action_space is {action_type} but wrappers.discrete is "
            f"{'set' if discrete is not None else 'null'} (a grid policy acts in Discrete)"
        )
    if w.get("shield") is not None:
        _check_shield(where, w["shield"], discrete, w.get("polar"))
    if "polar" in w:
        _check_polar(where, w["polar"], residual is not None or discrete is not None, action_type)


def _check_polar(where: str, polar: Any, other: bool, action_type: str) -> None:
    """``{n_directions?, radii?, mode?, brake_threshold?}`` of ``trajext_gym.envs.PolarWaypoints``, alone, in a Box."""
    _check_keys(where, "wrappers.polar", polar, (), POLAR_KEYS)
    radii = polar.get("radii", [1.0])
    if not _is_int(polar.get("n_directions", 2)):
        raise _bad(where, "wrappers.polar.n_directions", "an int", polar["n_directions"])
    if not (isinstance(radii, list) and radii and all(_is_real(r) for r in radii)):
        raise _bad(where, "wrappers.polar.radii", "a non-empty list of numbers", radii)
    threshold = polar.get("brake_threshold", 0.0)
    if not (_is_real(threshold) and -1.0 <= threshold < 1.0):
        raise _bad(where, "wrappers.polar.brake_threshold", "a number in [-1, 1)", threshold)
    if polar.get("mode", "scaled") not in ("scaled", "nearest"):
        raise _bad(where, "wrappers.polar.mode", "scaled or nearest", polar["mode"])
    if other:
        raise ValueError(f"{where}: manifest wrappers.polar excludes .residual and .discrete")
    if action_type != "Box":
        raise ValueError(f"{where}: manifest wrappers.polar needs a Box action_space")


SHIELD_KEYS = ("threshold", "lookahead", "episodes", "base")


def _check_shield(where: str, shield: Any, discrete: Any, polar: Any) -> None:
    """``{threshold in (0, 1), lookahead >= 1, episodes >= 1, base: the shielded bundle's content
    hash}``, on a policy with a BRAKE of its own (the shield's action): a grid with ``brake:
    true`` or a ``polar`` action."""
    _check_keys(where, "wrappers.shield", shield, SHIELD_KEYS)
    threshold, lookahead, episodes = shield["threshold"], shield["lookahead"], shield["episodes"]
    if not (_is_real(threshold) and 0 < threshold < 1):
        raise _bad(where, "wrappers.shield.threshold", "a number in (0, 1)", threshold)
    for key, value in (("lookahead", lookahead), ("episodes", episodes)):
        if not (_is_int(value) and value >= 1):
            raise _bad(where, f"wrappers.shield.{key}", "an int >= 1", value)
    if not (isinstance(shield["base"], str) and _HEX64.fullmatch(shield["base"])):
        raise _bad(where, "wrappers.shield.base", "a hex SHA-256", shield["base"])
    if polar is None and (discrete is None or discrete.get("brake") is not True):
        raise ValueError(
            f"{where}: manifest wrappers.shield needs wrappers.discrete.brake: true or "
            "wrappers.polar"
        )


def _check_env(where: str, env_kwargs: Any, env_config: Any) -> None:
    """``env_config`` has exactly the ``LeaderFollowConfig`` fields (``world`` the
    ``WorldConfig`` ones, ``reward`` the ``RewardWeights`` ones); ``env_kwargs`` are keyword
    arguments ``LeaderFollowConfig.from_kwargs`` accepts."""
    from dataclasses import fields

    from trajext_gym.envs.config import LeaderFollowConfig, RewardWeights, WorldConfig

    _check_keys(where, "env_config", env_config, LeaderFollowConfig.field_names())
    world = [f.name for f in fields(WorldConfig)]
    _check_keys(where, "env_config.world", env_config["world"], world)
    reward = [f.name for f in fields(RewardWeights)]
    _check_keys(where, "env_config.reward", env_config["reward"], reward)
    if not isinstance(env_kwargs, dict):
        raise _bad(where, "env_kwargs", "a mapping of gymnasium.make keyword arguments", env_kwargs)
    try:
        LeaderFollowConfig.from_kwargs(**{"level": env_config["level"], **env_kwargs})
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{where}: manifest field env_kwargs is not valid ({exc})") from None


def _check_files(where: str, files: Any, normalize: bool, shield: bool = False) -> None:
    """``{model.zip: SHA-256}``, plus ``vecnormalize.pkl`` exactly when ``normalize`` and
    ``shield.zip`` exactly when the wrappers have a ``shield``."""
    expected = [MODEL, *([VECNORMALIZE] if normalize else []), *([SHIELD] if shield else [])]
    if not isinstance(files, dict) or sorted(files) != sorted(expected):
        listed = sorted(files) if isinstance(files, dict) else files
        raise _bad(
            where, "files", f"the SHA-256 of {expected} (normalize={normalize}, shield={shield})",
            listed,
        )  # fmt: skip
    for name, digest in files.items():
        if not (isinstance(digest, str) and _HEX64.fullmatch(digest)):
            raise _bad(where, f"files.{name}", "a hex SHA-256", digest)


REWARD_FIELDS: tuple[str, ...] = ("reward", "track_sigma")
"""``LeaderFollowConfig`` fields that enter only the reward (the weights and the tracking
term's width): a training preset may shape them; evaluation uses the env's."""


def check_env_matches(bundle: Bundle, env: Any) -> list[str]:
    """Refuse an env the policy was not trained for; return the world fields that differ.

    The observation and action spaces must equal the manifest's, and every robot, trajectory,
    sensing and action setting (``LeaderFollowConfig`` fields except ``level``, ``world`` and
    the reward-only :data:`REWARD_FIELDS`, plus :data:`ROBOT_WORLD_FIELDS`) must equal the
    training env's. The reward may differ (training-only shaping: the policy sees and does the
    same). Obstacles and the leader's behaviour may differ (a transfer); their differing field
    names are returned.

    Raises:
        ValueError: spaces or robot settings differ, naming them.
    """
    m = bundle.manifest
    base = env.unwrapped
    # the policy sees the env's observation; a discrete or residual policy acts in the env's box
    if space_dict(base.observation_space) != m["observation_space"]:
        raise ValueError(
            f"{bundle.directory}: observation space {m['observation_space']['shape']} of the "
            f"model differs from the env's {list(base.observation_space.shape)}"
        )
    if space_dict(base.action_space) != m["env_action_space"]:
        raise ValueError(
            f"{bundle.directory}: the model acts in {m['env_action_space']}, the env in "
            f"{space_dict(base.action_space)}"
        )
    config = getattr(base, "config", None)
    if config is None:
        raise ValueError(f"{type(base).__name__}: not a TrajExt environment (no config)")
    now = config.to_dict()
    then = m["env_config"]
    own = [k for k in now if k not in ("level", "world", *REWARD_FIELDS)]
    differ = [k for k in own if _norm(now[k]) != _norm(then.get(k))]
    differ += [
        k for k in ROBOT_WORLD_FIELDS if _norm(now["world"][k]) != _norm(then["world"].get(k))
    ]
    if differ:
        pairs = ", ".join(
            f"{k}: trained {then.get(k, then['world'].get(k))!r}, env {now.get(k, now['world'].get(k))!r}"
            for k in differ
        )
        raise ValueError(f"{bundle.directory}: env settings differ from training ({pairs})")
    return sorted(k for k in now["world"] if _norm(now["world"][k]) != _norm(then["world"].get(k)))


def _norm(value: Any) -> Any:
    """JSON round-trip form, so tuples and lists compare equal."""
    return json.loads(json.dumps(value, default=str))
