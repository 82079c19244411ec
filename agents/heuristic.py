"""Hand-written designators: ``random``, ``pursuit`` and ``feasible_search``.

They read the observation through the environment's :class:`ObservationCodec` (robot frame,
SI units: ``decode``) and designate a robot-frame target with ``target_to_action``; they never
touch simulator internals. ``feasible_search`` additionally calls the environment's what-if query
``env.unwrapped.check_waypoints(actions)``, which the paper's DesignateWaypoint retry loop
(Kawabata 2016, Algorithm 1) is allowed to do.

Geometry shared by the heuristics (robot frame at the decision time ``t``, metres):

* the *anchor* ``A`` is the stop point of the current segment — with ``m = 2`` the carried-over
  waypoint at ``t + dt``; the designated waypoint ``W`` is reached at ``t + m·dt``;
* the leader is predicted at ``t + m·dt`` with its (last seen) velocity, aged by the time since
  it was seen (the prediction horizon is capped);
* the pursuit target holds the follow distance on the line of sight from the anchor to the
  predicted leader: ``W* = L̂ - d_f · (L̂ - A)/|L̂ - A|``;
* the step ``W - A`` is clipped to a reachable disc (``max_step``, a fraction of ``v_max·dt``:
  the segment from ``A`` to ``W`` lasts ``dt`` and must end at rest, so its peak speed is well
  above its mean) and its turn from the current direction of motion is limited when moving fast
  (curvature ``c_max`` and turn-rate limits);
* obstacles: lidar returns become points; a step whose swept disc (robot radius + margin) comes
  closer to any point is rotated about ``A`` to the nearest clear direction, else shortened.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from agents._kernels import pursuit_actions, pursuit_rows
from agents.base import BaseDesignator, register, validate_action, validate_actions
from trajext_gym._portable import atan2, norm2, unit_vectors
from trajext_gym.envs import target_to_action

__all__ = [
    "FeasibleSearchDesignator",
    "PursuitDesignator",
    "PursuitParams",
    "RandomDesignator",
    "SearchParams",
    "codec_of",
]

FloatArray = NDArray[np.float64]


def codec_of(env: gym.Env) -> Any:
    """The environment's observation codec (``env.unwrapped.codec``, else built from its config)."""
    base = env.unwrapped
    codec = getattr(base, "codec", None)
    if codec is None:
        from trajext_gym.envs.observation import ObservationCodec

        config = getattr(base, "config", None)
        if config is None:
            raise ValueError(
                f"{type(base).__name__} has neither .codec nor .config: not a TrajExt environment"
            )
        codec = ObservationCodec(config)
    return codec


# -- random ---------------------------------------------------------------------------------------


class RandomDesignator(BaseDesignator):
    """Uniform actions in the action space from its own seeded ``numpy.random.Generator``.

    The stop component (if any) is drawn uniformly like the others (so about half the decisions
    request NONE). ``reset(seed)`` reseeds; ``reset()`` keeps the stream going.
    """

    name = "random"
    uses_env = False

    def __init__(self, action_space: gym.spaces.Box, seed: int | None = None) -> None:
        super().__init__(action_space)
        if not (np.all(np.isfinite(action_space.low)) and np.all(np.isfinite(action_space.high))):
            raise ValueError("random designator needs a bounded action space")
        self.rng = np.random.default_rng(seed)
        self._low = action_space.low.astype(np.float64)
        self._span = action_space.high.astype(np.float64) - self._low

    def reset(self, seed: int | None = None) -> None:
        if seed is not None:
            self.rng = np.random.default_rng(seed)

    def act(self, obs: NDArray[np.floating], env: gym.Env | None = None) -> NDArray[np.float32]:
        # rng.uniform(low, high) with the same draws and floats (numpy computes low + (high -
        # low) * u per entry), without its broadcasting cost (~16 µs a call)
        a = self._low + self._span * self.rng.random(self._low.shape[0])
        return a.astype(np.float32)


