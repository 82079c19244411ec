"""Statistics of a benchmark that can tell: paired differences, seed aggregates, learning curves.

The benchmarking standard these functions serve: evaluation seeds disjoint from training seeds,
≥ 3 training seeds per learned designator, ≥ 200 episodes per designator and level, and every
comparison *paired* — episode ``i`` of every designator is reset with the same seed
(``agents.cli.eval_seed``), so per-episode returns line up column by column.

Shapes. A designator's per-episode returns on one level are an array ``(seeds, episodes)``: one
row per training seed of a learned designator, a single row (or a plain ``(episodes,)`` vector)
for a heuristic, which has no training seed. Column ``i`` is the same episode for every
designator.

Public API (all results JSON-ready: ``to_dict()`` on the dataclasses, plain ``dict``/``list``/
``float`` elsewhere):

* :func:`paired_difference` — mean of ``a - b`` over episodes with a bootstrap CI, the fraction
  of episodes where ``a`` is ahead/behind, and the verdict ``"better"`` (CI above 0: ``a`` *beats*
  ``b``), ``"worse"`` (CI below 0) or ``"on par"`` (CI contains 0);
* :func:`aggregate_over_seeds` — per-seed means, mean and IQM with CIs (rliable's estimators);
* :func:`probability_of_improvement` — rliable's P(X > Y) on paired episodes, with a CI;
* :func:`learning_curves` / :func:`plot_learning_curves` — SB3 ``EvalCallback`` logs of several
  training seeds, aligned on common timesteps, mean and a Student-t CI across seeds;
* :func:`t_quantile` — Student's t critical value, the one behind every t-interval of the
  project (these learning curves and ``agents.evaluation``'s per-designator means).

What the bootstrap resamples (``scheme="two-way"``, the default everywhere). Two sources of
chance are in a benchmark number: *which episodes* were drawn (a level is a distribution of
seeded layouts; 200 of them are a sample) and *which training seeds* were drawn (a learned
designator is a training procedure; 3 seeds are a sample of the policies it produces). The design
is crossed: training seed ``s`` is *one* policy that plays *all* the episodes, so the cells of a
row are not independent — a good seed is good on every episode. Each bootstrap replicate
therefore

1. resamples the episode columns with replacement — the *same* column indices for every designator
   in the comparison, which keeps the pairing (this is what makes a paired bootstrap paired), and
2. resamples the seed rows of each learned designator *as whole rows*, with replacement,
   independently per designator (a single-row heuristic has nothing to resample);

the statistic is recomputed on the resampled arrays and the CI is the percentile interval of the
replicates (rows and columns resampled independently is Owen's "pigeonhole" bootstrap for crossed
designs; it is mildly conservative, which is the safe side for a claim that one designator beats
another). Percentile rather than BCa: BCa's jackknife has no unique meaning on a two-way design
(delete a seed or an episode?), percentile is rliable's default, and it is exact in the
degenerate case (a noise-free shift gives the CI [shift, shift]). For a 1-D comparison the
two-way scheme *is* the ordinary paired percentile bootstrap of the per-episode differences (it
agrees with ``scipy.stats.bootstrap(..., paired=True, method="percentile")`` up to Monte Carlo
error; a test checks this). The resampler is written here because neither scipy's ``bootstrap``
(one resampled axis) nor rliable (see below) resamples two crossed axes; the statistics computed
on the replicates are rliable's/scipy's (``metrics.aggregate_iqm`` is ``trim_mean(x, 0.25)`` of
the flattened array; the probability of improvement is checked against
``metrics.probability_of_improvement``).

Why not rliable's stratified bootstrap by default. rliable arranges scores ``(runs, tasks)`` and
resamples the runs *within each task independently* (cell by cell), optionally also the tasks
(``task_bootstrap=True``). That is right for its setting — in Atari each game has its own training
runs, so run ``n`` of game ``m`` and run ``n`` of game ``m'`` are unrelated. Here the "tasks" are
episodes and a run plays all of them: picking a seed independently per episode averages a seed's
systematic advantage away over the 200 episodes and understates the seed uncertainty (with a
between-seed spread comparable to the episode noise, several-fold). ``scheme="rliable"`` is kept
for comparison with published rliable numbers: it calls ``rliable.library.get_interval_estimates``
unchanged (``task_bootstrap=True`` for the aggregates, so episodes are resampled too; for the
probability of improvement rliable resamples runs only — it does not support ``task_bootstrap``
for two score arrays — so the episodes stay fixed). rliable draws its indices from NumPy's
*global* RNG; this module seeds it for the call and restores its previous state afterwards.

Determinism. Every function takes ``seed``; the same inputs and seed give the same numbers. The
two-way resampler draws episodes and seed rows from separate ``numpy.random.SeedSequence``
streams, so the episode draws do not depend on the number of seeds: a ``(seeds, n)`` array of
identical rows gives the result of its ``(n,)`` row.
"""

