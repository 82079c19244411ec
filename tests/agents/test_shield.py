"""The learned shield (agents.shield): a shielded bundle verifies, loads as one designator, brakes
exactly when its risk model says so, and refuses what it cannot shield."""

from __future__ import annotations

import json
import shutil
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from _scripts import ROOT, TINY, assert_one_line_error, main_error, run_script

import trajext_gym  # noqa: F401
from agents.bundle import MANIFEST, SHIELD, check_manifest, read_bundle
from agents.cli import EVAL_CALLBACK_SEED_BASE, PRETRAIN_SEED_BASE, eval_seed
from agents.learned import load_policy
from agents.shield import ShieldArgs, build_shield, main, shield_seed

BASE = ROOT / "models" / "LeaderFollow-v0" / "maskable_ppo_brake_seed0"
NO_BRAKE = ROOT / "models" / "LeaderFollow-v0" / "safety_critic_seed0"


@pytest.fixture(scope="module")
def shielded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("shield") / "bundle"
    build_shield(ShieldArgs(model=str(BASE), out=str(out), episodes=4, epochs=2, seed=1))
    return out


def test_the_shielded_bundle_verifies_and_names_its_base(shielded: Path) -> None:
    bundle, base = read_bundle(shielded), read_bundle(BASE)
    shield = bundle.manifest["wrappers"]["shield"]
    assert shield == {"threshold": 0.015, "lookahead": 3, "episodes": 4, "base": base.content_hash}
    assert bundle.name == "maskable_ppo_brake_shield"
    assert sorted(bundle.manifest["files"]) == ["model.zip", SHIELD, "vecnormalize.pkl"]
    report = json.loads((shielded / "shield.json").read_text())
    assert report["labelled_decisions"] >= 4 and report["base_content_hash"] == base.content_hash


def _play(designator: object, env: gym.Env, seed: int, steps: int) -> tuple[list, list]:
    obs, _ = env.reset(seed=seed)
    designator.reset(seed=seed)  # type: ignore[attr-defined]
    actions, brakes = [], []
    for _ in range(steps):
        a = designator(obs, env)  # type: ignore[operator]
        actions.append(np.asarray(a).copy())
        brakes.append(designator.last_brake)  # type: ignore[attr-defined]
        obs, _, term, trunc, _ = env.step(a)
        if term or trunc:
            break
    return actions, brakes


def test_certain_risk_always_brakes_and_no_risk_is_the_policy(shielded: Path) -> None:
    env, env_base = gym.make("TrajExt/LeaderFollow-v0"), gym.make("TrajExt/LeaderFollow-v0")
    d, base = load_policy(shielded, env), load_policy(BASE, env_base)
    bias = d.shield[0].net[-1].bias
    with th.no_grad():
        bias.fill_(-40.0)  # risk ~ 4e-18: never above the threshold
    got, _ = _play(d, env, 1_234_567, 40)
    want, _ = _play(base, env_base, 1_234_567, 40)
    assert len(got) == len(want) and all(
        np.array_equal(a, b) for a, b in zip(got, want, strict=True)
    )
    with th.no_grad():
        bias.fill_(40.0)  # risk ~ 1: always above
    _, brakes = _play(d, env, 1_234_567, 20)
    assert all(brakes) and len(brakes) == 20


def test_an_edited_threshold_a_missing_or_a_stray_shield_is_refused(
    shielded: Path, tmp_path: Path
) -> None:
    edited = tmp_path / "edited"
    shutil.copytree(shielded, edited)
    m = json.loads((edited / MANIFEST).read_text())
    m["wrappers"]["shield"]["threshold"] = 0.5
    (edited / MANIFEST).write_text(json.dumps(m))
    with pytest.raises(ValueError, match="manifest_sha256"):
        read_bundle(edited)
    missing = tmp_path / "missing"
    shutil.copytree(shielded, missing)
    (missing / SHIELD).unlink()
    with pytest.raises(ValueError, match=r"shield\.zip is missing"):
        read_bundle(missing)
    stray = tmp_path / "stray"
    shutil.copytree(BASE, stray)
    shutil.copy(shielded / SHIELD, stray / SHIELD)
    with pytest.raises(ValueError, match="does not list it"):
        read_bundle(stray)


