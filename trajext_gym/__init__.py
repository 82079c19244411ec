"""trajext-gym: a policy designates the waypoints of an iteratively extended trajectory.

``import trajext_gym`` registers the Gymnasium environments (string entry points, so they also
exist in subprocess workers and under ``gymnasium.make("trajext_gym:TrajExt/...")``):

======================================  =====  ==================
id                                      level  max_episode_steps
======================================  =====  ==================
``TrajExt/LeaderFollowOpen-v0``         0      200
``TrajExt/LeaderFollow-v0``             1      200
``TrajExt/LeaderFollowCluttered-v0``    2      200
======================================  =====  ==================

Each id also has a ``vector_entry_point``: ``gymnasium.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point")`` builds the native batched
:class:`~trajext_gym.envs.vector.LeaderFollowVectorEnv` (``make_vec`` without a mode picks it
too); ``"sync"``/``"async"`` wrap N single envs as usual.

Layering: ``trajext_gym.core`` must not import gymnasium, and importing it runs this file. So the
registration runs at once only if gymnasium is already imported; otherwise a one-shot import hook
registers the ids right after gymnasium's own import finishes. Either way ``import trajext_gym``
followed (or preceded) by ``import gymnasium`` has the ids registered, while
``import trajext_gym.core`` alone never pulls gymnasium in.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import os
import sys
from types import ModuleType
from typing import Any

__version__ = "0.2.0"

if "numba" not in sys.modules:  # numba reads it at import (trajext_gym._platform says why)
    os.environ.setdefault("NUMBA_DISABLE_INTEL_SVML", "1")

ENV_IDS: dict[str, int] = {
    "TrajExt/LeaderFollowOpen-v0": 0,
    "TrajExt/LeaderFollow-v0": 1,
    "TrajExt/LeaderFollowCluttered-v0": 2,
}
"""Registered environment id → obstacle level."""

MAX_EPISODE_STEPS = 200
"""Time limit of every registered id, in steps (of ``dt`` = 2 s by default: 400 s)."""

_ENTRY_POINT = "trajext_gym.envs.leader_follow:LeaderFollowEnv"
_VECTOR_ENTRY_POINT = "trajext_gym.envs.vector:LeaderFollowVectorEnv"


def register_envs() -> None:
    """Register the ids with gymnasium (idempotent). Imports gymnasium."""
    from gymnasium.envs.registration import register, registry

    for env_id, level in ENV_IDS.items():
        if env_id in registry:
            continue
        register(
            id=env_id,
            entry_point=_ENTRY_POINT,
            vector_entry_point=_VECTOR_ENTRY_POINT,
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs={"level": level},
        )


class _RegisterAfterGymnasium(importlib.abc.MetaPathFinder):
    """One-shot meta-path finder: runs :func:`register_envs` once gymnasium has been imported."""

    def find_spec(
        self, fullname: str, path: Any = None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname != "gymnasium":
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        loader = None if spec is None else spec.loader
        if spec is None or loader is None or not hasattr(loader, "exec_module"):
            return spec
        original_exec = loader.exec_module

        def exec_module(module: ModuleType) -> None:
            original_exec(module)
            register_envs()

        loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


if "gymnasium" in sys.modules:
    register_envs()
elif not any(isinstance(f, _RegisterAfterGymnasium) for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterAfterGymnasium())
