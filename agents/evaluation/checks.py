"""The checks an evaluation makes before it plays any episode or writes any file.

Every function raises a one-line ``ValueError`` naming the problem (``agents.cli.run_main``
turns it into ``error: ...`` and exit status 2):

* :func:`make_envs` — every ``--env`` made with the ``--env-kwargs``, which are checked first
  (``gymnasium.make``'s own keys by type, the env's by the env);
* :func:`read_models` — the ``--model`` bundles, grouped by designator name; one bundle given
  twice (``D``, ``D/``, ``D/model.zip``, or a copy of ``D``: the same content hash) is refused,
  since its runs would pose as several training seeds;
* :func:`resolve_baseline` — ``--baseline`` is a designator of the run;
* :func:`check_outputs` — ``--json`` / ``--plots`` / ``--video`` are usable and do not collide;
* :func:`load_policies` — every model loaded for every env, so a bundle that verifies but does
  not load is refused before the other designators play.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from agents.cli import check_creatable, eval_seed

__all__ = [
    "DEFAULT_BASELINE",
    "check_outputs",
    "close_all",
    "load_policies",
    "make_envs",
    "read_models",
    "resolve_baseline",
]

DEFAULT_BASELINE = "pursuit"
"""The baseline when ``--baseline`` is not given and it is among the run's designators."""


def _check_make_kwargs(kwargs: dict[str, Any]) -> None:
    """The keys ``gymnasium.make`` itself takes (the rest go to the env, which checks them)."""
    steps = kwargs.get("max_episode_steps")
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or steps < 1):
        raise ValueError(f"--env-kwargs: max_episode_steps must be an int >= 1, got {steps!r}")
    checker = kwargs.get("disable_env_checker")
    if checker is not None and not isinstance(checker, bool):
        raise ValueError(
            f"--env-kwargs: disable_env_checker must be true or false, got {checker!r}"
        )
    mode = kwargs.get("render_mode")
    if mode is not None and not isinstance(mode, str):
        raise ValueError(f"--env-kwargs: render_mode must be a string or null, got {mode!r}")


def make_envs(env_ids: Sequence[str], kwargs: dict[str, Any]) -> dict[str, Any]:
    """``{env_id: gymnasium.make(env_id, **kwargs)}``; bad kwargs → one line naming them."""
    import gymnasium as gym

    _check_make_kwargs(kwargs)
    envs: dict[str, Any] = {}
    try:
        for env_id in env_ids:
            try:
                envs[env_id] = gym.make(env_id, **kwargs)
            except (ValueError, TypeError) as exc:
                raise ValueError(f"--env-kwargs rejected by {env_id}: {exc}") from None
    except BaseException:
        close_all(envs.values())
        raise
    return envs


def close_all(envs: Iterable[Any]) -> None:
    """Close every env of ``envs``."""
    for env in envs:
        env.close()


def read_models(paths: Sequence[str] | None) -> dict[str, list[Any]]:
    """Verified bundles (``agents.bundle.read_bundle``) grouped by designator name, in order.

    Raises:
        ValueError: a bundle ``read_bundle`` refuses, or one bundle given twice (compared by
            content hash, not by spelling), naming both spellings.
    """
    from agents.bundle import read_bundle

    groups: dict[str, list[Any]] = {}
    seen: dict[str, str] = {}
    for path in paths or []:
        bundle = read_bundle(path)
        first = seen.get(bundle.content_hash)
        if first is not None:
            raise ValueError(
                f"--model {first!r} and {path!r} are the same bundle (content hash "
                f"{bundle.content_hash[:16]}): given twice, its runs would pose as two "
                "training seeds"
            )
        seen[bundle.content_hash] = path
        groups.setdefault(bundle.name, []).append(bundle)
    return groups


def resolve_baseline(baseline: str | None, names: Sequence[str]) -> str | None:
    """The designator every other one is compared with: ``baseline``, which must be in the run
    (``names``); without one, :data:`DEFAULT_BASELINE` when it runs, else None (no
    comparisons)."""
    if baseline is None:
        return DEFAULT_BASELINE if DEFAULT_BASELINE in names else None
    if baseline not in names:
        raise ValueError(
            f"--baseline {baseline!r} is not a designator of this run (designators and models: "
            f"{list(names)})"
        )
    return baseline


def _plot_files(env_ids: Sequence[str]) -> set[str]:
    from agents.plots import slug

    return {
        f"{slug(e)}_{kind}.png" for e in env_ids for kind in ("metrics", "episodes", "profiles")
    }


def check_outputs(
    json: str | None,
    plots: str | None,
    video: str | None,
    env_ids: Sequence[str],
    names: Sequence[str],
) -> None:
    """Refuse unusable ``--json`` / ``--plots`` / ``--video`` paths, and a ``--json`` file that
    is (or lies above, or would be overwritten by a file of) the ``--plots`` / ``--video``
    folder: ``names`` are the run's designators (they name the videos)."""
    if json is not None:
        if Path(json).is_dir():
            raise ValueError(f"--json {json} is a directory; name a file")
        check_creatable(Path(json).parent, "--json")
    if plots is not None:
        if Path(plots).exists() and not Path(plots).is_dir():
            raise ValueError(f"--plots {plots} is a file; name a directory")
        check_creatable(Path(plots), "--plots")
    if video is not None:  # a writable folder, and imageio-ffmpeg installed
        from agents.video import check_video_dir

        check_video_dir(video)
    if json is None:
        return
    from agents.plots import slug

    target = Path(json).resolve()
    written = {
        "--plots": (plots, _plot_files(env_ids)),
        "--video": (video, {f"{slug(e)}_{n}.mp4" for e in env_ids for n in names}),
    }
    for flag, (folder, files) in written.items():
        if folder is None:
            continue
        d = Path(folder).resolve()
        if target == d or target in d.parents or (target.parent == d and target.name in files):
            raise ValueError(
                f"--json {json} collides with {flag} {folder} (the same path, a folder under "
                f"the JSON file, or one of the files {flag} writes there)"
            )


def load_policies(
    models: dict[str, list[Any]], envs: dict[str, Any], seed: int
) -> dict[str, dict[str, list[Any]]]:
    """``{env_id: {name: [designator per bundle]}}``: every model loaded for every env
    (``agents.learned.load_policy``, or the run's own ``load`` for ``--rllib``), which checks
    the env against the training env and unpickles the model and statistics."""
    from agents.learned import load_policy

    loaded: dict[str, dict[str, list[Any]]] = {}
    for env_id, env in envs.items():
        per_name = loaded.setdefault(env_id, {})
        for name, group in models.items():
            for bundle in group:
                load = getattr(bundle, "load", None)  # agents.rllib.RLlibRun (--rllib)
                policy = (
                    load(env)
                    if load
                    else load_policy(bundle.location, env, seed=eval_seed(seed, 0))
                )
                per_name.setdefault(name, []).append(policy)
    return loaded
