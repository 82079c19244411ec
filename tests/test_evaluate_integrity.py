"""``evaluate.py`` and ``agents.bundle.read_bundle`` against hostile input: every refusal is one
line, comes before any episode is played or any file written, and an unknown key is an error.

The bundles are copies of the committed ``models/LeaderFollow-v0`` ones (no training here); the
episodes, when some are played, are cut to a few steps (``max_episode_steps``).
"""

from __future__ import annotations

import hashlib
import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _scripts import ROOT, assert_one_line_error, main_error, run_script

import evaluate
from agents import evaluation
from agents.evaluation import episodes

MODELS = ROOT / "models" / "LeaderFollow-v0"
ENV_ID = "TrajExt/LeaderFollow-v0"
SHORT = '{"max_episode_steps": 4}'
FAST = ["--episodes", "1", "--no-progress-bar"]


class _Delete:
    """Marker: remove the field (its repr is stable, so test ids agree across xdist workers)."""

    def __repr__(self) -> str:
        return "DELETE"


DELETE = _Delete()


# -- helpers ---------------------------------------------------------------------------------------


def canonical_hash(manifest: dict[str, Any]) -> str:
    """The manifest hash scheme, stated here independently of ``agents.bundle``: SHA-256 of the
    canonical JSON (sorted keys, no whitespace, ASCII) of every field but ``manifest_sha256``."""
    body = {k: v for k, v in manifest.items() if k != "manifest_sha256"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def copy_bundle(name: str, dst: Path) -> Path:
    dst.mkdir(parents=True)
    for f in ("model.zip", "manifest.json"):
        shutil.copy(MODELS / name / f, dst / f)
    return dst


def edit_manifest(
    directory: Path, edit: Callable[[dict[str, Any]], None], *, reseal: bool = True
) -> None:
    """Apply ``edit`` to the bundle's manifest; with ``reseal`` its hash is recomputed, so the
    edit is the only thing wrong with it."""
    path = directory / "manifest.json"
    manifest = json.loads(path.read_text())
    edit(manifest)
    if reseal:
        manifest["manifest_sha256"] = canonical_hash(manifest)
    path.write_text(json.dumps(manifest, indent=2))


def setter(keys: tuple[str, ...], value: Any) -> Callable[[dict[str, Any]], None]:
    def edit(manifest: dict[str, Any]) -> None:
        node = manifest
        for k in keys[:-1]:
            node = node[k]
        if value is DELETE:
            del node[keys[-1]]
        else:
            node[keys[-1]] = value

    return edit


@pytest.fixture
def played(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The reset seeds of the episodes ``evaluate.main`` plays in this test."""
    seeds: list[int] = []
    real = episodes.run_episode

    def spy(env: Any, designator: Any, seed: int, trace: Any = None) -> dict[str, float]:
        seeds.append(seed)
        return real(env, designator, seed, trace)

    monkeypatch.setattr(episodes, "run_episode", spy)
    return seeds


def refused(argv: list[str], capsys: pytest.CaptureFixture[str], played: list[int]) -> str:
    """``evaluate.main(argv)`` exits with status 2 and one line, having played no episode."""
    line = main_error(evaluate.main, [*FAST, *argv], capsys)
    assert played == [], f"{len(played)} episode(s) played before the refusal: {line}"
    return line


# -- 1: one bundle, several spellings --------------------------------------------------------------


def test_one_bundle_spelled_three_ways_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], played: list[int]
) -> None:
    d = copy_bundle("safety_critic_seed0", tmp_path / "d")
    line = refused(
        ["--designators", "pursuit", "--model", str(d), f"{d}/", str(d / "model.zip")],
        capsys,
        played,
    )
    assert "same bundle" in line
    assert repr(str(d)) in line and repr(f"{d}/") in line  # both spellings, named


def test_a_copy_of_a_bundle_is_the_same_bundle(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], played: list[int]
) -> None:
    a = copy_bundle("safety_critic_seed1", tmp_path / "a")
    b = copy_bundle("safety_critic_seed1", tmp_path / "b")
    line = refused(["--designators", "pursuit", "--model", str(a), str(b)], capsys, played)
    assert "same bundle" in line and str(a) in line and str(b) in line


def test_distinct_seeds_are_still_pooled(tmp_path: Path, played: list[int]) -> None:
    out = tmp_path / "r.json"
    argv = [
        *FAST, "--designators", "pursuit", "--env-kwargs", SHORT, "--json", str(out),
        "--model", str(MODELS / "safety_critic_seed0"), str(MODELS / "safety_critic_seed1"),
    ]  # fmt: skip
    assert evaluate.main(argv) == 0
    metrics = json.loads(out.read_text())["designators"]["safety_critic"]
    assert len(metrics["seeds"]) == 2 and len(played) == 3


# -- 2: env kwargs ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ('{"max_episode_steps": "x"}', "max_episode_steps"),
        ('{"max_episode_steps": 2.5}', "max_episode_steps"),
        ('{"max_episode_steps": true}', "max_episode_steps"),
        ('{"max_episode_steps": 0}', "max_episode_steps"),
        ('{"disable_env_checker": "x"}', "disable_env_checker"),
        ('{"render_mode": 3}', "render_mode"),
        ('{"nope": 1}', "nope"),
        ('{"v_max": "fast"}', "v_max"),
    ],
)
def test_bad_env_kwargs_are_refused_before_any_episode(
    kwargs: str, needle: str, capsys: pytest.CaptureFixture[str], played: list[int]
) -> None:
    line = refused(["--designators", "pursuit", "--env-kwargs", kwargs], capsys, played)
    assert "--env-kwargs" in line and needle in line


def test_bad_env_kwargs_is_one_line_from_the_script() -> None:
    proc = run_script(
        "evaluate.py", "--designators", "pursuit", "--episodes", "1", "--no-progress-bar",
        "--env-kwargs", '{"max_episode_steps": "x"}',
    )  # fmt: skip
    assert_one_line_error(proc, "max_episode_steps")


# -- 3: output paths -------------------------------------------------------------------------------


@pytest.mark.parametrize("layout", ["same", "plots_under_json", "json_is_a_plot"])
def test_outputs_that_collide_are_refused_at_the_start(
    tmp_path: Path, layout: str, capsys: pytest.CaptureFixture[str], played: list[int]
) -> None:
    json_path = tmp_path / "out"
    plots = {
        "same": tmp_path / "out",
        "plots_under_json": tmp_path / "out" / "plots",
        "json_is_a_plot": tmp_path,
    }[layout]
    if layout == "json_is_a_plot":
        json_path = tmp_path / "LeaderFollow_metrics.png"
    line = refused(
        ["--designators", "pursuit", "--json", str(json_path), "--plots", str(plots)],
        capsys,
        played,
    )
    assert "--json" in line and "--plots" in line
    assert not json_path.exists() and sorted(tmp_path.iterdir()) == []  # nothing written


# -- 4: malformed manifests ------------------------------------------------------------------------

MALFORMED = [
    (("observation_space",), {}, "observation_space"),
    (("observation_space", "shape"), [49.5], "observation_space"),
    (("observation_space", "low"), [0.0], "observation_space"),
    (("action_space", "n"), "18", "action_space"),
    (("action_space", "n"), 0, "action_space"),
    (("env_action_space", "dtype"), "float32", "env_action_space"),
    (("wrappers",), None, "wrappers"),
    (("wrappers", "colour"), 1, "wrappers"),
    (("wrappers", "discrete", "colour"), 1, "wrappers.discrete"),
    (("wrappers", "discrete", "n_directions"), "8", "wrappers.discrete"),
    (("wrappers", "discrete", "radii"), [], "wrappers.discrete"),
    (("wrappers", "residual"), {"base": "pursuit", "scale": 0.25}, "exclude"),
    (("wrappers", "rejection_penalty"), -1.0, "rejection_penalty"),
    (("num_timesteps",), "60124", "num_timesteps"),
    (("num_timesteps",), -1, "num_timesteps"),
    (("normalize",), "false", "normalize"),
    (("designator",), "", "designator"),
    (("designator",), "../../x", "designator"),
    (("algo",), "dqn", "algo"),
    (("env_id",), 5, "env_id"),
    (("env_id",), DELETE, "env_id"),
    (("env_config",), [], "env_config"),
    (("env_config", "world"), None, "env_config"),
    (("env_config", "warp"), 9, "env_config"),
    (("env_kwargs",), [], "env_kwargs"),
    (("env_kwargs", "nope"), 1, "env_kwargs"),
    (("seed",), "0", "seed"),
    (("versions",), [], "versions"),
    (("files", "extra.bin"), "0" * 64, "files"),
    (("files", "model.zip"), 123, "files"),
    (("colour",), "blue", "colour"),
]


@pytest.mark.parametrize(("keys", "value", "needle"), MALFORMED, ids=lambda v: str(v)[:30])
def test_malformed_manifest_fields_are_refused_in_one_line(
    tmp_path: Path, keys: tuple[str, ...], value: Any, needle: str
) -> None:
    from agents.bundle import read_bundle

    d = copy_bundle("safety_critic_seed0", tmp_path / "d")
    edit_manifest(d, setter(keys, value))
    with pytest.raises(ValueError, match=r"\S") as info:
        read_bundle(d)
    message = str(info.value)
    assert needle in message and "\n" not in message, message


def test_malformed_manifest_is_refused_by_evaluate_before_any_episode(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], played: list[int]
) -> None:
    d = copy_bundle("safety_critic_seed0", tmp_path / "d")
    edit_manifest(d, setter(("observation_space",), {}))
    line = refused(["--designators", "pursuit", "--model", str(d)], capsys, played)
    assert "observation_space" in line


# -- 5: every model loads before any episode -------------------------------------------------------


def test_a_model_that_hashes_right_but_does_not_load_is_refused_first(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], played: list[int]
) -> None:
    good = copy_bundle("safety_critic_seed0", tmp_path / "good")
    bad = copy_bundle("safety_critic_seed1", tmp_path / "bad")
    data = (bad / "model.zip").read_bytes()
    (bad / "model.zip").write_bytes(data[: len(data) // 2])  # saved corrupt, hashed as saved
    digest = hashlib.sha256((bad / "model.zip").read_bytes()).hexdigest()
    edit_manifest(bad, setter(("files", "model.zip"), digest))
    line = refused(
        ["--designators", "pursuit", "--env-kwargs", SHORT, "--model", str(good), str(bad)],
        capsys,
        played,
    )
    assert "cannot be loaded" in line and str(bad) in line


# -- 6, 7: baseline and envs -----------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["--designators", "pursuit", "random", "--baseline", "foo"],
        ["--designators", "random", "--baseline", "pursuit"],  # asked for, but not in the run
    ],
)
def test_a_baseline_not_in_the_run_is_refused(
    argv: list[str], capsys: pytest.CaptureFixture[str], played: list[int]
) -> None:
    line = refused(argv, capsys, played)
    assert "--baseline" in line and argv[-1] in line


def test_the_default_baseline_is_pursuit_when_it_runs(tmp_path: Path, played: list[int]) -> None:
    out = tmp_path / "r.json"
    base = [*FAST, "--env-kwargs", SHORT, "--json", str(out)]
    assert evaluate.main([*base, "--designators", "random", "pursuit"]) == 0
    assert set(json.loads(out.read_text())["comparisons"]) == {"random"}
    assert evaluate.main([*base, "--designators", "random"]) == 0  # no pursuit: no comparisons
    assert json.loads(out.read_text())["comparisons"] == {}


def test_a_duplicated_env_is_refused(capsys: pytest.CaptureFixture[str], played: list[int]) -> None:
    line = refused(
        ["--designators", "pursuit", "--env", ENV_ID, "TrajExt/LeaderFollowOpen-v0", ENV_ID],
        capsys,
        played,
    )
    assert "--env" in line and ENV_ID in line


# -- 8: the manifest's own hash --------------------------------------------------------------------


@pytest.mark.parametrize(
    ("keys", "value"),
    [
        (("wrappers", "discrete", "radii"), [0.2, 0.6]),
        (("wrappers", "discrete", "include_none"), False),
        (("wrappers", "rejection_penalty"), 0.5),
        (("env_config", "v_max"), 0.3),
        (("num_timesteps",), 1),
        (("seed",), 7),
        (("designator",), "renamed"),
    ],
)
def test_an_edited_manifest_is_refused(tmp_path: Path, keys: tuple[str, ...], value: Any) -> None:
    from agents.bundle import read_bundle

    d = copy_bundle("safety_critic_seed0", tmp_path / "d")
    edit_manifest(d, setter(keys, value), reseal=False)
    with pytest.raises(ValueError, match="manifest_sha256"):
        read_bundle(d)


def test_a_manifest_without_its_hash_is_refused(tmp_path: Path) -> None:
    from agents.bundle import read_bundle

    d = copy_bundle("safety_critic_seed0", tmp_path / "d")
    edit_manifest(d, setter(("manifest_sha256",), DELETE), reseal=False)
    with pytest.raises(ValueError, match="manifest_sha256"):
        read_bundle(d)


def test_committed_manifests_carry_the_canonical_hash() -> None:
    from agents.bundle import read_bundle

    for path in sorted(MODELS.glob("*/manifest.json")):
        manifest = json.loads(path.read_text())
        assert manifest["manifest_sha256"] == canonical_hash(manifest), path
        assert read_bundle(path.parent).content_hash == manifest["manifest_sha256"]


# -- 9: statistics the manifest does not list ------------------------------------------------------


def test_unlisted_statistics_next_to_the_model_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], played: list[int]
) -> None:
    from agents.bundle import read_bundle

    d = copy_bundle("safety_critic_seed0", tmp_path / "d")
    (d / "vecnormalize.pkl").write_bytes(b"statistics of some other run")
    with pytest.raises(ValueError, match=r"vecnormalize\.pkl is there but the manifest") as info:
        read_bundle(d)
    assert "\n" not in str(info.value)
    refused(["--designators", "pursuit", "--model", str(d / "model.zip")], capsys, played)


# -- the t quantile (scipy) ------------------------------------------------------------------------

# (ci_low, ci_high) of the scipy-free quantile this replaced, for x_i = 10 + 3 sin(1.7 i) + 0.01 i
OLD_CI = {
    2: (-7.471477974905575, 30.456472406262982),
    3: (5.841119615338133, 15.651127801513141),
    5: (7.4873906060293605, 12.917916246654453),
    30: (9.324652647121201, 10.920975616288363),
    200: (10.685689318104458, 11.297722911551844),
    1000: (14.775662962224594, 15.220565292784904),
}


@pytest.mark.parametrize("n", sorted(OLD_CI))
def test_t_interval_is_unchanged_by_scipy(n: int) -> None:
    import scipy.stats

    from agents.stats import t_quantile

    x = 10 + 3 * np.sin(1.7 * np.arange(n)) + 0.01 * np.arange(n)
    _, _, lo, hi = evaluation.mean_ci95(x)
    assert lo == pytest.approx(OLD_CI[n][0], abs=1e-12)
    assert hi == pytest.approx(OLD_CI[n][1], abs=1e-12)
    assert t_quantile(n - 1) == float(scipy.stats.t.ppf(0.975, n - 1))


def test_deliberate_brakes_are_counted_apart_from_rejections() -> None:
    """A rejection the designator asked for (``last_brake``) is a brake, not a restriction
    failure; the two counts add up to the rejected steps."""
    import gymnasium as gym

    import agents

    class HalfBraking(agents.base.BaseDesignator):
        """Pursuit, but every third decision designates a waypoint far out of reach, as a brake
        on the first of them and as a plain (unintended) request on the others."""

        def __init__(self, env: Any) -> None:
            super().__init__(env.action_space)
            self.pursuit = agents.make_designator("pursuit", env)
            self.k = 0

        def reset(self, seed: int | None = None) -> None:
            self.k = 0

        def act(self, obs: Any, env: Any = None) -> Any:
            self.k += 1
            self.last_brake = self.k % 6 == 3
            if self.k % 3 == 0:
                return np.array([1.0, 1.0], dtype=np.float32)
            return self.pursuit(obs)

    env = gym.make("TrajExt/LeaderFollow-v0", max_episode_steps=60)
    rejected: list[bool] = []
    step = env.step

    def recording_step(action: Any) -> Any:
        out = step(action)
        rejected.append(bool(out[4]["restriction_failed"]))
        return out

    env.step = recording_step  # type: ignore[method-assign]
    designator = HalfBraking(env.unwrapped)
    out = evaluation.run_episode(env, designator, seed=1_070_000)
    assert out["brakes"] > 0 and out["restriction_failures"] > 0
    assert out["brakes"] + out["restriction_failures"] == sum(rejected)
    assert evaluation.METRIC_OF["brakes"] == "brakes_per_episode"
