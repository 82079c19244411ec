"""A Ray Tune sweep of ``train.py`` runs: seeds × presets × env ids, one run per trial (the
library behind ``sweep.py``: :class:`SweepArgs` and :func:`sweep`).

* :func:`check_inputs` — everything that needs no Ray: env ids, every preset for every env, OUT.
* :func:`grid` — one trial config per (env, preset, seed), its run folder
  ``OUT/<env>/<preset>/seed<k>`` (:func:`run_dir`).
* :func:`run_trial` — the Tune trainable: one :func:`agents.training.train` run, skipped when
  its folder holds a finished run of the asked budget, resumed when it holds an unfinished one
  (:func:`train_args`).
* :func:`collect` — the trial table, written to ``OUT/sweep.json`` / ``OUT/sweep.csv`` and the
  finished run folders of each env to ``OUT/models_<env>.txt``.
"""

from __future__ import annotations

import csv
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.cli import check_env_id
from agents.rllib import RayClusterArgs

__all__ = [
    "COLUMNS",
    "EXPERIMENT",
    "ROOT",
    "SweepArgs",
    "check_inputs",
    "collect",
    "env_slug",
    "finished_summary",
    "grid",
    "run_dir",
    "run_trial",
    "sweep",
    "train_args",
]

ROOT = Path(__file__).resolve().parents[2]
"""The checkout holding the ``agents`` package: put on ``sys.path`` in every trial."""
EXPERIMENT = "sweep"
"""The Tune experiment's name: its state lives in ``OUT/_tune/sweep``."""
COLUMNS = (
    "env",
    "preset",
    "seed",
    "run_dir",
    "status",
    "num_timesteps",
    "wall_time_s",
    "steps_per_s",
    "node",
    "error",
)
"""The columns of ``OUT/sweep.csv`` (and the keys of every row of ``OUT/sweep.json``)."""


@dataclass
class SweepArgs(RayClusterArgs):
    """Command-line arguments of ``sweep.py`` (one typed object; help per field)."""

    env: list[str] = field(
        default_factory=lambda: ["TrajExt/LeaderFollow-v0"],
        metadata={"help": "registered env ids"},
    )
    hyperparams: list[str] = field(
        default_factory=lambda: ["ppo"],
        metadata={"help": "train.py presets (names under agents/hyperparams/ or YAML paths)"},
    )
    seeds: list[int] = field(default_factory=lambda: [0, 1, 2], metadata={"help": "run seeds"})
    out: str = field(default="runs/sweep", metadata={"help": "sweep folder"})
    timesteps: int | None = field(
        default=None, metadata={"help": "env steps per trial (default: each preset's)"}
    )
    n_envs: int | None = field(default=None, metadata={"help": "envs per trial (default: preset)"})
    eval_freq: int | None = field(
        default=None, metadata={"help": "EvalCallback period, 0 = off (default: preset)"}
    )
    checkpoint_freq: int | None = field(
        default=None, metadata={"help": "checkpoint period in env steps (default: preset)"}
    )
    cpus_per_trial: int = field(default=1, metadata={"help": "CPUs Ray reserves per trial"})
    max_concurrent: int | None = field(
        default=None, metadata={"help": "at most this many trials at once (default: no limit)"}
    )
    resume: bool = field(default=False, metadata={"help": "continue an interrupted sweep in OUT"})

    def __post_init__(self) -> None:
        self.check_cluster()
        for name in ("timesteps", "n_envs", "checkpoint_freq", "max_concurrent"):
            value = getattr(self, name)
            if value is not None and value <= 0:
                raise ValueError(f"--{name.replace('_', '-')} must be > 0, got {value}")
        if self.eval_freq is not None and self.eval_freq < 0:
            raise ValueError(f"--eval-freq must be >= 0, got {self.eval_freq}")
        if self.cpus_per_trial <= 0:
            raise ValueError(f"--cpus-per-trial must be > 0, got {self.cpus_per_trial}")
        if any(s < 0 for s in self.seeds):
            raise ValueError(f"--seeds must be >= 0, got {self.seeds}")
        for flag, values in (("--env", self.env), ("--hyperparams", self.hyperparams)):
            if len(set(values)) != len(values):
                raise ValueError(f"{flag} has duplicates: {values}")
        if len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"--seeds has duplicates: {self.seeds}")


