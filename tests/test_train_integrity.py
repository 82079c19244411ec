"""train.py's run folder cannot be damaged by bad input, a resume, an interruption or a second
training: every refusal is one line before anything is written, ``--overwrite`` deletes only a
train.py run's own files, and a resumed run keeps its evaluation history, best model, target
and replay buffer."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from _scripts import ROOT, TINY, assert_one_line_error, load_script, main_error, run_script

ENV_ID = "TrajExt/LeaderFollow-v0"
SAC_TINY = """
default:
  n_timesteps: 128
  n_envs: 2
  learning_starts: 32
  buffer_size: 1000
  batch_size: 32
  normalize: true
  eval_freq: 0
  checkpoint_freq: 64
  policy_kwargs: {net_arch: [16]}
"""
HOOK = """
import os, signal, sys, time
from pathlib import Path
sys.path.insert(0, {root!r})
import agents.bundle as b
real = b._replace_atomically
def hooked(tmp, final):
{body}
    real(tmp, final)
b._replace_atomically = hooked
import train
sys.exit(train.run_main(train.main, {argv!r}))
"""


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return run_script("train.py", *args, "--no-progress-bar")


def hooked(body: str, argv: list[str]) -> list[str]:
    """``python -c`` running train.py whose every bundle file rename first runs ``body``."""
    code = HOOK.format(root=str(ROOT), body=body, argv=[*argv, "--no-progress-bar"])
    return [sys.executable, "-c", code]


def snapshot(folder: Path, skip: str = "") -> dict[str, str]:
    """Every file below ``folder`` (except those under its folder ``skip``) with the SHA-256
    of its bytes."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and not (skip and p.relative_to(folder).parts[0] == skip)
    }


def edit_config(out: Path, section: str, key: str, value: object) -> None:
    config = yaml.safe_load((out / "config.yml").read_text())
    config[section][key] = value
    (out / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False))


def evaluations(out: Path) -> dict[str, np.ndarray]:
    with np.load(out / "eval" / "evaluations.npz") as data:
        return {k: data[k] for k in data.files}


