"""Model bundles, safe resume and script input checks: runs and evaluations that cannot lie."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest
from _scripts import ROOT, assert_one_line_error, run_script
from _scripts import TINY as TINY_PPO

import trajext_gym  # noqa: F401

ENV_ID = "TrajExt/LeaderFollow-v0"
TINY = TINY_PPO.replace("  eval_freq: 128\n  eval_episodes: 1\n", "  eval_freq: 0\n") + (
    "  residual: {base: pursuit, scale: 0.25}\n"
)


def run(script: str, *args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    return run_script(script, *args, "--no-progress-bar", cwd=cwd)


@pytest.fixture(scope="module")
def preset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("preset") / "tiny.yml"
    path.write_text(TINY)
    return path


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory, preset: Path) -> Path:
    out = tmp_path_factory.mktemp("runs") / "run"
    proc = run(
        "train.py", "--hyperparams", str(preset), "--seed", "3", "--out", str(out),
        "--timesteps", "384",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return out


# -- bundles ----------------------------------------------------------------------------------


def test_bundle_verifies_and_loads_with_its_wrappers(run_dir: Path) -> None:
    from agents.bundle import read_bundle
    from agents.learned import load_policy

    bundle = read_bundle(run_dir / "model.zip")
    assert bundle.manifest["wrappers"]["residual"] == {"base": "pursuit", "scale": 0.25}
    assert bundle.manifest["seed"] == 3 and bundle.name == "tiny"
    policy = load_policy(run_dir, gym.make(ENV_ID))
    assert policy.residual_base is not None and policy.vecnormalize is not None


def test_model_without_its_manifest_is_refused(run_dir: Path, tmp_path: Path) -> None:
    shutil.copy(run_dir / "model.zip", tmp_path / "model.zip")
    from agents.learned import load_policy

    with pytest.raises(ValueError, match=r"no manifest\.json"):
        load_policy(tmp_path / "model.zip", gym.make(ENV_ID))
    proc = run("evaluate.py", "--model", str(tmp_path / "model.zip"), "--episodes", "1")
    assert_one_line_error(proc, "not a complete model bundle")


@pytest.mark.parametrize("damage", ["drop_stats", "swap_stats", "truncate_model"])
def test_incomplete_or_mixed_bundle_is_refused(run_dir: Path, tmp_path: Path, damage: str) -> None:
    from agents.bundle import read_bundle

    copy = tmp_path / "b"
    shutil.copytree(run_dir, copy, ignore=shutil.ignore_patterns("checkpoints", "tb"))
    if damage == "drop_stats":
        (copy / "vecnormalize.pkl").unlink()
        needle = "vecnormalize.pkl is missing"
    elif damage == "swap_stats":  # statistics of another bundle (an earlier checkpoint)
        ckpt = sorted((run_dir / "checkpoints").glob("step_*"))[0]
        shutil.copy(ckpt / "vecnormalize.pkl", copy / "vecnormalize.pkl")
        needle = "differs from the manifest"
    else:
        data = (copy / "model.zip").read_bytes()
        (copy / "model.zip").write_bytes(data[: len(data) // 2])
        needle = "differs from the manifest"
    with pytest.raises(ValueError, match=needle):
        read_bundle(copy)


def test_the_manifest_is_sealed_so_an_edited_residual_is_refused(
    run_dir: Path, tmp_path: Path
) -> None:
    from agents.bundle import MANIFEST_HASH, manifest_hash, read_bundle

    copy = tmp_path / "b"
    shutil.copytree(run_dir, copy, ignore=shutil.ignore_patterns("checkpoints", "tb"))
    manifest = json.loads((copy / "manifest.json").read_text())
    assert manifest[MANIFEST_HASH] == manifest_hash(manifest)  # train.py seals what it writes
    assert read_bundle(copy).content_hash == manifest[MANIFEST_HASH]
    # the same weights with another residual scale: another policy, so the bundle is refused
    manifest["wrappers"]["residual"]["scale"] = 0.5
    (copy / "manifest.json").write_text(json.dumps(manifest, indent=2))
    with pytest.raises(ValueError, match=MANIFEST_HASH):
        read_bundle(copy)
    proc = run("evaluate.py", "--model", str(copy), "--episodes", "1")
    assert_one_line_error(proc, f"content differs from its {MANIFEST_HASH}")


def test_rl_zoo_run_folder_with_unreadable_config_is_refused_clearly(
    run_dir: Path, tmp_path: Path
) -> None:
    # a Zoo run folder is read as a bundle (tests/test_zoo.py); one whose config.yml holds a
    # Python tag the Zoo never writes is refused in one line, before anything is unpickled
    zoo = tmp_path / "ppo" / "TrajExt-LeaderFollow-v0_1"
    (zoo / "TrajExt-LeaderFollow-v0").mkdir(parents=True)
    shutil.copy(run_dir / "model.zip", zoo / "TrajExt-LeaderFollow-v0.zip")
    shutil.copy(run_dir / "model.zip", zoo / "model.zip")
    for name in ("config.yml", "args.yml"):
        (zoo / "TrajExt-LeaderFollow-v0" / name).write_text("!!python/object/apply:x []\n")
    proc = run("evaluate.py", "--model", str(zoo / "model.zip"), "--episodes", "1")
    assert_one_line_error(proc, "not an RL Zoo YAML file")


def test_model_for_other_robot_settings_is_refused(run_dir: Path) -> None:
    from agents.learned import load_policy

    with pytest.raises(ValueError, match="observation space"):
        load_policy(run_dir, gym.make(ENV_ID, lidar_rays=8))
    with pytest.raises(ValueError, match="v_max"):
        load_policy(run_dir, gym.make(ENV_ID, v_max=0.3))
    # another level is a transfer, other reward settings are training-only shaping: allowed
    assert load_policy(run_dir, gym.make("TrajExt/LeaderFollowCluttered-v0")) is not None
    assert load_policy(run_dir, gym.make(ENV_ID, track_sigma=1.5, reward={"alive": 1.0}))


def test_overwrite_removes_the_old_runs_statistics(
    run_dir: Path, tmp_path: Path, preset: Path
) -> None:
    out = tmp_path / "ow"
    shutil.copytree(run_dir, out)
    proc = run(
        "train.py", "--hyperparams", str(preset), "--no-normalize", "--timesteps", "128",
        "--out", str(out), "--overwrite",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert not (out / "vecnormalize.pkl").exists()
    assert json.loads((out / "manifest.json").read_text())["normalize"] is False
    assert [p.name for p in (out / "checkpoints").glob("step_*")] == []  # the old ones are gone
    from agents.learned import load_policy

    assert load_policy(out, gym.make(ENV_ID)).vecnormalize is None


def test_overwrite_refuses_a_folder_that_is_not_a_run(tmp_path: Path, preset: Path) -> None:
    (tmp_path / "precious.txt").write_text("keep me")
    proc = run("train.py", "--hyperparams", str(preset), "--out", str(tmp_path), "--overwrite")
    assert_one_line_error(proc, "refusing to delete")
    assert (tmp_path / "precious.txt").read_text() == "keep me"


# -- resume ------------------------------------------------------------------------------------


def test_finished_run_refuses_resume_without_more_timesteps(run_dir: Path) -> None:
    before = (run_dir / "model.zip").read_bytes()
    assert_one_line_error(
        run("train.py", "--out", str(run_dir), "--resume"), "has finished (384 steps)"
    )
    assert (run_dir / "model.zip").read_bytes() == before


def test_resume_skips_a_corrupt_latest_checkpoint(run_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "r"
    shutil.copytree(run_dir, out)
    for name in ("model.zip", "manifest.json", "vecnormalize.pkl", "summary.json"):
        (out / name).unlink()  # as if killed before the end
    ckpt = sorted((out / "checkpoints").glob("step_*"))[-1]
    (ckpt / "model.zip").write_bytes(b"")  # a save killed half-way
    proc = run("train.py", "--out", str(out), "--resume", "--timesteps", "512")
    assert proc.returncode == 0, proc.stderr
    assert f"skipping checkpoint {ckpt}" in proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["resumed_from"] < int(ckpt.name[5:]) and summary["seed"] == 3


def test_a_kill_during_a_checkpoint_save_resumes_from_the_last_good_one(
    tmp_path: Path, preset: Path
) -> None:
    out = tmp_path / "killed"
    # the fourth bundle file rename of the run (checkpoint 256's model; 128's took three) kills
    # the process: a save interrupted between writing the weights and writing the manifest
    script = f"""
