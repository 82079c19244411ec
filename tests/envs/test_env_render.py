"""Rendering: fixed frame shape in rgb_array, a working offscreen human mode."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

from trajext_gym.envs.render import FRAME_SIZE


@pytest.mark.parametrize(
    "env_id", ["TrajExt/LeaderFollowOpen-v0", "TrajExt/LeaderFollowCluttered-v0"]
)
def test_rgb_array_frames_have_a_fixed_shape(env_id: str) -> None:
    env = gymnasium.make(env_id, render_mode="rgb_array", arena_width=20.0, arena_height=12.0)
    shapes = set()
    frames = []
    rng = np.random.default_rng(0)
    for seed in (0, 1):
        env.reset(seed=seed)
        frames.append(env.render())
        for _ in range(15):
            _, _, term, trunc, _ = env.step(rng.uniform(-0.4, 0.4, 2).astype(np.float32))
            frame = env.render()
            frames.append(frame)
            if term or trunc:
                break
    for f in frames:
        assert isinstance(f, np.ndarray) and f.dtype == np.uint8
        shapes.add(f.shape)
    assert shapes == {(FRAME_SIZE, FRAME_SIZE, 3)}
    # frames show something that changes: the robot/leader move between the first and last frame
    assert not np.array_equal(frames[0], frames[-1])
    assert len(np.unique(frames[-1].reshape(-1, 3), axis=0)) > 5
    env.close()


def test_rendering_draws_the_robot_and_the_leader_colours() -> None:
    from trajext_gym.envs import render

    env = gymnasium.make("TrajExt/LeaderFollowOpen-v0", render_mode="rgb_array")
    env.reset(seed=3)
    frame = env.render()
    colours = {tuple(c) for c in frame.reshape(-1, 3)}
    assert render._ROBOT in colours and render._LEADER in colours
    env.close()


def test_human_mode_runs_offscreen() -> None:
    env = gymnasium.make("TrajExt/LeaderFollow-v0", render_mode="human")
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(2, dtype=np.float32))
    assert env.render() is None
    env.close()


def test_unknown_render_mode_raises() -> None:
    with (
        pytest.warns(UserWarning, match="render_mode"),
        pytest.raises(ValueError, match="render_mode"),
    ):
        gymnasium.make("TrajExt/LeaderFollow-v0", render_mode="ascii")


def test_render_without_a_render_mode_warns_and_returns_none() -> None:
    env = gymnasium.make("TrajExt/LeaderFollow-v0")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.unwrapped.render() is None
    env.close()