def test_a_shield_needs_a_grid_with_a_brake(shielded: Path) -> None:
    m = read_bundle(shielded).manifest
    m["wrappers"] = {**m["wrappers"], "discrete": {**m["wrappers"]["discrete"], "brake": False}}
    with pytest.raises(ValueError, match=r"needs wrappers\.discrete\.brake: true"):
        check_manifest(m, "x")
    m["wrappers"]["shield"] = {**m["wrappers"]["shield"], "nope": 1}
    with pytest.raises(ValueError, match="unknown key"):
        check_manifest(m, "x")


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--out", "o"], "--model is required"),
        (["--model", str(BASE), "--out", "o", "--threshold", "1.5"], "--threshold"),
        (["--model", str(BASE), "--out", "o", "--episodes", "0"], "--episodes"),
        (["--model", str(BASE), "--out", "o", "--seed", "10"], "--seed"),
        (["--model", str(NO_BRAKE), "--out", "{tmp}/o"], "brake: true"),
        (["--model", "{tmp}/nothing", "--out", "{tmp}/o"], "model not found"),
    ],
)
def test_bad_arguments_are_one_line_errors(
    argv: list[str], needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert needle in main_error(main, argv, capsys)
    assert not (tmp_path / "o").exists()


def test_out_is_checked_before_any_episode_and_foreign_files_stay(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "busy"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    argv = ["--model", str(BASE), "--out", str(out)]
    assert "not empty" in main_error(main, argv, capsys)
    assert "left alone" in main_error(main, [*argv, "--overwrite"], capsys)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


def test_overwrite_replaces_a_shield_bundle(shielded: Path, tmp_path: Path) -> None:
    out = tmp_path / "again"
    shutil.copytree(shielded, out)
    build_shield(
        ShieldArgs(model=str(BASE), out=str(out), episodes=2, epochs=1, threshold=0.2,
                   overwrite=True)
    )  # fmt: skip
    assert read_bundle(out).manifest["wrappers"]["shield"]["threshold"] == 0.2


def test_labelling_seeds_meet_no_other_seed_range() -> None:
    first, last = shield_seed(0, 0), shield_seed(9, 10**4 - 1)
    assert PRETRAIN_SEED_BASE + 49 * 10**3 + 999 < first  # demonstrations, seeds < 50
    assert EVAL_CALLBACK_SEED_BASE + 49 * 10**3 < first
    assert last < eval_seed(0, 0)
    assert len({shield_seed(s, i) for s in range(10) for i in (0, 9_999)}) == 20


# -- the shield as the last stage of a train.py run ---------------------------------------------

GRID = "  discrete: {n_directions: 4, radii: [0.5], include_none: true, brake: true}\n"
TINY_MASKABLE = TINY.replace("  eval_freq: 128\n  eval_episodes: 1\n", "  eval_freq: 0\n") + GRID


def test_a_preset_with_a_shield_writes_the_shielded_final_policy(tmp_path: Path) -> None:
    preset = tmp_path / "maskable_ppo_s.yml"
    preset.write_text(TINY_MASKABLE + "  shield: {episodes: 2, epochs: 1}\n")
    out = tmp_path / "run"
    proc = run_script("train.py", "--hyperparams", str(preset), "--out", str(out))
    assert proc.returncode == 0, proc.stderr[-2000:]
    shielded, final = read_bundle(out / "shield"), read_bundle(out)
    assert shielded.manifest["wrappers"]["shield"]["base"] == final.content_hash
    assert shielded.manifest["wrappers"]["shield"]["threshold"] == 0.015  # the default
    summary = json.loads((out / "summary.json").read_text())
    assert summary["shield_wall_time_s"] > 0
    # the stage is agents.shield on the final bundle: the CLI fits the very same risk model
    again = tmp_path / "again"
    build_shield(ShieldArgs(model=str(out), out=str(again), episodes=2, epochs=1))
    weights = [zipfile.ZipFile(d / SHIELD).read("weights.pt") for d in (out / "shield", again)]
    assert weights[0] == weights[1]
    preset.write_text(TINY_MASKABLE)  # the same run without a shield, over the old one
    proc = run_script("train.py", "--hyperparams", str(preset), "--out", str(out), "--overwrite")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert not (out / "shield").exists()


@pytest.mark.parametrize(
    "extra, needle",
    [
        ("  shield: {episodes: 2, nope: 1}\n", "unknown shield key(s) ['nope']"),
        ("  shield: {threshold: 2.0}\n", "threshold must be in (0, 1)"),
        ("  shield: {episodes: true}\n", "shield.episodes must be a int"),
        ("  shield: [1]\n", "shield must be a mapping"),
    ],
)
def test_bad_shield_blocks_are_one_line_errors_before_any_work(
    tmp_path: Path, extra: str, needle: str
) -> None:
    preset = tmp_path / "maskable_ppo_s.yml"
    preset.write_text(TINY_MASKABLE + extra)
    proc = run_script("train.py", "--hyperparams", str(preset), "--out", str(tmp_path / "o"))
    assert needle in assert_one_line_error(proc, "shield")
    assert not (tmp_path / "o").exists()


def test_a_shield_needs_a_brake_in_the_preset(tmp_path: Path) -> None:
    preset = tmp_path / "maskable_ppo_s.yml"
    preset.write_text(TINY_MASKABLE.replace("brake: true", "brake: false") + "  shield: {}\n")
    proc = run_script("train.py", "--hyperparams", str(preset), "--out", str(tmp_path / "o"))
    assert_one_line_error(proc, "shield needs --algo maskable_ppo with discrete.brake: true or")
