"""Observation layout, encoding and decoding for the leader-following environments.

The observation is a bounded ``float32`` vector expressed in the **robot frame** at the decision
time: origin at the robot's position, x axis along its heading (the direction of the junction
velocity, or the last heading when at rest), y axis to its left. Every component is scaled to a
small range and clipped to its bounds, so the vector always lies in the observation space.

Three length/speed scales (all derived from the config):

* ``reach = v_max * m * dt`` [m] — how far the robot can travel in one segment;
* ``far = lost_distance`` [m] — the distance at which the leader is lost;
* ``v_max`` [m/s].

The blocks are one table, :func:`observation_components` (name, size, bounds, scale, source):
the layout, the bounds, ``decode``'s scales and the encoder kernel's starts and scales are all
built from it, and the env docstring's table is checked against it. Adding a block: a row of
the table, its argument and its line in ``_encode_kernel`` (named in ``_KERNEL_BLOCKS``), its
value in ``LeaderFollowEnv._observe`` and a row in the env docstring. (The encoder is one
compiled call with one argument per source: assembling a generic input vector in Python first
measured 3-8 µs more per step.)

This module has no gymnasium import: :class:`ObservationCodec` gives the (low, high) arrays and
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
    "target_to_action",
]

FloatArray = NDArray[np.float64]
Vec2 = FloatArray | tuple[float, float]  # a world-frame 2-vector: a (2,) array or two floats


@dataclass(frozen=True)
class ObservationComponent:
    """One named block of the observation vector: a row of :func:`observation_components`.

    Attributes:
        name: the key of ``obs_layout`` and of ``ObservationCodec.decode``.
        size: number of entries.
        low, high: the bounds every entry is clipped to.
        scale: the SI value of 1.0 in this block (``decode`` multiplies by it; the encoder
            divides by it); 1.0 for flags and actions.
        source: what the block holds (robot-relative vectors are rotated into the robot frame).
    """

    name: str
    size: int
    low: float
    high: float
    scale: float
    source: str


def observation_components(config: LeaderFollowConfig) -> tuple[ObservationComponent, ...]:
    """The ordered blocks of the observation for ``config``: the one table the layout, the
    bounds, the decoding scales and the encoder's constants are built from (the env's docstring
    table is checked against it). Blocks of size 0 (``waypoints`` when m = 2) are left out."""
    v_max, lidar_range = config.v_max, config.world_config.lidar_range
    reach = config.v_max * config.m * config.dt
    far = config.lost_distance
    wp = 2 * (config.m - 2)
    C = ObservationComponent
    table = (
        C("velocity", 2, -2.0, 2.0, v_max, "robot velocity at the junction [m/s]"),
        C("anchor", 2, -2.0, 2.0, reach, "stop point of the current segment - robot [m]"),
        C("waypoints", wp, -2.0, 2.0, reach, "other carried-over waypoints - robot [m], xy pairs"),
        C("leader_position", 2, -2.0, 2.0, far, "leader - robot [m] (last seen)"),
        C("leader_velocity", 2, -2.0, 2.0, v_max, "leader velocity [m/s] (last seen)"),
        C("leader_from_anchor", 2, -2.0, 2.0, far, "leader - anchor [m] (last seen)"),
        C("leader_visible", 1, 0.0, 1.0, 1.0, "1 if the leader is in sight now"),
        C("leader_age", 1, 0.0, 1.0, config.lost_time, "time since the leader was seen [s]"),
        C("lidar", config.world_config.lidar_rays, 0.0, 1.0, lidar_range, "ranges [m], CCW"),
        C("stopped", 1, 0.0, 1.0, 1.0, "1 in the STOP state"),
        C("time_to_stop", 1, 0.0, 1.0, config.segment_duration, "time until at rest [s]"),
        C("prev_action", config.action_dim, -1.0, 1.0, 1.0, "previous (clipped) action"),
        C("prev_rejected", 1, 0.0, 1.0, 1.0, "1 if the previous waypoint was rejected"),
    )
    return tuple(c for c in table if c.size > 0)


#: The blocks the encoder kernel writes, by name: the order of its ``start`` and ``scale``
#: arrays (``ObservationCodec`` builds them from the table; an absent block starts at 0, empty).
_KERNEL_BLOCKS = (
    "velocity",
    "anchor",
    "waypoints",
    "leader_position",
    "leader_velocity",
    "leader_from_anchor",
    "leader_visible",
    "leader_age",
    "lidar",
    "stopped",
    "time_to_stop",
    "prev_action",
    "prev_rejected",
)
(
    _VELOCITY,
    _ANCHOR,
    _WAYPOINTS,
    _LEADER_POSITION,
    _LEADER_VELOCITY,
    _LEADER_FROM_ANCHOR,
    _LEADER_VISIBLE,
    _LEADER_AGE,
    _LIDAR,
    _STOPPED,
    _TIME_TO_STOP,
    _PREV_ACTION,
    _PREV_REJECTED,
) = range(len(_KERNEL_BLOCKS))


def target_to_action(
    target: ArrayLike, anchor: ArrayLike, action_scale: float, stop: bool | None = None
) -> NDArray[np.float32]:
    """The action that designates ``target`` (robot frame, metres), given the ``anchor``.

    Pure function of robot-frame quantities: ``a = clip((target - anchor) / action_scale, -1, 1)``.
    With ``stop`` not None a third component is appended (+1 = NONE/stop, -1 = go). ``target``
    and ``anchor`` may be ``(2,)`` or batches ``(N, 2)`` (then the actions are ``(N, dim)``).
    """
    t = np.asarray(target, dtype=np.float64)
    a = np.clip((t - np.asarray(anchor, dtype=np.float64)) / float(action_scale), -1.0, 1.0)
    if stop is not None:
        flag = np.full((*a.shape[:-1], 1), 1.0 if stop else -1.0)
        a = np.concatenate((a, flag), axis=-1)
    return a.astype(np.float32)


@njit
def _encode_kernel(
    o: NDArray[np.float32],
    start: NDArray[np.intp],
    scale: FloatArray,
    bounds: FloatArray,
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
    """Fill ``o`` block by block, then clip it to ``bounds`` (rows low, high; float32 values).

    ``start[b]`` and ``scale[b]`` are block ``b``'s first index and scale, ``b`` numbering
    :data:`_KERNEL_BLOCKS`. Vectors ``(x, y)`` are world-frame and turned into the robot frame
    by ``(c x + s y, -s x + c y)``, ``(c, s)`` the heading's cosine and sine. The float
    operations are those of the numpy formulation: float64 values rounded once to float32 (a
    vector times 1/scale, a time divided by its scale), the lidar scaled in float32.
    """

    def put(b: int, x: float, y: float) -> None:  # a world-frame vector of block b
        inv = 1.0 / scale[b]
        o[start[b]] = np.float32((c * x + s * y) * inv)
        o[start[b] + 1] = np.float32((-s * x + c * y) * inv)

    put(_VELOCITY, vx, vy)
    put(_ANCHOR, ax, ay)
    put(_LEADER_POSITION, lx, ly)
    put(_LEADER_VELOCITY, ux, uy)
    put(_LEADER_FROM_ANCHOR, lx - ax, ly - ay)
    o[start[_LEADER_VISIBLE]] = np.float32(visible)
    o[start[_LEADER_AGE]] = np.float32(age / scale[_LEADER_AGE])
    o[start[_STOPPED]] = np.float32(stopped)
    o[start[_TIME_TO_STOP]] = np.float32(time_to_stop / scale[_TIME_TO_STOP])
    o[start[_PREV_REJECTED]] = np.float32(prev_rejected)
    inv_lidar = np.float32(1.0 / scale[_LIDAR])
    for i in range(lidar.shape[0]):
        o[start[_LIDAR] + i] = np.float32(lidar[i]) * inv_lidar
    for i in range(prev_action.shape[0]):
        o[start[_PREV_ACTION] + i] = np.float32(prev_action[i])
    inv_reach = 1.0 / scale[_WAYPOINTS]
    i0 = start[_WAYPOINTS]
    for i in range(waypoints.shape[0]):
        wx = waypoints[i, 0]
        wy = waypoints[i, 1]
        o[i0 + 2 * i] = np.float32((c * wx + s * wy) * inv_reach)
        o[i0 + 2 * i + 1] = np.float32((-s * wx + c * wy) * inv_reach)
    for i in range(o.shape[0]):
        if o[i] < bounds[0, i]:
            o[i] = bounds[0, i]
        elif o[i] > bounds[1, i]:
            o[i] = bounds[1, i]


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
        i = 0
        for comp in self.components:
            self.layout[comp.name] = slice(i, i + comp.size)
            i += comp.size
        self.size = i
        self.low = np.concatenate([np.full(c.size, c.low, np.float32) for c in self.components])
        self.high = np.concatenate([np.full(c.size, c.high, np.float32) for c in self.components])
        self.scales: dict[str, float] = {c.name: c.scale for c in self.components}
        self.reach = self.scales["anchor"]
        self.far = self.scales["leader_position"]
        sizes = {c.name: c.size for c in self.components}
        # the kernel's view of the table (see _encode_kernel)
        self._start = np.array(
            [self.layout[b].start if b in self.layout else 0 for b in _KERNEL_BLOCKS],
            dtype=np.intp,
        )
        self._scale = np.array([self.scales.get(b, 1.0) for b in _KERNEL_BLOCKS])
        self._bounds = np.stack((self.low, self.high)).astype(np.float64)
        self._lidar_shape = (sizes["lidar"],)
        self._pa_shape = (sizes["prev_action"],)
        self._n_wps = sizes.get("waypoints", 0) // 2
        self._no_wps = np.zeros((0, 2))
        # decode: every entry's scale, and the blocks' slices
        self._scale_vec = np.concatenate([np.full(c.size, c.scale) for c in self.components])
        self._decode_items = tuple(self.layout.items())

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
            self._start,
            self._scale,
            self._bounds,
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
        if o.ndim == 0 or o.shape[-1] != self.size:
            raise ValueError(f"observation must have {self.size} entries, got shape {o.shape}")
        # one product for all blocks (the same IEEE products as block by block); the values
        # are views of it, one per block
        full = o * self._scale_vec
        return {name: full[..., sl] for name, sl in self._decode_items}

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
