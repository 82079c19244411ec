"""The compiled kernels compute exactly what their Python source says.

Every hot path is a numba kernel (``trajext_gym/_jit.py``: no fastmath, so no reassociation or
fused multiply-add contraction). With ``NUMBA_DISABLE_JIT=1`` numba runs the same functions as
plain Python; an env rollout must then give the very same bytes. This pins the determinism
claim to the source code rather than to one compiler's output: a kernel compiled with a
flag that changes its arithmetic (or a Python fallback that drifts from it) fails here.
"""

from __future__ import annotations

import os
import subprocess
import sys

_SCRIPT = r"""
import hashlib
import numpy as np
import gymnasium as gym
import trajext_gym  # noqa: F401

h = hashlib.sha256()
for env_id in ["TrajExt/LeaderFollow-v0", "TrajExt/LeaderFollowCluttered-v0"]:
    env = gym.make(env_id)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(120):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        h.update(obs.tobytes())
        h.update(np.float64(r).tobytes())
        h.update(repr(sorted(info["rewards"].items())).encode())
        if term or trunc:
            obs, _ = env.reset()
    batch = env.unwrapped.check_waypoints(rng.uniform(-1, 1, (16, 2)))
    h.update(np.asarray(batch.ok).tobytes())
    h.update(repr([batch.violations(i) for i in range(16)]).encode())
print(h.hexdigest())
"""


def _fingerprint(disable_jit: bool) -> str:
    env = dict(os.environ)
    env.pop("NUMBA_DISABLE_JIT", None)
    if disable_jit:
        env["NUMBA_DISABLE_JIT"] = "1"
    out = subprocess.run(
        [sys.executable, "-c", _SCRIPT],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    return out.stdout.strip()


def test_compiled_rollout_equals_pure_python_rollout_bit_for_bit() -> None:
    compiled = _fingerprint(disable_jit=False)
    python = _fingerprint(disable_jit=True)
    assert len(compiled) == 64
    assert compiled == python
