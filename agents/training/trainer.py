"""One ``train.py`` run: :class:`TrainArgs` (its command line), :func:`prepare` (every check
before any work, ``--resume``'s against the saved run and its checkpoint) and :func:`train`.

:func:`train` builds the model before anything in OUT is touched, then locks the run folder
(``agents.runs``), trains with the checkpoint and evaluation callbacks, and writes the final
bundle, ``summary.json`` and, with a ``shield:`` block, ``OUT/shield/``. The offline algorithms
and the imitation warm start are :mod:`agents.training.offline`'s.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents import runs
from agents.cli import check_env_id
from agents.training.envs import (
    check_env_kwargs,
    eval_env,
    make_envs,
    probe_env,
    resolve_vec_env,
)
from agents.training.offline import train_offline, warm_start
from agents.training.presets import (
    ALGOS,
    DEFAULT_PRESET,
    OFFLINE_ALGOS,
    algo_defaults,
    algo_kwargs,
    check_hyperparams,
    preset_path,
    resolve_hyperparams,
)
from agents.training.records import run_manifest, run_summary, run_versions

SPACES = ("observation_space", "action_space")
RESUME_KEEPS = tuple(
    "algo hyperparams seed name vec_env n_envs normalize checkpoint_freq eval_freq".split()
)
"""Flags that ``--resume`` takes from the saved run: given, they must repeat its setting."""


@dataclass
class TrainArgs:
    """Command-line arguments of ``train.py`` (one typed object; help per field)."""

    env: str = field(default="TrajExt/LeaderFollow-v0", metadata={"help": "registered env id"})
    algo: str | None = field(
        default=None,
        metadata={
            "help": "algorithm (default: the preset name's prefix, e.g. maskable_ppo_x -> "
            "maskable_ppo, else ppo; with no --hyperparams either: maskable_ppo)",
            "choices": list(ALGOS),
        },
    )
    timesteps: int | None = field(
        default=None, metadata={"help": "total env steps (default: the preset's n_timesteps)"}
    )
    n_envs: int | None = field(
        default=None, metadata={"help": "parallel envs (default: the preset's n_envs)"}
    )
    seed: int | None = field(
        default=None, metadata={"help": "run seed: env rank r gets seed+r (default: 0)"}
    )
    out: str = field(default="runs/train", metadata={"help": "output directory"})
    hyperparams: str | None = field(
        default=None,
        metadata={
            "help": "preset name under agents/hyperparams/ or a YAML path (default: --algo's; "
            f"with no --algo either: {DEFAULT_PRESET})"
        },
    )
    name: str | None = field(
        default=None,
        metadata={"help": "designator name in benchmark tables (default: the preset's name)"},
    )
    resume: bool = field(default=False, metadata={"help": "continue from OUT's latest checkpoint"})
    overwrite: bool = field(
        default=False, metadata={"help": "delete an earlier run's files in OUT, then train"}
    )
    vec_env: str = field(
        default="auto",
        metadata={
            "help": "vectorisation: native (the native TrajExt vector env, agents/vec_env.py), "
            "dummy (in process), subproc, or auto (native unless the preset's discrete wrapper "
            "or a non-TrajExt id needs per-env wrappers: then dummy)",
            "choices": ["auto", "native", "dummy", "subproc"],
        },
    )
    normalize: bool | None = field(
        default=None, metadata={"help": "VecNormalize on/off (default: the preset's)"}
    )
    checkpoint_freq: int | None = field(
        default=None, metadata={"help": "checkpoint period in env steps (default: preset)"}
    )
    eval_freq: int | None = field(
        default=None,
        metadata={"help": "EvalCallback period in env steps, 0 = off (default: preset)"},
    )
    threads: int = field(default=1, metadata={"help": "torch.set_num_threads"})
    progress_bar: bool = field(default=True, metadata={"help": "show SB3's progress bar"})
    verbose: int = field(default=0, metadata={"help": "SB3 verbosity (0, 1, 2)"})

    def __post_init__(self) -> None:
        for name in ("timesteps", "n_envs", "checkpoint_freq"):
            value = getattr(self, name)
            if value is not None and value <= 0:
                raise ValueError(f"--{name.replace('_', '-')} must be > 0, got {value}")
        if self.eval_freq is not None and self.eval_freq < 0:
            raise ValueError(f"--eval-freq must be >= 0, got {self.eval_freq}")
        if self.seed is not None and self.seed < 0:
            raise ValueError(f"--seed must be >= 0, got {self.seed}")
        if self.threads <= 0:
            raise ValueError(f"--threads must be > 0, got {self.threads}")
        if self.verbose not in (0, 1, 2):
            raise ValueError(f"--verbose must be 0, 1 or 2, got {self.verbose}")
        if self.resume and self.overwrite:
            raise ValueError("--resume and --overwrite exclude each other")
        if self.name is not None and not self.name.replace("_", "").replace("-", "").isalnum():
            raise ValueError(f"--name must be letters, digits, '_' or '-', got {self.name!r}")
        if self.resume:
            return  # algo, preset and seed are the saved run's (prepare checks any given here)
        if self.seed is None:
            self.seed = 0
        if self.algo is None and self.hyperparams is None:
            self.hyperparams = DEFAULT_PRESET
        if self.algo is None:
            stem = Path(str(self.hyperparams)).stem
            prefixes = [a for a in ALGOS if stem == a or stem.startswith(a + "_")]
            self.algo = max(prefixes, key=len) if prefixes else "ppo"
        if self.hyperparams is None:
            self.hyperparams = self.algo


def prepare(args: TrainArgs) -> tuple[TrainArgs, dict[str, Any], Any]:
    """Validate everything before any work: env id, preset (or the saved run), env kwargs, OUT.

    Returns the run's arguments (from OUT/config.yml on --resume), its resolved hyperparameters
    and, on --resume, the checkpoint bundle to continue from (else None).
    """
    check_env_id(args.env)
    if args.resume:
        return _prepare_resume(args, Path(args.out))
    hp = resolve_hyperparams(preset_path(str(args.hyperparams)), args.env, str(args.algo))
    overrides: dict[str, Any] = {
        "n_timesteps": args.timesteps,
        "n_envs": args.n_envs,
        "normalize": args.normalize,
        "checkpoint_freq": args.checkpoint_freq,
        "eval_freq": args.eval_freq,
    }
    hp.update({k: v for k, v in overrides.items() if v is not None})
    _check_run(args, hp, "preset or CLI")
    runs.check_out_folder(Path(args.out), args.overwrite)
    return args, hp, None


def _check_run(args: TrainArgs, hp: dict[str, Any], source: str) -> None:
    """Step and env counts, the env kwargs and wrappers (one env is built), the vectorisation."""
    for key in ("n_timesteps", "n_envs"):
        least = 0 if key == "n_timesteps" and hp.get("pretrain") else 1  # (imitation only)
        value = hp.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise ValueError(f"{key} must be an int >= {least} ({source}), got {value!r}")
    check_env_kwargs(args.env, hp)
    resolve_vec_env(args.env, hp, args.vec_env)  # an impossible --vec-env native fails here


def _prepare_resume(args: TrainArgs, out: Path) -> tuple[TrainArgs, dict[str, Any], Any]:
    """``--resume``: the saved run's arguments and hyperparameters, checked as strictly as a
    fresh run's and against its newest intact checkpoint; the step target."""
    runs.check_writable(out)
    config = runs.read_config(out)
    where = str(out / runs.CONFIG)
    saved = runs.dataclass_from_mapping(TrainArgs, config["args"], f"{where}: args")
    if saved.env != args.env:
        raise ValueError(f"--resume: {out} was trained on {saved.env!r}, not {args.env!r}")
    if saved.algo in OFFLINE_ALGOS:
        raise ValueError(f"--resume: a {saved.algo} run is not resumable; train it again")
    hp = dict(config["hyperparams"])
    _check_resume_flags(args, saved, hp, out)
    latest = runs.latest_good_checkpoint(out, _off_policy)
    if latest is None:
        raise ValueError(f"--resume: no intact checkpoint in {out / 'checkpoints'}")
    steps, checkpoint = latest
    runs.check_manifest_matches({"algo": saved.algo}, checkpoint, where, ("algo",))
    hp = check_hyperparams(where, hp, str(saved.algo))
    _check_run(saved, hp, where)
    probe = probe_env(saved.env, hp)
    try:
        expected = {**run_manifest(saved, hp, probe), "normalize": hp["normalize"] is not False}
    finally:
        probe.close()
    fields = ("designator", "env_id", "env_kwargs", "wrappers", "normalize", "seed")
    runs.check_manifest_matches(expected, checkpoint, where, (*fields, *SPACES))
    target = runs.resume_target(out, args.timesteps or int(hp["n_timesteps"]), steps)
    run_args = dataclasses.replace(
        saved, out=args.out, resume=True, overwrite=False, timesteps=target,
        threads=args.threads, progress_bar=args.progress_bar, verbose=args.verbose,
    )  # fmt: skip
    return run_args, {**hp, "n_timesteps": target}, checkpoint