from __future__ import annotations

import contextlib
import math
import zipfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import scipy.stats
from numpy.typing import ArrayLike

__all__ = [
    "Improvement",
    "PairedDifference",
    "aggregate_over_seeds",
    "learning_curves",
    "paired_difference",
    "plot_learning_curves",
    "probability_of_improvement",
    "t_quantile",
]

Scheme = Literal["two-way", "rliable"]
_SCHEMES = ("two-way", "rliable")
# Elements of one (replicates × episodes) block of resampling indices: bounds the memory use and
# depends on the number of episodes only, so the episode stream is the same whatever the seeds.
_BLOCK_ELEMENTS = 1_000_000


# -- input checks ---------------------------------------------------------------------------------


def _as_runs(x: ArrayLike, name: str) -> np.ndarray:
    """``x`` as a finite float array ``(seeds, episodes)``; ``(episodes,)`` becomes one row."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric per-episode returns: {exc}") from None
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2:
        raise ValueError(
            f"{name} must have shape (episodes,) or (seeds, episodes), got {arr.shape}"
        )
    if arr.size == 0:
        raise ValueError(f"{name} is empty (shape {arr.shape})")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf ({int(np.sum(~np.isfinite(arr)))} values)")
    return arr


def _same_episodes(arrays: Sequence[np.ndarray], names: Sequence[str]) -> int:
    n = arrays[0].shape[1]
    for arr, name in zip(arrays[1:], names[1:], strict=True):
        if arr.shape[1] != n:
            raise ValueError(
                f"{names[0]} and {name} must cover the same episodes: {n} vs {arr.shape[1]}"
            )
    return n


def _check_options(reps: int, confidence: float, scheme: str = "two-way") -> None:
    if int(reps) != reps or reps < 1:
        raise ValueError(f"reps must be a positive integer, got {reps!r}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if scheme not in _SCHEMES:
        raise ValueError(f"scheme must be one of {_SCHEMES}, got {scheme!r}")


# -- resampling -----------------------------------------------------------------------------------


def _two_way_resamples(
    arrays: Sequence[np.ndarray], reps: int, seed: int
) -> Iterator[list[np.ndarray]]:
    """Blocks of bootstrap replicates: a list of ``(B, seeds_k, episodes)`` arrays per block.

    Episode columns: the same indices for every array (paired). Seed rows: whole rows,
    independently per array; a one-row array is left as it is.
    """
    n = arrays[0].shape[1]
    streams = np.random.SeedSequence(seed).spawn(1 + len(arrays))
    episode_rng = np.random.default_rng(streams[0])
    row_rngs = [np.random.default_rng(s) for s in streams[1:]]
    block = max(1, min(reps, _BLOCK_ELEMENTS // n))
    done = 0
    while done < reps:
        size = min(block, reps - done)
        cols = episode_rng.integers(0, n, size=(size, n))[:, None, :]  # (B, 1, n)
        out = []
        for arr, rng in zip(arrays, row_rngs, strict=True):
            seeds = arr.shape[0]
            if seeds == 1:
                rows = np.zeros((size, 1, 1), dtype=np.intp)
            else:
                rows = rng.integers(0, seeds, size=(size, seeds))[:, :, None]  # (B, S, 1)
            out.append(arr[rows, cols])
        yield out
        done += size


def _two_way_replicates(
    arrays: Sequence[np.ndarray],
    statistic: Callable[[list[np.ndarray]], np.ndarray],
    reps: int,
    seed: int,
) -> np.ndarray:
    """``statistic`` (batched: list of ``(B, S_k, n)`` → ``(B, k)``) on every replicate."""
    parts = [np.asarray(statistic(block)) for block in _two_way_resamples(arrays, reps, seed)]
    return np.concatenate(parts, axis=0)


def _percentile_ci(replicates: np.ndarray, confidence: float) -> np.ndarray:
    """Percentile interval along axis 0: ``(2, ...)``, rows lower and upper."""
    alpha = (1.0 - confidence) / 2.0
    return np.quantile(replicates, [alpha, 1.0 - alpha], axis=0)


@contextlib.contextmanager
def _global_numpy_seed(seed: int) -> Iterator[None]:
    """rliable draws from ``np.random`` (the global RNG): seed it, then restore its state."""
    state = np.random.get_state()  # noqa: NPY002 - rliable uses the legacy global RNG
    np.random.seed(seed)  # noqa: NPY002
    try:
        yield
    finally:
        np.random.set_state(state)  # noqa: NPY002


def _verdict(lo: float, hi: float) -> str:
    if lo > 0.0:
        return "better"
    if hi < 0.0:
        return "worse"
    return "on par"


# -- paired difference ----------------------------------------------------------------------------


@dataclass(frozen=True)
class PairedDifference:
    """``a - b`` on the same episodes. ``verdict`` reads "a is better/worse/on par with b".

    ``mean``: mean over episodes of the per-episode difference (each designator averaged over its
    training seeds first); ``ci``: its bootstrap percentile interval at ``confidence``;
    ``frac_positive``/``frac_negative``: fraction of episodes whose (seed-averaged) difference is
    > 0 / < 0 (the rest are ties); ``n``: episodes; ``seeds``: rows of a and of b.
    """

    mean: float
    ci: tuple[float, float]
    frac_positive: float
    frac_negative: float
    n: int
    verdict: str
    seeds: tuple[int, int] = (1, 1)
    confidence: float = 0.95
    reps: int = 10_000
    scheme: str = "two-way"

    @property
    def beats(self) -> bool:
        """The standard's "a beats b": the CI of the mean difference lies above 0."""
        return self.verdict == "better"

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["ci"] = [float(v) for v in self.ci]
        d["seeds"] = [int(v) for v in self.seeds]
        return d


