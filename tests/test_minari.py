"""examples/make_dataset.py: a Minari dataset of designator episodes, loaded back and replayed.

Needs the ``minari`` extra (Minari, h5py and jax, which its ``DataCollector`` uses), part of the
dev install; skipped without it.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

minari = pytest.importorskip("minari")
pytest.importorskip("jax")
pytest.importorskip("h5py")

import gymnasium  # noqa: E402
from _scripts import ROOT, load_script, main_error, run_script  # noqa: E402

import trajext_gym  # noqa: E402
from agents import make_designator  # noqa: E402
from trajext_gym.envs import VIOLATION_NAMES  # noqa: E402

SCRIPT = ROOT / "examples" / "make_dataset.py"
ENV_ID = "TrajExt/LeaderFollow-v0"
KWARGS = {"follow_distance": 1.2, "max_episode_steps": 25}


def run(*args: str, datasets: Path) -> subprocess.CompletedProcess[str]:
    return run_script(SCRIPT, *args, env={"MINARI_DATASETS_PATH": str(datasets)})


@pytest.fixture(scope="module")
def datasets(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A datasets root holding a 3-episode ``random`` dataset (run seed 4) made by the script."""
    root = tmp_path_factory.mktemp("minari")
    proc = run(
        "--env",
        ENV_ID,
        "--designator",
        "random",
        "--episodes",
        "3",
        "--seed",
        "4",
        "--env-kwargs",
        json.dumps(KWARGS),
        "--dataset-id",
        "trajext/test/random-v0",
        datasets=root,
    )
    assert proc.returncode == 0, proc.stderr
    assert "3 episodes" in proc.stdout
    return root


@pytest.fixture
def dataset(datasets: Path, monkeypatch: pytest.MonkeyPatch) -> Any:
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(datasets))
    return minari.load_dataset("trajext/test/random-v0")


def test_loads_back_with_episode_count_shapes_and_infos(dataset: Any) -> None:
    assert dataset.total_episodes == 3
    episodes = list(dataset.iterate_episodes())
    assert dataset.total_steps == sum(len(e.actions) for e in episodes)
    obs_dim = dataset.observation_space.shape[0]
    assert dataset.action_space == gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32)
    for ep in episodes:
        n = len(ep.rewards)
        assert 1 <= n <= KWARGS["max_episode_steps"]
        assert ep.observations.shape == (n + 1, obs_dim) and ep.observations.dtype == np.float32
        assert ep.actions.shape == (n, 2)
        assert ep.terminations.shape == ep.truncations.shape == (n,)
        assert ep.terminations[-1] or ep.truncations[-1]
        infos = ep.infos  # reset info first, then one per step
        assert infos["cost"].shape == (n + 1,)
        assert infos["violation_mask"].shape == (n + 1, len(VIOLATION_NAMES))
        assert infos["violation_mask"].dtype == bool
        np.testing.assert_array_equal(
            infos["violation_mask"].any(axis=1), infos["restriction_failed"]
        )
        assert infos["rewards"].keys() == set(trajext_gym.envs.REWARD_TERMS)
        assert infos["state"][0] in ("STOP", b"STOP")  # h5py gives strings back as bytes


def test_recorded_rewards_equal_a_replay_of_the_same_seed(dataset: Any) -> None:
    mod = load_script(SCRIPT)
    env = dataset.recover_environment()
    assert env.spec.id == ENV_ID and env.spec.max_episode_steps == KWARGS["max_episode_steps"]
    assert env.unwrapped.config.follow_distance == KWARGS["follow_distance"]
    seeds = [m["seed"] for m in dataset.storage.get_episode_metadata(range(3))]
    assert seeds == [mod.dataset_seed(4, i) for i in range(3)]
    designator = make_designator("random", env, seed=seeds[0])
    for ep, seed in zip(dataset.iterate_episodes(), seeds, strict=True):
        obs, _ = env.reset(seed=seed)
        designator.reset(seed=seed)
        np.testing.assert_array_equal(obs, ep.observations[0])
        for t in range(len(ep.rewards)):
            action = designator(obs, env)
            np.testing.assert_array_equal(action, ep.actions[t])  # the designator, reseeded
            obs, reward, terminated, truncated, _ = env.step(action)
            assert reward == ep.rewards[t]  # bit for bit
            np.testing.assert_array_equal(obs, ep.observations[t + 1])
            assert (terminated, truncated) == (ep.terminations[t], ep.truncations[t])
    env.close()