@register("random")
def _make_random(env: gym.Env, *, seed: int | None = None) -> RandomDesignator:
    return RandomDesignator(env.action_space, seed=seed)  # type: ignore[arg-type]


# -- pursuit --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PursuitParams:
    """Tuning of :class:`PursuitDesignator` (lengths [m], angles [rad], speeds [m/s]).

    Attributes:
        standoff: extra distance beyond ``follow_distance`` held from the predicted leader [m].
        offset_angle: behind the leader, the robot keeps this bearing off the leader's track, on
            the side where it already is, so that a leader walking back along its own track
            (reversal) passes beside the robot instead of into it: the robot is committed to its
            anchor for Δt and cannot back away faster than the leader walks. When the robot finds
            itself ahead of the leader it steps aside (bearing ±90°) rather than crossing.
        max_step_frac: longest step ``|W - A|`` as a fraction of ``v_max·dt``.
        back_step_frac: longest backward step (reversing along the line of motion), same unit.
        max_turn: largest turn of the step from the direction of motion while moving [rad].
        turn_len_per_speed: a turning step must be at least ``this · speed · turn/max_turn``
            long [s] (the curvature and turn-rate limits forbid short sharp turns at speed).
        rest_speed: below this junction speed every direction is reachable [m/s].
        horizon_cap: cap on the leader prediction horizon, in units of ``m·dt``.
        margin: extra clearance beyond the robot radius kept from lidar returns [m].
        n_dirs: directions tried on each side when the step is blocked.
    """

    standoff: float = 0.4
    offset_angle: float = 0.6
    max_step_frac: float = 0.7
    back_step_frac: float = 0.55
    max_turn: float = 0.6
    turn_len_per_speed: float = 1.2
    rest_speed: float = 0.04
    horizon_cap: float = 2.0
    margin: float = 0.1
    n_dirs: int = 12

    def __post_init__(self) -> None:
        for name in ("max_step_frac", "back_step_frac", "horizon_cap", "max_turn", "n_dirs"):
            if getattr(self, name) <= 0:
                raise ValueError(f"PursuitParams.{name} must be > 0, got {getattr(self, name)}")
        for name in ("standoff", "offset_angle", "turn_len_per_speed", "rest_speed", "margin"):
            if getattr(self, name) < 0:
                raise ValueError(f"PursuitParams.{name} must be >= 0, got {getattr(self, name)}")


def _segment_clearance(a: FloatArray, b: FloatArray, points: FloatArray) -> FloatArray:
    """Min distance from each segment ``a→b[k]`` to the points ``(P, 2)``; ``b`` is ``(K, 2)``."""
    if points.shape[0] == 0:
        return np.full(b.shape[0], np.inf)
    d = b - a  # (K, 2)
    rel = points[None, :, :] - a  # (1, P, 2)
    dd = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]  # (K,)
    u = rel[:, :, 0] * d[:, None, 0] + rel[:, :, 1] * d[:, None, 1]  # (K, P)
    u = np.clip(u / np.maximum(dd, 1e-12)[:, None], 0.0, 1.0)
    closest = a + u[..., None] * d[:, None, :]
    return np.min(np.linalg.norm(points[None, :, :] - closest, axis=-1), axis=1)


_PURSUIT_INPUTS = (
    "anchor",
    "velocity",
    "leader_position",
    "leader_velocity",
    "leader_age",
    "lidar",
)
_NO_TARGETS = np.zeros((0, 2))


