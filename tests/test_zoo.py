"""RL Baselines3 Zoo: the shipped presets, a real ``rl_zoo3.train`` run read by ``evaluate.py``,
and the one-line refusals of broken Zoo run folders."""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml

import trajext_gym  # noqa: F401
from agents import training
from agents.bundle import read_bundle
from agents.zoo import load_zoo_yaml

ROOT = Path(__file__).resolve().parents[1]
ZOO_DIR = ROOT / "agents" / "hyperparams" / "zoo"
ENV_ID = "TrajExt/LeaderFollow-v0"
ENV_NAME = "TrajExt-LeaderFollow-v0"
TRAJEXT_IDS = [i for i in gym.registry if i.startswith("TrajExt/")]
TINY = {
    "n_envs": 2,
    "n_steps": 64,
    "batch_size": 64,
    "n_epochs": 1,
    "policy_kwargs": "dict(net_arch=[16], activation_fn=nn.Tanh, log_std_init=-1.0)",
}


def _run(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout
    )


def _one_line_error(proc: subprocess.CompletedProcess[str], fragment: str) -> None:
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "error: " in lines[0], proc.stderr[-2000:]
    assert fragment in lines[0], lines[0]


@pytest.fixture(scope="module")
def zoo_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 256-step ``rl_zoo3.train`` run of the shipped residual-PPO preset (tiny net)."""
    logs = tmp_path_factory.mktemp("zoo_logs")
    params = [f"{k}:{v}" for k, v in TINY.items()]
    proc = _run(
        "-m", "rl_zoo3.train", "--algo", "ppo", "--env", ENV_ID, "--gym-packages", "trajext_gym",
        "--conf-file", str(ZOO_DIR / "ppo.yml"), "-f", str(logs), "-n", "256", "--seed", "0",
        "--eval-freq", "128", "--eval-episodes", "1", "--save-freq", "128", "--device", "cpu",
        "--num-threads", "1", "-params", *params,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    (run,) = sorted((logs / "ppo").glob(f"{ENV_NAME}_*"))
    return run


def _broken_copy(zoo_run: Path, tmp_path: Path) -> Path:
    run = tmp_path / "ppo" / zoo_run.name
    shutil.copytree(zoo_run, run)
    return run


def _edit_yaml(path: Path, **changes: Any) -> None:
    data = load_zoo_yaml(path)
    data.update(changes)
    path.write_text(yaml.safe_dump(data))


# -- the shipped presets ----------------------------------------------------------------------


@pytest.mark.parametrize("algo", ["ppo", "sac"])
@pytest.mark.parametrize("env_id", TRAJEXT_IDS)
def test_shipped_zoo_preset_builds_through_the_zoo(algo: str, env_id: str, tmp_path: Path) -> None:
    """The Zoo's own ExperimentManager reads the block, builds its wrappers, env and model:
    an unknown hyperparameter or wrapper would raise here."""
    from rl_zoo3.exp_manager import ExperimentManager

    manager = ExperimentManager(
        argparse.Namespace(), algo, env_id, str(tmp_path), config=str(ZOO_DIR / f"{algo}.yml"),
        hyperparams={"n_envs": 1}, eval_freq=-1, device="cpu", verbose=0,
    )  # fmt: skip
    built = manager.setup_experiment()
    assert built is not None
    model, saved = built
    try:
        assert model.env is not None
        inner = model.env.unwrapped.envs[0]  # type: ignore[attr-defined]
        if algo == "ppo":
            from agents.learned import ResidualActionWrapper

            residual = inner
            while not isinstance(residual, ResidualActionWrapper):
                residual = residual.env
            assert residual.scale == 0.25
        assert saved["n_timesteps"] > 0
    finally:
        model.env.close()


@pytest.mark.parametrize("algo", ["ppo", "sac"])
@pytest.mark.parametrize("env_id", TRAJEXT_IDS)
def test_zoo_preset_equals_the_train_py_preset(algo: str, env_id: str) -> None:
    from torch import nn

    ours = training.resolve_hyperparams(training.preset_path(algo), env_id, algo)
    zoo = dict(yaml.safe_load((ZOO_DIR / f"{algo}.yml").read_text())[env_id])
    kwargs = training.algo_kwargs(ours)
    zoo_policy_kwargs = eval(zoo.pop("policy_kwargs"), {"nn": nn})
    assert zoo_policy_kwargs == kwargs.pop("policy_kwargs")
    lr = kwargs.pop("learning_rate")
    assert zoo.pop("learning_rate") == lr
    for key, value in kwargs.items():
        assert zoo.pop(key) == value, key
    assert zoo.pop("policy") == ours["policy"]
    assert zoo.pop("n_timesteps") == ours["n_timesteps"]
    assert zoo.pop("n_envs") == ours["n_envs"]
    assert zoo.pop("normalize") == ours["normalize"]
    assert zoo.pop("env_kwargs", {}) == ours["env_kwargs"]
    wrappers = zoo.pop("env_wrapper", [])
    expected = []
    if ours.get("residual"):
        expected.append({"agents.learned.ResidualActionWrapper": ours["residual"]})
    if ours.get("rejection_penalty"):
        penalty = {"penalty": ours["rejection_penalty"]}
        expected.append({"agents.learned.RejectionPenaltyWrapper": penalty})
    assert wrappers == expected
    assert zoo.pop("monitor_kwargs") == "dict(info_keywords=('is_success',))"
    assert zoo == {}, f"keys of the Zoo preset without a train.py counterpart: {sorted(zoo)}"


# -- a real Zoo run, read by evaluate.py -------------------------------------------------------


def test_evaluate_reads_a_zoo_run_folder(zoo_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "eval.json"
    proc = _run(
        "evaluate.py", "--model", str(zoo_run), "--designators", "pursuit", "--episodes", "2",
        "--json", str(out), "--no-progress-bar",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(out.read_text())
    assert result["models"] == {"zoo_ppo": [str(zoo_run)]}
    metrics = result["designators"]["zoo_ppo"]
    assert len(metrics["returns"]) == 2
    assert "zoo_ppo" in result["comparisons"]


def test_zoo_designator_replays_the_zoo_action_pipeline(zoo_run: Path) -> None:
    """The loaded designator executes exactly what the Zoo's env pipeline executes: the model's
    deterministic action on VecNormalize-d observations, through the residual on pursuit."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.learned import ResidualActionWrapper, load_policy

    class Executed(gym.Wrapper):
        """Records the action the env executes."""

        def step(self, action: Any) -> Any:
            self.last = np.asarray(action).copy()
            return self.env.step(action)

    policy = load_policy(zoo_run, gym.make(ENV_ID))
    params = zoo_run / ENV_NAME
    model = PPO.load(zoo_run / f"{ENV_NAME}.zip", device="cpu")
    executed = Executed(gym.make(ENV_ID))
    env = ResidualActionWrapper(executed, base="pursuit", scale=0.25)
    stats = VecNormalize.load(str(params / "vecnormalize.pkl"), DummyVecEnv([lambda: env]))
    stats.training = False
    obs, _ = env.reset(seed=3)
    policy.reset(seed=3)
    steps = 0
    while steps < 40:
        steps += 1
        ours = policy.act(obs)
        raw, _ = model.predict(stats.normalize_obs(obs[None, :]), deterministic=True)
        obs, _, terminated, truncated, _ = env.step(raw[0])
        np.testing.assert_array_equal(ours, executed.last)
        if terminated or truncated:
            break
    assert steps >= 5


