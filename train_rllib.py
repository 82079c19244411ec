"""Train a waypoint designator with RLlib PPO (Ray, new API stack) on any registered Gymnasium id.

Example (a local Ray bound to 127.0.0.1, 2 env-runner actors with 4 envs each)::

    .venv-ray/bin/python train_rllib.py --env TrajExt/LeaderFollow-v0 --hyperparams ppo \\
        --num-env-runners 2 --envs-per-runner 4 --iterations 50 --out runs/rllib_ppo

``--address HOST:PORT`` (or ``auto``) joins an existing cluster instead (``ray start --head``);
the env runners are then placed on its nodes, which need this project installed (``pip install
'trajext-gym[ray]'``, the same versions). Ray lives in its own venv: ``make setup-ray``.

Hyperparameters come from ``agents/hyperparams/rllib/NAME.yml`` (``--hyperparams NAME``, or a
YAML path): the ``default`` block overridden by the block named after ``--env``, every key checked
for name and type before Ray starts (see ``ppo.yml`` there). ``env_kwargs``, ``residual`` (the
residual on pursuit, ``agents.learned.ResidualActionWrapper``) and ``rejection_penalty`` (the
training-only ``RejectionPenaltyWrapper``) mean what they mean for ``train.py`` and are applied
in the env creator (``agents.rllib.make_env``) on every env runner.

Training stops after ``--iterations`` iterations or ``--timesteps`` env steps (default: the
preset's ``n_timesteps``), whichever comes first. ``OUT/`` receives:

* ``checkpoints/iter_<N>/`` every ``checkpoint_freq`` iterations and at the end: an RLlib
  checkpoint plus ``trajext_manifest.json`` (``agents.rllib``), written in one rename;
  ``evaluate.py --rllib OUT`` plays its newest checkpoint as a designator;
* ``config.yml`` (arguments and resolved preset), ``progress.csv`` (one row per iteration),
  ``tb/`` (TensorBoard: every numeric result of every iteration), ``summary.json``.

``--resume`` continues from the newest complete checkpoint with the run's saved settings (seed
included) towards a larger ``--iterations`` / ``--timesteps``; ``--num-env-runners``,
``--envs-per-runner`` and ``--address`` may change on resume. Seeds: RLlib seeds env runner
``i``'s envs from ``--seed`` (``config.debugging(seed=...)``); with several env runners the
sample order depends on actor timing, so RLlib runs are repeatable in distribution, not bit for
bit (``train.py`` is).
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import json
import socket
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from agents.cli import (
    check_env_id,
    check_out_folder,
    load_run_config,
    package_versions,
    parse_args,
    run_main,
)
from agents.rllib import MODEL_KEYS, RLLIB_KEYS, RayClusterArgs, parse_address, require_ray

PRESETS_DIR = Path(__file__).resolve().parent / "agents" / "hyperparams" / "rllib"
PROJECT_KEYS = frozenset(
    {
        "n_timesteps",
        "env_kwargs",
        "residual",
        "rejection_penalty",
        "checkpoint_freq",
        "num_env_runners",
        "envs_per_runner",
        "rollout_fragment_length",
        "model",
    }
)
PROGRESS_COLUMNS = (
    "iteration",
    "env_steps",
    "episode_return_mean",
    "episode_len_mean",
    "episodes",
    "iteration_s",
    "steps_per_s",
)
RUN_FILES = ("config.yml", "progress.csv", "summary.json")
RUN_DIRS = ("checkpoints", "tb")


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


# -- preset -------------------------------------------------------------------------------------


def preset_path(name_or_path: str) -> Path:
    """``ppo`` → ``agents/hyperparams/rllib/ppo.yml``; a ``.yml`` path is returned as is."""
    import train

    return train.preset_path(name_or_path, PRESETS_DIR, "RLlib preset")


def _type_ok(value: Any, kind: Any) -> bool:
    if kind is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, kind)


def resolve_preset(path: Path, env_id: str) -> dict[str, Any]:
    """The preset's ``default`` block overridden by its ``env_id`` block, validated.

    ``env_kwargs`` and ``model`` merge key by key. The project keys (``residual``,
    ``rejection_penalty``, ``n_timesteps``, ``checkpoint_freq``, ``env_kwargs``) are checked by
    ``train.py``'s own validation (``train._check_extras``).

    Raises:
        ValueError: unreadable YAML, no ``default`` block, an unknown key, a wrong type — one
            line naming the file and the key.
    """
    from train import _check_extras

    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({type(exc).__name__})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot be read ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("default"), dict):
        raise ValueError(f"{path}: a preset needs a top-level 'default' mapping")
    override = data.get(env_id) or {}
    if not isinstance(override, dict):
        raise ValueError(f"{path}: block {env_id!r} must be a mapping, got {override!r}")
    hp = copy.deepcopy(data["default"])
    for key, value in copy.deepcopy(override).items():
        if key in ("env_kwargs", "model") and isinstance(value, dict):
            hp[key] = {**(hp.get(key) or {}), **value}
        else:
            hp[key] = value
    unknown = sorted(set(hp) - PROJECT_KEYS - set(RLLIB_KEYS))
    if unknown:
        known = sorted(PROJECT_KEYS | set(RLLIB_KEYS))
        raise ValueError(f"{path}: unknown key(s) {unknown} for RLlib PPO; known: {known}")
    for key, kind in RLLIB_KEYS.items():
        if key in hp and not _type_ok(hp[key], kind):
            raise ValueError(f"{path}: {key} must be {kind.__name__}, got {hp[key]!r}")  # type: ignore[union-attr]
    for key in ("gamma", "lambda_"):
        if key in hp and not 0 < hp[key] <= 1:
            raise ValueError(f"{path}: {key} must be in (0, 1], got {hp[key]!r}")
    for key in ("num_epochs", "minibatch_size", "train_batch_size_per_learner"):
        if key in hp and hp[key] <= 0:
            raise ValueError(f"{path}: {key} must be > 0, got {hp[key]!r}")
    model = hp.get("model") or {}
    if not isinstance(model, dict) or set(model) - set(MODEL_KEYS):
        raise ValueError(f"{path}: model must be a mapping with keys {sorted(MODEL_KEYS)}")
    for key, kind in MODEL_KEYS.items():
        if key in model and not _type_ok(model[key], kind):
            raise ValueError(f"{path}: model.{key} must be {kind.__name__}, got {model[key]!r}")  # type: ignore[union-attr]
    hidden = model.get("fcnet_hiddens", [])
    if not all(_type_ok(h, int) and h > 0 for h in hidden):
        raise ValueError(f"{path}: model.fcnet_hiddens must be ints > 0, got {hidden!r}")
    for key in ("num_env_runners", "envs_per_runner"):
        if key in hp and (not _type_ok(hp[key], int) or hp[key] < (key == "envs_per_runner")):
            raise ValueError(f"{path}: {key} must be an int >= {int(key == 'envs_per_runner')}")
    fragment = hp.get("rollout_fragment_length", "auto")
    if fragment != "auto" and not (_type_ok(fragment, int) and fragment > 0):
        raise ValueError(f"{path}: rollout_fragment_length must be auto or an int > 0")
    hp.setdefault("env_kwargs", {})
    hp.setdefault("checkpoint_freq", 10)
    hp.setdefault("n_timesteps", 100_000)
    hp.setdefault("num_env_runners", 2)
    hp.setdefault("envs_per_runner", 1)
    # train.py's checks of the shared project keys (its SB3-only keys get neutral values)
    _check_extras(path, {"policy": "MlpPolicy", "eval_freq": 0, "normalize": False, **hp}, "ppo")
    return hp


# -- Ray ----------------------------------------------------------------------------------------


def check_reachable(address: str, timeout: float = 5.0) -> None:
    """One TCP connection to the cluster's port, so a wrong ``--address`` fails in seconds."""
    target = parse_address(address)
    if target is None:
        return
    try:
        with socket.create_connection(target, timeout=timeout):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ValueError(f"cannot reach a Ray cluster at --address {address} ({reason})") from None


