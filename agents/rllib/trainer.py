"""One ``train_rllib.py`` run: :class:`RLlibArgs` (its command line), :func:`prepare` (every check
that needs no Ray, ``--resume``'s against the saved run) and :func:`train`.

:func:`train` starts or joins Ray, builds the PPO algorithm (restored from the newest checkpoint
on ``--resume``), trains until ``--iterations`` or the step budget, writing ``progress.csv``,
``tb/`` and a checkpoint every ``checkpoint_freq`` iterations and at the end, then
``summary.json``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from agents.cli import check_env_id, check_out_folder, load_run_config, package_versions
from agents.rllib.checkpoints import checkpoint_dirs, save_checkpoint
from agents.rllib.cluster import RayClusterArgs, init_ray, require_ray
from agents.rllib.config import build_config, env_config, make_env
from agents.rllib.presets import preset_path, resolve_preset

__all__ = [
    "PROGRESS_COLUMNS",
    "RUN_DIRS",
    "RUN_FILES",
    "RLlibArgs",
    "env_runner_nodes",
    "prepare",
    "train",
]

PROGRESS_COLUMNS = (
    "iteration",
    "env_steps",
    "episode_return_mean",
    "episode_len_mean",
    "episodes",
    "iteration_s",
    "steps_per_s",
)
"""The columns of ``OUT/progress.csv``, one row per iteration."""
RUN_FILES = ("config.yml", "progress.csv", "summary.json")
"""The files of a run that ``--overwrite`` deletes."""
RUN_DIRS = ("checkpoints", "tb")
"""The folders of a run that ``--overwrite`` deletes."""
RESUME_OVERRIDES = (
    "iterations",
    "timesteps",
    "num_env_runners",
    "envs_per_runner",
    "checkpoint_freq",
    "address",
)
"""Flags that may change on ``--resume`` (the run's other settings are the saved ones)."""


@dataclass
class RLlibArgs(RayClusterArgs):
    """Command-line arguments of ``train_rllib.py`` (one typed object; help per field)."""

    env: str = field(default="TrajExt/LeaderFollow-v0", metadata={"help": "registered env id"})
    hyperparams: str = field(
        default="ppo",
        metadata={"help": "preset name under agents/hyperparams/rllib/ or a YAML path"},
    )
    seed: int = field(default=0, metadata={"help": "run seed"})
    out: str = field(default="runs/rllib_ppo", metadata={"help": "output directory"})
    iterations: int | None = field(
        default=None, metadata={"help": "stop after this many training iterations"}
    )
    timesteps: int | None = field(
        default=None, metadata={"help": "stop after this many env steps (default: preset)"}
    )
    num_env_runners: int | None = field(
        default=None, metadata={"help": "env-runner actors, 0 = sample in the driver (preset)"}
    )
    envs_per_runner: int | None = field(
        default=None, metadata={"help": "vectorised envs per env runner (default: preset)"}
    )
    checkpoint_freq: int | None = field(
        default=None, metadata={"help": "checkpoint every K iterations (default: preset)"}
    )
    name: str | None = field(
        default=None,
        metadata={"help": "designator name in benchmark tables (default: rllib_<preset>)"},
    )
    resume: bool = field(default=False, metadata={"help": "continue from OUT's latest checkpoint"})
    overwrite: bool = field(
        default=False, metadata={"help": "delete an earlier run's files in OUT, then train"}
    )
    threads: int = field(default=1, metadata={"help": "torch.set_num_threads of the learner"})

    def __post_init__(self) -> None:
        self.check_cluster()
        for name in ("iterations", "timesteps", "envs_per_runner", "checkpoint_freq"):
            value = getattr(self, name)
            if value is not None and value <= 0:
                raise ValueError(f"--{name.replace('_', '-')} must be > 0, got {value}")
        if self.num_env_runners is not None and self.num_env_runners < 0:
            raise ValueError(f"--num-env-runners must be >= 0, got {self.num_env_runners}")
        if self.seed < 0:
            raise ValueError(f"--seed must be >= 0, got {self.seed}")
        if self.threads <= 0:
            raise ValueError(f"--threads must be > 0, got {self.threads}")
        if self.resume and self.overwrite:
            raise ValueError("--resume and --overwrite exclude each other")
        if self.name is not None and not self.name.replace("_", "").replace("-", "").isalnum():
            raise ValueError(f"--name must be letters, digits, '_' or '-', got {self.name!r}")


# -- checks -------------------------------------------------------------------------------------


def _with_cli_settings(hp: dict[str, Any], args: RLlibArgs) -> dict[str, Any]:
    """``hp`` with the preset keys the command line overrides (when given)."""
    for key, cli in (
        ("n_timesteps", args.timesteps),
        ("num_env_runners", args.num_env_runners),
        ("envs_per_runner", args.envs_per_runner),
        ("checkpoint_freq", args.checkpoint_freq),
    ):
        if cli is not None:
            hp[key] = cli
    return hp


def prepare(args: RLlibArgs) -> tuple[RLlibArgs, dict[str, Any]]:
    """Validate everything that needs no Ray: env id, preset, env kwargs, OUT."""
    from agents.training import check_env_kwargs

    check_env_id(args.env)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a directory")
    if args.resume:
        return _prepare_resume(args, out)
    hp = _with_cli_settings(resolve_preset(preset_path(args.hyperparams), args.env), args)
    check_env_kwargs(args.env, hp)
    check_out_folder(out, args.overwrite, "train_rllib.py")
    return args, hp


def _prepare_resume(args: RLlibArgs, out: Path) -> tuple[RLlibArgs, dict[str, Any]]:
    """The saved run's arguments and preset with the flags that may change on ``--resume``."""
    config = load_run_config(out, "train_rllib.py")
    saved = config["args"]
    if saved["env"] != args.env:
        raise ValueError(f"--resume: {out} was trained on {saved['env']!r}, not {args.env!r}")
    if not checkpoint_dirs(out):
        raise ValueError(f"--resume: no complete checkpoint in {out / 'checkpoints'}")
    keep = {k: v for k, v in saved.items() if k in RLlibArgs.__dataclass_fields__}
    changed = {k: getattr(args, k) for k in RESUME_OVERRIDES if getattr(args, k) is not None}
    run_args = dataclasses.replace(
        RLlibArgs(**keep), out=args.out, resume=True, overwrite=False, **changed
    )
    if args.address is None:
        run_args.address = None
    if args.timesteps is not None and args.iterations is None:
        run_args.iterations = None  # the new budget is in steps only
    hp = _with_cli_settings(dict(config["hyperparams"]), args)
    _check_budget(out, args, hp)
    return run_args, hp


def _check_budget(out: Path, args: RLlibArgs, hp: dict[str, Any]) -> None:
    """A finished run resumes only towards a larger ``--iterations`` or ``--timesteps``."""
    done = _finished(out)
    if done is None:
        return
    more_iters = args.iterations is not None and args.iterations > done["iteration"]
    more_steps = args.timesteps is not None and args.timesteps > done["env_steps"]
    if not (more_iters or more_steps):
        raise ValueError(
            f"--resume: {out} has finished ({done['iteration']} iterations, "
            f"{done['env_steps']} steps); pass a larger --iterations or --timesteps"
        )
    if done["env_steps"] >= int(hp["n_timesteps"]):
        raise ValueError(
            f"--resume: {out} reached its {hp['n_timesteps']} steps; pass --timesteps "
            f"> {done['env_steps']} too (training stops at whichever budget comes first)"
        )


def _finished(out: Path) -> dict[str, int] | None:
    """The iteration and env steps of a finished run's ``summary.json`` (None: none there)."""
    summary = out / "summary.json"
    if not summary.is_file():
        return None
    try:
        data = json.loads(summary.read_text())
        return {"iteration": int(data["iteration"]), "env_steps": int(data["env_steps"])}
    except (ValueError, KeyError, TypeError):
        return None


# -- the run ------------------------------------------------------------------------------------


def _versions() -> dict[str, str]:
    """The package versions recorded with a run."""
    return package_versions("gymnasium", "ray", "torch")


def _get(result: dict[str, Any], *paths: str) -> Any:
    """The first of ``paths`` ("a/b") present in RLlib's nested result dict, else None (also for
    NaN: RLlib reports NaN episode metrics for an iteration in which no episode ended)."""
    for path in paths:
        node: Any = result
        for part in path.split("/"):
            if not isinstance(node, dict) or part not in node:
                break
            node = node[part]
        else:
            return None if isinstance(node, float) and node != node else node
    return None


def _scalars(result: dict[str, Any], prefix: str = "") -> dict[str, float]:
    """Every finite numeric leaf of a nested result dict, keyed ``a/b/c``."""
    flat: dict[str, float] = {}
    for key, value in result.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_scalars(value, name + "/"))
        elif isinstance(value, int | float) and not isinstance(value, bool):
            if value == value and abs(value) != float("inf"):
                flat[name] = float(value)
    return flat


