"""agents.stats: paired differences, seed aggregates, probability of improvement, learning curves."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.stats
from rliable import metrics

from agents import stats

REPS = 2_000  # small: the whole file runs in a few seconds


def _dyadic(x: np.ndarray) -> np.ndarray:
    """Values on a 1/64 grid, so ``a - (a - 5)`` is exactly 5 in floating point."""
    return np.round(x * 64.0) / 64.0


# -- paired_difference ----------------------------------------------------------------------------


def test_identical_inputs_are_on_par() -> None:
    a = np.random.default_rng(0).normal(100.0, 30.0, 300)
    r = stats.paired_difference(a, a.copy(), reps=REPS)
    assert r.mean == 0.0
    assert r.ci[0] <= 0.0 <= r.ci[1]
    assert r.verdict == "on par" and not r.beats
    assert r.frac_positive == 0.0 and r.frac_negative == 0.0
    assert r.n == 300


def test_noise_free_shift_is_exact_and_better() -> None:
    a = _dyadic(np.random.default_rng(1).normal(100.0, 30.0, 250))
    r = stats.paired_difference(a, a - 5.0, reps=REPS)
    assert r.mean == 5.0
    assert r.ci[0] == pytest.approx(5.0, abs=1e-9) and r.ci[1] == pytest.approx(5.0, abs=1e-9)
    assert r.verdict == "better" and r.beats
    assert r.frac_positive == 1.0 and r.frac_negative == 0.0


def _paired_normals(n: int = 2000, seed: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Two N(·, sd 10) samples, means 1 apart, paired: a shared episode effect (sd √91) + own
    noise (sd 3) each — so the difference has sd 3√2 and the paired CI is ≈ 1 ± 0.19."""
    rng = np.random.default_rng(seed)
    episode = rng.normal(50.0, np.sqrt(91.0), n)
    return episode + 1.0 + rng.normal(0.0, 3.0, n), episode + rng.normal(0.0, 3.0, n)


def test_large_normal_sample_ci_covers_the_true_difference() -> None:
    a, b = _paired_normals()
    assert np.std(a) == pytest.approx(10.0, rel=0.05) and np.std(b) == pytest.approx(10.0, rel=0.05)
    r = stats.paired_difference(a, b, reps=REPS)
    assert r.ci[0] <= 1.0 <= r.ci[1]
    assert r.ci[0] > 0.0
    assert r.verdict == "better"
    assert 0.5 < r.frac_positive < 0.7  # P(N(1, 18) > 0) ≈ 0.59
    rev = stats.paired_difference(b, a, reps=REPS)
    assert rev.verdict == "worse"
    assert rev.mean == pytest.approx(-r.mean)
    assert rev.frac_positive == r.frac_negative


def test_independent_normals_n2000() -> None:
    """The literal case (independent samples, sd 10, means 1 apart): the SE is √200/√2000 ≈ 0.32."""
    rng = np.random.default_rng(3)
    a, b = rng.normal(1.0, 10.0, 2000), rng.normal(0.0, 10.0, 2000)
    r = stats.paired_difference(a, b, reps=REPS)
    assert r.ci[0] <= 1.0 <= r.ci[1]
    assert r.ci[1] - r.ci[0] == pytest.approx(2 * 1.96 * np.sqrt(200 / 2000), rel=0.1)


def test_one_dimensional_case_matches_scipy_percentile_bootstrap() -> None:
    rng = np.random.default_rng(4)
    episode = rng.normal(0.0, 30.0, 400)  # shared: an unpaired bootstrap would be 4x wider
    a, b = episode + rng.normal(3.0, 10.0, 400), episode + rng.normal(0.0, 10.0, 400)
    r = stats.paired_difference(a, b, reps=5_000, seed=0)
    ref = scipy.stats.bootstrap(
        (a, b),
        lambda x, y, axis: np.mean(x - y, axis=axis),
        paired=True,
        method="percentile",
        n_resamples=5_000,
        rng=np.random.default_rng(0),
    ).confidence_interval
    se = np.std(a - b, ddof=1) / np.sqrt(a.size)
    # Monte Carlo error of a 5,000-replicate percentile endpoint ≈ 0.04 se each
    assert r.ci[0] == pytest.approx(ref.low, abs=0.2 * se)
    assert r.ci[1] == pytest.approx(ref.high, abs=0.2 * se)