def env_slug(env_id: str) -> str:
    """Folder name of an env id: ``TrajExt/LeaderFollow-v0`` → ``TrajExt_LeaderFollow-v0``."""
    return env_id.replace("/", "_")


def run_dir(out: Path, env_id: str, preset: str, seed: int) -> Path:
    """``OUT/<env>/<preset>/seed<k>``: the train.py run folder of one trial."""
    return out / env_slug(env_id) / Path(preset).stem / f"seed{seed}"


def train_args(config: dict[str, Any]) -> Any:
    """``agents.training.TrainArgs`` of one trial (``resume`` when its folder holds an unfinished
    run)."""
    from agents.training import TrainArgs

    out = Path(config["run_dir"])
    started = (out / "config.yml").is_file() and (out / "checkpoints").is_dir()
    return TrainArgs(
        env=config["env"],
        hyperparams=config["preset"],
        seed=int(config["seed"]),
        out=str(out),
        timesteps=config.get("timesteps"),
        n_envs=config.get("n_envs"),
        eval_freq=config.get("eval_freq"),
        checkpoint_freq=config.get("checkpoint_freq"),
        resume=started,
        overwrite=(out / "config.yml").is_file() and not started,
        progress_bar=False,
    )


def finished_summary(out: Path, timesteps: int | None) -> dict[str, Any] | None:
    """A finished run's ``summary.json`` when it reached ``timesteps`` (any, when None)."""
    path = out / "summary.json"
    if not path.is_file():
        return None
    try:
        summary = json.loads(path.read_text())
        steps = int(summary["num_timesteps"])
    except (ValueError, KeyError, TypeError):
        return None
    if timesteps is not None and steps < timesteps:
        return None
    return dict(summary)


def run_trial(param: dict[str, Any]) -> dict[str, Any]:
    """Tune trainable: one ``train.py`` run (skipped when its folder holds a finished run)."""
    import warnings

    import ray

    config = param["trial"]
    if config["root"] not in sys.path:
        sys.path.insert(0, config["root"])  # the checkout's agents package, on every node
    out = Path(config["run_dir"])
    summary = finished_summary(out, config.get("timesteps"))
    skipped = summary is not None
    if summary is None:
        from agents.training import train

        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*get_wrapper_attr.*")
            summary = train(train_args(config))
    return {
        "num_timesteps": int(summary["num_timesteps"]),
        "wall_time_s": float(summary["wall_time_s"]),
        "steps_per_s": summary.get("steps_per_s"),
        "skipped": skipped,
        "run_dir": str(out),
        "node": str(ray.get_runtime_context().get_node_id()),
    }


def grid(args: SweepArgs, out: Path) -> list[dict[str, Any]]:
    """One config per (env, preset, seed) trial."""
    fixed = {
        "timesteps": args.timesteps,
        "n_envs": args.n_envs,
        "eval_freq": args.eval_freq,
        "checkpoint_freq": args.checkpoint_freq,
        "root": str(ROOT),
    }
    return [
        {
            "env": env_id,
            "preset": preset,
            "seed": seed,
            "run_dir": str(run_dir(out, env_id, preset, seed)),
            **fixed,
        }
        for env_id in args.env
        for preset in args.hyperparams
        for seed in args.seeds
    ]


def check_inputs(args: SweepArgs) -> Path:
    """Everything that needs no Ray: env ids, presets (every key, for every env), OUT."""
    from agents.training import TrainArgs, check_env_kwargs, preset_path, resolve_hyperparams

    for env_id in args.env:
        check_env_id(env_id)
    for preset in args.hyperparams:
        algo = TrainArgs(hyperparams=preset).algo
        for env_id in args.env:
            hp = resolve_hyperparams(preset_path(preset), env_id, str(algo))
            check_env_kwargs(env_id, hp)
    out = Path(args.out).resolve()
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a directory")
    started = (out / "_tune" / EXPERIMENT).is_dir()
    if started and not args.resume:
        raise ValueError(f"{out} already holds a sweep: pass --resume (or another --out)")
    if args.resume and not started:
        raise ValueError(f"--resume: {out} holds no sweep (no _tune/{EXPERIMENT})")
    return out