class PursuitDesignator(BaseDesignator):
    """Geometric leader pursuit from the observation alone (see the module docstring).

    Args:
        env: a ``TrajExt/*`` environment (its codec and config are read once).
        params: tuning; the defaults were tuned on ``TrajExt/LeaderFollow-v0`` (see the report).
    """

    name = "pursuit"
    uses_env = False

    def __init__(self, env: gym.Env, params: PursuitParams | None = None) -> None:
        super().__init__(env.action_space)
        self.codec = codec_of(env)
        self.config = self.codec.config
        self.params = params or PursuitParams()
        c = self.config
        self.scene = c.world_config
        self.max_step = self.params.max_step_frac * c.v_max * c.dt
        self.clearance = self.scene.robot_radius + self.params.margin
        n = self.scene.lidar_rays
        ang = 2.0 * np.pi * np.arange(n) / n
        self._ray_dirs = unit_vectors(ang)
        self._hit_range = self.scene.lidar_range * (1.0 - 1e-6)
        k = self.params.n_dirs
        # avoid's candidate turns, in preference order: 0, +1, -1, +2, -2, ... (× 90°/n_dirs)
        offsets = np.concatenate(([0.0], np.repeat(np.arange(1, k + 1), 2) * np.tile([1, -1], k)))
        self._offsets = offsets * (np.pi / 2) / k
        self._stop = False if c.stop_action else None
        p = self.params
        horizon = c.m * c.dt
        self._target_params = np.array(
            (horizon, p.horizon_cap * horizon, c.follow_distance + p.standoff, p.offset_angle)
        )
        self._step_params = np.array(
            (
                self.max_step,
                p.rest_speed,
                p.back_step_frac * c.v_max * c.dt,
                p.max_turn,
                p.turn_len_per_speed,
                0.1 * c.v_max * c.dt,
            )
        )
        layout = self.codec.layout
        self._cols = np.array(
            [layout[k].start for k in _PURSUIT_INPUTS]
            + [layout["lidar"].stop - layout["lidar"].start],
            dtype=np.intp,
        )
        self._flag = 0.0 if self._stop is None else -1.0  # (the third entry of a stop_action's)
        # the kernels' constant arguments after the observation's rows
        self._pursuit_consts = (
            self._target_params,
            self._step_params,
            self._ray_dirs,
            self._hit_range,
            self._offsets,
            self.clearance,
        )

    # ---- geometry, all in the robot frame [m] ----
    # The stages take one decoded observation (entries ``(k,)``) or a batch (entries
    # ``(N, k)``: ``decode`` of an ``(N, obs_dim)`` array) and return ``(2,)`` or ``(N, 2)``;
    # each is one call of the compiled :func:`agents._kernels.pursuit_rows`, row by row, so row
    # i of a batch is the single observation i's result bit for bit.
    def decode(self, obs: NDArray[np.floating]) -> dict[str, FloatArray]:
        """The observation(s) in SI units (``ObservationCodec.decode``)."""
        return self.codec.decode(obs)

    def obstacle_points(self, d: dict[str, FloatArray]) -> FloatArray:
        """Lidar returns shorter than the max range as robot-frame points ``(P, 2)`` (one
        observation)."""
        r = d["lidar"]
        hit = r < self._hit_range
        return r[hit, None] * self._ray_dirs[hit]

    def pursuit_target(self, d: dict[str, FloatArray]) -> FloatArray:
        """``W*``: the follow distance (plus ``standoff``) from the leader predicted at the
        waypoint's time ``t + m·dt`` (its last seen velocity, aged, the horizon capped), behind
        it and ``offset_angle`` off its track, or beside it when the robot is ahead of it."""
        return self._stages(0, d, None)

    def shape_step(self, d: dict[str, FloatArray], target: FloatArray) -> FloatArray:
        """Clip ``target - anchor`` to the reachable region measured for the restrictions.

        At rest: a disc of radius ``max_step``. Moving: a forward wedge of half-angle
        ``max_turn`` (a turning step also has a minimum length, growing with speed) plus a
        narrow backward cone (reversing along the line of motion, shorter).
        """
        return self._stages(1, d, target)

    def avoid(self, d: dict[str, FloatArray], target: FloatArray) -> FloatArray:
        """Rotate (then shorten) the step about the anchor until its swept disc is clear.

        Directions are tried alternately left and right of the step (``n_dirs`` each side, up
        to ±90°), at step scales 1.0, 0.6 and 0.3; the first whose segment from the anchor keeps
        ``min(clearance, anchor's own clearance - 1 mm)`` from every lidar return is taken, else
        the anchor (never demanding more clearance than the anchor already has: near a wall
        every step would otherwise be "blocked"; the environment's sweep still guards real
        contact). Identical bit for bit to the numpy formulation (:func:`_segment_clearance`)
        the compiled scan replaced.
        """
        return self._stages(2, d, target)

    def designate(self, d: dict[str, FloatArray]) -> FloatArray:
        """The robot-frame waypoint(s) pursuit designates for decoded observation(s) ``d``:
        ``avoid(d, shape_step(d, pursuit_target(d)))`` in one compiled call."""
        return self._stages(3, d, None)

    def _stages(
        self, stages: int, d: dict[str, FloatArray], target: FloatArray | None
    ) -> FloatArray:
        single = d["anchor"].ndim == 1
        rows = {k: d[k][None] if single else d[k] for k in _PURSUIT_INPUTS}
        if target is None:
            targets = _NO_TARGETS
        else:
            targets = np.asarray(target, dtype=np.float64)
            targets = targets[None] if single else targets
        out = pursuit_rows(
            stages,
            rows["anchor"],
            rows["velocity"],
            rows["leader_position"],
            rows["leader_velocity"],
            rows["leader_age"][:, 0],
            rows["lidar"],
            targets,
            *self._pursuit_consts,
        )
        return out[0] if single else out

    def act(self, obs: NDArray[np.floating], env: gym.Env | None = None) -> NDArray[np.float32]:
        o = np.asarray(obs)
        if o.shape != (self.codec.size,):
            self.decode(o)  # (raises the codec's error for a wrong size)
            raise ValueError(f"observation must have shape ({self.codec.size},), got {o.shape}")
        return self._actions(o[None])[0]

    def act_batch(self, obs: NDArray[np.floating]) -> NDArray[np.float32]:
        """The actions ``(N, action_dim)`` for observations ``(N, obs_dim)``: row i is
        ``act(obs[i])`` bit for bit, with one compiled call for all rows (the residual's base in
        a vector env)."""
        o = np.asarray(obs)
        if o.ndim != 2:
            raise ValueError(f"act_batch needs observations of shape (N, obs_dim), got {o.shape}")
        if o.shape[1] != self.codec.size:
            self.decode(o)  # (raises the codec's error naming the size)
        return self._actions(o)

    def _actions(self, o: NDArray[np.floating]) -> NDArray[np.float32]:
        """``target_to_action(designate(decode(o)))`` for rows ``o (N, obs_dim)`` in one
        compiled call (:func:`agents._kernels.pursuit_actions`), checked against the action
        space."""
        space = self.action_space
        out = np.empty((o.shape[0], *space.shape), dtype=np.float32)
        ok = pursuit_actions(
            o,
            self.codec._scale_vec,
            self._cols,
            *self._pursuit_consts,
            float(self.config.action_scale),
            self._flag,
            space.low,
            space.high,
            out,
        )
        return out if ok else validate_actions(out, space)

    def _action(self, d: dict[str, FloatArray], target: FloatArray) -> NDArray[np.float32]:
        """``codec.target_to_action`` from the already decoded observation(s) ``d`` (the
        anchor it would decode again)."""
        return target_to_action(target, d["anchor"], self.config.action_scale, self._stop)


