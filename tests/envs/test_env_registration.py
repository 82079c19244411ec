"""Registration: string entry points, time limits, fresh processes, and the core layering."""

from __future__ import annotations

import json
import subprocess
import sys

import gymnasium
import pytest

import trajext_gym

IDS = list(trajext_gym.ENV_IDS)


def _run(code: str) -> str:
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=180
    )
    return out.stdout.strip().splitlines()[-1]


@pytest.mark.parametrize("env_id", IDS)
def test_ids_are_registered_with_string_entry_points_and_a_time_limit(env_id: str) -> None:
    spec = gymnasium.spec(env_id)
    assert isinstance(spec.entry_point, str)
    assert spec.max_episode_steps == trajext_gym.MAX_EPISODE_STEPS
    assert spec.kwargs["level"] == trajext_gym.ENV_IDS[env_id]


def test_make_with_module_prefix_in_a_fresh_process() -> None:
    code = (
        "import gymnasium, json\n"
        "env = gymnasium.make('trajext_gym:TrajExt/LeaderFollow-v0')\n"
        "obs, info = env.reset(seed=0)\n"
        "print(json.dumps([type(env).__name__, env.unwrapped.config.level, len(obs)]))\n"
    )
    name, level, size = json.loads(_run(code))
    assert name == "TimeLimit"
    assert level == 1
    assert size == gymnasium.make("TrajExt/LeaderFollow-v0").observation_space.shape[0]


def test_import_before_gymnasium_registers_through_the_hook() -> None:
    code = (
        "import json, sys\n"
        "import trajext_gym\n"
        "before = 'gymnasium' in sys.modules\n"
        "import gymnasium\n"
        "ids = sorted(k for k in gymnasium.registry if k.startswith('TrajExt/'))\n"
        "print(json.dumps([before, ids]))\n"
    )
    before, ids = json.loads(_run(code))
    assert before is False
    assert ids == sorted(IDS)


def test_importing_core_does_not_import_gymnasium() -> None:
    code = (
        "import json, sys\nimport trajext_gym.core\nprint(json.dumps('gymnasium' in sys.modules))\n"
    )
    assert json.loads(_run(code)) is False


def test_registration_is_idempotent_and_warning_free() -> None:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        trajext_gym.register_envs()
    assert all(i in gymnasium.registry for i in IDS)


@pytest.mark.parametrize(("env_id", "level"), list(trajext_gym.ENV_IDS.items()))
def test_levels_differ_in_obstacles(env_id: str, level: int) -> None:
    env = gymnasium.make(env_id)
    env.reset(seed=3)
    n = len(env.unwrapped.world.obstacles)
    if level == 0:
        assert n == 0
    else:
        assert n > 0
    env.close()
