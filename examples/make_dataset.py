"""Record episodes of any designator into a Minari dataset (offline RL, imitation learning).

    python examples/make_dataset.py --env TrajExt/LeaderFollow-v0 --designator pursuit \\
        --episodes 100 --seed 0 --dataset-id trajext/leaderfollow/pursuit-v0
    python examples/make_dataset.py --model models/LeaderFollow-v0/best --episodes 50 \\
        --out datasets/

The designator is a registered one (``--designator``: ``pursuit``, ``random``,
``feasible_search``, ``planner``, ``oracle``; ``agents.make_designator``) or a trained policy
(``--model``: a model bundle, ``agents.load_policy``), driven as ``evaluate.py`` drives it:
episode ``i`` is reset with seed ``2·10^6 + seed·10^4 + i`` (:func:`dataset_seed`: disjoint from
the training seeds and from ``evaluate.py``'s ``10^6 + seed·10^4 + i``) and the designator is
reseeded with the same number, so a dataset is repeatable bit for bit. Minari's
``DataCollector`` records observations, actions, rewards, terminations, truncations and every
``info`` entry (``record_infos=True``) together with each episode's seed and the env spec
(id and ``gymnasium.make`` kwargs), so ``minari.load_dataset(ID).recover_environment()`` makes
the env again. Every ``info`` entry keeps one shape over the steps (the violations are the
fixed bool vector ``violation_mask`` over :data:`trajext_gym.envs.VIOLATION_NAMES`), so the
plain ``DataCollector`` stores them as they are.

The dataset goes to ``--out`` or else ``$MINARI_DATASETS_PATH`` or else
``~/.minari/datasets`` (Minari's own rule), as ``<root>/<dataset id>/``. Every input is checked
before any episode runs (env id, designator or bundle and its fit to the env, counts, dataset id
syntax, output folder, an existing dataset of that id unless ``--overwrite``); bad input is a
one-line error with exit status 2. Needs the ``minari`` extra (``pip install
'trajext-gym[minari]'``: Minari with its HDF5 storage and jax, which its ``DataCollector``
uses; Python >= 3.11).
"""

from __future__ import annotations

import json
import os
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.cli import check_creatable, check_env_id, parse_args, parse_env_kwargs, run_main

DATASET_SEED_BASE = 2 * 10**6
"""Dataset episode i of run seed s is reset with ``2 * 10**6 + s * 10**4 + i`` (``i < 10**4``)."""
MAX_EPISODES = 10**4


def dataset_seed(seed: int, episode: int) -> int:
    """Reset seed of dataset episode ``episode`` for run seed ``seed`` (see the module docstring).

    Raises:
        ValueError: negative seed or episode, or ``episode >= 10**4``.
    """
    if seed < 0 or episode < 0:
        raise ValueError(f"seed and episode must be >= 0, got seed={seed}, episode={episode}")
    if episode >= MAX_EPISODES:
        raise ValueError(f"at most {MAX_EPISODES} dataset episodes per seed, got episode {episode}")
    return DATASET_SEED_BASE + seed * MAX_EPISODES + episode


@dataclass
class DatasetArgs:
    """Command-line arguments of ``make_dataset.py`` (one typed object; help per field)."""

    env: str = field(default="TrajExt/LeaderFollow-v0", metadata={"help": "registered env id"})
    designator: str | None = field(
        default=None, metadata={"help": "registered designator name (or --model)"}
    )
    model: str | None = field(
        default=None, metadata={"help": "model bundle directory or its model.zip (or --designator)"}
    )
    episodes: int = field(default=10, metadata={"help": "episodes to record (1..10**4)"})
    seed: int = field(
        default=0, metadata={"help": "run seed (episode i: 2*10**6 + seed*10**4 + i)"}
    )
    dataset_id: str | None = field(
        default=None,
        metadata={"help": "Minari id (namespace/)name-vN (default: trajext/<env>/<designator>-v0)"},
    )
    out: str | None = field(
        default=None,
        metadata={"help": "datasets root (default: $MINARI_DATASETS_PATH or ~/.minari/datasets)"},
    )
    env_kwargs: str | None = field(
        default=None, metadata={"help": "JSON object of gymnasium.make kwargs"}
    )
    overwrite: bool = field(
        default=False, metadata={"help": "replace an existing dataset of the same id"}
    )
    author: str | None = field(default=None, metadata={"help": "dataset author (metadata)"})
    author_email: str | None = field(default=None, metadata={"help": "author e-mail (metadata)"})
    code_permalink: str | None = field(
        default=None, metadata={"help": "link to the code that made it (metadata)"}
    )

    def __post_init__(self) -> None:
        if (self.designator is None) == (self.model is None):
            raise ValueError("give exactly one of --designator NAME or --model BUNDLE")
        if not 1 <= self.episodes <= MAX_EPISODES:
            raise ValueError(f"--episodes must be in [1, {MAX_EPISODES}], got {self.episodes}")
        if self.seed < 0:
            raise ValueError(f"--seed must be >= 0, got {self.seed}")
        if self.model is not None and not Path(self.model).exists():
            raise ValueError(f"--model not found: {self.model}")

    def parsed_env_kwargs(self) -> dict[str, Any]:
        """``--env-kwargs`` as a dict (``ValueError`` if it is not a JSON object)."""
        return parse_env_kwargs(self.env_kwargs)