@register("pursuit")
def _make_pursuit(
    env: gym.Env, *, seed: int | None = None, params: PursuitParams | None = None
) -> PursuitDesignator:
    return PursuitDesignator(env, params)


# -- feasible search ------------------------------------------------------------------------------


@dataclass(frozen=True)
class SearchParams:
    """Tuning of :class:`FeasibleSearchDesignator`.

    Attributes:
        budget: candidates checked per decision (one batched ``check_waypoints`` call) — the
            deterministic stand-in for the paper's wall-clock retry budget Δτ ≤ Δt.
        n_angles: directions of the polar candidate grid around the anchor.
        radii: step lengths of the grid, in units of ``v_max·dt`` (the hold point, step 0, is
            always a candidate too).
        clearance_weight: ranking penalty per metre of lidar clearance missing [m/m].
        turn_weight: ranking penalty per radian of deviation of the step from the line of motion
            (forwards or straight back), times the junction speed / v_max [m/rad].
        rank_shaped: rank by distance to pursuit's shaped waypoint (True) rather than to the raw
            target ``W*`` (False).
        margin_weight: among accepted candidates, penalty per unit of ``max_curvature/c_max``
            [m]: keeps curvature margin for the next extension.
        min_moving_step: while moving, candidates with a shorter step are ranked last [m] (a
            near-hold makes the robot overshoot its anchor and come back: a cusp after which no
            extension passes the turn-rate limit).
        stop_to_turn: with ``stop_action=True`` only, stop voluntarily when the best accepted
            candidate misses ``W*`` by more than ``max(|W* - A|, 0.3 m)``.
        idle_speed: the leader counts as standing below this speed [m/s] ...
        idle_tolerance: ... and the robot as in place when its stop point is within this
            distance of the pursuit target [m]; then it stops voluntarily.
        leader_margin: a candidate is *safe* when its predicted clearance to the leader is at
            least ``robot_radius + leader_radius + leader_margin`` [m]; 0 < margin, or ``None``
            to disable the leader check (the pre-06:30 behaviour).
        leader_samples: time samples of the candidate's own span ``[t + Δt, t + m·Δt]`` at
            which the clearance is evaluated.
        leader_horizon_cap: the constant-velocity leader prediction is frozen after this many
            seconds from the decision time [s] (the leader turns; beyond a few seconds a
            straight-line extrapolation is noise).
        leader_standstill: also predict the leader standing where it is now (it may stop).
        standstill_slack: the stand-still prediction's clearance counts this much more [m]
            (i.e. it needs ``leader_margin - standstill_slack`` only: following the leader
            means driving through where it stands now).
        brake_when_unsafe: when accepted candidates exist but none is safe, brake (stay at the
            anchor) unless an accepted one keeps more leader clearance than the anchor (True);
            else always take the accepted one with the most clearance (False).
    """

    budget: int = 64
    n_angles: int = 36
    radii: tuple[float, ...] = (0.06, 0.19, 0.38, 0.56, 0.75)
    clearance_weight: float = 2.0
    turn_weight: float = 0.0
    rank_shaped: bool = False
    margin_weight: float = 0.0
    min_moving_step: float = 0.0
    stop_to_turn: bool = True
    idle_speed: float = 0.02
    idle_tolerance: float = 0.25
    leader_margin: float | None = 0.3
    leader_samples: int = 10
    leader_horizon_cap: float = 3.0
    brake_when_unsafe: bool = True
    leader_standstill: bool = True
    standstill_slack: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.budget, int) or self.budget < 1:
            raise ValueError(f"SearchParams.budget must be an int >= 1, got {self.budget!r}")
        if not isinstance(self.n_angles, int) or self.n_angles < 1:
            raise ValueError(f"SearchParams.n_angles must be an int >= 1, got {self.n_angles!r}")
        if not self.radii or any(r <= 0 for r in self.radii):
            raise ValueError(f"SearchParams.radii must be positive, got {self.radii!r}")
        for name in ("idle_speed", "idle_tolerance"):
            if getattr(self, name) <= 0:
                raise ValueError(f"SearchParams.{name} must be > 0, got {getattr(self, name)}")
        if self.clearance_weight < 0 or self.turn_weight < 0:
            raise ValueError("SearchParams.clearance_weight and turn_weight must be >= 0")
        if self.standstill_slack < 0:
            raise ValueError(
                f"SearchParams.standstill_slack must be >= 0, got {self.standstill_slack}"
            )
        if self.leader_margin is not None and self.leader_margin < 0:
            raise ValueError(f"SearchParams.leader_margin must be >= 0, got {self.leader_margin}")
        if not isinstance(self.leader_samples, int) or self.leader_samples < 2:
            raise ValueError(
                f"SearchParams.leader_samples must be an int >= 2, got {self.leader_samples!r}"
            )
        if self.leader_horizon_cap <= 0:
            raise ValueError(
                f"SearchParams.leader_horizon_cap must be > 0, got {self.leader_horizon_cap}"
            )


