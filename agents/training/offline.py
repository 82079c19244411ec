"""The supervised parts of ``train.py``: the imitation warm start of an SB3 model
(:func:`warm_start`, the preset's ``pretrain:`` block) and the offline algorithms ``fitted_q`` and
``safety_critic`` (:func:`train_offline`), fitted on collected episodes with no SB3 learning loop.

Their episodes are reset with seeds ``PRETRAIN_SEED_BASE + seed·10^3 + i``
(``agents.cli.PRETRAIN_SEED_BASE``), disjoint from training, EvalCallback and evaluation seeds.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from agents import runs
from agents.training.presets import algo_defaults
from agents.training.records import run_manifest, run_summary, run_versions

if TYPE_CHECKING:
    from agents.training.trainer import TrainArgs


def warm_start(model: Any, args: TrainArgs, hp: dict[str, Any], out: Path) -> None:
    """Imitation warm start (``pretrain`` preset block, ``agents.imitation``): behaviour cloning
    of a designator's episodes (``method: bc``) or DAgger with it as the expert (``method:
    dagger``, ``iterations`` rounds), on seeds ``PRETRAIN_SEED_BASE + seed·10^3 + i``; policy and
    critic are fitted, the history goes to ``OUT/pretrain.json``."""
    import gymnasium as gym

    from agents import make_designator
    from agents.cli import PRETRAIN_SEED_BASE
    from agents.imitation import collect_demonstrations, dagger, pretrain

    spec = dict(hp["pretrain"])
    env = gym.make(args.env, **dict(hp["env_kwargs"]))
    wrapper = None
    if hp.get("discrete"):
        from agents.learned import discrete_wrapper

        discrete = dict(hp["discrete"])
        wrapper = lambda e: discrete_wrapper(e, **discrete)  # noqa: E731
    expert = make_designator(
        str(spec.get("demonstrator", "pursuit")), env, **dict(spec.get("demonstrator_kwargs", {}))
    )
    seed0 = PRETRAIN_SEED_BASE + args.seed * 10**3
    fit = {
        "epochs": int(spec.get("epochs", 50)),
        "batch_size": int(spec.get("batch_size", 256)),
        "lr": float(spec.get("learning_rate", 1e-3)),
        "seed": args.seed,
    }
    episodes = int(spec.get("episodes", 50))
    if spec.get("method", "bc") == "dagger":
        iterations = int(spec.get("iterations", 5))
        record = dagger(
            model, env, expert, iterations=iterations, episodes=episodes, seed0=seed0,
            wrapper=wrapper, beta_decay=float(spec.get("beta_decay", 0.5)), **fit,
        )  # fmt: skip
    else:
        demos = collect_demonstrations(env, expert, episodes, seed0, wrapper=wrapper)
        record = {"steps": demos.n_steps, "history": pretrain(model, demos, **fit)}
    env.close()
    record = {
        "method": spec.get("method", "bc"),
        "demonstrator": spec.get("demonstrator", "pursuit"),
        **record,
    }
    (out / "pretrain.json").write_text(json.dumps(record, default=float))


def train_offline(args: TrainArgs, hp: dict[str, Any]) -> dict[str, Any]:
    """``--algo fitted_q`` / ``safety_critic``: data from episodes reset with seeds
    ``PRETRAIN_SEED_BASE + seed·10^3 + i`` until ``n_timesteps`` decisions, then a supervised fit
    (``agents.fitted_q`` / ``agents.safety_critic``); the bundle goes to ``OUT/`` and
    ``OUT/best/`` alike (there is no model selection). The model is built before OUT is
    touched."""
    import gymnasium as gym

    from agents.bundle import write_bundle
    from agents.learned import discrete_wrapper

    out = Path(args.out)
    env = gym.make(args.env, **dict(hp["env_kwargs"]))
    try:
        grid = discrete_wrapper(env, **dict(hp["discrete"]))
        model = _offline_model(args, hp, env, grid)
        with runs.fresh_run(out, args.overwrite, dataclasses.asdict(args), hp, run_versions()):
            start = time.perf_counter()
            fit = _fit_fitted_q if args.algo == "fitted_q" else _fit_safety_critic
            record = fit(args, hp, env, grid, model)
            wall = time.perf_counter() - start
            manifest = run_manifest(args, hp, model)
            write_bundle(out, model, None, manifest)
            write_bundle(out / "best", model, None, manifest)
            (out / "fit.json").write_text(json.dumps(record, default=float))
            summary = run_summary(args, manifest, model, None, wall, 1)
            (out / "summary.json").write_text(json.dumps(summary, indent=2))
            return summary
    finally:
        env.close()


def _offline_model(args: TrainArgs, hp: dict[str, Any], env: Any, grid: Any) -> Any:
    """The unfitted FittedQ / SafetyCritic on the env's observation and ``grid``'s actions."""
    from agents.fitted_q import FittedQ
    from agents.safety_critic import SafetyCritic

    kwargs = _offline_kwargs(str(args.algo), hp)
    n, base = int(grid.action_space.n), grid.base_index
    try:
        if args.algo == "fitted_q":
            return FittedQ(env.observation_space, n, base, seed=args.seed, **kwargs)
        return SafetyCritic(
            env.observation_space, n, base, grid.none_index, seed=args.seed, **kwargs
        )
    except (ValueError, TypeError) as exc:
        raise ValueError(f"hyperparameters rejected by {args.algo}: {exc}") from None


def _offline_kwargs(algo: str, hp: dict[str, Any]) -> dict[str, Any]:
    kwargs = {k: hp[k] for k in algo_defaults(algo) if k in hp}
    if "hidden" in kwargs:
        kwargs["hidden"] = tuple(kwargs["hidden"])
    return kwargs


def _fit_settings(hp: dict[str, Any], epochs: int, weight_decay: float) -> dict[str, Any]:
    fit = dict(hp.get("fit") or {})
    return {
        "epochs": int(fit.get("epochs", epochs)),
        "batch_size": int(fit.get("batch_size", 256)),
        "lr": float(fit.get("learning_rate", 1e-3)),
        "weight_decay": float(fit.get("weight_decay", weight_decay)),
    }


def _fit_fitted_q(args: TrainArgs, hp: dict[str, Any], env: Any, grid: Any, model: Any) -> Any:
    import numpy as np

    from agents.cli import PRETRAIN_SEED_BASE
    from agents.fitted_q import QTargets, collect_q_targets, fit_q

    collect = dict(hp.get("collect") or {})

    def play(episode: int) -> Any:
        part, _ = collect_q_targets(
            env, grid, episodes=1, seed0=PRETRAIN_SEED_BASE + args.seed * 10**3 + episode,
            horizon=int(collect.get("horizon", 8)), gamma=float(collect.get("gamma", 0.95)),
            oracle_mix=float(collect.get("oracle_mix", 0.5)),
            terminal_per_step=float(collect.get("terminal_per_step", 1.0)),
            seed=args.seed * 10**3 + episode,
        )  # fmt: skip
        return part

    parts, episodes = _collect_episodes(hp, play)
    data = QTargets(
        np.concatenate([p.obs for p in parts]), np.concatenate([p.values for p in parts])
    )
    history = fit_q(model, data, seed=args.seed, **_fit_settings(hp, 60, 1e-5))
    return {"episodes": episodes, **history}


def _fit_safety_critic(args: TrainArgs, hp: dict[str, Any], env: Any, grid: Any, model: Any) -> Any:
    import numpy as np

    from agents import make_designator
    from agents.cli import PRETRAIN_SEED_BASE
    from agents.safety_critic import RiskLabels, collect_risk_labels, fit_risk

    collect = dict(hp.get("collect") or {})
    base = make_designator(str(hp["discrete"]["base"]), env)

    def play(episode: int) -> Any:
        return collect_risk_labels(
            env, base, episodes=1, seed0=PRETRAIN_SEED_BASE + args.seed * 10**3 + episode,
            lookahead=int(collect.get("lookahead", 2)),
        )  # fmt: skip

    parts, episodes = _collect_episodes(hp, play)
    data = RiskLabels(
        np.concatenate([p.obs for p in parts]), np.concatenate([p.labels for p in parts])
    )
    history = fit_risk(model, data, seed=args.seed, **_fit_settings(hp, 25, 1e-4))
    return {"episodes": episodes, "positives": int(data.labels.sum()), **history}


def _collect_episodes(hp: dict[str, Any], play: Callable[[int], Any]) -> tuple[list[Any], int]:
    """``play(i)``'s data of episode i = 0, 1, ... until they hold ``n_timesteps`` decisions (at
    most 1,000 episodes, the run seed's block); returns the parts and the episode count."""
    parts: list[Any] = []
    states, episode = 0, 0
    while states < int(hp["n_timesteps"]) and episode < 1000:
        part = play(episode)
        parts.append(part)
        states += len(part)
        episode += 1
    return parts, episode