def paired_difference(
    a: ArrayLike,
    b: ArrayLike,
    *,
    reps: int = 10_000,
    seed: int = 0,
    confidence: float = 0.95,
) -> PairedDifference:
    """Paired comparison of per-episode returns ``a`` and ``b`` (same episodes, same order).

    ``a`` and ``b`` are each ``(episodes,)`` or ``(seeds, episodes)``: typically a learned
    designator's ``(seeds, n)`` against a heuristic's ``(n,)``, but any combination works (two
    learned designators: both have rows). Per episode the difference is
    ``mean_s a[s, i] - mean_s b[s, i]``; its mean over episodes gets a two-way percentile
    bootstrap CI (episodes resampled with the same indices for a and b, seed rows of each resampled
    as whole rows — see the module docstring for why). Deterministic given ``seed``.
    """
    _check_options(reps, confidence)
    arr_a, arr_b = _as_runs(a, "a"), _as_runs(b, "b")
    n = _same_episodes([arr_a, arr_b], ["a", "b"])
    diff = arr_a.mean(axis=0) - arr_b.mean(axis=0)
    mean = float(diff.mean())

    def statistic(block: list[np.ndarray]) -> np.ndarray:
        ra, rb = block  # per replicate: seed-average, pair up, then average the episodes
        return (ra.mean(axis=1) - rb.mean(axis=1)).mean(axis=1)

    replicates = _two_way_replicates([arr_a, arr_b], statistic, int(reps), seed)
    lo, hi = (float(v) for v in _percentile_ci(replicates, confidence))
    # Rounding in the replicate means must not turn an exactly constant difference into a
    # hair-wide interval that misses the point estimate.
    lo, hi = min(lo, mean), max(hi, mean)
    return PairedDifference(
        mean=mean,
        ci=(lo, hi),
        frac_positive=float(np.mean(diff > 0.0)),
        frac_negative=float(np.mean(diff < 0.0)),
        n=int(n),
        verdict=_verdict(lo, hi),
        seeds=(int(arr_a.shape[0]), int(arr_b.shape[0])),
        confidence=float(confidence),
        reps=int(reps),
    )