def _check_resume_flags(args: TrainArgs, saved: TrainArgs, hp: dict[str, Any], out: Path) -> None:
    """Refuse :data:`RESUME_KEEPS` flags given with ``--resume`` that differ from the run's."""
    have = {
        "algo": saved.algo,
        "hyperparams": saved.hyperparams,
        "seed": saved.seed,
        "name": saved.name or Path(str(saved.hyperparams)).stem,
        "vec_env": saved.vec_env,
        "n_envs": hp.get("n_envs"),
        "normalize": hp.get("normalize") not in (False, None),
        "checkpoint_freq": hp.get("checkpoint_freq"),
        "eval_freq": hp.get("eval_freq"),
    }
    unset = {f.name: f.default for f in dataclasses.fields(TrainArgs)}
    given = {k: getattr(args, k) for k in RESUME_KEEPS if getattr(args, k) != unset[k]}
    runs.check_kept_settings(given, have, out)


def train(args: TrainArgs) -> dict[str, Any]:
    """Run one training job; returns the summary written to ``OUT/summary.json``.

    Everything is checked first (:func:`prepare`, then the model is built), then the run folder
    is locked and checked again under the lock (``agents.runs.fresh_run``), and only then is
    anything deleted (``--overwrite``) or written.
    """
    import torch

    torch.set_num_threads(args.threads)
    if args.resume:
        return _train_resumed(args)
    args, hp, _ = prepare(args)
    if args.algo in OFFLINE_ALGOS:
        return train_offline(args, hp)
    out = Path(args.out)
    venv = make_envs(args.env, int(hp["n_envs"]), int(args.seed or 0), hp, args.vec_env)
    try:
        model = _new_model(args, hp, venv)
        with runs.fresh_run(out, args.overwrite, dataclasses.asdict(args), hp, run_versions()):
            pretrain_s = 0.0
            if hp.get("pretrain"):
                t_pretrain = time.perf_counter()
                warm_start(model, args, hp, out)
                pretrain_s = time.perf_counter() - t_pretrain
            return _learn(args, hp, model, venv, pretrain_s)
    finally:
        venv.close()