def init_ray(address: str | None, num_cpus: int | None = None) -> float:
    """Connect to ``address`` or start a local Ray bound to 127.0.0.1; returns the seconds taken.

    Raises:
        ValueError: Ray missing (naming the extra and ``make setup-ray``), or the cluster is
            unreachable.
    """
    require_ray()
    if address is not None:
        check_reachable(address)
    import ray

    start = time.perf_counter()
    try:
        if address is None:
            ray.init(
                _node_ip_address="127.0.0.1",
                include_dashboard=False,
                num_cpus=num_cpus,
                logging_level="warning",
            )
        else:
            ray.init(address=address, logging_level="warning")
    except (ConnectionError, RuntimeError) as exc:
        msg = " ".join(str(exc).split())[:300]
        raise ValueError(f"cannot connect to Ray at {address or 'a local node'} ({msg})") from None
    return time.perf_counter() - start


# -- the run ------------------------------------------------------------------------------------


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
    from agents.rllib import checkpoint_dirs
    from train import check_env_kwargs

    check_env_id(args.env)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a directory")
    if args.resume:
        config = load_run_config(out, "train_rllib.py")
        saved = config["args"]
        if saved["env"] != args.env:
            raise ValueError(f"--resume: {out} was trained on {saved['env']!r}, not {args.env!r}")
        if not checkpoint_dirs(out):
            raise ValueError(f"--resume: no complete checkpoint in {out / 'checkpoints'}")
        keep = {k: v for k, v in saved.items() if k in RLlibArgs.__dataclass_fields__}
        changed = {
            k: getattr(args, k)
            for k in (
                "iterations",
                "timesteps",
                "num_env_runners",
                "envs_per_runner",
                "checkpoint_freq",
                "address",
            )
            if getattr(args, k) is not None
        }
        run_args = dataclasses.replace(
            RLlibArgs(**keep), out=args.out, resume=True, overwrite=False, **changed
        )
        if args.address is None:
            run_args.address = None
        if args.timesteps is not None and args.iterations is None:
            run_args.iterations = None  # the new budget is in steps only
        hp = _with_cli_settings(dict(config["hyperparams"]), args)
        done = _finished(out)
        if done is not None:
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
        return run_args, hp
    hp = _with_cli_settings(resolve_preset(preset_path(args.hyperparams), args.env), args)
    check_env_kwargs(args.env, hp)
    check_out_folder(out, args.overwrite, "train_rllib.py")
    return args, hp