import os, signal, sys
sys.path.insert(0, {str(ROOT)!r})
import agents.bundle as b
calls = [0]
real = b._replace_atomically
def dying(tmp, final):
    calls[0] += 1
    if calls[0] == 4:
        os.kill(os.getpid(), signal.SIGKILL)
    real(tmp, final)
b._replace_atomically = dying
import train
sys.exit(train.main(["--hyperparams", {str(preset)!r}, "--out", {str(out)!r},
                     "--timesteps", "512", "--checkpoint-freq", "128", "--no-progress-bar"]))
"""
    proc = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == -9, proc.stderr
    assert not (out / "summary.json").exists()
    proc = run("train.py", "--out", str(out), "--resume")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["resumed_from"] == 128 and summary["num_timesteps"] >= 512


def test_checkpoint_names_say_the_steps_of_their_weights(run_dir: Path) -> None:
    from agents.bundle import read_bundle

    for ckpt in (run_dir / "checkpoints").glob("step_*"):
        assert read_bundle(ckpt).manifest["num_timesteps"] == int(ckpt.name[5:])


# -- script input ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("default:\n  n_steps: [64\n", "not valid YAML at line"),
        ("default:\n  n_steps: abc\n", "n_steps must be an int"),
        ("default:\n  batch_size: 0\n", "batch_size must be > 0"),
        ("default:\n  learning_rate: [1]\n", "learning_rate must be a number"),
        ("default: 5\n", "block 'default' must be a mapping"),
        ("default:\n  gamma: high\n", "gamma must be a finite number"),
        ("default:\n  gamma: 1.5\n", "gamma must be in (0, 1]"),
        (
            "default:\n  n_timesteps: 64\n  n_envs: 1\n  env_kwargs: {nope: 1}\n",
            "unknown LeaderFollowConfig",
        ),
        ("default:\n  discrete: {n_directions: 8}\n", "'discrete' needs --algo maskable_ppo"),
    ],
)
def test_bad_presets_are_one_line_errors(tmp_path: Path, text: str, needle: str) -> None:
    (tmp_path / "bad.yml").write_text(text)
    proc = run("train.py", "--hyperparams", str(tmp_path / "bad.yml"), "--out", str(tmp_path / "o"))
    assert_one_line_error(proc, needle)
    assert not (tmp_path / "o").exists()  # nothing was written


def test_subproc_bad_env_kwargs_is_a_assert_one_line_error(tmp_path: Path, preset: Path) -> None:
    (tmp_path / "bad.yml").write_text(TINY + "  env_kwargs: {nope: 1}\n")
    proc = run(
        "train.py", "--hyperparams", str(tmp_path / "bad.yml"), "--vec-env", "subproc",
        "--out", str(tmp_path / "o"),
    )  # fmt: skip
    assert_one_line_error(proc, "unknown LeaderFollowConfig key")


@pytest.mark.parametrize("where", ["dir", "under_file"])
def test_evaluate_checks_output_paths_before_running(tmp_path: Path, where: str) -> None:
    (tmp_path / "afile").write_text("")
    target = tmp_path if where == "dir" else tmp_path / "afile" / "out.json"
    proc = run("evaluate.py", "--designators", "pursuit", "--episodes", "1", "--json", str(target))
    assert_one_line_error(proc, "--json")
    proc = run(
        "evaluate.py", "--designators", "pursuit", "--episodes", "1",
        "--plots", str(tmp_path / "afile" / "plots"),
    )  # fmt: skip
    assert_one_line_error(proc, "--plots")


def test_help_does_not_state_two_defaults() -> None:
    proc = run("train.py", "--help")
    assert "(default: the preset's) (default:" not in " ".join(proc.stdout.split())


SMALL = """
default:
  n_timesteps: 128
  n_envs: 2
  normalize: true
  eval_freq: 0
  checkpoint_freq: 64
  policy_kwargs: {net_arch: [16]}