def _progress_line(row: dict[str, Any], max_iter: int | None, target: int) -> str:
    """The line printed after every iteration."""

    def num(value: Any, fmt: str) -> str:
        return "-" if value is None else format(value, fmt)

    of = f"/{max_iter}" if max_iter else ""
    return (
        f"iter {row['iteration']}{of}  steps {row['env_steps']}/{target}"
        f"  return {num(row['episode_return_mean'], '.2f')}"
        f"  len {num(row['episode_len_mean'], '.1f')}"
        f"  {num(row['steps_per_s'], '.0f')} steps/s  {row['iteration_s']:.1f} s"
    )


def env_runner_nodes(algo: Any) -> list[str]:
    """Ray node id of every remote env runner (the local one when there are none)."""
    import ray

    def node_id(_runner: Any) -> str:
        return str(ray.get_runtime_context().get_node_id())

    group = algo.env_runner_group
    remote = group.num_remote_env_runners() > 0
    return list(group.foreach_env_runner(node_id, local_env_runner=not remote))


def train(args: RLlibArgs) -> dict[str, Any]:
    """Run (or resume) one RLlib training job; returns the summary written to ``summary.json``."""
    args, hp = prepare(args)
    require_ray()
    out = Path(args.out)
    ray_s = init_ray(args.address, args.num_cpus)
    import ray
    import torch

    torch.set_num_threads(args.threads)
    try:
        algo, iteration, steps = _start(args, hp, out)
        manifest = _manifest(args, hp)
        nodes = env_runner_nodes(algo)
        first, first_steps = iteration, steps
        iteration, steps, wall = _iterate(algo, args, hp, manifest, iteration, steps)
        algo.stop()
        summary = {
            "env_id": args.env,
            "algo": "rllib_ppo",
            "designator": manifest["designator"],
            "iteration": iteration,
            "env_steps": steps,
            "resumed_from_iteration": first if args.resume else None,
            "wall_time_s": round(wall, 2),
            "steps_per_s": round((steps - first_steps) / wall, 1) if wall > 0 else None,
            "ray_init_s": round(ray_s, 2),
            "num_env_runners": int(hp["num_env_runners"]),
            "envs_per_runner": int(hp["envs_per_runner"]),
            "env_runner_nodes": nodes,
            "cluster_nodes": [n["NodeID"] for n in ray.nodes() if n.get("Alive")],
            "checkpoint": str(checkpoint_dirs(out)[0][1]) if checkpoint_dirs(out) else None,
            "seed": args.seed,
        }
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
        return summary
    finally:
        ray.shutdown()


