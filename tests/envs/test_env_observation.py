"""The observation codec: bounds, robot-frame rotation, decode/encode, target_to_action."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from trajext_gym.envs.config import LeaderFollowConfig
from trajext_gym.envs.observation import (
    _KERNEL_BLOCKS,
    ObservationCodec,
    observation_components,
    target_to_action,
)

CFG = LeaderFollowConfig()
CODEC = ObservationCodec(CFG)
N_RAYS = CFG.world_config.lidar_rays

coord = st.floats(-20.0, 20.0, allow_nan=False)
vec = st.tuples(coord, coord).map(np.array)


def _to_robot_frame(v: np.ndarray, heading: float) -> np.ndarray:
    """A world-frame vector in the frame whose x axis points along ``heading``."""
    c, s = math.cos(heading), math.sin(heading)
    return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1]])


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
    rf = _to_robot_frame(world, heading)
    np.testing.assert_allclose(d["anchor"], rf, atol=1e-6)
    np.testing.assert_allclose(d["leader_position"], 3.0 * rf, atol=1e-5)
    np.testing.assert_allclose(d["leader_from_anchor"], 2.0 * rf, atol=1e-5)
    np.testing.assert_allclose(d["velocity"], 0.1 * rf, atol=1e-6)
    assert d["leader_age"][0] == pytest.approx(3.0, rel=1e-6)
    np.testing.assert_allclose(d["lidar"], 2.0, rtol=1e-6)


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


def _numpy_encode(codec: ObservationCodec, **kw: object) -> np.ndarray:
    """The numpy formulation the compiled encoder replaced (an independent reference)."""
    L, cfg = codec.layout, codec.config
    h = float(kw["heading"])  # type: ignore[arg-type]
    c, s = math.cos(h), math.sin(h)
    o = np.empty(codec.size, dtype=np.float32)

    def rot(v: object, scale: float) -> list[float]:
        x, y = (float(q) for q in np.asarray(v, dtype=np.float64))
        return [(c * x + s * y) * scale, (-s * x + c * y) * scale]

    anchor = np.asarray(kw["anchor"], dtype=np.float64)
    leader = np.asarray(kw["leader_position"], dtype=np.float64)
    o[L["velocity"]] = rot(kw["velocity"], 1.0 / cfg.v_max)
    o[L["anchor"]] = rot(anchor, 1.0 / codec.reach)
    o[L["leader_position"]] = rot(leader, 1.0 / codec.far)
    o[L["leader_velocity"]] = rot(kw["leader_velocity"], 1.0 / cfg.v_max)
    o[L["leader_from_anchor"]] = rot(
        [leader[0] - anchor[0], leader[1] - anchor[1]], 1.0 / codec.far
    )
    o[L["leader_visible"]] = 1.0 if kw["leader_visible"] else 0.0
    o[L["leader_age"]] = float(kw["leader_age"]) / cfg.lost_time  # type: ignore[arg-type]
    o[L["stopped"]] = 1.0 if kw["stopped"] else 0.0
    o[L["time_to_stop"]] = float(kw["time_to_stop"]) / cfg.segment_duration  # type: ignore[arg-type]
    o[L["prev_rejected"]] = 1.0 if kw["prev_rejected"] else 0.0
    if "waypoints" in L:
        o[L["waypoints"]] = np.ravel(
            [rot(w, 1.0 / codec.reach) for w in np.asarray(kw["waypoints"]).reshape(-1, 2)]
        )
    o[L["lidar"]] = kw["lidar"]
    o[L["lidar"]] *= 1.0 / cfg.world_config.lidar_range  # float32 scaling, as before
    o[L["prev_action"]] = kw["prev_action"]
    return np.clip(o, codec.low, codec.high)


@pytest.mark.parametrize("m", [2, 4])
@given(
    heading=st.floats(-10.0, 10.0),
    vecs=st.lists(st.tuples(coord, coord), min_size=6, max_size=6),
    lidar=st.lists(st.floats(0.0, 12.0), min_size=N_RAYS, max_size=N_RAYS),
    age=st.floats(0.0, 40.0),
    tts=st.floats(0.0, 10.0),
    flags=st.tuples(st.booleans(), st.booleans(), st.booleans()),
)
def test_compiled_encode_is_the_numpy_formulation_bit_for_bit(
    m: int,
    heading: float,
    vecs: list[tuple[float, float]],
    lidar: list[float],
    age: float,
    tts: float,
    flags: tuple[bool, bool, bool],
) -> None:
    cfg = LeaderFollowConfig(m=m, n=m + 3)
    codec = ObservationCodec(cfg)
    kw: dict[str, object] = dict(
        heading=heading,
        velocity=np.array(vecs[0]),
        anchor=vecs[1],  # a pair of floats is accepted as well as an array
        waypoints=np.array(vecs[2 : 2 + max(0, m - 2)]).reshape(-1, 2),
        leader_position=np.array(vecs[4]),
        leader_velocity=vecs[5],
        leader_visible=flags[0],
        leader_age=age,
        lidar=np.array(lidar),
        stopped=flags[1],
        time_to_stop=tts,
        prev_action=np.clip(np.array(vecs[0]) / 10.0, -1.0, 1.0),
        prev_rejected=flags[2],
    )
    got = codec.encode(**kw)  # type: ignore[arg-type]
    assert got.dtype == np.float32 and got.tobytes() == _numpy_encode(codec, **kw).tobytes()
    out = np.full(codec.size, np.nan, dtype=np.float32)
    assert codec.encode(**kw, out=out) is out and out.tobytes() == got.tobytes()  # type: ignore[arg-type]


def test_encode_rejects_wrongly_shaped_arrays() -> None:
    good: dict[str, object] = dict(
        heading=0.0,
        velocity=np.zeros(2),
        anchor=np.zeros(2),
        waypoints=np.zeros((0, 2)),
        leader_position=np.ones(2),
        leader_velocity=np.zeros(2),
        leader_visible=True,
        leader_age=0.0,
        lidar=np.ones(N_RAYS),
        stopped=False,
        time_to_stop=0.0,
        prev_action=np.zeros(2),
        prev_rejected=False,
    )
    CODEC.encode(**good)  # type: ignore[arg-type]
    for key, bad in (("lidar", np.ones(N_RAYS - 1)), ("prev_action", np.zeros(3))):
        with pytest.raises(ValueError, match=key):
            CODEC.encode(**{**good, key: bad})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="out"):
        CODEC.encode(**good, out=np.empty(CODEC.size))  # type: ignore[arg-type]


@pytest.mark.parametrize("kw", [{}, {"m": 4, "n": 7}, {"stop_action": True, "lidar_rays": 8}])
def test_the_component_table_is_the_one_source_of_layout_bounds_and_scales(
    kw: dict[str, object],
) -> None:
    cfg = LeaderFollowConfig.from_kwargs(**kw)
    codec = ObservationCodec(cfg)
    table = observation_components(cfg)
    assert [c.name for c in table] == list(codec.layout)
    assert set(codec.layout) <= set(_KERNEL_BLOCKS)  # the encoder writes every block
    decoded = codec.decode(np.full(codec.size, 0.5, dtype=np.float32))
    for c in table:
        sl = codec.layout[c.name]
        assert sl.stop - sl.start == c.size > 0
        assert np.all(codec.low[sl] == c.low) and np.all(codec.high[sl] == c.high)
        np.testing.assert_array_equal(decoded[c.name], 0.5 * c.scale)