def _train_resumed(args: TrainArgs) -> dict[str, Any]:
    """``--resume``: under the run's lock, the checks of :func:`prepare`, then training on from
    the newest intact checkpoint."""
    out = Path(args.out)
    runs.check_writable(out)
    runs.read_config(out)  # a folder that holds no train.py run gets no lock file
    with runs.run_lock(out):
        args, hp, checkpoint = prepare(args)
        venv = make_envs(args.env, int(hp["n_envs"]), int(args.seed or 0), hp, args.vec_env)
        try:
            model, venv = _load_model(args, hp, venv, checkpoint)
            return _learn(args, hp, model, venv, 0.0)
        finally:
            venv.close()


def _new_model(args: TrainArgs, hp: dict[str, Any], venv: Any) -> Any:
    """The algorithm built on the training env: its constructor's checks run before anything in
    OUT is touched."""
    from agents.learned import algorithm_class

    cls = algorithm_class(str(args.algo))
    try:
        return cls(
            hp["policy"],
            venv,
            seed=args.seed,
            device="cpu",
            verbose=args.verbose,
            tensorboard_log=str(Path(args.out) / "tb"),
            **algo_kwargs(hp),
        )
    except (AssertionError, ValueError, TypeError, KeyError, RuntimeError) as exc:
        raise ValueError(f"hyperparameters rejected by {cls.__name__}: {exc}") from None