@pytest.fixture(scope="module")
def preset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("preset") / "tiny.yml"
    path.write_text(TINY)
    return path


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory, preset: Path) -> Path:
    """A finished 256-step PPO run (seed 1): evaluations at 128 and 256, checkpoint 128."""
    out = tmp_path_factory.mktemp("runs") / "run"
    proc = run("--hyperparams", str(preset), "--seed", "1", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture
def copy(finished: Path, tmp_path: Path) -> Path:
    out = tmp_path / "run"
    shutil.copytree(finished, out)
    return out


@pytest.fixture(scope="module")
def train_module() -> object:
    return load_script("train.py")


# -- 1. the best model and the evaluation history survive a resume -----------------------------


def test_resume_appends_to_the_history_and_keeps_a_better_best(copy: Path) -> None:
    before = evaluations(copy)
    before["results"][1] = 1e6  # the run's best so far: no resumed model can beat it
    np.savez(copy / "eval" / "evaluations.npz", **before)
    best = snapshot(copy / "best")
    proc = run("--out", str(copy), "--resume", "--timesteps", "512")
    assert proc.returncode == 0, proc.stderr
    after = evaluations(copy)
    assert after["timesteps"].tolist() == [128, 256, 384, 512]
    assert set(after) == set(before)
    for key, value in before.items():
        np.testing.assert_array_equal(after[key][:2], value, err_msg=key)
    assert snapshot(copy / "best") == best


def test_resumed_best_is_the_best_of_the_whole_history(copy: Path) -> None:
    proc = run("--out", str(copy), "--resume", "--timesteps", "640")
    assert proc.returncode == 0, proc.stderr
    history = evaluations(copy)
    assert history["timesteps"].tolist() == [128, 256, 384, 512, 640]
    means = history["results"].mean(axis=1)
    best_step = int(history["timesteps"][int(np.argmax(means))])  # the first of equal maxima
    assert json.loads((copy / "best" / "manifest.json").read_text())["num_timesteps"] == best_step


# -- 2. nothing is deleted before the preset has passed every check ----------------------------


@pytest.mark.parametrize(
    ("algo", "text", "needle"),
    [
        ("ppo", TINY + "  policy: NoSuchPolicy\n", "NoSuchPolicy"),
        ("ppo", TINY.replace("net_arch: [16],", "net_arch: [16], no_such_kw: 1,"), "no_such_kw"),
        ("ppo", TINY.replace("net_arch: [16]", "net_arch: [-5]"), "net_arch"),
        ("ppo", TINY + "  ent_coef: auto\n", "ent_coef"),
        (
            "safety_critic",
            "default:\n  n_timesteps: 20\n  n_envs: 1\n  fit: {epochs: 2}\n"
            "  discrete: {base: pursuit, n_directions: 4, radii: [0.3], include_none: false}\n",
            "include_none",
        ),
    ],
)
def test_overwrite_deletes_nothing_when_the_preset_fails(
    copy: Path, tmp_path: Path, algo: str, text: str, needle: str
) -> None:
    (tmp_path / "bad.yml").write_text(text)
    before = snapshot(copy)
    proc = run("--algo", algo, "--hyperparams", str(tmp_path / "bad.yml"), "--out", str(copy),
               "--overwrite")  # fmt: skip
    assert_one_line_error(proc, needle)
    assert snapshot(copy) == before


# -- 3. --overwrite deletes only a train.py run's own files ------------------------------------


@pytest.mark.parametrize("kind", ["foreign", "train_rllib"])
def test_overwrite_refuses_a_folder_of_another_program(
    tmp_path: Path, preset: Path, kind: str
) -> None:
    out = tmp_path / "other"
    (out / "checkpoints" / "iter_000010").mkdir(parents=True)
    (out / "checkpoints" / "iter_000010" / "ckpt.bin").write_bytes(b"\x00weights")
    (out / "notes.txt").write_text("keep me")
    config = (
        {"lr": 0.1}
        if kind == "foreign"
        else {"args": {"env": ENV_ID, "iterations": 10}, "hyperparams": {}, "versions": {}}
    )
    (out / "config.yml").write_text(yaml.safe_dump(config))
    before = snapshot(out)
    proc = run("--hyperparams", str(preset), "--out", str(out), "--overwrite")
    assert_one_line_error(proc, "refusing to delete")
    assert snapshot(out) == before


def test_overwrite_keeps_files_train_py_did_not_write(copy: Path, preset: Path) -> None:
    (copy / "notes.txt").write_text("keep me")
    (copy / "checkpoints" / "README").write_text("keep me too")
    (copy / "eval" / "my_plot.png").write_bytes(b"png")
    proc = run("--hyperparams", str(preset), "--out", str(copy), "--overwrite",
               "--timesteps", "128", "--eval-freq", "0")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert (copy / "notes.txt").read_text() == "keep me"
    assert (copy / "checkpoints" / "README").read_text() == "keep me too"
    assert (copy / "eval" / "my_plot.png").read_bytes() == b"png"
    assert not (copy / "eval" / "evaluations.npz").exists()  # the old run's, eval is off now
    assert not list((copy / "checkpoints").glob("step_*"))  # 128 steps: no checkpoint yet
    assert json.loads((copy / "summary.json").read_text())["num_timesteps"] == 128


# -- 4. a raised target survives an interruption -----------------------------------------------


def test_an_interrupted_extension_resumes_towards_its_new_target(copy: Path) -> None:
    # killed at the first bundle file written once checkpoint 512 of the extension is complete
    body = (
        f"    if (Path({str(copy)!r}) / 'checkpoints' / 'step_0000000512' / 'manifest.json')"
        ".is_file():\n        os.kill(os.getpid(), signal.SIGKILL)"
    )
    argv = ["--out", str(copy), "--resume", "--timesteps", "1024"]
    proc = subprocess.run(hooked(body, argv), cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == -9, proc.stderr[-2000:]
    assert yaml.safe_load((copy / "config.yml").read_text())["hyperparams"]["n_timesteps"] == 1024
    proc = run("--out", str(copy), "--resume")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((copy / "summary.json").read_text())
    assert summary["resumed_from"] == 512 and summary["num_timesteps"] >= 1024
    steps = evaluations(copy)["timesteps"].tolist()
    assert steps == sorted(set(steps)) and steps[-1] >= 1024  # one row per step, in order


def test_resume_below_the_steps_already_trained_is_refused(copy: Path) -> None:
    (copy / "summary.json").unlink()  # as if interrupted after its last bundle
    before = snapshot(copy)
    proc = run("--out", str(copy), "--resume", "--timesteps", "200")
    assert_one_line_error(proc, "256")
    assert snapshot(copy) == before


# -- 5. an off-policy run resumes with its replay buffer ----------------------------------------


def test_sac_checkpoints_hold_the_replay_buffer_and_resume_refills_from_it(
    tmp_path: Path,
) -> None:
    from stable_baselines3.common.save_util import load_from_pkl

    (tmp_path / "sac.yml").write_text(SAC_TINY)
    out = tmp_path / "sac"
    proc = run("--algo", "sac", "--hyperparams", str(tmp_path / "sac.yml"), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    ckpts = sorted((out / "checkpoints").glob("step_*"))
    assert ckpts
    for ckpt in ckpts:  # n_envs 2: one buffer row per vector step
        assert load_from_pkl(ckpt / "replay_buffer.pkl").size() == int(ckpt.name[5:]) // 2
    for name in ("model.zip", "manifest.json", "vecnormalize.pkl", "summary.json"):
        (out / name).unlink()  # as if killed after the last checkpoint
    proc = run("--out", str(out), "--resume", "--timesteps", "256")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["resumed_from"] == int(ckpts[-1].name[5:])
    assert load_from_pkl(out / "replay_buffer.pkl").size() == summary["num_timesteps"] // 2


# -- 6. one training per run folder ------------------------------------------------------------


def test_a_second_training_on_the_same_folder_is_refused(tmp_path: Path, preset: Path) -> None:
    out = tmp_path / "shared"
    ready, go = tmp_path / "ready", tmp_path / "go"
    body = (
        f"    if not Path({str(go)!r}).exists():\n"
        f"        Path({str(ready)!r}).write_text(str(os.getpid()))\n"
        f"        deadline = time.time() + 300\n"
        f"        while not Path({str(go)!r}).exists() and time.time() < deadline:\n"
        f"            time.sleep(0.05)"
    )
    first = subprocess.Popen(
        hooked(body, ["--hyperparams", str(preset), "--out", str(out)]),
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.time() + 300
        while not ready.exists() and first.poll() is None and time.time() < deadline:
            time.sleep(0.05)
        assert ready.exists(), first.communicate()[1][-2000:]
        before = snapshot(out, skip="tb")  # (TensorBoard's writer thread may still flush)
        second = run("--hyperparams", str(preset), "--out", str(out), "--overwrite")
        line = assert_one_line_error(second, str(out))
        assert str(first.pid) in line
        assert snapshot(out, skip="tb") == before
    finally:
        go.write_text("")
        _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err[-2000:]
    from agents.bundle import read_bundle

    assert read_bundle(out).manifest["num_timesteps"] == 256


# -- 7. edited configs, bad values, bad folders and conflicting flags ---------------------------


@pytest.mark.parametrize(
    ("section", "key", "value", "needle"),
    [
        ("hyperparams", "env_kwargs", {"lidar_rays": 8}, "env_kwargs"),
        ("hyperparams", "normalize", False, "normalize"),
        ("hyperparams", "n_steps", 32, "n_steps"),
        ("hyperparams", "n_stepz", 64, "n_stepz"),
        ("hyperparams", "n_envs", 0, "n_envs"),
        ("args", "algo", "sac", "algo"),
        ("args", "seed", "abc", "seed"),
        ("args", "seed", 5, "seed"),
        ("args", "vec_env", "bogus", "vec_env"),
        ("args", "no_such_arg", 1, "no_such_arg"),
    ],
)
def test_resume_refuses_an_edited_config(
    copy: Path, section: str, key: str, value: object, needle: str
) -> None:
    edit_config(copy, section, key, value)
    before = snapshot(copy)
    proc = run("--out", str(copy), "--resume", "--timesteps", "512")
    line = assert_one_line_error(proc, needle)
    assert "config.yml" in line
    assert snapshot(copy) == before


@pytest.mark.parametrize(
    ("flags", "needles"),
    [
        (
            ["--hyperparams", "sac", "--algo", "sac", "--seed", "9", "--n-envs", "7"],
            ["--hyperparams", "--algo", "--seed", "--n-envs"],
        ),
        (["--seed", "0"], ["--seed"]),
        (["--no-normalize"], ["--normalize"]),
        (["--name", "other"], ["--name"]),
        (["--vec-env", "subproc"], ["--vec-env"]),
        (["--eval-freq", "64"], ["--eval-freq"]),
        (["--checkpoint-freq", "64"], ["--checkpoint-freq"]),
    ],
)
def test_resume_refuses_flags_that_contradict_the_run(
    copy: Path, flags: list[str], needles: list[str]
) -> None:
    before = snapshot(copy)
    proc = run("--out", str(copy), "--resume", "--timesteps", "512", *flags)
    line = assert_one_line_error(proc, needles[0])
    for needle in needles:
        assert needle in line
    assert snapshot(copy) == before


def test_resume_accepts_flags_that_repeat_the_run(copy: Path, preset: Path) -> None:
    proc = run("--out", str(copy), "--resume", "--timesteps", "384", "--seed", "1",
               "--n-envs", "2", "--hyperparams", str(preset), "--algo", "ppo",
               "--normalize")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert json.loads((copy / "summary.json").read_text())["num_timesteps"] >= 384


def test_algorithm_settings_are_checked_for_their_algorithm(tmp_path: Path) -> None:
    from agents.training import resolve_hyperparams

    path = tmp_path / "hp.yml"
    for algo, value, ok in (
        ("ppo", "auto", False),
        ("ppo", "auto_0.1", False),
        ("ppo", 0.01, True),
        ("sac", "auto", True),
        ("sac", "auto_0.1", True),
        ("sac", 0.2, True),
        ("sac", "bogus", False),
        ("sac", "auto_x", False),
    ):
        path.write_text(f"default:\n  ent_coef: {value}\n")
        if ok:
            assert resolve_hyperparams(path, ENV_ID, algo)["ent_coef"] == value
        else:
            with pytest.raises(ValueError, match="ent_coef"):
                resolve_hyperparams(path, ENV_ID, algo)
    for arch in ("[-5]", "[16, 0]", "[1.5]", "{pi: [8], vf: [-1]}", "{pi: [8], nope: [8]}", "8"):
        path.write_text(f"default:\n  policy_kwargs: {{net_arch: {arch}}}\n")
        with pytest.raises(ValueError, match="net_arch"):
            resolve_hyperparams(path, ENV_ID, "ppo")
    for arch in ("[]", "[8, 8]", "{pi: [8], vf: [8]}"):
        path.write_text(f"default:\n  policy_kwargs: {{net_arch: {arch}}}\n")
        assert "net_arch" in resolve_hyperparams(path, ENV_ID, "ppo")["policy_kwargs"]


@pytest.mark.parametrize("where", ["under_a_file", "file"])
def test_out_that_cannot_be_a_folder_is_refused_first(
    tmp_path: Path,
    preset: Path,
    where: str,
    train_module: object,
    capsys: pytest.CaptureFixture[str],
) -> None:
    (tmp_path / "afile").write_text("data")
    out = tmp_path / "afile" / "run" if where == "under_a_file" else tmp_path / "afile"
    argv = ["--hyperparams", str(preset), "--out", str(out), "--no-progress-bar"]
    line = main_error(train_module.main, argv, capsys)  # type: ignore[attr-defined]
    assert "--out" in line and str(tmp_path / "afile") in line
    assert (tmp_path / "afile").read_text() == "data"


def test_out_on_a_read_only_filesystem_is_refused_first(tmp_path: Path, preset: Path) -> None:
    mount = tmp_path / "ro"
    mount.mkdir()
    probe = subprocess.run(
        ["unshare", "-m", "sh", "-c", f"mount -t tmpfs -o ro none {mount} && true"],
        capture_output=True,
    )
    if probe.returncode != 0:
        pytest.skip("needs unshare -m and mount (a private read-only tmpfs)")
    script = (
        f"mount -t tmpfs -o ro none {mount} && exec {sys.executable} {ROOT / 'train.py'} "
        f"--hyperparams {preset} --out {mount / 'run'} --no-progress-bar"
    )
    proc = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True)
    line = assert_one_line_error(proc, "--out")
    assert "not writable" in line and str(mount) in line