def _row(config: dict[str, Any], errors: dict[str, str], nodes: dict[str, str]) -> dict[str, Any]:
    """One trial's row of the table (:data:`COLUMNS`), read from its run folder."""
    folder = Path(config["run_dir"])
    summary = finished_summary(folder, config.get("timesteps"))
    error = errors.get(config["run_dir"])
    status = "finished" if summary else ("error" if error else "unfinished")
    return {
        "env": config["env"],
        "preset": config["preset"],
        "seed": config["seed"],
        "run_dir": str(folder),
        "status": status,
        "num_timesteps": summary["num_timesteps"] if summary else None,
        "wall_time_s": summary["wall_time_s"] if summary else None,
        "steps_per_s": summary.get("steps_per_s") if summary else None,
        "node": nodes.get(config["run_dir"]),
        "error": error,
    }


def collect(
    configs: list[dict[str, Any]], errors: dict[str, str], nodes: dict[str, str], out: Path
) -> list[dict[str, Any]]:
    """The table of every trial (read from the run folders; ``nodes``: the Ray node that ran
    it this time), written as JSON, CSV and one list of run folders per env."""
    rows = [_row(config, errors, nodes) for config in configs]
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.json").write_text(json.dumps({"trials": rows}, indent=2))
    with open(out / "sweep.csv", "w", newline="") as fh:
        table = csv.DictWriter(fh, fieldnames=COLUMNS)
        table.writeheader()
        table.writerows(rows)
    for env_id in {r["env"] for r in rows}:
        done = [r["run_dir"] for r in rows if r["env"] == env_id and r["status"] == "finished"]
        (out / f"models_{env_slug(env_id)}.txt").write_text("".join(d + "\n" for d in done))
    return rows


def sweep(args: SweepArgs) -> list[dict[str, Any]]:
    """Run (or resume) the sweep; returns the trial table (also printed, one line per trial,
    with the ``evaluate.py`` command of each env's benchmark)."""
    from agents.rllib import init_ray

    out = check_inputs(args)
    configs = grid(args, out)
    init_ray(args.address, args.num_cpus)
    import ray

    try:
        errors, nodes = _fit(args, out, configs)
    finally:
        ray.shutdown()
    rows = collect(configs, errors, nodes, out)
    for row in rows:
        node = (row["node"] or "-")[:8]
        where = f"{row['env']} {row['preset']} seed{row['seed']} node {node}"
        print(f"{row['status']:10s} {where} {row['run_dir']}")
    for env_id in args.env:
        print(
            f"benchmark: evaluate.py --env {env_id} --episodes 200 "
            f"--model $(cat {out / f'models_{env_slug(env_id)}.txt'})"
        )
    return rows


def _fit(
    args: SweepArgs, out: Path, configs: list[dict[str, Any]]
) -> tuple[dict[str, str], dict[str, str]]:
    """Run the Tune experiment (new, or restored with ``--resume``); returns each trial's error
    and Ray node, keyed by its run folder."""
    from ray import tune

    trainable = tune.with_resources(run_trial, {"cpu": args.cpus_per_trial})
    storage = str(out / "_tune")
    if args.resume:
        tuner = tune.Tuner.restore(
            str(out / "_tune" / EXPERIMENT),
            trainable=trainable,
            resume_unfinished=True,
            resume_errored=False,
            restart_errored=True,
        )
    else:
        tuner = tune.Tuner(
            trainable,
            param_space={"trial": tune.grid_search(configs)},
            tune_config=tune.TuneConfig(max_concurrent_trials=args.max_concurrent),
            run_config=tune.RunConfig(name=EXPERIMENT, storage_path=storage, verbose=1),
        )
    results = tuner.fit()
    errors: dict[str, str] = {}
    nodes: dict[str, str] = {}
    for result in results:
        key = str((result.config or {}).get("trial", {}).get("run_dir"))
        if result.error is not None:
            errors[key] = " ".join(str(result.error).split())[-300:]
        if result.metrics and result.metrics.get("node"):
            nodes[key] = str(result.metrics["node"])
    return errors, nodes
