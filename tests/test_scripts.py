"""Subprocess smoke tests of train.py and evaluate.py (tiny budgets)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _scripts import ROOT, TINY, assert_one_line_error
from _scripts import run_script as run

ENV_ID = "TrajExt/LeaderFollow-v0"
METRICS = (
    "mean_return",
    "std_return",
    "ci95_return",
    "success_rate",
    "collision_rate",
    "restriction_failures_per_episode",
    "stops_per_episode",
    "mean_distance_error",
    "mean_decision_ms",
)


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("train")
    (tmp / "tiny.yml").write_text(TINY)
    out = tmp / "run"
    proc = run(
        "train.py",
        "--env",
        ENV_ID,
        "--hyperparams",
        str(tmp / "tiny.yml"),
        "--seed",
        "1",
        "--out",
        str(out),
        "--no-progress-bar",
    )
    assert proc.returncode == 0, proc.stderr
    return out


def test_train_writes_a_loadable_model(trained: Path) -> None:
    from stable_baselines3 import PPO

    model = PPO.load(trained / "model.zip", device="cpu")
    assert model.num_timesteps >= 256
    for bundle in (trained, trained / "best", *sorted((trained / "checkpoints").glob("step_*"))):
        names = {p.name for p in bundle.iterdir()}
        assert {"model.zip", "vecnormalize.pkl", "manifest.json"} <= names, bundle
    manifest = json.loads((trained / "manifest.json").read_text())
    assert manifest["algo"] == "ppo" and manifest["normalize"] is True
    assert manifest["num_timesteps"] == model.num_timesteps
    config = (trained / "config.yml").read_text()
    assert "n_steps: 64" in config and ENV_ID in config
    assert (
        json.loads((trained / "summary.json").read_text())["num_timesteps"] == model.num_timesteps
    )


def test_resume_continues_the_step_counter(trained: Path, tmp_path: Path) -> None:
    import shutil

    out = tmp_path / "resumed"
    shutil.copytree(trained, out)
    last = json.loads((out / "summary.json").read_text())["num_timesteps"]
    proc = run(
        "train.py",
        "--env",
        ENV_ID,
        "--out",
        str(out),
        "--resume",
        "--timesteps",
        "512",
        "--no-progress-bar",
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["resumed_from"] == last  # the finished run's final bundle is the newest
    assert summary["num_timesteps"] >= 512
    assert summary["seed"] == 1  # from the run's config.yml, not the CLI default
    after = sorted(int(p.name[5:]) for p in (out / "checkpoints").glob("step_*"))
    assert after[-1] > last


def test_fresh_run_refuses_to_clobber_checkpoints(trained: Path) -> None:
    proc = run("train.py", "--env", ENV_ID, "--out", str(trained), "--timesteps", "64")
    assert proc.returncode != 0
    assert "--resume or --overwrite" in proc.stderr


def test_evaluate_writes_every_metric_and_repeats(trained: Path, tmp_path: Path) -> None:
    args = [
        "--env",
        ENV_ID,
        "--episodes",
        "2",
        "--seed",
        "7",
        "--model",
        str(trained),
        "--no-progress-bar",
    ]
    first, second = tmp_path / "a.json", tmp_path / "b.json"
    proc = run("evaluate.py", *args, "--json", str(first), "--plots", str(tmp_path / "plots"))
    assert proc.returncode == 0, proc.stderr
    assert run("evaluate.py", *args, "--json", str(second)).returncode == 0
    a, b = json.loads(first.read_text()), json.loads(second.read_text())
    assert a["env_id"] == ENV_ID and a["episodes"] == 2 and a["seed"] == 7
    assert set(a["designators"]) == {"random", "pursuit", "feasible_search", "tiny"}
    assert set(a["comparisons"]) == {"random", "feasible_search", "tiny"}
    for name, metrics in a["designators"].items():
        metrics.pop("seeds", None)
        b["designators"][name].pop("seeds", None)
        for key in METRICS:
            assert key in metrics, (name, key)
        metrics.pop("mean_decision_ms")
        metrics["ci95"].pop("mean_decision_ms")
        other = b["designators"][name]
        other.pop("mean_decision_ms")
        other["ci95"].pop("mean_decision_ms")
        assert metrics == other, name
    pngs = sorted(p.name for p in (tmp_path / "plots").glob("*.png"))
    assert pngs == [
        "LeaderFollow_episodes.png",
        "LeaderFollow_metrics.png",
        "LeaderFollow_profiles.png",
    ]


def test_evaluate_several_envs_writes_a_list(tmp_path: Path) -> None:
    out = tmp_path / "multi.json"
    proc = run(
        "evaluate.py",
        "--env",
        ENV_ID,
        "TrajExt/LeaderFollowOpen-v0",
        "--episodes",
        "1",
        "--designators",
        "pursuit",
        "--json",
        str(out),
        "--no-progress-bar",
    )
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    assert [d["env_id"] for d in data] == [ENV_ID, "TrajExt/LeaderFollowOpen-v0"]


@pytest.mark.parametrize(
    ("script", "args", "message"),
    [
        ("train.py", ["--env", "TrajExt/Nope-v0", "--timesteps", "64"], "unknown environment id"),
        ("train.py", ["--timesteps", "0"], "--timesteps must be > 0"),
        ("train.py", ["--timesteps", "-5"], "--timesteps must be > 0"),
        ("train.py", ["--hyperparams", "no_such_preset"], "unknown hyperparameter preset"),
        ("evaluate.py", ["--env", "TrajExt/Nope-v0"], "unknown environment id"),
        ("evaluate.py", ["--model", "missing/model.zip"], "--model not found"),
        ("evaluate.py", ["--episodes", "0"], "--episodes must be > 0"),
        ("evaluate.py", ["--designators", "nobody"], "unknown designator"),
    ],
)
def test_bad_cli_input_exits_with_one_line(
    script: str, args: list[str], message: str, tmp_path: Path
) -> None:
    out = ["--out", str(tmp_path / "run")] if script == "train.py" else []
    assert_one_line_error(run(script, *args, *out), message)


def test_train_with_subprocess_envs(tmp_path: Path) -> None:
    (tmp_path / "tiny.yml").write_text(TINY.replace("eval_freq: 128", "eval_freq: 0"))
    out = tmp_path / "sub"
    proc = run(
        "train.py",
        "--hyperparams",
        str(tmp_path / "tiny.yml"),
        "--vec-env",
        "subproc",
        "--timesteps",
        "128",
        "--out",
        str(out),
        "--no-progress-bar",
    )
    assert proc.returncode == 0, proc.stderr
    assert (out / "model.zip").is_file() and (out / "vecnormalize.pkl").is_file()


def test_hyperparams_merge_env_block_and_reject_unknown_keys(tmp_path: Path) -> None:
    from agents.training import preset_path, resolve_hyperparams

    path = tmp_path / "hp.yml"
    path.write_text(
        "default:\n  n_steps: 64\n  env_kwargs: {dt: 2.0}\n  policy_kwargs: {net_arch: [8]}\n"
        f"{ENV_ID}:\n  n_steps: 32\n  env_kwargs: {{m: 2}}\n"
    )
    hp = resolve_hyperparams(path, ENV_ID, "ppo")
    assert hp["n_steps"] == 32
    assert hp["env_kwargs"] == {"dt": 2.0, "m": 2}
    assert resolve_hyperparams(path, "TrajExt/LeaderFollowOpen-v0", "ppo")["n_steps"] == 64
    path.write_text("default:\n  n_stepz: 64\n")
    with pytest.raises(ValueError, match=r"unknown hyperparameter key.*n_stepz"):
        resolve_hyperparams(path, ENV_ID, "ppo")
    path.write_text("n_steps: 64\n")
    with pytest.raises(ValueError, match="'default' block"):
        resolve_hyperparams(path, ENV_ID, "ppo")
    path.write_text("default:\n  rejection_penalty: 1.5\n")
    assert resolve_hyperparams(path, ENV_ID, "ppo")["rejection_penalty"] == 1.5
    for bad in ("-1.0", "yes", "'a'"):
        path.write_text(f"default:\n  rejection_penalty: {bad}\n")
        with pytest.raises(ValueError, match="rejection_penalty must be a number >= 0"):
            resolve_hyperparams(path, ENV_ID, "ppo")
    from agents.training import DEFAULT_PRESET, TrainArgs

    # with neither flag, the preset that beats pursuit from scratch; --algo alone keeps its own
    assert (TrainArgs().algo, TrainArgs().hyperparams) == ("maskable_ppo", DEFAULT_PRESET)
    assert TrainArgs(algo="ppo").hyperparams == "ppo"
    assert TrainArgs(hyperparams="sac").algo == "sac"
    shipped = sorted((ROOT / "agents" / "hyperparams").glob("*.yml"))
    assert len(shipped) >= 3
    for preset in shipped:  # the shipped presets resolve for every id, for their algorithm
        algo = TrainArgs(hyperparams=preset.stem).algo
        assert algo is not None
        for env_id in (ENV_ID, "TrajExt/LeaderFollowOpen-v0", "TrajExt/LeaderFollowCluttered-v0"):
            hp = resolve_hyperparams(preset_path(preset.stem), env_id, algo)
            assert hp["n_timesteps"] > 0 or (hp["n_timesteps"] == 0 and hp["pretrain"])


@pytest.mark.parametrize("vec_env", ["native", "dummy"])
def test_residual_with_normalisation_and_evaluations_trains_on_every_vec_env(
    tmp_path: Path, vec_env: str
) -> None:
    """The residual, VecNormalize and the EvalCallback together (the demo preset's mix): SB3
    syncs the statistics through the same wrapper chain in the training and the eval env."""
    preset = tmp_path / "residual.yml"
    preset.write_text(TINY + "  residual: {base: pursuit, scale: 0.25}\n")
    out = tmp_path / vec_env
    proc = run(
        "train.py", "--hyperparams", str(preset), "--seed", "0", "--out", str(out),
        "--vec-env", vec_env, "--no-progress-bar",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    evaluations = np.load(out / "eval" / "evaluations.npz")
    assert evaluations["results"].shape[0] == 2  # eval_freq 128 over 256 steps
    assert (out / "best" / "manifest.json").is_file()


def test_ab_benchmark_times_a_revision_against_the_tree_and_checks_its_input() -> None:
    """``bench_ab.py --base HEAD``: the exported revision and this tree step the same episodes
    (checked bit for bit by the script after every round) and the figure is printed."""
    proc = run(
        "benchmarks/bench_ab.py", "--base", "HEAD", "--stack", "vector", "--num-envs", "2",
        "--rounds", "4", "--block", "3",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = proc.stdout.strip().splitlines()[-1]
    assert "vector stack, N = 2, 4 rounds x 3 vector steps (the same episodes)" in line
    assert float(line.split("this tree / base ")[1].split(" ")[0]) > 0
    for args, message in (
        (["--base", "no-such-revision"], "is not a commit of this repository"),
        (["--base", "HEAD", "--rounds", "3"], "--rounds must be >= 4"),
        (["--base", "HEAD", "--env", "CartPole-v1"], "--env must be one of"),
    ):
        proc = run("benchmarks/bench_ab.py", *args)
        assert proc.returncode == 2 and message in proc.stderr, proc.stderr[-500:]
        assert "Traceback" not in proc.stderr


def test_training_step_benchmark_prints_its_figure_and_checks_its_input() -> None:
    proc = run(
        "benchmarks/bench_training_step.py", "--num-envs", "2", "--steps", "3", "--repeats", "2"
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = proc.stdout.strip().splitlines()[-1]
    assert "N = 2:" in line and "best of 2 passes of 3 vector steps" in line
    assert float(line.split("N = 2: ")[1].split(" ")[0]) > 0
    for args, message in (
        (["--steps", "0"], "--steps must be >= 1"),
        (["--env", "CartPole-v1"], "--env must be one of"),
    ):
        proc = run("benchmarks/bench_training_step.py", *args)
        assert proc.returncode == 2 and message in proc.stderr
        assert "Traceback" not in proc.stderr
