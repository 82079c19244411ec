"""A learned shield for a policy with a BRAKE of its own: brake where the policy's own episodes say
contact with the leader is near.

A MaskablePPO policy over the waypoint grid with a BRAKE of its own (``maskable_ppo_brake``)
follows the leader closely and runs into it more often than pursuit. Restored from snapshots,
most of its collisions turn out to be decided one decision before the contact: it brakes at the
last decision, when that is too late, and braking one decision earlier avoids the contact (the
measurement is in ``docs/results/README.md``). The risk of a contact within two decisions is
predictable from the observation, so this module learns it and lets it override the policy, as
Recovery RL's safety critic (Thananjeyan et al., 2021) hands control to a recovery action:

1. **labels**: episodes of the bundle's own designator (reset seeds :func:`shield_seed`); each
   decision is labelled 1 when a collision follows within ``lookahead`` decisions
   (``agents.safety_critic.collect_risk_labels``);
2. **fit**: an MLP classifier ``observation → P(contact soon)``
   (``agents.safety_critic.RiskModel``, ``fit_risk``);
3. **act**: the result is a new model bundle, the base bundle's files plus ``shield.zip`` and a
   manifest whose ``wrappers.shield`` holds the threshold, the lookahead, the number of labelled
   episodes and the base bundle's content hash. ``agents.learned.load_policy`` loads it as one
   designator that takes BRAKE when the predicted risk exceeds the threshold and asks the policy
   otherwise: two networks, no heuristic at decision time. BRAKE is the grid's BRAKE index
   (``trajext_gym.envs.DiscreteWaypoints(brake=True)``, MaskablePPO) or the brake of the
   continuous ``trajext_gym.envs.PolarWaypoints`` action (PPO, SAC): the same env action.

Command line (checks every input before it plays an episode)::

    python -m agents.shield --model models/LeaderFollow-v0/maskable_ppo_brake_seed0 \\
        --out runs/shield_seed0 --seed 0

The defaults (2,000 episodes, lookahead 3, threshold 0.015) were chosen on validation episodes
(``evaluate.py --seed 5``) for the committed ``maskable_ppo_brake`` models; a risk model fitted
on a few thousand positives is a ranking more than a calibrated probability, so the threshold
is low. ``OUT`` must be new or empty; with ``--overwrite`` it may hold a bundle this module wrote, whose
files are replaced. ``OUT/shield.json`` records the labels, the fit and the wall time.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "SETTINGS",
    "SHIELD_SEED_BASE",
    "ShieldArgs",
    "build_shield",
    "check_settings",
    "fit_shield",
    "main",
    "shield_seed",
]

SHIELD_SEED_BASE = 8 * 10**5
"""Labelling episode i of shield seed s is reset with ``8·10^5 + s·10^4 + i`` (``i < 10^4``):
disjoint from the training (``seed + rank``), EvalCallback (``5·10^5 + s·10^3``), demonstration
(``7·10^5 + s·10^3``) and evaluation (``10^6 + s·10^4``) seeds for ``0 <= s < 10``."""

REPORT = "shield.json"


def shield_seed(seed: int, episode: int) -> int:
    """Reset seed of labelling episode ``episode`` of shield seed ``seed`` (:data:`SHIELD_SEED_BASE`)."""
    if not 0 <= seed < 10:
        raise ValueError(f"--seed must be in [0, 10), got {seed}")
    if not 0 <= episode < 10**4:
        raise ValueError(f"at most 10**4 labelling episodes, got episode {episode}")
    return SHIELD_SEED_BASE + seed * 10**4 + episode


@dataclass
class ShieldArgs:
    """Arguments of ``python -m agents.shield`` (validated on construction)."""

    model: str | None = field(
        default=None, metadata={"help": "bundle of a discrete policy with brake: true (required)"}
    )
    out: str | None = field(default=None, metadata={"help": "output bundle directory (required)"})
    seed: int = field(default=0, metadata={"help": "labelling episodes and weight init (0-9)"})
    episodes: int = field(default=2000, metadata={"help": "episodes of the policy to label"})
    lookahead: int = field(default=3, metadata={"help": "label: contact within this many steps"})
    threshold: float = field(default=0.015, metadata={"help": "brake when the risk exceeds it"})
    epochs: int = field(default=25, metadata={"help": "training epochs of the risk model"})
    name: str | None = field(default=None, metadata={"help": "designator name (MODEL's + _shield)"})
    overwrite: bool = field(default=False, metadata={"help": "replace a shield bundle in OUT"})

    def __post_init__(self) -> None:
        for flag, value in (("--model", self.model), ("--out", self.out)):
            if not value:
                raise ValueError(f"{flag} is required")
        shield_seed(self.seed, 0)
        if not 1 <= self.episodes <= 10**4:
            raise ValueError(f"--episodes must be in [1, 10**4], got {self.episodes}")
        if self.lookahead < 1:
            raise ValueError(f"--lookahead must be >= 1, got {self.lookahead}")
        if not 0.0 < self.threshold < 1.0:
            raise ValueError(f"--threshold must be in (0, 1), got {self.threshold}")
        if self.epochs < 1:
            raise ValueError(f"--epochs must be >= 1, got {self.epochs}")
        if self.name is not None and (not self.name or "/" in self.name or self.name[0] == "."):
            raise ValueError(f"--name must be a name (no '/', no leading '.'), got {self.name!r}")


SETTINGS = ("episodes", "lookahead", "threshold", "epochs")
"""The keys of a ``train.py`` preset's ``shield:`` block (the :class:`ShieldArgs` fields of the
same names; the run's ``--seed`` is the shield's)."""


def check_settings(where: str, settings: Any) -> dict[str, Any]:
    """A preset's ``shield:`` block, checked as :class:`ShieldArgs` checks its flags; returns
    the settings with every default filled in. One-line ``ValueError`` naming ``where``."""
    if not isinstance(settings, dict):
        raise ValueError(f"{where}: shield must be a mapping of {list(SETTINGS)}, got {settings!r}")
    unknown = sorted(set(settings) - set(SETTINGS))
    if unknown:
        raise ValueError(f"{where}: unknown shield key(s) {unknown}; known {list(SETTINGS)}")
    types = {"episodes": int, "lookahead": int, "threshold": float, "epochs": int}
    for key, value in settings.items():
        ok = isinstance(value, (int, float)) if types[key] is float else isinstance(value, int)
        if isinstance(value, bool) or not ok:
            raise ValueError(
                f"{where}: shield.{key} must be a {types[key].__name__}, got {value!r}"
            )
    try:
        args = ShieldArgs(model="-", out="-", **settings)
    except ValueError as exc:
        raise ValueError(f"{where}: shield: {exc}".replace("--", "")) from None
    return {key: getattr(args, key) for key in SETTINGS}


def _check_out(out: Path, overwrite: bool) -> None:
    """``out`` is new or empty, or (with ``overwrite``) holds a shield bundle and nothing else."""
    from agents.bundle import MANIFEST, MODEL, SHIELD, VECNORMALIZE
    from agents.runs import check_writable

    check_writable(out)
    if not out.exists() or not any(out.iterdir()):
        return
    if not overwrite:
        raise ValueError(f"--out {out} is not empty; pass --overwrite to replace a shield there")
    ours = {MANIFEST, MODEL, SHIELD, VECNORMALIZE, REPORT}
    others = sorted(p.name for p in out.iterdir() if p.name not in ours)
    try:
        shielded = json.loads((out / MANIFEST).read_text())["wrappers"].get("shield") is not None
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        shielded = False
    if others or not shielded:
        why = f"it holds {others}" if others else "it holds no shield bundle"
        raise ValueError(f"--overwrite: {out} is left alone, {why}")


def _base_designator(model: str | Path) -> tuple[Any, Any, Any]:
    """The base bundle, an env made as it was trained, and its designator; refuses a bundle
    without a BRAKE index or that already has a shield."""
    import gymnasium as gym

    import trajext_gym  # noqa: F401  (registers the ids)
    from agents.bundle import read_bundle
    from agents.learned import load_policy

    bundle = read_bundle(model)
    wrappers = bundle.manifest["wrappers"]
    if wrappers.get("shield") is not None:
        raise ValueError(f"--model {model} already has a shield")
    if (wrappers.get("discrete") or {}).get("brake") is not True and not wrappers.get("polar"):
        raise ValueError(
            f"--model {model} has no BRAKE of its own (the shield's action): it needs a "
            "discrete grid with brake: true or a polar action"
        )
    env = gym.make(bundle.manifest["env_id"], **bundle.manifest["env_kwargs"])
    return bundle, env, load_policy(bundle.location, env)


def build_shield(args: ShieldArgs) -> dict[str, Any]:
    """``python -m agents.shield``: check ``--out``, then :func:`fit_shield`."""
    out = Path(str(args.out))
    _check_out(out, args.overwrite)
    settings = {key: getattr(args, key) for key in SETTINGS}
    return fit_shield(str(args.model), out, seed=args.seed, name=args.name, **settings)


def fit_shield(
    model: str | Path,
    out: Path,
    *,
    seed: int,
    episodes: int,
    lookahead: int,
    threshold: float,
    epochs: int,
    name: str | None = None,
) -> dict[str, Any]:
    """Label, fit and write the shielded bundle of the module docstring into ``out`` (its files
    are replaced); returns the report, also written to ``out/shield.json``."""
    from agents.bundle import write_bundle
    from agents.cli import package_versions

    bundle, env, base = _base_designator(model)
    try:
        data, risk, history, wall = _label_and_fit(env, base, seed, episodes, lookahead, epochs)
    finally:
        env.close()
    manifest = _shield_manifest(bundle, name, threshold, lookahead, episodes)
    write_bundle(out, base.model, base.vecnormalize, manifest, shield=risk)
    report = {
        "base": str(bundle.location),
        "base_content_hash": bundle.content_hash,
        "labelled_decisions": len(data),
        "positives": int(data.labels.sum()),
        "validation_auc": history["validation_auc"],
        "wall_time_s": wall,
        "versions": package_versions("gymnasium", "stable_baselines3", "torch"),
        "settings": {
            "seed": seed,
            "episodes": episodes,
            "lookahead": lookahead,
            "threshold": threshold,
            "epochs": epochs,
        },
        "history": history,
    }
    (out / REPORT).write_text(json.dumps(report, indent=2, default=float))
    return report


def _label_and_fit(
    env: Any, base: Any, seed: int, episodes: int, lookahead: int, epochs: int
) -> tuple[Any, Any, dict[str, Any], float]:
    """Stages 1-2 of the module docstring, on one thread: the labels, the fitted risk model, its
    fit history and the wall time [s] of both."""
    import numpy as np
    import torch as th

    from agents.safety_critic import RiskLabels, RiskModel, collect_risk_labels, fit_risk

    threads = th.get_num_threads()
    th.set_num_threads(1)
    try:
        start = time.perf_counter()
        parts = [
            collect_risk_labels(
                env, base, episodes=1, seed0=shield_seed(seed, i), lookahead=lookahead
            )
            for i in range(episodes)
        ]
        data = RiskLabels(
            np.concatenate([p.obs for p in parts]), np.concatenate([p.labels for p in parts])
        )
        risk = RiskModel(env.observation_space, seed=seed)
        history = fit_risk(risk, data, epochs=epochs, seed=seed)
        return data, risk, history, time.perf_counter() - start
    finally:
        th.set_num_threads(threads)


def _shield_manifest(
    bundle: Any, name: str | None, threshold: float, lookahead: int, episodes: int
) -> dict[str, Any]:
    """The shielded bundle's manifest fields: the base's, renamed, with ``wrappers.shield``."""
    m = bundle.manifest
    manifest = {k: v for k, v in m.items() if k not in ("format", "normalize", "num_timesteps",
                                                        "files", "manifest_sha256")}  # fmt: skip
    manifest["designator"] = name or f"{m['designator']}_shield"
    manifest["wrappers"] = {
        **m["wrappers"],
        "shield": {
            "threshold": threshold,
            "lookahead": lookahead,
            "episodes": episodes,
            "base": bundle.content_hash,
        },
    }
    return manifest


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (see the module docstring)."""
    from agents.cli import parse_args

    args = parse_args(ShieldArgs, __doc__.splitlines()[0], argv)
    report = build_shield(args)
    keys = ("labelled_decisions", "positives", "validation_auc", "wall_time_s")
    print(json.dumps({k: report[k] for k in keys}))
    return 0


if __name__ == "__main__":
    from agents.cli import run_main

    sys.exit(run_main(main))
