"""Golden episodes: the env's transitions, bit for bit, against recorded digests, so that a
rewrite of the step (compiled stages, array state) can show it changed nothing, and so that
``make test-portable`` can show that the BLAS kernel and numpy's CPU dispatch change nothing.
The digests were recorded on 2026-12-24 (the episodes of version 0.2.0, extension maps computed
exactly); the earlier ones, recorded on 2026-12-20 (commit 62a8118), matched the code up to that
change.

Each case plays whole episodes of one id and config under one designator and hashes, step by
step, the observation, the reward (float64), ``terminated``/``truncated`` and the info entries
that describe the step (acceptance, violation mask, stop/coast flags, state, collision, leader
flags, distance, cost, reward terms, waypoint). ``random`` covers rejections, voluntary stops
and coasting; ``pursuit`` covers long accepted runs, yielding and replanning leaders;
``feasible_search``, ``planner`` and ``oracle`` cover the what-if queries and snapshots the
searching designators make their decisions with (and their own arithmetic).

Regenerate the digests (only for an intended change of the episodes, with a CHANGELOG entry):
``python tests/envs/test_env_golden.py --write``.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import trajext_gym  # noqa: F401  (registers the ids)
from agents import make_designator

DATA = Path(__file__).resolve().parent / "data" / "golden_episodes.json"
EPISODES = 3

#: (case name, env id, config overrides, designator)
CASES: list[tuple[str, str, dict[str, Any], str]] = [
    ("open-random", "TrajExt/LeaderFollowOpen-v0", {}, "random"),
    ("open-pursuit", "TrajExt/LeaderFollowOpen-v0", {}, "pursuit"),
    ("default-random", "TrajExt/LeaderFollow-v0", {}, "random"),
    ("default-pursuit", "TrajExt/LeaderFollow-v0", {}, "pursuit"),
    ("cluttered-random", "TrajExt/LeaderFollowCluttered-v0", {}, "random"),
    ("cluttered-pursuit", "TrajExt/LeaderFollowCluttered-v0", {}, "pursuit"),
    ("stop-action-random", "TrajExt/LeaderFollow-v0", {"stop_action": True}, "random"),
    ("stop-action-pursuit", "TrajExt/LeaderFollow-v0", {"stop_action": True}, "pursuit"),
    ("m3-random", "TrajExt/LeaderFollow-v0", {"m": 3}, "random"),
    ("m3-pursuit", "TrajExt/LeaderFollow-v0", {"m": 3}, "pursuit"),
    (
        "no-collision-check-random",
        "TrajExt/LeaderFollowCluttered-v0",
        {"collision_check": False},
        "random",
    ),
    (
        "no-collision-check-pursuit",
        "TrajExt/LeaderFollowCluttered-v0",
        {"collision_check": False},
        "pursuit",
    ),
    ("min-jerk-pursuit", "TrajExt/LeaderFollow-v0", {"objective": "min-jerk"}, "pursuit"),
    (
        "n7-m3-min-acceleration-random",
        "TrajExt/LeaderFollow-v0",
        {"n": 7, "m": 3, "objective": "min-acceleration"},
        "random",
    ),
    ("default-feasible-search", "TrajExt/LeaderFollow-v0", {}, "feasible_search"),
    ("cluttered-feasible-search", "TrajExt/LeaderFollowCluttered-v0", {}, "feasible_search"),
    ("default-planner", "TrajExt/LeaderFollow-v0", {}, "planner"),
    ("default-oracle", "TrajExt/LeaderFollow-v0", {}, "oracle"),
]

#: steps per episode of the cases whose designator searches (snapshots and what-if queries):
#: long enough to cover their rollouts, short enough for every run of the suite
STEP_CAP: dict[str, int] = {"default-planner": 30, "default-oracle": 30}

_INFO_KEYS = (
    "t",
    "accepted",
    "restriction_failed",
    "violation_mask",
    "voluntary_stop",
    "coasting",
    "stopped",
    "state",
    "collision",
    "collision_with",
    "leader_lost",
    "leader_visible",
    "distance_to_leader",
    "distance_error",
    "cost",
    "waypoint",
    "is_success",
)


def _feed(h: Any, value: Any) -> None:
    """Hash ``value`` with its type (a bool that became ``numpy.bool_`` changes the digest)."""
    h.update(type(value).__name__.encode())
    if isinstance(value, np.ndarray):
        h.update(value.dtype.str.encode() + str(value.shape).encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, (bool, np.bool_)):
        h.update(b"T" if value else b"F")
    elif isinstance(value, (float, np.floating)):
        h.update(np.float64(value).tobytes())
    elif isinstance(value, (int, np.integer)):
        h.update(int(value).to_bytes(8, "little", signed=True))
    elif isinstance(value, str):
        h.update(value.encode() + b"\0")
    elif isinstance(value, dict):
        for k in sorted(value):
            h.update(k.encode())
            _feed(h, value[k])
    else:
        raise TypeError(f"cannot hash {type(value).__name__}")


def digest(
    env_id: str, overrides: dict[str, Any], designator: str, cap: int | None = None
) -> dict[str, Any]:
    """The case's digest and counts (steps, accepted, rejected, stops, coasting, collisions),
    each episode cut after ``cap`` steps if given."""
    env = gym.make(env_id, **overrides)
    d = make_designator(designator, env, seed=11)
    h = hashlib.sha256()
    counts = dict.fromkeys(("steps", "accepted", "rejected", "stops", "coasting", "collisions"), 0)
    for ep in range(EPISODES):
        obs, info = env.reset(seed=2000 + ep)
        d.reset(seed=ep)
        _feed(h, obs)
        _feed(h, {k: info[k] for k in _INFO_KEYS})
        done, t = False, 0
        while not done:
            obs, reward, terminated, truncated, info = env.step(d.act(obs, env))
            for value in (obs, float(reward), bool(terminated), bool(truncated)):
                _feed(h, value)
            _feed(h, {k: info[k] for k in _INFO_KEYS})
            _feed(h, info["rewards"])
            counts["steps"] += 1
            t += 1
            done = terminated or truncated or t == cap
            counts["accepted"] += bool(info["accepted"])
            counts["rejected"] += bool(info["restriction_failed"])
            counts["stops"] += bool(info["voluntary_stop"])
            counts["coasting"] += bool(info["coasting"])
            counts["collisions"] += bool(info["collision"])
    env.close()
    return {"sha256": h.hexdigest(), **counts}


@pytest.fixture(scope="module")
def golden() -> dict[str, Any]:
    return json.loads(DATA.read_text())


@pytest.mark.parametrize(
    ("name", "env_id", "overrides", "designator"), CASES, ids=[c[0] for c in CASES]
)
def test_episodes_match_the_recorded_digests(
    golden: dict[str, Any], name: str, env_id: str, overrides: dict[str, Any], designator: str
) -> None:
    assert digest(env_id, overrides, designator, STEP_CAP.get(name)) == golden[name]


def test_the_cases_exercise_what_they_are_for(golden: dict[str, Any]) -> None:
    """The recorded episodes contain rejections, stops, acceptances and collisions (a digest of
    episodes that never reject would not guard the rejection path)."""
    total = {k: sum(golden[c[0]][k] for c in CASES) for k in ("accepted", "rejected", "collisions")}
    assert min(total.values()) > 0, total
    assert golden["stop-action-random"]["stops"] > 0
    assert golden["m3-random"]["coasting"] > 0
    assert all(golden[c[0]]["steps"] >= EPISODES for c in CASES)


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        raise SystemExit("usage: python tests/envs/test_env_golden.py --write")
    DATA.parent.mkdir(exist_ok=True)
    out = {name: digest(env_id, kw, des, STEP_CAP.get(name)) for name, env_id, kw, des in CASES}
    DATA.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(json.dumps(out, indent=1))
