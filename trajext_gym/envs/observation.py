"""Observation layout, encoding and decoding for the leader-following environments.

The observation is a bounded ``float32`` vector expressed in the **robot frame** at the decision
time: origin at the robot's position, x axis along its heading (the direction of the junction
velocity, or the last heading when at rest), y axis to its left. Every component is scaled to a
small range and clipped to its bounds, so the vector always lies in the observation space.

Three length/speed scales (all derived from the config):

* ``reach = v_max * m * dt`` [m] — how far the robot can travel in one segment;
* ``far = lost_distance`` [m] — the distance at which the leader is lost;
* ``v_max`` [m/s].

This module has no gymnasium import: :func:`observation_bounds` gives the (low, high) arrays and
the env wraps them in a ``Box``. Heuristics that work from the observation alone use
:class:`ObservationCodec` (``decode`` back to metres, ``target_to_action``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajext_gym._jit import njit
from trajext_gym.envs.config import LeaderFollowConfig

__all__ = [
    "ObservationCodec",
    "ObservationComponent",
    "observation_components",
    "rotate_to_frame",
    "target_to_action",
]

FloatArray = NDArray[np.float64]
Vec2 = FloatArray | tuple[float, float]  # a world-frame 2-vector: a (2,) array or two floats


@dataclass(frozen=True)
class ObservationComponent:
    """One named block of the observation vector."""

    name: str
    size: int
    low: float
    high: float
    description: str


def observation_components(config: LeaderFollowConfig) -> tuple[ObservationComponent, ...]:
    """The ordered blocks of the observation for ``config`` (the class docstring's table)."""
    comps = [
        ObservationComponent("velocity", 2, -2.0, 2.0, "junction velocity / v_max"),
        ObservationComponent("anchor", 2, -2.0, 2.0, "stop point of the current segment / reach"),
    ]
    if config.m >= 3:
        comps.append(
            ObservationComponent(
                "waypoints",
                2 * (config.m - 2),
                -2.0,
                2.0,
                "other carried-over waypoints (at t+dt ... t+(m-2)dt) / reach, xy pairs",
            )
        )
    comps += [
        ObservationComponent("leader_position", 2, -2.0, 2.0, "leader - robot / far (last seen)"),
        ObservationComponent(
            "leader_velocity", 2, -2.0, 2.0, "leader velocity / v_max (last seen)"
        ),
        ObservationComponent(
            "leader_from_anchor", 2, -2.0, 2.0, "leader - anchor / far (last seen)"
        ),
        ObservationComponent("leader_visible", 1, 0.0, 1.0, "1 if the leader is in sight now"),
        ObservationComponent("leader_age", 1, 0.0, 1.0, "time since last seen / lost_time"),
        ObservationComponent(
            "lidar",
            config.world_config.lidar_rays,
            0.0,
            1.0,
            "ranges / lidar_range, ray 0 ahead, CCW",
        ),
        ObservationComponent(
            "stopped", 1, 0.0, 1.0, "1 in the STOP state (segment run out or running out)"
        ),
        ObservationComponent(
            "time_to_stop", 1, 0.0, 1.0, "time until the robot is at rest / (m dt)"
        ),
        ObservationComponent(
            "prev_action", config.action_dim, -1.0, 1.0, "previous (clipped) action"
        ),
        ObservationComponent(
            "prev_rejected", 1, 0.0, 1.0, "1 if the previous waypoint was rejected"
        ),
    ]
    return tuple(comps)


def rotate_to_frame(vectors: ArrayLike, heading: float) -> FloatArray:
    """World-frame vectors ``(..., 2)`` expressed in a frame rotated by ``heading`` [rad]."""
    v = np.asarray(vectors, dtype=np.float64)
    c, s = np.cos(heading), np.sin(heading)
    x, y = v[..., 0], v[..., 1]
    return np.stack((c * x + s * y, -s * x + c * y), axis=-1)


def target_to_action(
    target: ArrayLike, anchor: ArrayLike, action_scale: float, stop: bool | None = None
) -> NDArray[np.float32]:
    """The action that designates ``target`` (robot frame, metres), given the ``anchor``.

    Pure function of robot-frame quantities: ``a = clip((target - anchor) / action_scale, -1, 1)``.
    With ``stop`` not None a third component is appended (+1 = NONE/stop, -1 = go).
    """
    t = np.asarray(target, dtype=np.float64)
    a = np.clip((t - np.asarray(anchor, dtype=np.float64)) / float(action_scale), -1.0, 1.0)
    if stop is not None:
        a = np.concatenate((a, [1.0 if stop else -1.0]))
    return a.astype(np.float32)


@njit
def _encode_kernel(
    o: NDArray[np.float32],
    idx: NDArray[np.intp],
    k: FloatArray,
    c: float,
    s: float,
    vx: float,
    vy: float,
    ax: float,
    ay: float,
    lx: float,
    ly: float,
    ux: float,
    uy: float,
    visible: float,
    age: float,
    stopped: float,
    time_to_stop: float,
    prev_rejected: float,
    lidar: FloatArray,
    prev_action: FloatArray,
    waypoints: FloatArray,
) -> None:
    """Fill ``o``: the 15 scalar slots ``idx[:15]``, lidar from ``idx[15]``, prev_action from
    ``idx[16]``, waypoints from ``idx[17]``; then clip to ``[low, high]`` (float32).

    ``k`` = (1/v_max, 1/reach, 1/far, lost_time, segment_duration, 1/lidar_range, then the
    ``size`` lower and the ``size`` upper bounds: float32 values, exact in float64). The float
    operations are those of the numpy formulation: float64 values rounded once to float32,
    except the lidar, scaled in float32 (``o[lidar] = ranges; o[lidar] *= 1/lidar_range``).
    """
    inv_v = k[0]
    inv_reach = k[1]
    inv_far = k[2]
    fx = lx - ax
    fy = ly - ay
    o[idx[0]] = np.float32((c * vx + s * vy) * inv_v)
    o[idx[1]] = np.float32((-s * vx + c * vy) * inv_v)
    o[idx[2]] = np.float32((c * ax + s * ay) * inv_reach)
    o[idx[3]] = np.float32((-s * ax + c * ay) * inv_reach)
    o[idx[4]] = np.float32((c * lx + s * ly) * inv_far)
    o[idx[5]] = np.float32((-s * lx + c * ly) * inv_far)
    o[idx[6]] = np.float32((c * ux + s * uy) * inv_v)
    o[idx[7]] = np.float32((-s * ux + c * uy) * inv_v)
    o[idx[8]] = np.float32((c * fx + s * fy) * inv_far)
    o[idx[9]] = np.float32((-s * fx + c * fy) * inv_far)
    o[idx[10]] = np.float32(visible)
    o[idx[11]] = np.float32(age / k[3])
    o[idx[12]] = np.float32(stopped)
    o[idx[13]] = np.float32(time_to_stop / k[4])
    o[idx[14]] = np.float32(prev_rejected)
    i0 = idx[15]
    inv_lidar = np.float32(k[5])
    for i in range(lidar.shape[0]):
        o[i0 + i] = np.float32(lidar[i]) * inv_lidar
    i0 = idx[16]
    for i in range(prev_action.shape[0]):
        o[i0 + i] = np.float32(prev_action[i])
    i0 = idx[17]
    for i in range(waypoints.shape[0]):
        wx = waypoints[i, 0]
        wy = waypoints[i, 1]
        o[i0 + 2 * i] = np.float32((c * wx + s * wy) * inv_reach)
        o[i0 + 2 * i + 1] = np.float32((-s * wx + c * wy) * inv_reach)
    n = o.shape[0]
    for i in range(n):
        x = o[i]
        lo = k[6 + i]
        hi = k[6 + n + i]
        if x < lo:
            o[i] = lo
        elif x > hi:
            o[i] = hi


class ObservationCodec:
    """Builds and reads the observation vector for one config.

    Attributes:
        layout: ``dict[str, slice]`` name → slice of the observation vector.
        low, high: float32 bounds (finite).
        reach, far: the length scales [m] (see the module docstring).
    """

    def __init__(self, config: LeaderFollowConfig) -> None:
        self.config = config
        self.components = observation_components(config)
        self.layout: dict[str, slice] = {}
        lows: list[float] = []
        highs: list[float] = []
        i = 0
        for comp in self.components:
            self.layout[comp.name] = slice(i, i + comp.size)
            lows += [comp.low] * comp.size
            highs += [comp.high] * comp.size
            i += comp.size
        self.size = i
        self.low = np.asarray(lows, dtype=np.float32)
        self.high = np.asarray(highs, dtype=np.float32)
        self.reach = config.v_max * config.m * config.dt
        self.far = config.lost_distance
        self._scales = self._component_scales()
        L = self.layout
        self._head = tuple(
            (L[n].start, L[n].start + 1)
            for n in (
                "velocity",
                "anchor",
                "leader_position",
                "leader_velocity",
                "leader_from_anchor",
            )
        )
        self._i_visible = L["leader_visible"].start
        self._i_age = L["leader_age"].start
        self._i_stopped = L["stopped"].start
        self._i_tts = L["time_to_stop"].start
        self._i_prev_rej = L["prev_rejected"].start
        self._inv_lidar = 1.0 / config.world_config.lidar_range
        # for the kernel: every scalar slot ``encode`` writes, in the order it lists their
        # values, then the starts of lidar, prev_action and waypoints (0 when absent: empty)
        self._scalar_idx = np.array(
            [i for pair in self._head for i in pair]
            + [self._i_visible, self._i_age, self._i_stopped, self._i_tts, self._i_prev_rej]
            + [L["lidar"].start, L["prev_action"].start]
            + [L["waypoints"].start if "waypoints" in L else 0],
            dtype=np.intp,
        )
        self._consts = np.array(
            [
                1.0 / config.v_max,
                1.0 / self.reach,
                1.0 / self.far,
                config.lost_time,
                config.segment_duration,
                self._inv_lidar,
                *self.low.tolist(),
                *self.high.tolist(),
            ]
        )
        self._lidar_shape = (config.world_config.lidar_rays,)
        self._pa_shape = (config.action_dim,)
        self._n_wps = max(0, config.m - 2)
        self._no_wps = np.zeros((0, 2))

    def _component_scales(self) -> dict[str, float]:
        c = self.config
        return {
            "velocity": c.v_max,
            "anchor": self.reach,
            "waypoints": self.reach,
            "leader_position": self.far,
            "leader_velocity": c.v_max,
            "leader_from_anchor": self.far,
            "leader_visible": 1.0,
            "leader_age": c.lost_time,
            "lidar": c.world_config.lidar_range,
            "stopped": 1.0,
            "time_to_stop": c.segment_duration,
            "prev_action": 1.0,
            "prev_rejected": 1.0,
        }

    def encode(
        self,
        *,
        heading: float,
        velocity: Vec2,
        anchor: Vec2,
        waypoints: FloatArray,
        leader_position: Vec2,
        leader_velocity: Vec2,
        leader_visible: bool,
        leader_age: float,
        lidar: FloatArray,
        stopped: bool,
        time_to_stop: float,
        prev_action: FloatArray,
        prev_rejected: bool,
        out: NDArray[np.float32] | None = None,
    ) -> NDArray[np.float32]:
        """Observation from robot-relative world-frame quantities (one compiled kernel call).

        Args:
            heading: robot heading [rad] (the frame's x axis).
            velocity: junction velocity, world frame [m/s].
            anchor: stop point minus robot position, world frame [m].
            waypoints: ``(m-2, 2)`` other carried-over waypoints minus robot position [m].
            leader_position: (last seen) leader position minus robot position, world frame [m].
            leader_velocity: (last seen) leader velocity, world frame [m/s].
            leader_visible: leader in sight now.
            leader_age: time since the leader was last seen [s].
            lidar: ``(n_lidar,)`` ranges [m], ray 0 along the heading.
            stopped: STOP state.
            time_to_stop: time until the robot is at rest [s] (0 when at rest).
            prev_action: previous clipped action.
            prev_rejected: the previous waypoint was rejected.
            out: optional ``(size,)`` float32 array to fill and return.

        The 2-vectors are ``(2,)`` arrays or pairs of floats. A lidar, prev_action or waypoints
        array of the wrong shape raises ``ValueError``.
        """
        if out is None:
            o = np.empty(self.size, dtype=np.float32)
        else:
            o = out
            if o.dtype != np.float32 or o.shape != (self.size,):
                raise ValueError(f"out must be a float32 array of shape ({self.size},)")
        lid = np.ascontiguousarray(lidar, dtype=np.float64)
        pa = np.ascontiguousarray(prev_action, dtype=np.float64)
        if lid.shape != self._lidar_shape or pa.shape != self._pa_shape:
            what, arr, want = (
                ("lidar", lid, self._lidar_shape)
                if lid.shape != self._lidar_shape
                else ("prev_action", pa, self._pa_shape)
            )
            raise ValueError(f"{what} must have shape {want}, got {arr.shape}")
        if self._n_wps:
            w = np.ascontiguousarray(waypoints, dtype=np.float64).reshape(-1, 2)
            if w.shape[0] != self._n_wps:
                raise ValueError(f"waypoints must have shape ({self._n_wps}, 2), got {w.shape}")
        else:
            w = self._no_wps
        _encode_kernel(
            o,
            self._scalar_idx,
            self._consts,
            math.cos(heading),
            math.sin(heading),
            float(velocity[0]),
            float(velocity[1]),
            float(anchor[0]),
            float(anchor[1]),
            float(leader_position[0]),
            float(leader_position[1]),
            float(leader_velocity[0]),
            float(leader_velocity[1]),
            1.0 if leader_visible else 0.0,
            float(leader_age),
            1.0 if stopped else 0.0,
            float(time_to_stop),
            1.0 if prev_rejected else 0.0,
            lid,
            pa,
            w,
        )
        return o

    def decode(self, obs: ArrayLike) -> dict[str, FloatArray]:
        """Undo the scaling: robot-frame quantities in SI units, keyed by component name.

        Positions [m] are relative to the robot (``leader_from_anchor``: to the anchor), speeds
        [m/s], ``leader_age`` and ``time_to_stop`` [s], ``lidar`` [m]; flags and actions as is.
        Values that were clipped to the bounds stay clipped.
        """
        o = np.asarray(obs, dtype=np.float64)
        if o.shape[-1] != self.size:
            raise ValueError(f"observation must have {self.size} entries, got shape {o.shape}")
        return {name: o[..., sl] * self._scales[name] for name, sl in self.layout.items()}

    def target_to_action(
        self, obs: ArrayLike, target: ArrayLike, stop: bool | None = None
    ) -> NDArray[np.float32]:
        """Action designating the robot-frame ``target`` [m], using the anchor read from ``obs``.

        ``stop`` is needed (True/False) exactly when the config has ``stop_action``.
        """
        if (stop is not None) != self.config.stop_action:
            raise ValueError(
                "stop must be given (True/False) exactly when the config has stop_action=True"
            )
        anchor = self.decode(obs)["anchor"]
        return target_to_action(target, anchor, self.config.action_scale, stop)
