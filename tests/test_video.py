"""agents.video, examples/render_episode.py and evaluate.py --video: headless MP4/GIF/PNG output."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pytest
from _scripts import ROOT, load_script, main_error
from _scripts import run_script as run

import trajext_gym  # noqa: F401  (registers the ids)
from agents import make_designator
from agents.video import (
    check_video_dir,
    check_video_path,
    evaluation_videos,
    record_episode,
    write_video,
)

pytest.importorskip("pygame")
iio = pytest.importorskip("imageio.v3")
pytest.importorskip("imageio_ffmpeg")

ENV_ID = "TrajExt/LeaderFollow-v0"


def read_mp4(path: Path) -> tuple[np.ndarray, dict[str, Any]]:
    """All frames ``(N, H, W, 3)`` and the metadata (fps, codec) of an MP4, decoded by ffmpeg."""
    frames = iio.imread(path, index=None, plugin="FFMPEG")
    return frames, iio.immeta(path, plugin="FFMPEG")


@pytest.fixture
def env() -> Any:
    e = gymnasium.make(ENV_ID, render_mode="rgb_array")
    yield e
    e.close()


def test_mp4_has_the_frames_of_the_episode(env: Any, tmp_path: Path) -> None:
    rec = record_episode(env, make_designator("pursuit", env), seed=3, max_steps=12)
    assert rec.steps == 12 and not rec.done and len(rec.frames) == 13
    path = write_video(tmp_path / "sub" / "ep.mp4", rec.frames, fps=4)
    frames, meta = read_mp4(path)
    assert frames.shape == (13, 640, 640, 3) and frames.dtype == np.uint8
    assert meta["fps"] == 4.0 and meta["codec"] == "h264"
    # lossy but close to what was rendered, frame by frame (and not just the first frame)
    for got, want in zip(frames, rec.frames, strict=True):
        assert np.abs(got.astype(int) - want.astype(int)).mean() < 4.0
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 0.05


def test_gif_and_png_strip(env: Any, tmp_path: Path) -> None:
    from PIL import Image

    rec = record_episode(env, make_designator("random", env), seed=0, max_steps=5)
    gif = write_video(tmp_path / "ep.gif", rec.frames, fps=5)
    with Image.open(gif) as im:
        assert im.n_frames == len(rec.frames) == 6
        assert im.info["duration"] == 200
    png = write_video(tmp_path / "ep.png", rec.frames, strip_frames=4)
    with Image.open(png) as im:
        assert im.size == (3 * 640, 2 * 640)  # 4 frames, 3 per row


def test_recording_is_the_evaluated_episode_and_repeatable(env: Any) -> None:
    from agents.evaluation import run_episode

    plain = gymnasium.make(ENV_ID)
    row = run_episode(plain, make_designator("random", plain, seed=1), seed=11)
    plain.close()
    a = record_episode(env, make_designator("random", env, seed=1), seed=11)
    b = record_episode(env, make_designator("random", env, seed=2), seed=11)  # reseeded anyway
    assert a.done and a.steps == row["length"] and a.total_reward == row["return"]
    assert len(a.frames) == a.steps + 1
    assert b.total_reward == a.total_reward
    for fa, fb in zip(a.frames, b.frames, strict=True):
        np.testing.assert_array_equal(fa, fb)


def test_bad_arguments_are_value_errors(env: Any, tmp_path: Path) -> None:
    plain = gymnasium.make(ENV_ID)
    with pytest.raises(ValueError, match="render_mode='rgb_array'"):
        record_episode(plain, make_designator("pursuit", plain), seed=0)
    plain.close()
    with pytest.raises(ValueError, match="max_steps must be >= 1"):
        record_episode(env, make_designator("pursuit", env), seed=0, max_steps=0)
    frame = np.zeros((64, 64, 3), np.uint8)
    with pytest.raises(ValueError, match=r"must end in one of \.mp4"):
        write_video(tmp_path / "a.avi", [frame])
    with pytest.raises(ValueError, match="no frames"):
        write_video(tmp_path / "a.mp4", [])
    with pytest.raises(ValueError, match="one shape"):
        write_video(tmp_path / "a.mp4", [frame, np.zeros((32, 32, 3), np.uint8)])
    with pytest.raises(ValueError, match="one shape"):
        write_video(tmp_path / "a.mp4", [frame.astype(np.float32)])  # type: ignore[list-item]
    with pytest.raises(ValueError, match="fps must be > 0"):
        write_video(tmp_path / "a.gif", [frame], fps=0)
    (tmp_path / "file").write_text("x")
    (tmp_path / "d.mp4").mkdir()
    with pytest.raises(ValueError, match="is a directory"):
        check_video_path(tmp_path / "d.mp4")
    with pytest.raises(ValueError, match="is a file"):
        check_video_path(tmp_path / "file" / "a.mp4")
    with pytest.raises(ValueError, match=r"--video .* is a file"):
        check_video_dir(tmp_path / "file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.mp4", "file"]  # nothing written


def test_evaluation_videos_names_and_lengths(tmp_path: Path) -> None:
    paths = evaluation_videos(tmp_path, ENV_ID, {"max_episode_steps": 7}, ["pursuit"], {}, seed=0)
    assert paths == [tmp_path / "LeaderFollow_pursuit.mp4"]
    frames, _ = read_mp4(paths[0])
    assert frames.shape[0] == 8  # truncated after 7 steps: reset frame + 7


def test_evaluate_video_flag_and_render_episode_script(tmp_path: Path) -> None:
    out = tmp_path / "videos"
    proc = run(
        "evaluate.py",
        "--episodes",
        "1",
        "--designators",
        "pursuit",
        "random",
        "--env-kwargs",
        json.dumps({"max_episode_steps": 6}),
        "--json",
        str(tmp_path / "eval.json"),
        "--video",
        str(out),
        "--no-progress-bar",
    )
    assert proc.returncode == 0, proc.stderr
    lengths = {
        k: v["mean_length"]
        for k, v in json.loads((tmp_path / "eval.json").read_text())["designators"].items()
    }
    for name in ("pursuit", "random"):
        frames, _ = read_mp4(out / f"LeaderFollow_{name}.mp4")
        assert frames.shape[0] == lengths[name] + 1
    clip = tmp_path / "clip.mp4"
    proc = run("examples/render_episode.py", "--designator", "feasible_search", "--steps", "4",
               "--out", str(clip))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert read_mp4(clip)[0].shape[0] == 5


@pytest.mark.parametrize(
    ("script", "args", "message"),
    [
        ("evaluate.py", ["--episodes", "1", "--video", "README.md"], "--video README.md is a file"),
        ("examples/render_episode.py", ["--out", "x.avi"], "--out must end in one of"),
        ("examples/render_episode.py", ["--out", "x.mp4", "--designator", "nope"], "unknown"),
        ("examples/render_episode.py", ["--out", "x.mp4", "--steps", "0"], "--steps must be"),
        ("examples/render_episode.py", ["--steps", "3"], "--out is required"),
    ],
)
def test_bad_video_input_is_a_one_line_error(
    script: str,
    args: list[str],
    message: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(ROOT)
    assert message in main_error(load_script(script).main, args, capsys)
    assert not (ROOT / "x.mp4").exists() and not (ROOT / "x.avi").exists()
