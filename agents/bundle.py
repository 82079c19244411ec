"""Model bundles: one self-describing unit per trained policy (final, best, each checkpoint).

A bundle is a directory holding

* ``model.zip`` — the Stable-Baselines3 model (weights and optimiser state);
* ``vecnormalize.pkl`` — the ``VecNormalize`` statistics, present exactly when the run normalised
  observations;
* ``manifest.json`` — what the policy is: the algorithm, the designator name, the env id and the
  keyword arguments it was trained with, the training-time wrappers (residual base, discrete
  waypoint grid, rejection penalty), the observation/action spaces, the step count of the weights,
  package versions, and the SHA-256 of every other file of the bundle.

``train.py`` writes ``OUT/`` (final), ``OUT/best/`` (EvalCallback's best) and
``OUT/checkpoints/step_<N>/`` as bundles. The manifest is written last and every file is written
to a temporary name first and then renamed, so an interrupted save leaves a bundle whose manifest
is missing or whose hashes do not match: :func:`read_bundle` refuses it, and ``--resume`` skips it.

An RL Baselines3 Zoo run folder (``rl_zoo3.train``'s ``<log>/<algo>/<env>_<n>/``, or one of its
model zips) is read as a bundle too: :func:`read_bundle` hands it to ``agents.zoo.read_zoo_run``,
which builds the manifest from the run's ``config.yml`` and ``args.yml`` (designator
``zoo_<algo>``; its ``env_wrapper`` residual is re-applied in evaluation).

**A bundle is code**: SB3 zips and ``vecnormalize.pkl`` are unpickled on load. :func:`read_bundle`
checks the manifest's hashes before anything is unpickled, which catches corrupt and mixed-up
files, not malice: load bundles only from a trusted source. A Zoo run has no hashes to check.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "FORMAT",
    "MANIFEST",
    "MODEL",
    "VECNORMALIZE",
    "Bundle",
    "check_env_matches",
    "make_manifest",
    "read_bundle",
    "space_dict",
    "write_bundle",
]

FORMAT = "trajext-gym-bundle/1"
MANIFEST = "manifest.json"
MODEL = "model.zip"
VECNORMALIZE = "vecnormalize.pkl"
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
)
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
    def location(self) -> Path:
        """The path to pass to :func:`read_bundle` (or ``load_policy``) for this same bundle."""
        return self.source or self.directory

    @property
    def name(self) -> str:
        """The designator name the benchmark reports (``manifest["designator"]``)."""
        return str(self.manifest["designator"])


def _replace_atomically(tmp: Path, final: Path) -> None:
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, final)


def write_bundle(
    directory: str | Path, model: Any, vecnormalize: Any, manifest: dict[str, Any]
) -> Path:
    """Save ``model`` (+ ``vecnormalize`` statistics, if not None) as a bundle in ``directory``.

    ``manifest`` holds every :data:`REQUIRED` field except ``format``, ``normalize``, ``files``
    and ``num_timesteps``, which are filled in here. Each file is written under a temporary name
    and renamed; the manifest comes last. Returns the directory.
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
    tmp_manifest = out / f".{MANIFEST}.tmp"
    tmp_manifest.write_text(json.dumps(full, indent=2, default=str))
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

    Nothing is unpickled here. Raises ``ValueError`` naming the problem: no manifest (not a
    bundle — e.g. a ``model.zip`` copied out of its folder), an unreadable or incomplete
    manifest, a missing file, a file whose SHA-256 differs from the manifest's, or statistics
    present/absent against the manifest's ``normalize``; for a Zoo run, what
    ``read_zoo_run`` refuses.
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
    try:
        manifest = json.loads(manifest_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{manifest_path}: unreadable manifest ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise ValueError(f"{manifest_path}: not a {FORMAT} manifest")
    missing = [k for k in REQUIRED if k not in manifest]
    if missing:
        raise ValueError(f"{manifest_path}: manifest lacks field(s) {missing}")
    files = manifest["files"]
    if not isinstance(files, dict) or MODEL not in files:
        raise ValueError(f"{manifest_path}: manifest lists no {MODEL}")
    if bool(manifest["normalize"]) != (VECNORMALIZE in files):
        raise ValueError(
            f"{manifest_path}: normalize={manifest['normalize']} but {VECNORMALIZE} is "
            f"{'not ' if VECNORMALIZE not in files else ''}listed"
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