def test_zoo_run_zips_are_read_with_their_statistics(zoo_run: Path) -> None:
    best = read_bundle(zoo_run / "best_model.zip")
    assert best.model_path == zoo_run / "best_model.zip"
    assert best.location == zoo_run / "best_model.zip"
    assert read_bundle(best.location).model_path == best.model_path
    final = read_bundle(zoo_run)
    assert final.model_path == zoo_run / f"{ENV_NAME}.zip"
    assert final.vecnormalize_path == zoo_run / ENV_NAME / "vecnormalize.pkl"
    assert final.manifest["num_timesteps"] == 256
    assert final.manifest["wrappers"]["residual"] == {"base": "pursuit", "scale": 0.25}
    assert final.manifest["env_kwargs"] == {"reward": {"alive": 0.7, "rejection": 0.5}}
    checkpoint = read_bundle(zoo_run / "rl_model_128_steps.zip")
    assert checkpoint.manifest["num_timesteps"] == 128


# -- broken Zoo folders: one-line errors --------------------------------------------------------


def test_zoo_run_without_its_model_is_refused(zoo_run: Path, tmp_path: Path) -> None:
    run = _broken_copy(zoo_run, tmp_path)
    (run / f"{ENV_NAME}.zip").unlink()
    proc = _run("evaluate.py", "--model", str(run), "--episodes", "1", "--no-progress-bar")
    _one_line_error(proc, "without its final model")


@pytest.mark.parametrize(
    ("change", "fragment"),
    [
        ({"env_wrapper": ["rl_zoo3.wrappers.TimeFeatureWrapper"]}, "is not one evaluate.py"),
        (
            {"env_wrapper": [{"agents.learned.ResidualActionWrapper": {"gain": 1.0}}]},
            "unknown argument(s) ['gain']",
        ),
        ({"env_kwargs": {"lidar_rays": 8}}, "config mismatch"),
        ({"frame_stack": 4}, "not supported by evaluate.py"),
    ],
)
def test_broken_zoo_config_is_refused(
    zoo_run: Path, tmp_path: Path, change: dict[str, Any], fragment: str
) -> None:
    run = _broken_copy(zoo_run, tmp_path)
    _edit_yaml(run / ENV_NAME / "config.yml", **change)
    with pytest.raises(ValueError, match=r"config\.yml") as info:
        read_bundle(run)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_zoo_run_of_another_algo_or_without_statistics_is_refused(
    zoo_run: Path, tmp_path: Path
) -> None:
    run = _broken_copy(zoo_run, tmp_path)
    _edit_yaml(run / ENV_NAME / "args.yml", algo="td3")
    with pytest.raises(ValueError, match=r"algo 'td3' is not loadable"):
        read_bundle(run)
    _edit_yaml(run / ENV_NAME / "args.yml", algo="ppo")
    (run / ENV_NAME / "vecnormalize.pkl").unlink()
    with pytest.raises(ValueError, match=r"vecnormalize\.pkl is missing"):
        read_bundle(run)


def test_zoo_script_runner_refuses_an_unknown_script(capsys: pytest.CaptureFixture[str]) -> None:
    from agents.zoo import main

    assert main(["plot_everything"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown RL Zoo script 'plot_everything'" in err[0]


def test_record_video_runs_through_agents_zoo(zoo_run: Path, tmp_path: Path) -> None:
    """``rl_zoo3.record_video`` has no --gym-packages (RL Zoo #396): ``python -m agents.zoo``
    registers the TrajExt ids first, and the env renders headless ``rgb_array`` frames."""
    proc = _run(
        "-m", "agents.zoo", "record_video", "--algo", "ppo", "--env", ENV_ID,
        "-f", str(zoo_run.parents[1]), "--exp-id", zoo_run.name.rsplit("_", 1)[1],
        "-n", "20", "-o", str(tmp_path / "videos"),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    (video,) = (tmp_path / "videos").glob("*.mp4")
    assert video.stat().st_size > 0
