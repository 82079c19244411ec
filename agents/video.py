"""Record episodes of any designator as video, headless: MP4, animated GIF or a PNG frame strip.

* :func:`record_episode` drives a designator through one episode the way ``evaluate.py`` does
  (reset with the seed, the designator reseeded with it) on an env made with
  ``render_mode="rgb_array"`` and keeps one frame after the reset and one after every step.
* :func:`write_video` writes the frames by the file's suffix: ``.mp4`` (H.264, yuv420p, with
  imageio's ffmpeg plugin: ``imageio[ffmpeg]``, which ships its own ffmpeg binary), ``.gif``
  (Pillow) or ``.png`` (a strip of evenly spaced frames, Pillow).
* :func:`check_video_path` / :func:`check_video_dir` refuse unusable outputs and missing writers
  before any episode runs.
* :func:`evaluation_videos` writes ``<slug>_<designator>.mp4`` of episode 0 of every designator
  of an ``evaluate.py`` run (``--video DIR``).

Frames are the env's ``rgb_array`` renders (640 × 640), one per decision (Δt = 2 s of simulated
time), played at the env's ``metadata["render_fps"]`` (4 frames/s: 8× real time) unless ``fps``
says otherwise. Rendering needs pygame (``trajext-gym[render]``); no display is opened
(``SDL_VIDEODRIVER=dummy`` unless set).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from agents.cli import check_creatable

__all__ = [
    "SUFFIXES",
    "Recording",
    "check_video_dir",
    "check_video_path",
    "evaluation_videos",
    "record_episode",
    "write_video",
]

SUFFIXES = (".mp4", ".gif", ".png")
"""Output formats by file suffix (see :func:`write_video`)."""

_EXTRA_HINT = "pip install 'trajext-gym[render]'"


@dataclass
class Recording:
    """Frames of one episode and its outcome.

    Attributes:
        frames: ``(H, W, 3)`` uint8 frames: after the reset, then after every step.
        total_reward: sum of the rewards.
        steps: steps taken.
        info: the last step's ``info`` (the reset's if no step was taken).
        done: the episode ended (terminated or truncated) rather than hit ``max_steps``.
    """

    frames: list[NDArray[np.uint8]] = field(default_factory=list)
    total_reward: float = 0.0
    steps: int = 0
    info: dict[str, Any] = field(default_factory=dict)
    done: bool = False


def record_episode(env: Any, designator: Any, seed: int, max_steps: int | None = None) -> Recording:
    """Play one episode reset with ``seed`` and keep its frames (see the module docstring).

    Args:
        env: a ``gymnasium.make(..., render_mode="rgb_array")`` environment.
        designator: a :class:`agents.base.Designator` (registered or ``load_policy``); reseeded
            with ``seed`` as in ``agents.evaluation.run_episode``.
        seed: reset seed.
        max_steps: stop after this many steps (None: at the episode's end).

    Raises:
        ValueError: the env's render mode is not ``rgb_array``, or ``max_steps < 1``.
    """
    if getattr(env, "render_mode", None) != "rgb_array":
        raise ValueError(
            f"the env must be made with render_mode='rgb_array', got {getattr(env, 'render_mode', None)!r}"
        )
    if max_steps is not None and max_steps < 1:
        raise ValueError(f"max_steps must be >= 1, got {max_steps}")
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    obs, info = env.reset(seed=seed)
    designator.reset(seed=seed)
    rec = Recording(frames=[env.render()], info=info)
    while max_steps is None or rec.steps < max_steps:
        obs, reward, terminated, truncated, info = env.step(designator(obs, env))
        rec.total_reward += float(reward)
        rec.steps += 1
        rec.info = info
        rec.frames.append(env.render())
        if terminated or truncated:
            rec.done = True
            break
    return rec


def _check_writer(suffix: str) -> None:
    """The library that writes ``suffix`` is installed (``ValueError`` naming the extra)."""
    try:
        if suffix == ".mp4":
            import imageio  # noqa: F401
            import imageio_ffmpeg

            imageio_ffmpeg.get_ffmpeg_exe()
        else:
            import PIL  # noqa: F401
    except (ImportError, RuntimeError) as exc:
        what = "imageio[ffmpeg]" if suffix == ".mp4" else "Pillow"
        raise ValueError(f"writing {suffix} needs {what} ({exc}): {_EXTRA_HINT}") from None


def check_video_path(path: str | Path, flag: str = "--out") -> Path:
    """``path`` has a known suffix, can be written, and its writer is installed.

    Raises:
        ValueError: one line naming ``flag`` and the problem.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(f"{flag} must end in one of {', '.join(SUFFIXES)}, got {str(p)!r}")
    if p.is_dir():
        raise ValueError(f"{flag} {p} is a directory; name a file")
    check_creatable(p.parent, flag)
    _check_writer(suffix)
    return p


def check_video_dir(path: str | Path, flag: str = "--video") -> Path:
    """``path`` is or can become a writable directory, and the MP4 writer is installed.

    Raises:
        ValueError: one line naming ``flag`` and the problem.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{flag} {p} is a file; name a directory")
    check_creatable(p, flag)
    _check_writer(".mp4")
    return p


def write_video(
    path: str | Path,
    frames: Sequence[NDArray[np.uint8]],
    fps: float = 4.0,
    strip_frames: int = 6,
) -> Path:
    """Write ``frames`` to ``path`` by its suffix (``.mp4``, ``.gif``, ``.png`` strip).

    Args:
        path: output file; its folder is created.
        frames: equally sized ``(H, W, 3)`` uint8 frames (at least one).
        fps: frames per second of an MP4 or GIF.
        strip_frames: frames of a PNG strip (evenly spaced, first and last included; 3 per row).

    Raises:
        ValueError: bad suffix, no frames, frames of another shape or dtype, ``fps <= 0``.
    """
    p = check_video_path(path, "path")
    if not frames:
        raise ValueError("no frames to write")
    shape = frames[0].shape
    for f in frames:
        if f.dtype != np.uint8 or f.ndim != 3 or f.shape != shape or f.shape[2] != 3:
            raise ValueError(f"frames must all be (H, W, 3) uint8 of one shape, got {f.shape}")
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be > 0, got {fps}")
    if strip_frames < 1:
        raise ValueError(f"strip_frames must be >= 1, got {strip_frames}")
    p.parent.mkdir(parents=True, exist_ok=True)
    suffix = p.suffix.lower()
    if suffix == ".mp4":
        import imageio.v2 as imageio

        # H.264 in yuv420p plays everywhere (browsers, GitHub); 640 is a multiple of 16
        with imageio.get_writer(
            p,
            format="FFMPEG",
            mode="I",
            fps=fps,
            codec="libx264",
            pixelformat="yuv420p",
            macro_block_size=16,
            ffmpeg_log_level="error",
        ) as writer:
            for f in frames:
                writer.append_data(f)
        return p
    from PIL import Image

    images = [Image.fromarray(f) for f in frames]
    if suffix == ".gif":
        images[0].save(
            p, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0
        )
        return p
    idx = np.linspace(0, len(images) - 1, min(strip_frames, len(images))).round().astype(int)
    pick = [images[i] for i in idx]
    cols = min(3, len(pick))
    rows = math.ceil(len(pick) / cols)
    w, h = pick[0].size
    strip = Image.new("RGB", (cols * w, rows * h), (255, 255, 255))
    for j, im in enumerate(pick):
        strip.paste(im, ((j % cols) * w, (j // cols) * h))
    strip.save(p)
    return p


def evaluation_videos(
    folder: str | Path,
    env_id: str,
    env_kwargs: Mapping[str, Any],
    designators: Sequence[str],
    models: Mapping[str, Sequence[Any]],
    seed: int,
) -> list[Path]:
    """MP4 of episode 0 of every designator of an ``evaluate.py`` run (``--video DIR``).

    Episode 0 is reset with ``agents.cli.eval_seed(seed, 0)``, as in the evaluation, so each
    video shows the very episode the evaluation's first row counted. A model group (training
    seeds of one learned designator) is shown by its first bundle. Files:
    ``<slug>_<designator>.mp4``, ``<slug>`` being the env id without ``TrajExt/`` and ``-vN``.

    Args:
        folder: output directory (created).
        env_id: registered env id; made with ``render_mode="rgb_array"`` and ``env_kwargs``.
        env_kwargs: ``gymnasium.make`` kwargs.
        designators: registered designator names.
        models: designator name -> its bundles (``agents.bundle.Bundle``, or runs with a
            ``load(env)`` method), as ``evaluate.py`` groups them.
        seed: the run seed.
    """
    import gymnasium as gym

    from agents.base import make_designator
    from agents.cli import eval_seed
    from agents.learned import load_policy
    from agents.plots import slug

    out = Path(folder)
    first = eval_seed(seed, 0)
    env = gym.make(env_id, render_mode="rgb_array", **dict(env_kwargs))
    fps = float(env.metadata.get("render_fps", 4))
    written: list[Path] = []
    try:
        players: list[tuple[str, Any]] = [
            (name, make_designator(name, env, seed=first)) for name in designators
        ]
        for name, group in models.items():
            bundle = group[0]
            load = getattr(bundle, "load", None)  # a run that loads itself (evaluate.py --rllib)
            if load is not None:
                players.append((name, load(env)))
            else:
                location = getattr(bundle, "location", None) or bundle.directory
                players.append((name, load_policy(location, env, seed=first)))
        for name, designator in players:
            rec = record_episode(env, designator, first)
            written.append(write_video(out / f"{slug(env_id)}_{name}.mp4", rec.frames, fps))
    finally:
        env.close()
    return written