# -- aggregates across seeds ----------------------------------------------------------------------


def _iqm_and_mean(scores: np.ndarray) -> np.ndarray:
    from rliable import metrics

    return np.array([metrics.aggregate_iqm(scores), metrics.aggregate_mean(scores)])


def aggregate_over_seeds(
    scores: ArrayLike,
    *,
    reps: int = 2_000,
    seed: int = 0,
    confidence: float = 0.95,
    scheme: Scheme = "two-way",
) -> dict[str, Any]:
    """Mean and IQM of ``scores`` ``(seeds, episodes)`` with bootstrap CIs (rliable's estimators).

    IQM = ``rliable.metrics.aggregate_iqm`` = ``scipy.stats.trim_mean(scores, 0.25)`` over all
    seed × episode values (the mean of the middle 50 %); mean = ``aggregate_mean``. CIs: percentile
    intervals of the ``scheme``'s bootstrap — ``"two-way"`` (episodes and whole seed rows
    resampled) or ``"rliable"`` (``rliable.library.get_interval_estimates({"scores": scores},
    ..., task_bootstrap=True)``: episodes resampled and, within each episode, seeds resampled
    independently). Returns a JSON-ready dict: ``seeds``, ``episodes``, ``per_seed_means``,
    ``seed_std`` (std of the per-seed means, ddof 1; ``None`` for one seed), ``mean``,
    ``mean_ci``, ``iqm``, ``iqm_ci``, ``confidence``, ``reps``, ``scheme``.
    """
    _check_options(reps, confidence, scheme)
    arr = _as_runs(scores, "scores")
    point = _iqm_and_mean(arr)
    if scheme == "rliable":
        from rliable import library

        with _global_numpy_seed(seed):
            _, intervals = library.get_interval_estimates(
                {"scores": arr},
                _iqm_and_mean,
                method="percentile",
                task_bootstrap=True,
                reps=int(reps),
                confidence_interval_size=confidence,
            )
        ci = np.asarray(intervals["scores"], dtype=float)  # (2, [iqm, mean])
    else:

        def statistic(block: list[np.ndarray]) -> np.ndarray:
            (x,) = block
            flat = x.reshape(x.shape[0], -1)
            iqm = scipy.stats.trim_mean(flat, proportiontocut=0.25, axis=1)
            return np.stack([iqm, flat.mean(axis=1)], axis=1)

        ci = _percentile_ci(_two_way_replicates([arr], statistic, int(reps), seed), confidence)
    per_seed = arr.mean(axis=1)
    return {
        "seeds": int(arr.shape[0]),
        "episodes": int(arr.shape[1]),
        "per_seed_means": [float(v) for v in per_seed],
        "seed_std": float(np.std(per_seed, ddof=1)) if arr.shape[0] > 1 else None,
        "mean": float(point[1]),
        "mean_ci": [float(ci[0, 1]), float(ci[1, 1])],
        "iqm": float(point[0]),
        "iqm_ci": [float(ci[0, 0]), float(ci[1, 0])],
        "confidence": float(confidence),
        "reps": int(reps),
        "scheme": scheme,
    }