"""


@pytest.mark.parametrize(
    ("algo", "extra"),
    [  # extra=None: a preset of its own
        (
            "maskable_ppo",
            "  n_steps: 32\n  batch_size: 32\n  discrete: {n_directions: 8, radii: [0.5, 1.0]}\n",
        ),
        ("sac", "  learning_starts: 32\n  buffer_size: 1000\n  batch_size: 32\n"),
        ("fitted_q", None),
        ("safety_critic", None),
    ],
)
def test_each_algorithm_trains_and_evaluates_as_a_bundle(
    tmp_path: Path, algo: str, extra: str | None
) -> None:
    from agents.learned import algorithm_class

    own = {
        "fitted_q": "  collect: {horizon: 1}\n",
        "safety_critic": "  collect: {lookahead: 2}\n  threshold: 0.3\n",
    }
    text = (
        SMALL + extra
        if extra is not None
        else "default:\n  n_timesteps: 20\n  n_envs: 1\n  fit: {epochs: 2}\n"
        "  discrete: {base: pursuit, n_directions: 4, radii: [0.3]}\n" + own[algo]
    )
    (tmp_path / f"{algo}.yml").write_text(text)
    out = tmp_path / "run"
    proc = run(
        "train.py", "--algo", algo, "--hyperparams", str(tmp_path / f"{algo}.yml"),
        "--out", str(out), "--name", f"my_{algo}",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    steps = 20 if extra is None else 128
    assert algorithm_class(algo).load(out / "model.zip", device="cpu").num_timesteps >= steps
    proc = run(
        "evaluate.py", "--designators", "pursuit", "--episodes", "2", "--model", str(out),
        "--json", str(tmp_path / "e.json"),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    result = json.loads((tmp_path / "e.json").read_text())
    metrics = result["designators"][f"my_{algo}"]
    assert len(metrics["returns"]) == 2
    if algo == "maskable_ppo":  # the mask: a masked policy is never rejected (NONE fallback aside)
        assert metrics["restriction_failures_per_episode"] <= 1.0
    assert "paired_difference" in result["comparisons"][f"my_{algo}"]


def test_committed_models_verify_and_load() -> None:
    from agents.bundle import read_bundle
    from agents.learned import load_policy

    bundles = sorted(p.parent for p in (ROOT / "models").glob("*/*/manifest.json"))
    assert (ROOT / "models" / "LeaderFollow-v0" / "best") in bundles
    env = gym.make(ENV_ID)
    for folder in bundles:
        bundle = read_bundle(folder)
        policy = load_policy(folder, env)
        obs, _ = env.reset(seed=0)
        policy.reset(seed=0)
        assert env.action_space.contains(policy(obs, env)), bundle.name