def _load_model(args: TrainArgs, hp: dict[str, Any], venv: Any, checkpoint: Any) -> tuple[Any, Any]:
    """The checkpoint's model on the training env, with its statistics and (off-policy) replay
    buffer; its settings must be the run's ``config.yml`` ones. Returns it and the env."""
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.learned import algorithm_class

    out = Path(args.out)
    where = str(out / runs.CONFIG)
    if checkpoint.vecnormalize_path is not None:
        venv = VecNormalize.load(str(checkpoint.vecnormalize_path), venv.venv)
    try:  # SB3 refuses other spaces
        model = algorithm_class(str(args.algo)).load(
            checkpoint.model_path, env=venv, device="cpu", tensorboard_log=str(out / "tb")
        )
    except (ValueError, KeyError) as exc:
        raise ValueError(
            f"--resume: {where} does not match the checkpoint {checkpoint.directory} ({exc})"
        ) from None
    kwargs = algo_kwargs(hp)
    settings = {k: hp[k] for k in algo_defaults(str(args.algo)) if k in hp}
    if "policy_kwargs" in kwargs:
        settings["policy_kwargs"] = kwargs["policy_kwargs"]
    runs.check_model_settings(model, settings, where)
    if _off_policy(str(args.algo)):
        model.load_replay_buffer(checkpoint.directory / runs.REPLAY_BUFFER)
    model.set_random_seed(int(args.seed or 0) + int(checkpoint.manifest["num_timesteps"]))
    return model, venv


def _learn(
    args: TrainArgs, hp: dict[str, Any], model: Any, venv: Any, pretrain_s: float
) -> dict[str, Any]:
    """Train ``model`` to the run's step target, then write the final bundle (with the replay
    buffer, off-policy) and ``summary.json``; on a resume the new target is recorded first."""
    from stable_baselines3.common.vec_env import VecNormalize

    out = Path(args.out)
    total = int(hp["n_timesteps"])
    resumed_from = int(model.num_timesteps) if args.resume else None
    manifest = run_manifest(args, hp, venv)
    callbacks = _callbacks(args, hp, venv, manifest, resumed_from)
    if args.resume:
        (out / "summary.json").unlink(missing_ok=True)
        runs.set_target(out, total)
    remaining = max(total - model.num_timesteps, 0)
    start = time.perf_counter()
    if remaining > 0:
        model.learn(
            total_timesteps=remaining,
            callback=callbacks,
            reset_num_timesteps=not args.resume,
            progress_bar=args.progress_bar,
            tb_log_name=str(args.algo),
        )
    wall = time.perf_counter() - start
    stats = venv if isinstance(venv, VecNormalize) else None
    runs.write_final(out, model, stats, manifest, _off_policy(str(args.algo)))
    summary = run_summary(args, manifest, model, resumed_from, wall, int(hp["n_envs"]))
    summary["pretrain_wall_time_s"] = round(pretrain_s, 2)
    if hp.get("shield"):
        from agents.shield import fit_shield

        report = fit_shield(out, out / runs.SHIELD_DIR, seed=int(args.seed or 0), **hp["shield"])
        summary["shield_wall_time_s"] = round(float(report["wall_time_s"]), 2)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _callbacks(
    args: TrainArgs,
    hp: dict[str, Any],
    train_env: Any,
    manifest: dict[str, Any],
    resumed_from: int | None,
) -> list[Any]:
    """Checkpoints, and (``eval_freq > 0``) the EvalCallback with its ``best/`` bundle; on a
    resume it continues the run's evaluation history (``agents.runs.restore_evaluations``)."""
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize

    out = Path(args.out)
    stats = train_env if isinstance(train_env, VecNormalize) else None
    freq = int(hp["checkpoint_freq"])
    checkpoint = runs.checkpoint_callback(out, freq, stats, manifest, _off_policy(str(args.algo)))
    if int(hp["eval_freq"]) <= 0:
        return [checkpoint]
    eval_cls: Any = EvalCallback
    if args.algo == "maskable_ppo":
        from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback

        eval_cls = MaskableEvalCallback
    evaluation = eval_cls(
        eval_env(args.env, int(args.seed or 0), hp, args.vec_env, stats is not None),
        n_eval_episodes=int(hp["eval_episodes"]),
        eval_freq=max(int(hp["eval_freq"]) // int(hp["n_envs"]), 1),
        best_model_save_path=None,
        log_path=str(out / "eval"),
        deterministic=True,
        callback_on_new_best=runs.best_callback(out / "best", stats, manifest),
        verbose=0,
    )
    if resumed_from is not None:
        try:
            runs.restore_evaluations(evaluation, out / "eval" / "evaluations.npz", resumed_from)
        except ValueError:
            evaluation.eval_env.close()
            raise
    return [checkpoint, evaluation]


def _off_policy(algo: str) -> bool:
    """Whether ``algo`` learns from a replay buffer (saved with its checkpoints)."""
    if algo in OFFLINE_ALGOS:
        return False
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    from agents.learned import algorithm_class

    return issubclass(algorithm_class(algo), OffPolicyAlgorithm)