def test_existing_dataset_is_refused_then_replaced_with_overwrite(
    datasets: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    args = ["--designator", "pursuit", "--episodes", "2", "--dataset-id", "trajext/test/p-v0"]
    args += ["--env-kwargs", json.dumps({"max_episode_steps": 5}), "--out", str(tmp_path)]
    assert run(*args, datasets=datasets).returncode == 0
    proc = run(*args, datasets=datasets)
    assert proc.returncode == 2 and "exists" in proc.stderr and "--overwrite" in proc.stderr
    args[3] = "1"  # one episode this time
    proc = run(*args, "--overwrite", datasets=datasets)
    assert proc.returncode == 0, proc.stderr
    assert not (datasets / "trajext" / "test" / "p-v0").exists()  # --out wins over the env var
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    assert minari.load_dataset("trajext/test/p-v0").total_episodes == 1


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ([], "exactly one of --designator"),
        (["--designator", "pursuit", "--model", "models"], "exactly one of --designator"),
        (["--designator", "nope"], "unknown designator 'nope'"),
        (["--designator", "pursuit", "--episodes", "0"], "--episodes must be in"),
        (["--designator", "pursuit", "--seed", "-1"], "--seed must be >= 0"),
        (["--designator", "pursuit", "--env", "Nope-v0"], "unknown environment id"),
        (["--designator", "pursuit", "--dataset-id", "a b-v0"], "--dataset-id 'a b-v0'"),
        (["--designator", "pursuit", "--dataset-id", "trajext/x"], "--dataset-id 'trajext/x'"),
        (["--designator", "pursuit", "--env-kwargs", "[1]"], "must be a JSON object"),
        (["--designator", "pursuit", "--env-kwargs", '{"bogus": 1}'], "'bogus'"),
        (["--designator", "pursuit", "--out", "/dev/null/x"], "--out: /dev/null is a file"),
        (["--model", "no/such/bundle"], "--model not found"),
        (["--designator", "pursuit", "--bogus", "1"], "unrecognized arguments: --bogus"),
    ],
)
def test_bad_input_is_a_one_line_error_before_any_work(
    args: list[str],
    message: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    assert message in main_error(load_script(SCRIPT).main, args, capsys)
    assert list(tmp_path.iterdir()) == []  # nothing written


@pytest.mark.filterwarnings("ignore:.*is set to None:UserWarning")  # optional metadata
@pytest.mark.parametrize("env_id", ["TrajExt/LeaderFollow-v0", "TrajExt/LeaderFollowOpen-v0"])
def test_plain_data_collector_records_every_info_entry(
    env_id: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Minari's own ``DataCollector(record_infos=True)`` on ``gymnasium.make``, no callback:
    reset and step infos have the same keys and every entry one shape."""
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    collector = minari.DataCollector(
        gymnasium.make(env_id, max_episode_steps=12), record_infos=True
    )
    rng = np.random.default_rng(0)
    for seed in (0, 1):
        collector.reset(seed=seed)
        while True:
            _, _, term, trunc, _ = collector.step(rng.uniform(-1, 1, 2).astype(np.float32))
            if term or trunc:
                break
    dataset = collector.create_dataset(
        dataset_id="trajext/plain/random-v0", algorithm_name="random"
    )
    collector.close()
    episodes = list(dataset.iterate_episodes())
    assert len(episodes) == 2
    for ep in episodes:
        n = len(ep.rewards)
        assert ep.infos["violation_mask"].shape == (n + 1, len(VIOLATION_NAMES))
        assert ep.infos["restriction_failed"].shape == (n + 1,)
        assert set(ep.infos["rewards"]) == set(trajext_gym.envs.REWARD_TERMS)