def _finished(out: Path) -> dict[str, int] | None:
    summary = out / "summary.json"
    if not summary.is_file():
        return None
    try:
        data = json.loads(summary.read_text())
        return {"iteration": int(data["iteration"]), "env_steps": int(data["env_steps"])}
    except (ValueError, KeyError, TypeError):
        return None


def _versions() -> dict[str, str]:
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
    import shutil

    args, hp = prepare(args)
    require_ray()
    out = Path(args.out)
    ray_s = init_ray(args.address, args.num_cpus)
    import ray
    import torch

    from agents.bundle import make_manifest
    from agents.rllib import build_config, checkpoint_dirs, make_env, save_checkpoint

    torch.set_num_threads(args.threads)
    try:
        if args.overwrite:
            for name in RUN_FILES:
                (out / name).unlink(missing_ok=True)
            for name in RUN_DIRS:
                if (out / name).exists():
                    shutil.rmtree(out / name)
        out.mkdir(parents=True, exist_ok=True)
        runners = int(hp["num_env_runners"])
        per_runner = int(hp["envs_per_runner"])
        config = build_config(
            args.env, hp, seed=args.seed, num_env_runners=runners, envs_per_runner=per_runner
        )
        algo = config.build_algo()
        iteration, steps = 0, 0
        if args.resume:
            (out / "summary.json").unlink(missing_ok=True)
            _, latest = checkpoint_dirs(out)[0]
            algo.restore_from_path(str(latest.resolve()))
            state = json.loads((latest / "trajext_manifest.json").read_text())
            iteration, steps = int(state["iteration"]), int(state["env_steps"])
        else:
            saved = {"args": dataclasses.asdict(args), "hyperparams": hp, "versions": _versions()}
            (out / "config.yml").write_text(yaml.safe_dump(saved, sort_keys=False))
        probe = make_env(config.env_config)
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
        nodes = env_runner_nodes(algo)
        max_iter = args.iterations
        target = int(hp["n_timesteps"])
        freq = int(hp["checkpoint_freq"])
        from tensorboardX import SummaryWriter

        writer = SummaryWriter(str(out / "tb"))
        new_csv = not (out / "progress.csv").is_file()
        start, first, first_steps, last_saved = time.perf_counter(), iteration, steps, -1
        with open(out / "progress.csv", "a", newline="") as fh:
            table = csv.DictWriter(fh, fieldnames=PROGRESS_COLUMNS)
            if new_csv:
                table.writeheader()
            while (max_iter is None or iteration < max_iter) and steps < target:
                t0 = time.perf_counter()
                result = algo.train()
                dt = time.perf_counter() - t0
                iteration += 1
                sampled = _get(result, "env_runners/num_env_steps_sampled") or 0
                steps += int(sampled)
                row = {
                    "iteration": iteration,
                    "env_steps": steps,
                    "episode_return_mean": _get(result, "env_runners/episode_return_mean"),
                    "episode_len_mean": _get(result, "env_runners/episode_len_mean"),
                    "episodes": _get(result, "env_runners/num_episodes"),
                    "iteration_s": round(dt, 3),
                    "steps_per_s": round(sampled / dt, 1) if dt > 0 else None,
                }
                table.writerow(row)
                fh.flush()
                for key, value in _scalars(result).items():
                    writer.add_scalar(key, value, steps)
                writer.flush()
                print(_progress_line(row, max_iter, target), flush=True)
                if iteration % freq == 0:
                    save_checkpoint(
                        algo, out, {**manifest, "iteration": iteration, "env_steps": steps}
                    )
                    last_saved = iteration
        writer.close()
        if last_saved != iteration and iteration > first:
            save_checkpoint(algo, out, {**manifest, "iteration": iteration, "env_steps": steps})
        wall = time.perf_counter() - start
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
            "num_env_runners": runners,
            "envs_per_runner": per_runner,
            "env_runner_nodes": nodes,
            "cluster_nodes": [n["NodeID"] for n in ray.nodes() if n.get("Alive")],
            "checkpoint": str(checkpoint_dirs(out)[0][1]) if checkpoint_dirs(out) else None,
            "seed": args.seed,
        }
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
        return summary
    finally:
        ray.shutdown()


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (see the module docstring)."""
    args = parse_args(RLlibArgs, __doc__.splitlines()[0], argv)
    summary = train(args)
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