def default_dataset_id(env_id: str, designator: str) -> str:
    """``trajext/<env name, lower case>/<designator>-v0``, e.g. ``trajext/leaderfollow/pursuit-v0``."""
    import gymnasium as gym

    name = gym.spec(env_id).name.lower()
    slug = "".join(c if (c.isalnum() or c in "-_") else "_" for c in designator)
    return f"trajext/{name}/{slug}-v0"


def import_minari() -> Any:
    """``minari`` with what ``DataCollector`` needs (jax, h5py), or a one-line ``ValueError``."""
    hint = "pip install 'trajext-gym[minari]' (Python >= 3.11)"
    try:
        import minari
    except ImportError:
        raise ValueError(f"minari is not installed: {hint}") from None
    for module in ("jax", "h5py"):
        try:
            __import__(module)
        except ImportError:
            raise ValueError(f"minari's DataCollector needs {module}: {hint}") from None
    return minari


def datasets_root(out: str | None) -> Path:
    """Where Minari reads and writes datasets: ``--out``, ``$MINARI_DATASETS_PATH`` or the default."""
    if out is not None:
        return Path(out)
    env = os.environ.get("MINARI_DATASETS_PATH")
    return Path(env) if env else Path.home() / ".minari" / "datasets"


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (see the module docstring)."""
    args = parse_args(DatasetArgs, __doc__.splitlines()[0], argv)
    import gymnasium as gym

    import trajext_gym
    from agents import REGISTRY, make_designator

    check_env_id(args.env)
    env_kwargs = args.parsed_env_kwargs()
    if args.designator is not None and args.designator not in REGISTRY:
        raise ValueError(f"unknown designator {args.designator!r}; known: {sorted(REGISTRY)}")
    minari = import_minari()
    from minari.dataset.minari_dataset import parse_dataset_id

    bundle = None
    if args.model is not None:
        from agents.bundle import read_bundle

        bundle = read_bundle(args.model)
    name = args.designator if bundle is None else bundle.name
    assert name is not None
    dataset_id = args.dataset_id or default_dataset_id(args.env, name)
    try:
        parse_dataset_id(dataset_id)  # (a missing -vN passes the regex, then int(None) fails)
    except (ValueError, TypeError):
        raise ValueError(
            f"--dataset-id {dataset_id!r} is malformed: use (namespace/)name-vN"
        ) from None
    root = datasets_root(args.out)
    check_creatable(root, "--out")
    target = root / dataset_id
    if target.exists() and not args.overwrite:
        raise ValueError(f"dataset {dataset_id} exists in {root}; pass --overwrite to replace it")

    env = gym.make(args.env, **env_kwargs)  # bad kwargs: ValueError naming them
    if bundle is not None:
        from agents.bundle import check_env_matches

        check_env_matches(bundle, env)
    root.mkdir(parents=True, exist_ok=True)
    os.environ["MINARI_DATASETS_PATH"] = str(root)  # read by DataCollector and create_dataset
    collector = minari.DataCollector(env, record_infos=True)
    first = dataset_seed(args.seed, 0)
    designator: Any
    if args.model is not None:
        from agents.learned import load_policy

        designator = load_policy(args.model, collector, seed=first)
    else:
        designator = make_designator(name, collector, seed=first)

    returns: list[float] = []
    steps = 0
    for i in range(args.episodes):
        seed = dataset_seed(args.seed, i)
        obs, _ = collector.reset(seed=seed)
        designator.reset(seed=seed)
        total = 0.0
        while True:
            obs, reward, terminated, truncated, _ = collector.step(designator(obs, collector))
            total += float(reward)
            steps += 1
            if terminated or truncated:
                break
        returns.append(total)

    if target.exists():  # --overwrite: replaced only once the new episodes are recorded
        minari.delete_dataset(dataset_id)
    description = (
        f"{args.episodes} episodes of the {name!r} designator on {args.env} "
        f"(gymnasium.make kwargs {json.dumps(env_kwargs, sort_keys=True)}), made by trajext-gym's "
        f"examples/make_dataset.py --seed {args.seed}: episode i reset with seed "
        f"{DATASET_SEED_BASE} + {args.seed}*{MAX_EPISODES} + i. infos: every env info entry "
        "(violation_mask: a bool vector over trajext_gym.envs.VIOLATION_NAMES)."
    )
    with warnings.catch_warnings():  # Minari's advice to fill optional metadata (--author ...)
        warnings.filterwarnings("ignore", message=r".*is set to None", category=UserWarning)
        dataset = collector.create_dataset(
            dataset_id=dataset_id,
            algorithm_name=name if bundle is None else f"{name} ({bundle.manifest['algo']})",
            description=description,
            author=args.author,
            author_email=args.author_email,
            code_permalink=args.code_permalink,
            requirements=[f"trajext-gym=={trajext_gym.__version__}"],  # checked on recovery
        )
    collector.close()
    print(
        f"{dataset.total_episodes} episodes, {dataset.total_steps} steps, mean return "
        f"{np.mean(returns):.2f} -> {target}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
