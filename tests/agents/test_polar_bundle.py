"""A PolarWaypoints policy end to end: the preset checks, the bundle's ``wrappers.polar``, and a
loaded designator that acts exactly as the policy did through the training wrapper."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from _scripts import TINY, run_script

import trajext_gym  # noqa: F401
from agents.bundle import MANIFEST, check_manifest, read_bundle
from agents.learned import load_policy
from trajext_gym.envs import PolarWaypoints

ENV_ID = "TrajExt/LeaderFollow-v0"
PRESET = TINY + "  polar: {n_directions: 8, radii: [0.5, 1.0]}\n"


@pytest.fixture(scope="module")
def polar_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("polar")
    (root / "p.yml").write_text(PRESET)
    out = root / "run"
    proc = run_script(
        "train.py", "--hyperparams", str(root / "p.yml"), "--out", str(out), "--no-progress-bar"
    )
    assert proc.returncode == 0, proc.stderr
    return out


def test_the_bundle_records_polar_and_verifies(polar_run: Path) -> None:
    bundle = read_bundle(polar_run)
    w = bundle.manifest["wrappers"]
    assert w["polar"] == {
        "n_directions": 8,
        "radii": [0.5, 1.0],
        "mode": "nearest",
        "brake_threshold": 0.0,
    }
    assert w["discrete"] is None and w["residual"] is None
    assert bundle.manifest["action_space"]["shape"] == [3]
    assert bundle.manifest["env_action_space"]["shape"] == [2]


def test_the_loaded_designator_acts_as_the_training_wrapper(polar_run: Path) -> None:
    """Same seed: the designator (its own PolarWaypoints on the evaluation env) and the policy
    stepped through the training wrapper give the same env actions, bit for bit."""
    bundle = read_bundle(polar_run)
    env_a = gym.make(ENV_ID)
    designator = load_policy(polar_run, env_a)
    assert designator.uses_env and designator.polar is not None
    model, stats = designator.model, designator.vecnormalize
    env_b = PolarWaypoints(gym.make(ENV_ID), **bundle.manifest["wrappers"]["polar"])
    obs_a, _ = env_a.reset(seed=4)
    obs_b, _ = env_b.reset(seed=4)
    brakes = 0
    for _ in range(150):
        wp_a = designator(obs_a, env_a)
        x = np.asarray(stats.normalize_obs(obs_b[None, :]), dtype=np.float32)
        raw, _ = model.predict(x, deterministic=True)
        wp_b = env_b.action(raw.reshape(-1))
        np.testing.assert_array_equal(wp_a, wp_b)
        assert designator.last_brake == env_b.last_brake
        brakes += int(env_b.last_brake)
        obs_a, _, term, trunc, _ = env_a.step(wp_a)
        obs_b, _, _, _, _ = env_b.env.step(wp_b)
        np.testing.assert_array_equal(obs_a, obs_b)
        if term or trunc:
            break


def test_evaluate_runs_a_polar_bundle(polar_run: Path, tmp_path: Path) -> None:
    proc = run_script(
        "evaluate.py", "--designators", "pursuit", "--episodes", "2", "--model", str(polar_run),
        "--json", str(tmp_path / "e.json"), "--no-progress-bar",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((tmp_path / "e.json").read_text())["designators"]["p"]
    assert len(metrics["returns"]) == 2


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda w: w["polar"].update(bogus=1), "wrappers.polar has unknown key"),
        (lambda w: w["polar"].update(radii=[]), "wrappers.polar.radii"),
        (lambda w: w.update(residual={"base": "pursuit", "scale": 0.5}), "excludes"),
    ],
)
def test_a_bad_polar_manifest_is_refused(polar_run: Path, edit: object, needle: str) -> None:
    manifest = copy.deepcopy(json.loads((polar_run / MANIFEST).read_text()))
    edit(manifest["wrappers"])  # type: ignore[operator]
    with pytest.raises(ValueError, match=needle):
        check_manifest(manifest, "m.json")


@pytest.mark.parametrize(
    ("algo", "extra", "needle"),
    [
        ("maskable_ppo", "  polar: true\n  discrete: {n_directions: 4}\n", "polar is a continuous"),
        ("ppo", "  polar: {n_directions: 8, nope: 1}\n", "polar must be true or a mapping"),
        ("ppo", "  polar: true\n  residual: {base: pursuit}\n", "polar excludes residual"),
        ("ppo", "  shield: {episodes: 10}\n", "shield needs"),
        ("sac", "  polar: false\n  shield: {episodes: 10}\n", "shield needs"),
    ],
)
def test_bad_polar_presets_are_refused(tmp_path: Path, algo: str, extra: str, needle: str) -> None:
    from agents.training import resolve_hyperparams

    (tmp_path / "hp.yml").write_text("default:\n" + extra)
    with pytest.raises(ValueError, match=needle):
        resolve_hyperparams(tmp_path / "hp.yml", ENV_ID, algo)


def test_polar_true_is_recorded_with_explicit_settings(tmp_path: Path) -> None:
    from agents.training import resolve_hyperparams

    (tmp_path / "hp.yml").write_text("default:\n  polar: true\n")
    hp = resolve_hyperparams(tmp_path / "hp.yml", ENV_ID, "ppo")
    assert hp["polar"] == {
        "n_directions": 16,
        "radii": [0.25, 0.5, 0.75, 1.0],
        "mode": "nearest",
        "brake_threshold": 0.0,
    }


def test_a_polar_policy_takes_a_shield_that_brakes_by_its_gate(
    polar_run: Path, tmp_path: Path
) -> None:
    import torch as th

    from agents.shield import ShieldArgs, build_shield

    out = tmp_path / "shielded"
    build_shield(ShieldArgs(model=str(polar_run), out=str(out), episodes=3, epochs=1, seed=2))
    bundle = read_bundle(out)
    assert (
        bundle.manifest["wrappers"]["polar"] == read_bundle(polar_run).manifest["wrappers"]["polar"]
    )
    env, env_base = gym.make(ENV_ID), gym.make(ENV_ID)
    d, base = load_policy(out, env), load_policy(polar_run, env_base)
    bias = d.shield[0].net[-1].bias
    for value, always_brakes in ((-40.0, False), (40.0, True)):
        with th.no_grad():
            bias.fill_(value)
        obs, _ = env.reset(seed=77)
        obs_base, _ = env_base.reset(seed=77)
        for _ in range(25):
            a = d(obs, env)
            if always_brakes:
                assert d.last_brake
            else:  # no risk: the policy's own action, step for step
                np.testing.assert_array_equal(a, base(obs_base, env_base))
                obs_base, *_ = env_base.step(a)
            obs, _, term, trunc, _ = env.step(a)
            if term or trunc:
                break


def test_a_polar_preset_takes_a_shield_block(tmp_path: Path) -> None:
    from agents.training import resolve_hyperparams

    (tmp_path / "hp.yml").write_text("default:\n  polar: true\n  shield: {episodes: 10}\n")
    hp = resolve_hyperparams(tmp_path / "hp.yml", ENV_ID, "sac")
    assert hp["shield"]["episodes"] == 10 and hp["polar"]["mode"] == "nearest"


def test_bad_polar_values_are_one_line_errors_before_any_work(tmp_path: Path) -> None:
    from _scripts import assert_one_line_error

    for value, needle in (("{radii: [2.0]}", "radii"), ("{mode: far}", "mode")):
        (tmp_path / "p.yml").write_text(TINY + f"  polar: {value}\n")
        proc = run_script(
            "train.py", "--hyperparams", str(tmp_path / "p.yml"), "--out", str(tmp_path / "o")
        )
        assert_one_line_error(proc, needle)
        assert not (tmp_path / "o").exists()
