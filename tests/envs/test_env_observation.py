"""The observation codec: bounds, robot-frame rotation, decode/encode, target_to_action."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from trajext_gym.envs.config import LeaderFollowConfig
from trajext_gym.envs.observation import ObservationCodec, rotate_to_frame, target_to_action

CFG = LeaderFollowConfig()
CODEC = ObservationCodec(CFG)
N_RAYS = CFG.world_config.lidar_rays

coord = st.floats(-20.0, 20.0, allow_nan=False)
vec = st.tuples(coord, coord).map(np.array)


def _encode(heading: float, anchor: np.ndarray, leader: np.ndarray, v: np.ndarray) -> np.ndarray:
    return CODEC.encode(
        heading=heading,
        velocity=v,
        anchor=anchor,
        waypoints=np.zeros((0, 2)),
        leader_position=leader,
        leader_velocity=v,
        leader_visible=True,
        leader_age=3.0,
        lidar=np.full(N_RAYS, 2.0),
        stopped=False,
        time_to_stop=1.0,
        prev_action=np.zeros(2),
        prev_rejected=False,
    )


@given(st.floats(-10.0, 10.0), vec, vec, vec)
def test_encoded_observation_is_always_within_bounds(
    heading: float, anchor: np.ndarray, leader: np.ndarray, v: np.ndarray
) -> None:
    obs = _encode(heading, anchor, leader, v)
    assert obs.dtype == np.float32 and obs.shape == (CODEC.size,)
    assert np.all(obs >= CODEC.low) and np.all(obs <= CODEC.high)


@given(st.floats(-math.pi, math.pi), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
def test_decode_returns_robot_frame_si_values(heading: float, x: float, y: float) -> None:
    world = np.array([x, y])
    obs = _encode(heading, world, 3.0 * world, 0.1 * world)
    d = CODEC.decode(obs)
    rf = rotate_to_frame(world, heading)
    np.testing.assert_allclose(d["anchor"], rf, atol=1e-6)
    np.testing.assert_allclose(d["leader_position"], 3.0 * rf, atol=1e-5)
    np.testing.assert_allclose(d["leader_from_anchor"], 2.0 * rf, atol=1e-5)
    np.testing.assert_allclose(d["velocity"], 0.1 * rf, atol=1e-6)
    assert d["leader_age"][0] == pytest.approx(3.0, rel=1e-6)
    np.testing.assert_allclose(d["lidar"], 2.0, rtol=1e-6)


def test_rotate_to_frame_puts_the_heading_on_the_x_axis() -> None:
    h = 0.7
    np.testing.assert_allclose(
        rotate_to_frame([math.cos(h), math.sin(h)], h), [1.0, 0.0], atol=1e-15
    )
    np.testing.assert_allclose(
        rotate_to_frame([-math.sin(h), math.cos(h)], h), [0.0, 1.0], atol=1e-15
    )


def test_target_to_action_is_the_scaled_offset_from_the_anchor_and_clips() -> None:
    a = target_to_action([0.5, 0.2], [0.1, 0.0], 0.8)
    np.testing.assert_allclose(a, [0.5, 0.25], rtol=1e-6)
    np.testing.assert_array_equal(target_to_action([9.0, -9.0], [0.0, 0.0], 0.8), [1.0, -1.0])
    assert target_to_action([0.0, 0.0], [0.0, 0.0], 0.8, stop=True)[2] == 1.0


def test_codec_target_to_action_requires_the_stop_flag_exactly_with_stop_action() -> None:
    obs = _encode(0.0, np.zeros(2), np.ones(2), np.zeros(2))
    with pytest.raises(ValueError, match="stop"):
        CODEC.target_to_action(obs, [0.1, 0.0], stop=True)
    with pytest.raises(ValueError, match="entries"):
        CODEC.decode(obs[:-1])
