"""Designator protocol, registry, CLI plumbing and statistics (no environment needed)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import agents
from agents.base import BaseDesignator, validate_action
from agents.cli import build_parser, eval_seed, parse_args
from agents.evaluation import aggregate, mean_ci95, wilson_ci95
from agents.stats import t_quantile

BOX = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)


def test_registry_names() -> None:
    assert {"random", "pursuit", "feasible_search"} <= set(agents.REGISTRY)
    assert "ppo" not in agents.REGISTRY  # trained policies come from bundles (load_policy)


def test_unknown_designator_names_the_known_ones() -> None:
    env = gym.make("Pendulum-v1")
    with pytest.raises(ValueError, match=r"unknown designator 'nope'.*pursuit"):
        agents.make_designator("nope", env)


def test_register_rejects_duplicates() -> None:
    with pytest.raises(ValueError, match="already registered"):
        agents.register("random")(lambda env, **kw: None)


def test_base_designator_needs_a_box() -> None:
    with pytest.raises(ValueError, match="1-D Box"):
        BaseDesignator(gym.spaces.Discrete(3))


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (np.array([0.0, np.nan]), "non-finite"),
        (np.array([np.inf, 0.0]), "non-finite"),
        (np.array([-np.inf, 0.0]), "non-finite"),
        (np.array([1.5, np.nan]), "non-finite"),  # the non-finite entry is named first
        (np.array([0.0, 1.5]), "outside"),
        (np.array([-1.0 - 1e-6, 0.0]), "outside"),
        (np.array([0.0, 0.0, 0.0]), "shape"),
    ],
)
def test_validate_action_rejects(action: np.ndarray, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        validate_action(action, BOX)


def test_validate_action_casts_to_float32() -> None:
    out = validate_action(np.array([0.25, -1.0]), BOX)
    assert out.dtype == np.float32
    assert out.tolist() == [0.25, -1.0]


def test_random_designator_is_reproducible_and_in_space() -> None:
    a = agents.RandomDesignator(BOX, seed=3)
    b = agents.RandomDesignator(BOX, seed=3)
    xs = np.stack([a(np.zeros(1)) for _ in range(50)])
    ys = np.stack([b(np.zeros(1)) for _ in range(50)])
    np.testing.assert_array_equal(xs, ys)
    assert np.all((xs >= -1) & (xs <= 1)) and xs.dtype == np.float32
    assert len(np.unique(xs[:, 0])) == 50
    a.reset(seed=3)
    np.testing.assert_array_equal(a(np.zeros(1)), xs[0])
    assert isinstance(a, agents.Designator)
    # the draws of numpy's uniform on the space's bounds, bit for bit (an uneven box)
    box = gym.spaces.Box(np.float32([-1.0, 0.0, -2.0]), np.float32([1.0, 3.0, 0.5]))
    c, rng = agents.RandomDesignator(box, seed=9), np.random.default_rng(9)
    for _ in range(100):
        want = rng.uniform(box.low, box.high).astype(np.float32)
        assert c(np.zeros(1)).tobytes() == want.tobytes()


# -- seeds ------------------------------------------------------------------------------------


def test_eval_seeds_are_disjoint_from_training_seeds() -> None:
    evals = {eval_seed(s, i) for s in range(5) for i in range(1000)}
    assert len(evals) == 5000
    training = {s + rank for s in range(50) for rank in range(1000)}
    assert not evals & training


@pytest.mark.parametrize(("seed", "episode"), [(-1, 0), (0, -1), (0, 10**4)])
def test_eval_seed_rejects(seed: int, episode: int) -> None:
    with pytest.raises(ValueError):
        eval_seed(seed, episode)


# -- CLI generation -----------------------------------------------------------------------------


@dataclass
class _Args:
    name: str = field(default="x", metadata={"help": "a name"})
    count: int | None = field(default=None, metadata={"help": "a count"})
    flag: bool = field(default=False, metadata={"help": "a flag"})
    items: list[str] = field(default_factory=lambda: ["a"], metadata={"help": "items"})
    mode: str = field(default="p", metadata={"help": "mode", "choices": ["p", "q"]})


def test_parser_from_dataclass() -> None:
    args = parse_args(_Args, "t", ["--count", "3", "--flag", "--items", "u", "v", "--mode", "q"])
    assert args == _Args(name="x", count=3, flag=True, items=["u", "v"], mode="q")
    assert parse_args(_Args, "t", []) == _Args()
    helptext = build_parser(_Args, "t").format_help()
    for f in dataclasses.fields(_Args):
        assert f.metadata["help"] in helptext


@pytest.mark.parametrize("argv", [["--count", "x"], ["--mode", "r"], ["--bogus", "1"]])
def test_parser_errors_exit_2_in_one_line(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:
        parse_args(_Args, "t", argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "error" in err


# -- statistics ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("df", "table"),
    # two-sided 95% critical values of Student's t (standard statistical tables)
    [(1, 12.706), (2, 4.303), (3, 3.182), (5, 2.571), (10, 2.228), (30, 2.042), (120, 1.980)],
)
def test_t_quantile_matches_tables(df: int, table: float) -> None:
    assert t_quantile(df) == pytest.approx(table, abs=2e-3)


def test_mean_ci95_contains_the_mean_and_shrinks_with_n() -> None:
    rng = np.random.default_rng(0)
    small = rng.normal(5.0, 2.0, 10)
    large = rng.normal(5.0, 2.0, 1000)
    m, s, lo, hi = mean_ci95(small)
    assert lo < m < hi and s == pytest.approx(np.std(small, ddof=1))
    _, _, lo2, hi2 = mean_ci95(large)
    assert hi2 - lo2 < (hi - lo) / 3
    assert mean_ci95([2.0, 2.0, 2.0]) == (2.0, 0.0, 2.0, 2.0)


def test_ci95_coverage_is_about_95_percent() -> None:
    rng = np.random.default_rng(1)
    hits = 0
    for _ in range(2000):
        _, _, lo, hi = mean_ci95(rng.normal(0.0, 1.0, 8))
        hits += lo <= 0.0 <= hi
    assert 0.93 < hits / 2000 < 0.97


def test_aggregate_keys_and_rates() -> None:
    per = {
        "return": [1.0, 3.0],
        "length": [10.0, 20.0],
        "success": [1.0, 0.0],
        "collision": [0.0, 0.0],
        "lost": [0.0, 1.0],
        "restriction_failures": [2.0, 4.0],
        "brakes": [0.0, 1.0],
        "stops": [1.0, 1.0],
        "distance_error": [0.5, 0.7],
        "decision_ms": [0.1, 0.2],
    }
    m = aggregate(per)
    assert m["mean_return"] == 2.0 and m["success_rate"] == 0.5
    assert m["std_return"] == pytest.approx(math.sqrt(2.0))
    assert m["restriction_failures_per_episode"] == 3.0 and m["lost_rate"] == 0.5
    assert m["brakes_per_episode"] == 0.5
    lo, hi = m["ci95_return"]
    assert lo < 2.0 < hi
    assert m["returns"] == [1.0, 3.0]


@pytest.mark.parametrize(
    ("k", "n", "lo", "hi"),
    # Wilson score intervals, z = 1.96 (Newcombe 1998, Table I: 0/10, 1/10, 5/10 examples)
    [(0, 10, 0.0, 0.2775), (1, 10, 0.0179, 0.4042), (5, 10, 0.2366, 0.7634), (10, 10, 0.7225, 1.0)],
)
def test_wilson_interval(k: int, n: int, lo: float, hi: float) -> None:
    got = wilson_ci95(k, n)
    assert got == pytest.approx((lo, hi), abs=1e-3)


def test_rate_intervals_stay_in_unit_range() -> None:
    per = {
        "return": [1.0, 2.0, 3.0],
        "length": [1.0, 1.0, 1.0],
        "success": [0.0, 0.0, 1.0],
        "collision": [1.0, 1.0, 1.0],
        "lost": [0.0, 0.0, 0.0],
        "restriction_failures": [0.0, 0.0, 9.0],
        "brakes": [0.0, 0.0, 0.0],
        "stops": [0.0, 0.0, 0.0],
        "distance_error": [0.1, 0.2, 0.3],
        "decision_ms": [0.1, 0.1, 0.1],
    }
    ci = aggregate(per)["ci95"]
    for key in ("success_rate", "collision_rate", "lost_rate"):
        assert 0.0 <= ci[key][0] <= ci[key][1] <= 1.0
    assert ci["restriction_failures_per_episode"][0] == 0.0


def test_every_interval_contains_its_mean_and_plots_draw(tmp_path: Path) -> None:
    from agents.plots import plot_metrics

    zeros_ones = {k: [0.0] * 5 for k in ("length", "success", "lost", "stops", "decision_ms")}
    per = {
        **zeros_ones,
        "return": [3.0, 1.0, 2.0, 5.0, 4.0],
        "collision": [1.0] * 5,
        "restriction_failures": [0.0, 1.0, 0.0, 0.0, 0.0],
        "brakes": [0.0, 0.0, 2.0, 0.0, 0.0],
        "distance_error": [0.1, 0.2, 0.3, 0.2, 0.1],
    }
    m = aggregate(per)
    for key, (lo, hi) in m["ci95"].items():
        assert lo <= m[key] <= hi, key
    result = {"env_id": "X", "episodes": 5, "seed": 0, "designators": {"a": m, "b": m}}
    plot_metrics(result, tmp_path / "m.png")
    assert (tmp_path / "m.png").stat().st_size > 10_000