def _start(args: RLlibArgs, hp: dict[str, Any], out: Path) -> tuple[Any, int, int]:
    """The algorithm and the (iteration, env steps) it starts from: OUT cleared with
    ``--overwrite``, the algorithm built, then restored (``--resume``) or ``config.yml`` written."""
    import shutil

    if args.overwrite:
        for name in RUN_FILES:
            (out / name).unlink(missing_ok=True)
        for name in RUN_DIRS:
            if (out / name).exists():
                shutil.rmtree(out / name)
    out.mkdir(parents=True, exist_ok=True)
    config = build_config(
        args.env,
        hp,
        seed=args.seed,
        num_env_runners=int(hp["num_env_runners"]),
        envs_per_runner=int(hp["envs_per_runner"]),
    )
    algo = config.build_algo()
    if not args.resume:
        saved = {"args": dataclasses.asdict(args), "hyperparams": hp, "versions": _versions()}
        (out / "config.yml").write_text(yaml.safe_dump(saved, sort_keys=False))
        return algo, 0, 0
    (out / "summary.json").unlink(missing_ok=True)
    _, latest = checkpoint_dirs(out)[0]
    algo.restore_from_path(str(latest.resolve()))
    state = json.loads((latest / "trajext_manifest.json").read_text())
    return algo, int(state["iteration"]), int(state["env_steps"])