def test_identical_seed_rows_equal_the_single_row() -> None:
    rng = np.random.default_rng(5)
    a, b = rng.normal(10.0, 5.0, 220), rng.normal(9.0, 5.0, 220)
    one = stats.paired_difference(a, b, reps=REPS, seed=7)
    many = stats.paired_difference(np.tile(a, (3, 1)), b, reps=REPS, seed=7)
    assert many.seeds == (3, 1) and one.seeds == (1, 1)
    assert many.mean == pytest.approx(one.mean, rel=1e-12)
    np.testing.assert_allclose(many.ci, one.ci, rtol=1e-12)
    assert (many.frac_positive, many.frac_negative, many.verdict) == (
        one.frac_positive,
        one.frac_negative,
        one.verdict,
    )


def test_seed_rows_are_resampled_whole() -> None:
    """A training seed's systematic offset widens the CI (it would not if seeds were picked per
    episode, rliable-style): offsets −8, 0, +8 on top of a +4 advantage make it "on par"."""
    rng = np.random.default_rng(6)
    base = rng.normal(100.0, 30.0, 200)
    b = base + rng.normal(0.0, 5.0, 200)
    a = base[None] + 4.0 + rng.normal(0.0, 5.0, (3, 200)) + np.array([[-8.0], [0.0], [8.0]])
    pooled = stats.paired_difference(a.mean(axis=0), b, reps=REPS)
    by_seed = stats.paired_difference(a, b, reps=REPS)
    assert pooled.verdict == "better"
    assert by_seed.verdict == "on par"
    assert by_seed.mean == pytest.approx(pooled.mean)
    assert by_seed.ci[1] - by_seed.ci[0] > 3 * (pooled.ci[1] - pooled.ci[0])


def test_deterministic_under_a_fixed_seed() -> None:
    rng = np.random.default_rng(8)
    a, b = rng.normal(1.0, 10.0, (3, 200)), rng.normal(0.0, 10.0, 200)
    r1 = stats.paired_difference(a, b, reps=REPS, seed=11)
    r2 = stats.paired_difference(a, b, reps=REPS, seed=11)
    r3 = stats.paired_difference(a, b, reps=REPS, seed=12)
    assert r1 == r2
    assert r1.ci != r3.ci
    assert r1.mean == r3.mean


@pytest.mark.parametrize(
    ("a", "b", "match"),
    [
        (np.ones(10), np.ones(9), "same episodes"),
        (np.ones((3, 10)), np.ones(9), "same episodes"),
        (np.array([1.0, np.nan, 2.0]), np.ones(3), "NaN"),
        (np.ones(3), np.array([1.0, np.inf, 2.0]), "NaN or inf"),
        (np.array([]), np.array([]), "empty"),
        (np.ones((2, 0)), np.ones(0), "empty"),
        (np.ones((2, 2, 2)), np.ones(2), "shape"),
        (["x", "y"], [1.0, 2.0], "numeric"),
    ],
)
def test_bad_input_raises_a_one_line_value_error(a: object, b: object, match: str) -> None:
    with pytest.raises(ValueError, match=match) as info:
        stats.paired_difference(a, b, reps=10)  # type: ignore[arg-type]
    assert "\n" not in str(info.value)


def test_bad_options_raise() -> None:
    with pytest.raises(ValueError, match="reps"):
        stats.paired_difference(np.ones(3), np.ones(3), reps=0)
    with pytest.raises(ValueError, match="confidence"):
        stats.paired_difference(np.ones(3), np.ones(3), confidence=1.5)
    with pytest.raises(ValueError, match="scheme"):
        stats.aggregate_over_seeds(np.ones((2, 3)), scheme="nope")  # type: ignore[arg-type]


