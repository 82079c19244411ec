"""Input checks of the Ray scripts (train_rllib.py, sweep.py, evaluate.py --rllib) that run
before Ray starts, and the RLlib env creator: none of this needs Ray installed."""

from __future__ import annotations

import importlib.util
import socket
import sys
from pathlib import Path

import pytest
from _scripts import ROOT
from _scripts import main_error as error_of

if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import evaluate
import sweep
import train_rllib
from agents import rllib
from agents.training.sweep import SweepArgs, collect, grid

ENV_ID = "TrajExt/LeaderFollow-v0"
HAS_RAY = importlib.util.find_spec("ray") is not None


def test_unknown_env_id(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    msg = error_of(train_rllib.main, ["--env", "TrajExt/Nope-v0", "--out", str(tmp_path)], capsys)
    assert "unknown environment id 'TrajExt/Nope-v0'" in msg
    msg = error_of(sweep.main, ["--env", "Nope-v3", "--out", str(tmp_path)], capsys)
    assert "unknown environment id 'Nope-v3'" in msg


def test_unknown_preset_and_key(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    msg = error_of(train_rllib.main, ["--hyperparams", "nope", "--out", str(tmp_path)], capsys)
    assert "unknown RLlib preset 'nope'" in msg and "'ppo'" in msg
    bad = tmp_path / "bad.yml"
    bad.write_text("default:\n  lr: 0.001\n  learning_rate: 0.001\n")
    msg = error_of(train_rllib.main, ["--hyperparams", str(bad), "--out", str(tmp_path)], capsys)
    assert "unknown key(s) ['learning_rate']" in msg
    bad.write_text("default:\n  num_epochs: 2.5\n")
    msg = error_of(train_rllib.main, ["--hyperparams", str(bad), "--out", str(tmp_path)], capsys)
    assert "num_epochs must be int" in msg
    bad.write_text("default:\n  model: {fcnet_hidden: [8]}\n")
    msg = error_of(train_rllib.main, ["--hyperparams", str(bad), "--out", str(tmp_path)], capsys)
    assert "model must be a mapping with keys" in msg
    # the project keys go through train.py's own checks
    bad.write_text("default:\n  residual: {base: pursuit, size: 2}\n")
    msg = error_of(train_rllib.main, ["--hyperparams", str(bad), "--out", str(tmp_path)], capsys)
    assert "residual must be false or" in msg
    bad.write_text("default:\n  env_kwargs: {v_maxx: 1.0}\n")
    msg = error_of(train_rllib.main, ["--hyperparams", str(bad), "--out", str(tmp_path)], capsys)
    assert "env_kwargs rejected" in msg and "v_maxx" in msg
    msg = error_of(sweep.main, ["--hyperparams", "nope", "--out", str(tmp_path)], capsys)
    assert "unknown hyperparameter preset 'nope'" in msg


@pytest.mark.parametrize("preset", ["ppo", "tiny"])
@pytest.mark.parametrize(
    "env_id",
    ["TrajExt/LeaderFollow-v0", "TrajExt/LeaderFollowOpen-v0", "TrajExt/LeaderFollowCluttered-v0"],
)
def test_shipped_presets_resolve(preset: str, env_id: str) -> None:
    hp = rllib.resolve_preset(rllib.preset_path(preset), env_id)
    assert hp["residual"] == {"base": "pursuit", "scale": 0.25}
    assert hp["train_batch_size_per_learner"] % hp["minibatch_size"] == 0
    assert set(hp["model"]) <= set(rllib.MODEL_KEYS)


def test_env_block_overrides_and_merges(tmp_path: Path) -> None:
    path = tmp_path / "p.yml"
    path.write_text(
        "default:\n  lr: 0.001\n  env_kwargs: {v_max: 0.3, follow_distance: 1.0}\n"
        f"{ENV_ID}:\n  lr: 0.002\n  env_kwargs: {{v_max: 0.35}}\n"
    )
    hp = rllib.resolve_preset(path, ENV_ID)
    assert hp["lr"] == 0.002
    assert hp["env_kwargs"] == {"v_max": 0.35, "follow_distance": 1.0}
    assert rllib.resolve_preset(path, "TrajExt/LeaderFollowOpen-v0")["lr"] == 0.001


@pytest.mark.skipif(HAS_RAY, reason="Ray is installed in this venv")
def test_no_ray_names_the_extra(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    argv = ["--hyperparams", "tiny", "--out", str(tmp_path / "r")]
    for main in (train_rllib.main, sweep.main):
        msg = error_of(main, argv if main is train_rllib.main else ["--out", str(tmp_path)], capsys)
        assert "Ray is not installed" in msg
        assert "trajext-gym[ray]" in msg and "make setup-ray" in msg
    assert not (tmp_path / "r").exists()  # nothing written before the check
    msg = error_of(evaluate.main, ["--episodes", "1", "--rllib", str(tmp_path)], capsys)
    assert "Ray is not installed" in msg


def test_bad_and_unreachable_address(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    msg = error_of(train_rllib.main, ["--address", "no-port", "--out", str(tmp_path)], capsys)
    assert "--address must be HOST:PORT" in msg
    msg = error_of(sweep.main, ["--address", "h:99999", "--out", str(tmp_path)], capsys)
    assert "--address must be HOST:PORT" in msg
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(
        ValueError, match=f"cannot reach a Ray cluster at --address 127.0.0.1:{port}"
    ):
        rllib.check_reachable(f"127.0.0.1:{port}")
    assert rllib.parse_address("ray://10.0.0.1:10001") == ("10.0.0.1", 10001)
    assert rllib.parse_address("auto") is None


def test_resume_and_overwrite_checks(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    msg = error_of(train_rllib.main, ["--resume", "--out", str(tmp_path)], capsys)
    assert "nothing to resume" in msg
    (tmp_path / "config.yml").write_text("args: {}\nhyperparams: {}\n")
    msg = error_of(train_rllib.main, ["--hyperparams", "tiny", "--out", str(tmp_path)], capsys)
    assert "already holds a run" in msg
    msg = error_of(sweep.main, ["--resume", "--out", str(tmp_path / "s")], capsys)
    assert "holds no sweep" in msg


def test_sweep_grid_layout(tmp_path: Path) -> None:
    args = SweepArgs(
        env=[ENV_ID, "TrajExt/LeaderFollowOpen-v0"], hyperparams=["demo", "ppo"], seeds=[0, 3]
    )
    configs = grid(args, tmp_path)
    dirs = {c["run_dir"] for c in configs}
    assert len(configs) == len(dirs) == 8
    assert str(tmp_path / "TrajExt_LeaderFollowOpen-v0" / "ppo" / "seed3") in dirs
    rows = collect(configs, {}, {}, tmp_path)
    assert {r["status"] for r in rows} == {"unfinished"}
    assert (tmp_path / "models_TrajExt_LeaderFollow-v0.txt").read_text() == ""


def test_make_env_applies_training_wrappers() -> None:
    from agents.learned import RejectionPenaltyWrapper, ResidualActionWrapper
    from agents.rllib import make_env

    env = make_env(
        {
            "env_id": ENV_ID,
            "env_kwargs": {"v_max": 0.35},
            "residual": {"base": "pursuit", "scale": 0.25},
            "rejection_penalty": 1.0,
        }
    )
    assert isinstance(env, RejectionPenaltyWrapper)
    assert isinstance(env.env, ResidualActionWrapper) and env.env.scale == 0.25
    assert env.unwrapped.config.v_max == 0.35
    env.close()
    plain = make_env({"env_id": ENV_ID})
    assert not isinstance(plain, RejectionPenaltyWrapper | ResidualActionWrapper)
    plain.close()


def test_read_run_refuses_other_folders(tmp_path: Path) -> None:
    from agents.rllib import is_rllib_path, read_run

    with pytest.raises(ValueError, match=r"not a train_rllib\.py run or checkpoint"):
        read_run(tmp_path)
    (tmp_path / "checkpoints" / "iter_000001").mkdir(parents=True)  # no manifest: incomplete
    assert not is_rllib_path(tmp_path)
    with pytest.raises(ValueError, match=r"not a train_rllib\.py run"):
        read_run(tmp_path)
    with pytest.raises(ValueError, match="not found"):
        read_run(tmp_path / "missing")


def test_resume_budget_and_overrides(tmp_path: Path) -> None:
    """--resume of a finished run: a larger budget is required; runner counts may change."""
    import dataclasses
    import json

    import yaml

    args = rllib.RLlibArgs(hyperparams="tiny", out=str(tmp_path), iterations=2)
    hp = rllib.resolve_preset(rllib.preset_path("tiny"), ENV_ID)
    hp["n_timesteps"] = 512
    config = {"args": dataclasses.asdict(args), "hyperparams": hp}
    (tmp_path / "config.yml").write_text(yaml.safe_dump(config))
    ckpt = tmp_path / "checkpoints" / "iter_000002"
    ckpt.mkdir(parents=True)
    (ckpt / "trajext_manifest.json").write_text('{"format": "trajext-gym-rllib/1"}')
    (tmp_path / "summary.json").write_text(json.dumps({"iteration": 2, "env_steps": 512}))

    def resume(**kw: object) -> tuple[rllib.RLlibArgs, dict]:
        return rllib.prepare(rllib.RLlibArgs(out=str(tmp_path), resume=True, **kw))

    with pytest.raises(ValueError, match="has finished"):
        resume()
    with pytest.raises(ValueError, match="reached its 512 steps"):
        resume(iterations=5)
    run_args, run_hp = resume(iterations=5, timesteps=2000, num_env_runners=4)
    assert (run_args.iterations, run_hp["n_timesteps"], run_hp["num_env_runners"]) == (5, 2000, 4)
    assert run_args.hyperparams == "tiny" and run_hp["envs_per_runner"] == hp["envs_per_runner"]
    run_args, _ = resume(timesteps=2000)
    assert run_args.iterations is None  # a budget in steps only