# -- probability of improvement -------------------------------------------------------------------


def _poi_batched(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) (+ half the ties) per replicate; x ``(B, Sx, n)``, y ``(B, Sy, n)`` → ``(B,)``.

    Per episode: the Mann–Whitney U of x's seeds against y's seeds divided by ``Sx·Sy``; then the
    mean over episodes — ``rliable.metrics.probability_of_improvement`` without the per-task
    Python loop.
    """
    xs, ys = x[:, :, None, :], y[:, None, :, :]
    wins = (xs > ys).mean(axis=(1, 2, 3))
    ties = (xs == ys).mean(axis=(1, 2, 3))
    return wins + 0.5 * ties


@dataclass(frozen=True)
class Improvement:
    """P(X > Y) on paired episodes with its bootstrap CI (see :func:`probability_of_improvement`)."""

    probability: float
    ci: tuple[float, float]
    n: int
    seeds: tuple[int, int]
    confidence: float = 0.95
    reps: int = 2_000
    scheme: str = "two-way"

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["ci"] = [float(v) for v in self.ci]
        d["seeds"] = [int(v) for v in self.seeds]
        return d


def probability_of_improvement(
    x: ArrayLike,
    y: ArrayLike,
    *,
    reps: int = 2_000,
    seed: int = 0,
    confidence: float = 0.95,
    scheme: Scheme = "two-way",
) -> Improvement:
    """rliable's probability of improvement of X over Y, the "tasks" being the paired episodes.

    ``x`` ``(seeds_x, episodes)``, ``y`` ``(seeds_y, episodes)`` (a heuristic: one row or
    ``(episodes,)``). rliable's definition, per task ``m``: ``U_m / (Sx·Sy)`` with ``U_m`` the
    Mann–Whitney U statistic of ``x[:, m]`` against ``y[:, m]``; then the mean over tasks. With
    episodes as tasks this is, exactly, the probability that on a random episode of the sample a
    random training seed of X scores more than a random seed of Y *on that same episode*, ties
    counting one half — a paired, scale-free "how often does X win" (it fits per-episode returns
    as it is; with one row each it is ``frac_positive + ties / 2`` of :func:`paired_difference`).
    It is not ``P(X > Y)`` between the two return distributions pooled over episodes, which would
    compare X on easy episodes with Y on hard ones. The point estimate is
    ``rliable.metrics.probability_of_improvement(x, y)``. CI: ``"two-way"`` resamples the episodes
    (same indices for x and y) and the seed rows of each; ``"rliable"`` is
    ``rliable.library.get_interval_estimates({"poi": [x, y]}, ...)`` — each array's seeds
    resampled within each episode, episodes fixed (so it omits the episode sampling error).
    """
    from rliable import metrics

    _check_options(reps, confidence, scheme)
    arr_x, arr_y = _as_runs(x, "x"), _as_runs(y, "y")
    n = _same_episodes([arr_x, arr_y], ["x", "y"])
    prob = float(metrics.probability_of_improvement(arr_x, arr_y))

    if scheme == "rliable":
        from rliable import library

        def func(sx: np.ndarray, sy: np.ndarray) -> np.ndarray:
            return _poi_batched(sx[None], sy[None])

        with _global_numpy_seed(seed):
            _, intervals = library.get_interval_estimates(
                {"poi": [arr_x, arr_y]},
                func,
                method="percentile",
                reps=int(reps),
                confidence_interval_size=confidence,
            )
        lo, hi = (float(v) for v in np.asarray(intervals["poi"], dtype=float).ravel())
    else:

        def statistic(block: list[np.ndarray]) -> np.ndarray:
            return _poi_batched(block[0], block[1])

        replicates = _two_way_replicates([arr_x, arr_y], statistic, int(reps), seed)
        lo, hi = (float(v) for v in _percentile_ci(replicates, confidence))
    return Improvement(
        probability=prob,
        ci=(min(lo, prob), max(hi, prob)),
        n=int(n),
        seeds=(int(arr_x.shape[0]), int(arr_y.shape[0])),
        confidence=float(confidence),
        reps=int(reps),
        scheme=scheme,
    )


# -- learning curves ------------------------------------------------------------------------------


def _evaluations_file(run: str | Path) -> Path:
    """``<run>/eval/evaluations.npz``; also accepts the ``eval/`` directory or the file itself."""
    path = Path(run)
    if path.is_file():
        return path
    for candidate in (path / "eval" / "evaluations.npz", path / "evaluations.npz"):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"no EvalCallback log: {path / 'eval' / 'evaluations.npz'} is missing")


def _read_evaluations(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    try:
        data = np.load(path)
    except (OSError, EOFError, ValueError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{path}: cannot read it as an .npz file ({exc})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise ValueError(f"{path}: not an .npz archive")
    with data:
        missing = [k for k in ("timesteps", "results") if k not in data.files]
        if missing:
            raise ValueError(f"{path}: not an EvalCallback log, missing {missing}")
        steps = np.asarray(data["timesteps"]).astype(np.int64).ravel()
        results = np.asarray(data["results"], dtype=float)
        lengths = (
            np.asarray(data["ep_lengths"], dtype=float) if "ep_lengths" in data.files else None
        )
    if results.ndim == 1:
        results = results[:, None]
    if results.ndim != 2 or results.shape[0] != steps.size or results.shape[1] == 0:
        raise ValueError(
            f"{path}: results must be (n_evals, n_episodes) with n_evals = {steps.size} "
            f"timesteps, got {results.shape}"
        )
    if steps.size == 0:
        raise ValueError(f"{path}: no evaluations logged")
    if np.unique(steps).size != steps.size:
        raise ValueError(f"{path}: repeated timesteps (a resumed run?)")
    if not np.all(np.isfinite(results)):
        raise ValueError(f"{path}: results contain NaN or inf")
    if lengths is not None and lengths.shape[0] != steps.size:
        lengths = None
    return steps, results, lengths


def t_quantile(df: int, confidence: float = 0.95) -> float:
    """The two-sided critical value of Student's t with ``df`` degrees of freedom: its
    ``0.5 + confidence / 2`` quantile (``scipy.stats.t.ppf``; 0.975 for a 95% interval).

    Raises:
        ValueError: ``df < 1``.
    """
    if df < 1:
        raise ValueError(f"df must be >= 1, got {df}")
    return float(scipy.stats.t.ppf(0.5 + confidence / 2.0, df))


def _mean_t_ci(values: np.ndarray, confidence: float) -> tuple[np.ndarray, np.ndarray | None]:
    """Mean over axis 0 and a Student-t half width (``None`` with a single row)."""
    mean = values.mean(axis=0)
    k = values.shape[0]
    if k < 2:
        return mean, None
    half = t_quantile(k - 1, confidence) * values.std(axis=0, ddof=1)
    return mean, half / math.sqrt(k)


def learning_curves(run_dirs: Sequence[str | Path], *, confidence: float = 0.95) -> dict[str, Any]:
    """Mean learning curve across training seeds from SB3 ``EvalCallback`` logs.

    ``run_dirs``: one ``train.py`` output directory per training seed (``<run>/eval/
    evaluations.npz``; an ``eval/`` directory or the ``.npz`` itself also work). Per run and
    evaluation the score is the mean return over that evaluation's episodes; the runs are aligned
    on the timesteps they *all* logged (intersection: runs of different lengths are cut to the
    common part, nothing is interpolated). Across runs, per timestep: the mean and a Student-t CI
    (``mean ± t_{df=k-1} · sd / √k``). A t interval rather than a bootstrap because the sample is
    the k ≈ 3 seeds: a percentile bootstrap of 3 values has only 10 distinct resamples and covers
    far less than its nominal 95 %; t is honest (and wide) there. One run: the CI is ``None``.

    Returns a JSON-ready dict: ``timesteps``, ``mean``, ``ci_low``, ``ci_high``, ``std`` (ddof 1,
    ``None`` for one run), ``per_run`` (each run's curve on the common timesteps), ``ep_length``
    (mean episode length across runs, if logged), ``runs``, ``n_runs``, ``confidence``,
    ``method``.
    """
    _check_options(1, confidence)
    if isinstance(run_dirs, (str, Path)):
        run_dirs = [run_dirs]
    if len(run_dirs) == 0:
        raise ValueError("learning_curves needs at least one run directory")
    files = [_evaluations_file(r) for r in run_dirs]
    logs = [_read_evaluations(f) for f in files]
    common = logs[0][0]
    for steps, _, _ in logs[1:]:
        common = np.intersect1d(common, steps)
    if common.size == 0:
        raise ValueError(
            "the runs share no evaluation timestep: "
            + ", ".join(f"{f} [{s[0]}..{s[-1]}]" for f, (s, _, _) in zip(files, logs, strict=True))
        )
    curves, lengths = [], []
    for steps, results, ep_lengths in logs:
        idx = np.searchsorted(steps, common) if np.all(np.diff(steps) > 0) else None
        if idx is None:  # unsorted log: look each timestep up
            idx = np.array([int(np.flatnonzero(steps == t)[0]) for t in common])
        curves.append(results[idx].mean(axis=1))
        if ep_lengths is not None:
            lengths.append(ep_lengths[idx].mean(axis=1))
    values = np.stack(curves)
    mean, half = _mean_t_ci(values, confidence)
    return {
        "timesteps": [int(t) for t in common],
        "mean": [float(v) for v in mean],
        "ci_low": None if half is None else [float(v) for v in mean - half],
        "ci_high": None if half is None else [float(v) for v in mean + half],
        "std": None if half is None else [float(v) for v in values.std(axis=0, ddof=1)],
        "per_run": [[float(v) for v in c] for c in values],
        "ep_length": (
            [float(v) for v in np.mean(lengths, axis=0)] if len(lengths) == len(logs) else None
        ),
        "runs": [str(f) for f in files],
        "n_runs": len(files),
        "confidence": float(confidence),
        "method": "mean over each evaluation's episodes; Student-t CI across runs",
    }


def plot_learning_curves(
    curves_by_name: Mapping[str, Mapping[str, Any]],
    path: str | Path,
    *,
    title: str | None = None,
    ylabel: str = "mean evaluation return",
    show_runs: bool = True,
) -> Path:
    """Draw :func:`learning_curves` results (one line + CI band per name) into a PNG at ``path``.

    Uses ``matplotlib.figure.Figure`` directly (no pyplot, no backend switch: safe headless and
    inside other matplotlib programs). ``show_runs`` adds each run's curve as a thin line.
    """
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise ImportError(
            "plot_learning_curves needs matplotlib: pip install 'trajext-gym[render]'"
        ) from exc
    if not curves_by_name:
        raise ValueError("plot_learning_curves needs at least one curve")
    fig = Figure(figsize=(7.0, 4.2), dpi=80)
    ax = fig.add_subplot()
    for i, (name, curve) in enumerate(curves_by_name.items()):
        color = f"C{i % 10}"
        steps = np.asarray(curve["timesteps"], dtype=float)
        mean = np.asarray(curve["mean"], dtype=float)
        n_runs = int(curve.get("n_runs", 1))
        ax.plot(steps, mean, color=color, lw=2.0, label=f"{name} (n={n_runs})")
        if curve.get("ci_low") is not None and curve.get("ci_high") is not None:
            ax.fill_between(steps, curve["ci_low"], curve["ci_high"], color=color, alpha=0.2)
        if show_runs:
            for run in curve.get("per_run") or []:
                ax.plot(steps, run, color=color, lw=0.6, alpha=0.5)
    ax.set_xlabel("environment steps")
    ax.set_ylabel(ylabel)
    conf = next(iter(curves_by_name.values())).get("confidence", 0.95)
    ax.set_title(title or f"learning curves: mean across seeds, {100 * conf:.0f}% t-CI")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out