def test_paired_difference_to_dict_is_json() -> None:
    r = stats.paired_difference(np.arange(20.0), np.arange(20.0) - 1.0, reps=50)
    d = json.loads(json.dumps(r.to_dict()))
    assert d["ci"] == [1.0, 1.0] and d["verdict"] == "better" and d["seeds"] == [1, 1]
    assert set(d) >= {"mean", "ci", "frac_positive", "frac_negative", "n", "verdict"}


# -- aggregate_over_seeds -------------------------------------------------------------------------


@pytest.mark.parametrize("scheme", ["two-way", "rliable"])
def test_iqm_matches_scipy_trim_mean(scheme: str) -> None:
    scores = np.random.default_rng(9).gamma(2.0, 30.0, (3, 201))
    out = stats.aggregate_over_seeds(scores, reps=300, scheme=scheme)  # type: ignore[arg-type]
    assert out["iqm"] == pytest.approx(scipy.stats.trim_mean(scores.ravel(), 0.25), rel=1e-12)
    assert out["mean"] == pytest.approx(scores.mean(), rel=1e-12)
    np.testing.assert_allclose(out["per_seed_means"], scores.mean(axis=1))
    assert out["iqm_ci"][0] < out["iqm"] < out["iqm_ci"][1]
    assert out["mean_ci"][0] < out["mean"] < out["mean_ci"][1]
    assert (out["seeds"], out["episodes"], out["scheme"]) == (3, 201, scheme)
    json.dumps(out)


def test_aggregate_is_deterministic_and_leaves_the_global_rng_alone() -> None:
    scores = np.random.default_rng(10).normal(0.0, 1.0, (3, 50))
    state = np.random.get_state()  # noqa: NPY002
    r1 = stats.aggregate_over_seeds(scores, reps=200, seed=3, scheme="rliable")
    after = np.random.get_state()  # noqa: NPY002
    assert all(np.array_equal(x, y) for x, y in zip(state[1:3], after[1:3], strict=True))
    assert stats.aggregate_over_seeds(scores, reps=200, seed=3, scheme="rliable") == r1
    two = stats.aggregate_over_seeds(scores, reps=200, seed=3)
    assert stats.aggregate_over_seeds(scores, reps=200, seed=3) == two


def test_aggregate_single_row() -> None:
    out = stats.aggregate_over_seeds(np.arange(10.0), reps=100)
    assert out["seeds"] == 1 and out["seed_std"] is None
    assert out["mean"] == 4.5


# -- probability_of_improvement -------------------------------------------------------------------


def test_poi_of_clearly_separated_arrays_is_one() -> None:
    rng = np.random.default_rng(12)
    x, y = rng.normal(100.0, 1.0, (3, 200)), rng.normal(0.0, 1.0, 200)
    r = stats.probability_of_improvement(x, y, reps=REPS)
    assert r.probability == 1.0 and r.ci == (1.0, 1.0)
    assert stats.probability_of_improvement(y, x, reps=REPS).probability == 0.0


@pytest.mark.parametrize("scheme", ["two-way", "rliable"])
def test_poi_of_identical_arrays_is_one_half(scheme: str) -> None:
    x = np.random.default_rng(13).normal(0.0, 1.0, (3, 200))
    r = stats.probability_of_improvement(x, x.copy(), reps=REPS, scheme=scheme)  # type: ignore[arg-type]
    assert r.probability == pytest.approx(0.5)
    assert r.ci[0] <= 0.5 <= r.ci[1]


def test_poi_matches_rliable_and_paired_fractions() -> None:
    rng = np.random.default_rng(14)
    x = np.round(rng.normal(1.0, 3.0, (3, 150)))  # rounded: ties happen
    y = np.round(rng.normal(0.0, 3.0, (1, 150)))
    batched = stats._poi_batched(x[None], y[None])[0]
    assert batched == pytest.approx(metrics.probability_of_improvement(x, y), rel=1e-12)
    x1 = x[:1]
    d = stats.paired_difference(x1, y, reps=10)
    ties = 1.0 - d.frac_positive - d.frac_negative
    p = stats.probability_of_improvement(x1, y, reps=200)
    assert p.probability == pytest.approx(d.frac_positive + 0.5 * ties)
    assert p.ci[0] < p.probability < p.ci[1]
    json.dumps(p.to_dict())