def _manifest(args: RLlibArgs, hp: dict[str, Any]) -> dict[str, Any]:
    """The project's manifest of the run's checkpoints (spaces from a probe env)."""
    from agents.bundle import make_manifest

    probe = make_env(env_config(args.env, hp))
    manifest = make_manifest(
        algo="rllib_ppo",
        designator=args.name or f"rllib_{Path(args.hyperparams).stem}",
        env_id=args.env,
        env_kwargs=hp["env_kwargs"],
        wrappers=hp,
        policy_spaces=probe,
        seed=args.seed,
        versions=_versions(),
    )
    probe.close()
    return manifest


def _iterate(
    algo: Any,
    args: RLlibArgs,
    hp: dict[str, Any],
    manifest: dict[str, Any],
    iteration: int,
    steps: int,
) -> tuple[int, int, float]:
    """Train until the budget, logging every iteration and checkpointing every
    ``checkpoint_freq`` iterations and at the end; returns (iteration, env steps, wall seconds)."""
    from tensorboardX import SummaryWriter

    out = Path(args.out)
    target, freq = int(hp["n_timesteps"]), int(hp["checkpoint_freq"])
    writer = SummaryWriter(str(out / "tb"))
    new_csv = not (out / "progress.csv").is_file()
    start, first, last_saved = time.perf_counter(), iteration, -1
    with open(out / "progress.csv", "a", newline="") as fh:
        table = csv.DictWriter(fh, fieldnames=PROGRESS_COLUMNS)
        if new_csv:
            table.writeheader()
        while (args.iterations is None or iteration < args.iterations) and steps < target:
            t0 = time.perf_counter()
            result = algo.train()
            dt = time.perf_counter() - t0
            iteration += 1
            sampled = _get(result, "env_runners/num_env_steps_sampled") or 0
            steps += int(sampled)
            row = _progress_row(result, iteration, steps, dt, sampled)
            table.writerow(row)
            fh.flush()
            for key, value in _scalars(result).items():
                writer.add_scalar(key, value, steps)
            writer.flush()
            print(_progress_line(row, args.iterations, target), flush=True)
            if iteration % freq == 0:
                save_checkpoint(algo, out, {**manifest, "iteration": iteration, "env_steps": steps})
                last_saved = iteration
    writer.close()
    if last_saved != iteration and iteration > first:
        save_checkpoint(algo, out, {**manifest, "iteration": iteration, "env_steps": steps})
    return iteration, steps, time.perf_counter() - start


def _progress_row(
    result: dict[str, Any], iteration: int, steps: int, dt: float, sampled: Any
) -> dict[str, Any]:
    """One ``progress.csv`` row (:data:`PROGRESS_COLUMNS`) of an iteration's result."""
    return {
        "iteration": iteration,
        "env_steps": steps,
        "episode_return_mean": _get(result, "env_runners/episode_return_mean"),
        "episode_len_mean": _get(result, "env_runners/episode_len_mean"),
        "episodes": _get(result, "env_runners/num_episodes"),
        "iteration_s": round(dt, 3),
        "steps_per_s": round(sampled / dt, 1) if dt > 0 else None,
    }