class FeasibleSearchDesignator(PursuitDesignator):
    """The paper's DesignateWaypoint retry loop, batched: rank, check, take the best accepted.

    Each decision ranks a fixed polar grid of candidate waypoints around the anchor (directions
    every ``360/n_angles`` degrees × step lengths ``radii``, plus the hold point) by distance to
    the pursuit target ``W*`` (plus a lidar-clearance penalty), checks the ``budget`` best in one
    ``env.unwrapped.check_waypoints`` call, and designates the best-ranked accepted one. The
    pursuit waypoint itself is always candidate 0. A candidate is *safe* when its step's
    predicted clearance to the leader (:meth:`leader_clearance`) is at least robot_radius +
    leader_radius + ``leader_margin``; the best-ranked accepted safe one is designated. When accepted
    candidates exist but none is safe it brakes: holds at the anchor (NONE with
    ``stop_action=True``, else the zero action if accepted) unless an accepted candidate keeps
    more clearance than the anchor does, which it then takes (also when the hold is rejected: it
    never designates a rejected waypoint while an accepted one was checked). It stops
    voluntarily (NONE) when no candidate qualifies, or when the leader stands still and the robot already holds the follow distance —
    with the stop-capable action (``stop_action=True``) as the stop component; without it as the
    "hold" waypoint (zero action: stop where the current segment stops) if that one is accepted,
    else the best-ranked candidate (which the environment will reject, i.e. Algorithm 1's STOP).

    After each :meth:`act`, ``last_actions``, ``last_ok``, ``last_clearance`` [m], ``last_safe``
    and ``last_choice`` (index, or -1 for a stop) describe the decision (for tests and plots).
    """

    name = "feasible_search"
    act_batch = None  # type: ignore[assignment]  # (it queries each env: no batch)
    uses_env = True

    def __init__(
        self,
        env: gym.Env,
        params: SearchParams | None = None,
        pursuit: PursuitParams | None = None,
    ) -> None:
        super().__init__(env, pursuit)
        self.search = params or SearchParams()
        c = self.config
        ang = 2.0 * np.pi * np.arange(self.search.n_angles) / self.search.n_angles
        radii = np.asarray(self.search.radii) * c.v_max * c.dt
        dirs = unit_vectors(ang)
        grid = (radii[:, None, None] * dirs[None, :, :]).reshape(-1, 2)
        self._grid = np.concatenate((np.zeros((1, 2)), grid), axis=0)
        self.last_actions: NDArray[np.float32] = np.zeros(
            (0, self.action_space.shape[0]), np.float32
        )
        self.last_ok: NDArray[np.bool_] = np.zeros(0, dtype=bool)
        self.last_choice: int = -1
        self.last_clearance: FloatArray = np.zeros(0)
        self.last_safe: NDArray[np.bool_] = np.zeros(0, dtype=bool)
        margin = self.search.leader_margin
        self._leader_need = (
            self.scene.robot_radius + self.scene.leader_radius + margin
            if margin is not None
            else -np.inf
        )

    def candidates(self, d: dict[str, FloatArray]) -> tuple[FloatArray, FloatArray]:
        """The ``budget`` best-ranked robot-frame waypoints ``(K, 2)``, best first, and their
        ranking costs ``(K,)`` [m] (pursuit's own waypoint first, at cost 0)."""
        anchor = d["anchor"]
        goal = self.pursuit_target(d)
        first = self.designate(d)
        pts = anchor + self._grid
        cost = np.linalg.norm(pts - (first if self.search.rank_shaped else goal), axis=1)
        obstacles = self.obstacle_points(d)
        if obstacles.shape[0] and self.search.clearance_weight > 0:
            clear = _segment_clearance(anchor, pts, obstacles)
            cost = cost + self.search.clearance_weight * np.maximum(self.clearance - clear, 0.0)
        speed = norm2(d["velocity"]) / self.config.v_max
        motion = anchor if norm2(anchor) > 1e-6 else d["velocity"]
        if speed > 0 and norm2(motion) > 1e-9 and self.search.turn_weight > 0:
            # moving: prefer smooth continuations (sharp turns and off-line reversals leave the
            # robot in states where the next candidates all break the turn-rate limit)
            step = self._grid
            heading = math.atan2(float(motion[1]), float(motion[0]))
            delta = atan2(step[:, 1], step[:, 0]) - heading  # wrapped to [-pi, pi] next
            turn = np.abs(
                atan2([math.sin(x) for x in delta.tolist()], [math.cos(x) for x in delta.tolist()])
            )
            turn = np.where(np.linalg.norm(step, axis=1) > 1e-9, turn, 0.0)
            cost = cost + self.search.turn_weight * speed * np.minimum(turn, np.pi - turn)
        if speed * self.config.v_max > self.params.rest_speed and self.search.min_moving_step > 0:
            short = np.linalg.norm(self._grid, axis=1) < self.search.min_moving_step
            cost = cost + 100.0 * short
        k = min(self.search.budget - 1, pts.shape[0])
        best = np.argpartition(cost, k - 1)[:k] if k > 0 else np.zeros(0, dtype=int)
        best = best[np.lexsort((best, cost[best]))]
        targets = np.concatenate((first[None, :], pts[best]), axis=0)
        return targets, np.concatenate(([0.0], cost[best]))

    def _actions(
        self, d: dict[str, FloatArray], targets: FloatArray, stop: bool
    ) -> NDArray[np.float32]:
        """The actions ``(K, dim)`` designating ``targets (K, 2)`` from the decoded ``d``."""
        s = stop if self.config.stop_action else None
        return target_to_action(targets, d["anchor"], self.config.action_scale, s)

    def act(self, obs: NDArray[np.floating], env: gym.Env | None = None) -> NDArray[np.float32]:
        base: Any = self._require_env(env).unwrapped
        d = self.decode(obs)
        targets, cost = self.candidates(d)
        actions = self._actions(d, targets, stop=False)
        goal = self.pursuit_target(d)
        leader_speed = norm2(d["leader_velocity"])
        idle = (
            leader_speed < self.search.idle_speed
            and float(d["leader_visible"][0]) > 0.5
            and norm2(d["anchor"] - goal) < self.search.idle_tolerance
        )
        if idle:
            hold = self._hold(obs, d, base)
            if hold is not None:
                return hold
        result = base.check_waypoints(actions)
        ok = np.asarray(result.ok, dtype=bool)
        self.last_actions, self.last_ok = actions, ok
        clear = self.leader_clearance(d, targets)
        self.last_clearance = clear
        safe = clear >= self._leader_need
        usable = ok & safe
        self.last_safe = safe
        if self.config.stop_action and self.search.stop_to_turn and np.any(usable):
            # with a NONE available: when the best accepted waypoint misses the target by more
            # than the target's own step, stopping (then restarting from rest, where every
            # direction is reachable) serves better than a long detour
            best = int(np.argmin(np.where(usable, cost, np.inf)))
            miss = norm2(targets[best] - goal)
            if miss > max(norm2(goal - d["anchor"]), 0.3):
                self.last_choice = -1
                return self._actions(d, d["anchor"][None, :], stop=True)[0]
        if np.any(usable):
            # among the accepted safe ones, the best rank plus a preference for curvature margin
            score = cost + self.search.margin_weight * np.asarray(result.max_curvature) / (
                self.config.c_max
            )
            self.last_choice = int(np.argmin(np.where(usable, score, np.inf)))
            return validate_action(actions[self.last_choice], self.action_space)
        if np.any(ok):
            # accepted candidates exist but none keeps clear of the predicted leader: brake
            # (stay at the anchor) unless some accepted candidate keeps more clearance than
            # the anchor itself does (the leader walking onto the anchor)
            hold_clear = float(self.leader_clearance(d, d["anchor"][None, :])[0])
            best = int(np.argmax(np.where(ok, clear, -np.inf)))
            if clear[best] > hold_clear + 1e-6 or not self.search.brake_when_unsafe:
                self.last_choice = best
                return validate_action(actions[best], self.action_space)
            self.last_choice = -1
            hold = self._hold(obs, d, base)
            if hold is not None:
                return hold
            # the hold point itself is rejected: the clearest accepted one (never a rejected
            # waypoint while an accepted one was checked)
            self.last_choice = best
            return validate_action(actions[best], self.action_space)
        self.last_choice = -1
        hold = self._hold(obs, d, base)
        return hold if hold is not None else validate_action(actions[0], self.action_space)

    def leader_clearance(self, d: dict[str, FloatArray], targets: FloatArray) -> FloatArray:
        """Predicted minimum robot–leader centre distance [m] for each waypoint ``(K, 2)``.

        The candidate's span ``[t + (m-1)·Δt, t + m·Δt]`` is approximated by the straight step
        from the anchor to the waypoint at uniform speed (``leader_samples`` times). The leader
        is predicted two ways from the observation (last seen position and velocity, aged by
        ``leader_age``): at constant velocity (frozen after ``leader_horizon_cap`` s) and
        (``leader_standstill``) standing where the constant-velocity guess puts it now; the
        clearance is the smaller.
        ``inf`` everywhere when ``leader_margin`` is None or the leader was never seen.
        """
        if self.search.leader_margin is None:
            return np.full(targets.shape[0], np.inf)
        c = self.config
        age = float(d["leader_age"][0])
        n = self.search.leader_samples
        frac = np.linspace(0.0, 1.0, n)  # (S,)
        tau = ((c.m - 1) + frac) * c.dt  # seconds from now
        cap = self.search.leader_horizon_cap
        vel = d["leader_velocity"]
        lead = d["leader_position"]
        cv = lead + vel * np.minimum(tau + age, cap)[:, None]  # (S, 2)
        now = lead + vel * min(age, cap)  # (2,)
        anchor = d["anchor"]
        path = anchor + frac[None, :, None] * (targets - anchor)[:, None, :]  # (K, S, 2)
        d_cv = np.linalg.norm(path - cv[None, :, :], axis=-1).min(axis=1)
        d_now = np.linalg.norm(path - now, axis=-1).min(axis=1)
        if not self.search.leader_standstill:
            return d_cv
        return np.minimum(d_cv, d_now + self.search.standstill_slack)

    def _hold(
        self, obs: NDArray[np.floating], d: dict[str, FloatArray], base: Any
    ) -> NDArray[np.float32] | None:
        """Voluntary stop: NONE with the stop component, else the anchor waypoint if accepted."""
        if self.config.stop_action:
            self.last_choice = -1
            return self._actions(d, d["anchor"][None, :], stop=True)[0]
        hold = self._actions(d, d["anchor"][None, :], stop=False)
        if bool(base.check_waypoint(hold[0]).ok):
            self.last_choice = -1
            return hold[0]
        return None


@register("feasible_search")
def _make_search(
    env: gym.Env,
    *,
    seed: int | None = None,
    params: SearchParams | None = None,
    pursuit: PursuitParams | None = None,
) -> FeasibleSearchDesignator:
    return FeasibleSearchDesignator(env, params, pursuit)