def test_poi_bad_input() -> None:
    with pytest.raises(ValueError, match="same episodes"):
        stats.probability_of_improvement(np.ones((3, 5)), np.ones((1, 4)))


# -- learning curves ------------------------------------------------------------------------------


def _write_run(root: Path, name: str, steps: list[int], per_eval: list[float]) -> Path:
    run = root / name
    (run / "eval").mkdir(parents=True)
    results = np.array([[v - 1.0, v, v + 1.0] for v in per_eval])  # mean v per evaluation
    np.savez(
        run / "eval" / "evaluations.npz",
        timesteps=np.array(steps),
        results=results,
        ep_lengths=np.full_like(results, 100.0),
    )
    return run


def test_learning_curves_mean_and_t_ci(tmp_path: Path) -> None:
    r1 = _write_run(tmp_path, "s0", [1000, 2000, 3000], [10.0, 20.0, 30.0])
    r2 = _write_run(tmp_path, "s1", [1000, 2000, 3000, 4000], [20.0, 40.0, 60.0, 80.0])
    c = stats.learning_curves([r1, r2])
    assert c["timesteps"] == [1000, 2000, 3000]  # the common ones: s1's 4000 is dropped
    np.testing.assert_allclose(c["mean"], [15.0, 30.0, 45.0])
    assert c["per_run"] == [[10.0, 20.0, 30.0], [20.0, 40.0, 60.0]]
    lo, hi = scipy.stats.t.interval(
        0.95, df=1, loc=15.0, scale=np.std([10.0, 20.0], ddof=1) / 2**0.5
    )
    assert c["ci_low"][0] == pytest.approx(lo) and c["ci_high"][0] == pytest.approx(hi)
    assert c["ep_length"] == [100.0, 100.0, 100.0]
    assert c["n_runs"] == 2
    json.dumps(c)
    # the eval dir or the file itself work too
    same = stats.learning_curves([r1 / "eval", r2 / "eval" / "evaluations.npz"])
    assert same["mean"] == c["mean"]


def test_learning_curves_bad_input(tmp_path: Path) -> None:
    r1 = _write_run(tmp_path, "s0", [1000, 2000], [1.0, 2.0])
    r2 = _write_run(tmp_path, "s1", [5000, 6000], [1.0, 2.0])
    with pytest.raises(ValueError, match="share no evaluation timestep"):
        stats.learning_curves([r1, r2])
    with pytest.raises(FileNotFoundError, match=r"evaluations\.npz"):
        stats.learning_curves([tmp_path / "missing"])
    with pytest.raises(ValueError, match="at least one"):
        stats.learning_curves([])
    bad = tmp_path / "bad.npz"
    np.savez(bad, timesteps=np.array([1, 2, 3]), results=np.ones((2, 4)))
    with pytest.raises(ValueError, match="n_evals"):
        stats.learning_curves([bad])
    nokey = tmp_path / "nokey.npz"
    np.savez(nokey, timesteps=np.array([1]))
    with pytest.raises(ValueError, match="missing"):
        stats.learning_curves([nokey])
    junk = tmp_path / "junk.npz"
    junk.write_text("not a zip")
    with pytest.raises(ValueError, match="cannot read"):
        stats.learning_curves([junk])


def test_single_run_has_no_ci(tmp_path: Path) -> None:
    c = stats.learning_curves([_write_run(tmp_path, "s0", [10, 20], [1.0, 3.0])])
    assert c["mean"] == [1.0, 3.0] and c["ci_low"] is None and c["std"] is None


def test_plot_learning_curves_writes_a_png(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    runs = [_write_run(tmp_path, f"s{i}", [1000, 2000, 3000], [i, 2.0 + i, 5.0]) for i in range(3)]
    out = stats.plot_learning_curves(
        {"ppo": stats.learning_curves(runs), "one": stats.learning_curves(runs[:1])},
        tmp_path / "fig" / "curves.png",
    )
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_learning_curves_names_the_extra(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    for mod in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, mod)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(ImportError, match=r"trajext-gym\[render\]"):
        stats.plot_learning_curves({"x": {"timesteps": [1], "mean": [1.0]}}, tmp_path / "x.png")
