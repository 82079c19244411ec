"""The leader-following environment: a policy designates the waypoints of the robot's trajectory.

See :class:`LeaderFollowEnv` (its docstring is the documentation).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from trajext_gym.core.extender import (
    ACCEPTED_REASONS,
    BatchEvaluation,
    ExtenderState,
    TrajectoryExtender,
)
from trajext_gym.core.polynomial import PolySegment, held_path
from trajext_gym.core.restrictions import _NAMES_BY_CODE, LIMIT_NAMES, CheckResult, Restrictions
from trajext_gym.core.solver import ExtensionSolver
from trajext_gym.envs._kernels import (
    COLLISION,
    OVERFLOW,
    drive_and_walk,
    evaluate_candidate,
    sense_and_encode,
)
from trajext_gym.envs.config import LeaderFollowConfig
from trajext_gym.envs.observation import ObservationCodec
from trajext_gym.envs.render import Renderer
from trajext_gym.envs.reward import REWARD_TERMS, step_terms, weight_values
from trajext_gym.world.obstacles import Geometry
from trajext_gym.world.world import SweepHit, World

__all__ = [
    "VIOLATION_NAMES",
    "EnvState",
    "LastStep",
    "LeaderFollowEnv",
    "WaypointBatchCheck",
    "WaypointCheck",
    "violation_mask",
    "violation_names",
]

FloatArray = NDArray[np.float64]

VIOLATION_NAMES: tuple[str, ...] = (*LIMIT_NAMES, "collision", "coasting")
"""Every reason a waypoint can be rejected: the restrictions' limits, the world's collision sweep,
and ``"coasting"`` (STOP state but the robot has not reached its stop point yet, only when m > 2:
no restart is possible before it stands still; reported by the what-if checks only — ``step``
flags it as ``info["coasting"]`` and does not count it as a rejection)."""

_VIOLATION_INDEX = {name: j for j, name in enumerate(VIOLATION_NAMES)}


def violation_mask(names: tuple[str, ...] | list[str]) -> NDArray[np.bool_]:
    """The ``(len(VIOLATION_NAMES),)`` bool mask of the failed checks ``names`` (the form of
    ``info["violation_mask"]``: a fixed shape, so vector envs and dataset recorders stack it).

    Raises ``ValueError`` for a name that is not in :data:`VIOLATION_NAMES`.
    """
    mask = np.zeros(len(VIOLATION_NAMES), dtype=np.bool_)
    for name in names:
        j = _VIOLATION_INDEX.get(name)
        if j is None:
            raise ValueError(f"unknown violation {name!r}; known: {list(VIOLATION_NAMES)}")
        mask[j] = True
    return mask


def violation_names(mask: ArrayLike) -> tuple[str, ...]:
    """The names of the failed checks in a violation mask (``info["violation_mask"]``, a row
    of :attr:`WaypointBatchCheck.violation_mask`), in :data:`VIOLATION_NAMES` order.

    Raises ``ValueError`` unless ``mask`` is a bool array of shape ``(len(VIOLATION_NAMES),)``.
    """
    m = np.asarray(mask)
    if m.dtype != np.bool_ or m.shape != (len(VIOLATION_NAMES),):
        raise ValueError(
            f"a violation mask is a bool array of shape ({len(VIOLATION_NAMES)},), "
            f"got dtype {m.dtype} and shape {m.shape}"
        )
    return tuple(n for n, bad in zip(VIOLATION_NAMES, m.tolist(), strict=True) if bad)


_HEADING_SPEED = 1e-3  # m/s: below this the velocity direction is not trusted as the heading


class _SweepValidator:
    """The world's collision sweep as a ``TrajectoryExtender`` batch validator.

    (``World.validator`` is a bound method and has no ``validate_batch`` attribute, so the
    extender would not find the batched sweep on it.)
    """

    __slots__ = ("world",)

    def __init__(self, world: World) -> None:
        self.world = world

    def __call__(self, segment: PolySegment) -> tuple[str, ...]:
        # World.validator without its type check: the extender passes its own PolySegments
        return ("collision",) if self.world._hits_along(segment) else ()

    def validate_batch(
        self, coeffs: FloatArray, t0: float, duration: float
    ) -> list[tuple[str, ...]]:
        return self.world.validate_batch(coeffs, t0, duration)


@dataclass(frozen=True)
class WaypointCheck:
    """Result of :meth:`LeaderFollowEnv.check_waypoint` (the same test ``step`` applies).

    Attributes:
        ok: the waypoint would be accepted (a NONE/stop action is always "ok").
        violations: names (from :data:`VIOLATION_NAMES`) of the failed checks; empty when ok.
        waypoint: the designated waypoint, world frame [m] (the stop point for a NONE action).
        segment: the candidate segment (None for a NONE action or while coasting).
        check: the restrictions' verdict with maxima and margins (None when not evaluated).
        stop: the action was a NONE (voluntary stop, ``stop_action=True`` only).
    """

    ok: bool
    violations: tuple[str, ...]
    waypoint: FloatArray
    segment: PolySegment | None
    check: CheckResult | None
    stop: bool = False


@dataclass(frozen=True)
class WaypointBatchCheck:
    """Result of :meth:`LeaderFollowEnv.check_waypoints` for ``K`` actions.

    Attributes:
        ok: ``(K,)`` bool, the waypoint would be accepted (NONE actions are ok).
        waypoints: ``(K, 2)`` designated waypoints, world frame [m].
        stop: ``(K,)`` bool, the action is a NONE (voluntary stop).
        violation_mask: ``(K, len(VIOLATION_NAMES))`` bool, columns in :data:`VIOLATION_NAMES` order.
        max_speed: ``(K,)`` maximum candidate speed [m/s] (0 where not evaluated).
        max_curvature: ``(K,)`` maximum curvature where speed > v_curv [1/m] (0 where not evaluated).
    """

    ok: NDArray[np.bool_]
    waypoints: FloatArray
    stop: NDArray[np.bool_]
    violation_mask: NDArray[np.bool_]
    max_speed: FloatArray
    max_curvature: FloatArray

    def __len__(self) -> int:
        return int(self.ok.shape[0])

    def violations(self, i: int) -> tuple[str, ...]:
        """Names of the checks candidate ``i`` fails."""
        return violation_names(self.violation_mask[i])


class LastStep(NamedTuple):
    """What the last :meth:`LeaderFollowEnv.step` did, as one immutable record.

    ``env.unwrapped.last_step``; after a reset, a neutral record (nothing designated, the
    sensing at the start). The renderer draws from it and the observation takes
    ``prev_action``, ``prev_rejected``, ``leader_visible`` and ``lidar`` from it; most ``info``
    entries are its fields. (A ``NamedTuple``: immutable, and built in a third of a frozen
    dataclass's time, once per step.)

    Attributes:
        action: the clipped action, ``(action_dim,)`` (zeros after a reset).
        waypoint: the designated waypoint, world frame [m] (the anchor for a NONE action or
            after a reset).
        accepted: the waypoint was accepted (a new segment was committed).
        rejected: the waypoint was rejected (``info["restriction_failed"]``).
        failed_checks: names from :data:`VIOLATION_NAMES` of the failed checks; empty unless
            rejected (``info["violation_mask"]`` is their mask, :func:`violation_mask`).
        rejected_segment: the rejected candidate segment (None unless rejected).
        voluntary_stop: the action was a NONE (``stop_action=True`` only).
        coasting: STOP but still driving to the stop point: no candidate existed (m > 2 only).
        collision_with: ``""`` or what the robot touched (``"leader"``, ``"box"``, ...).
        distance_to_leader: robot–leader centre distance at the end of the step [m].
        leader_visible: the leader is in sight at the end of the step.
        leader_lost: the leader is lost (too far or out of sight too long).
        leader_seen_position: where the leader was last seen, world frame [m].
        lidar: lidar ranges [m] at the end of the step, ray 0 along the heading.
        rewards: the weighted reward terms (``info["rewards"]``; all 0.0 after a reset).
    """

    action: FloatArray
    waypoint: FloatArray
    accepted: bool
    rejected: bool
    failed_checks: tuple[str, ...]
    rejected_segment: PolySegment | None
    voluntary_stop: bool
    coasting: bool
    collision_with: str
    distance_to_leader: float
    leader_visible: bool
    leader_lost: bool
    leader_seen_position: FloatArray
    lidar: FloatArray
    rewards: dict[str, float]

    @property
    def collision(self) -> bool:
        """The robot touched something during the step."""
        return self.collision_with != ""

    @property
    def terminated(self) -> bool:
        """The step ended the episode (a collision or the leader lost)."""
        return self.collision_with != "" or self.leader_lost


#: the per-episode attributes of LeaderFollowEnv a snapshot covers, besides the world, the
#: extender and the generator (everything ``reset``/``step`` assign; ``_reset_state`` lists them)
_EPISODE_ATTRS: tuple[str, ...] = (
    "_heading",
    "_pos",
    "_vel",
    "_seen_position",
    "_seen_velocity",
    "_seen_time",
    "_err_sum",
    "_n_steps",
    "_last_step",
)
#: the World attributes holding its pymunk scene (built on first use, ``World.space``): a
#: snapshot carries none of them (its world builds the space again if it is ever needed)
_SCENE_ATTRS: tuple[str, ...] = (
    "_space",
    "_leader_body",
    "_leader_shape",
    "_robot_body",
    "_robot_shape",
    "_shape_index_map",
)


@dataclass(frozen=True, eq=False)
class EnvState:
    """A snapshot of a :class:`LeaderFollowEnv` episode (:meth:`LeaderFollowEnv.get_state`).

    Opaque: restore it with :meth:`LeaderFollowEnv.set_state`, into the same env or any env
    built with the same config; it pickles. The public fields are for reading only.

    Attributes:
        config: the config of the env it was taken from (``set_state`` requires an equal one).
        t: the decision time [s] it was taken at.
        steps: steps taken since the reset (``TimeLimit`` wrappers count the same steps, but
            keep their own counter: a restore does not rewind it).
    """

    config: LeaderFollowConfig
    t: float
    steps: int
    _payload: dict[str, Any] = field(repr=False)


def _config_diff(a: LeaderFollowConfig, b: LeaderFollowConfig) -> list[str]:
    """Dotted names of the config fields that differ (``reward.alive``, ``world.lidar_rays``)."""

    def flat(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in d.items():
            if isinstance(v, dict):
                out.update(flat(v, f"{prefix}{k}."))
            else:
                out[f"{prefix}{k}"] = v
        return out

    fa, fb = flat(a.to_dict()), flat(b.to_dict())
    return sorted(k for k in fa.keys() | fb.keys() if fa.get(k, None) != fb.get(k, None))


def _copy_generator(g: np.random.Generator) -> np.random.Generator:
    """An independent copy of ``g`` (bit generator state and seed sequence), as
    ``copy.deepcopy(g)`` makes it, in about a quarter of its time."""
    bg = g.bit_generator
    seq = bg.seed_seq
    if not isinstance(seq, np.random.SeedSequence):
        return copy.deepcopy(g)
    new = type(bg)(copy.deepcopy(seq))
    new.state = bg.state
    return np.random.Generator(new)


class LeaderFollowEnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    r"""Follow a walking leader by designating, every Δt, the next waypoint of the trajectory.

    ## Description

    The robot's trajectory is built by the iterative extension of Kawabata (2016): a chain of
    degree-``n`` polynomial segments, each lasting ``m·Δt``, each starting at the junction with the
    current segment's position and velocity, passing through its ``m-1`` carried-over waypoints and
    ending at rest on the newly designated waypoint (so the robot can stop at the end of any
    segment). The agent is the paper's ``DesignateWaypoint()``; one step is one turn of the paper's
    Algorithm 1 and lasts Δt of simulated time (default 2 s):

    1. the action designates a waypoint; it gives a candidate segment: the extension of the current
       segment (state EXECUTE), or a restart from rest at the stop point (state STOP, once the
       robot stands still);
    2. the candidate is accepted when it passes ``CheckRestrictions`` (speed ≤ ``v_max``
       everywhere, curvature ≤ ``c_max`` where speed > ``v_curv``, turn rate ≤ ``omega_max``) AND
       the world's collision sweep of the robot disc over the whole candidate
       (``collision_check=True``);
    3. accepted: the robot drives the first Δt of the new segment; rejected: a penalty, ``info``
       names the failed checks, the state becomes STOP and the robot keeps driving the current
       segment towards its stop point (with the default m = 2 it stands there at the end of this
       step); a NONE (``stop_action``) does the same without penalty;
    4. meanwhile the leader walks for Δt (legs, pauses, reversals); it yields to the robot:
       it waits rather than step within a keep-off distance of it, and walks away after a while.

    While STOP the robot stands at its stop point (stop penalty, unless the leader stands too);
    the next accepted waypoint restarts from rest. The episode goes on through stops. Because
    accepted segments are swept, obstacle collisions only happen with ``collision_check=False``
    (learning without the oracle: candidates are then only checked against the restrictions and
    a contact along the driven path terminates); contact with the leader (centre distance <
    robot_radius + leader_radius on the leader's 0.1 s substep grid) can always happen.

    ## Action Space

    ``Box(-1, 1, (2,), float32)`` (``(3,)`` with ``stop_action=True``). The robot frame at the
    decision time: origin at the robot, x along its heading (direction of the junction velocity,
    or the last heading when at rest — at reset, towards the leader), y to the left. The waypoint
    is

        ``waypoint = anchor + R(heading) · S · a[:2]``

    with ``anchor`` the last carried-over waypoint, i.e. the current segment's end: the point where
    the robot stops anyway. The zero action thus means "come to rest where you were going to
    stop". ``S = action_scale`` (default 0.8 m, calibrated on the acceptance region: a restart
    from rest reaches 0.78 m, an extension while cruising ~0.6 m ahead and ~0.5 m sideways of the
    anchor) reaches a bit beyond what the limits allow, so the policy can also ask for
    infeasible points (they are rejected). With ``stop_action=True``,
    ``a[2] > 0`` means NONE (voluntary stop at the end of the current segment). Out-of-range
    actions are clipped to [-1, 1]; a NaN/inf action or a wrong shape raises ``ValueError`` and
    changes nothing. Helpers: :meth:`action_to_waypoint`, :meth:`waypoint_to_action`, and for
    observation-only heuristics :meth:`ObservationCodec.target_to_action
    <trajext_gym.envs.observation.ObservationCodec.target_to_action>` (``env.unwrapped.codec``).

    ## Observation Space

    A ``float32`` vector in the robot frame, clipped to its finite bounds. ``env.unwrapped
    .obs_layout`` maps names to slices; ``env.unwrapped.codec.decode(obs)`` returns SI units.
    Scales: ``reach = v_max·m·Δt`` (1.6 m), ``far = lost_distance`` (6 m). Indices for the
    defaults (32 lidar rays, m = 2, 2-D action; m ≥ 3 inserts ``waypoints`` after ``anchor``):

    | Num   | Name               | Observation                                           | Min | Max |
    |-------|--------------------|-------------------------------------------------------|-----|-----|
    | 0-1   | velocity           | robot velocity at the junction / v_max                | -2  | 2   |
    | 2-3   | anchor             | stop point of the current segment / reach             | -2  | 2   |
    | 4-5   | leader_position    | leader − robot / far (last seen when not visible)     | -2  | 2   |
    | 6-7   | leader_velocity    | leader velocity / v_max (last seen)                   | -2  | 2   |
    | 8-9   | leader_from_anchor | leader − anchor / far (last seen)                     | -2  | 2   |
    | 10    | leader_visible     | 1 if in line of sight and within sight_range          | 0   | 1   |
    | 11    | leader_age         | time since the leader was last seen / lost_time       | 0   | 1   |
    | 12-43 | lidar              | ranges / lidar_range; ray i at heading + 2πi/32       | 0   | 1   |
    | 44    | stopped            | 1 in the STOP state                                   | 0   | 1   |
    | 45    | time_to_stop       | time until the robot is at rest / (m·Δt)              | 0   | 1   |
    | 46-47 | prev_action        | previous clipped action                               | -1  | 1   |
    | 48    | prev_rejected      | 1 if the previous waypoint was rejected               | 0   | 1   |

    ## Rewards

    Named terms (:mod:`trajext_gym.envs.reward`): each unweighted term lies in [-1, 1] and is
    multiplied by its weight in ``reward=RewardWeights(...)``; ``info["rewards"]`` holds the
    weighted terms every step and the reward is their sum, ``Σ w[k]·term[k]``. With the default
    weights: ``alive`` (+0.3 per non-terminal step), ``tracking`` (+exp(−(d − follow_distance)² /
    2σ²) ∈ [0, 1], d the robot–leader distance, σ = 0.5 m), ``rejection`` (−0.1), ``stop`` (−0.1
    per step standing while the leader moves), ``smoothness`` (−0.05 × the acceleration jump at
    the junction / (v_max/Δt), capped at 1), ``collision`` (−10, terminal), ``leader_lost`` (−10,
    terminal). The weights are validated so that ``alive ≥ rejection + stop + smoothness``: a
    non-terminal step earns ≥ 0 and a terminal one only loses, so crashing or losing the leader
    is never better than carrying on.

    ## Cost

    For constrained (safe) RL, ``info["cost"]`` every step: 1.0 when the designated waypoint was
    rejected (``info["restriction_failed"]``: a restriction or the collision sweep failed) or
    the robot touched something (``info["collision"]``), else 0.0; a voluntary stop and coasting
    cost nothing, and ``reset`` gives 0.0. It does not enter the reward (which keeps its own
    rejection and collision terms). ``info["costs"]`` splits it by kind, so that a constrained
    learner can price one alone (e.g. contact, the cost that matters; a rejection is also the
    2-D action's only way to brake): ``contact`` (``info["collision"]``), ``rejection``
    (``info["restriction_failed"]``) and ``stop`` (a voluntary stop of ``stop_action``), each
    1.0 or 0.0. :class:`~trajext_gym.envs.wrappers.SafetyGymnasiumAPI`
    returns it as Safety-Gymnasium's ``(obs, reward, cost, terminated, truncated, info)``.

    ## Starting State

    The world is rebuilt from the seed: obstacles of the level, the leader at a random free point
    with a random heading, the robot ``robot_start_distance`` (1 m) behind it, at rest, in the
    STOP state, facing the leader (which it sees). The first accepted waypoint starts it.

    ## Episode End

    Termination: a collision (with the leader; with an obstacle or the arena wall only when
    ``collision_check=False``), or the leader lost (farther than ``lost_distance`` = 6 m, or out of
    sight longer than ``lost_time`` = 20 s). Truncation: the time limit of the registered ids,
    200 steps (400 s). ``info["is_success"]`` (every step): not terminated and the mean
    |d − follow_distance| so far below ``success_tolerance`` (0.75 m) — SB3 reads it on the final
    step.

    ``info`` keys every step: ``restriction_failed`` (bool, the waypoint was rejected for any
    reason), ``violation_mask`` (bool array over :data:`VIOLATION_NAMES`, True for each failed
    check; :func:`violation_names` gives the names), ``accepted``,
    ``voluntary_stop``, ``coasting`` (m > 2 only: STOP but still driving to the stop point, no
    candidate exists; the action is ignored without penalty), ``stopped`` (standing at the end
    of the step), ``state`` ("EXECUTE" or "STOP"), ``collision`` (bool), ``collision_with`` ("" or "leader"/"box"/"wall"/"circle"/
    "arena"), ``leader_lost``, ``leader_visible``, ``distance_to_leader`` [m],
    ``distance_error`` [m], ``cost`` (1.0 on a rejection or collision, else 0.0), ``costs``
    (the same split by kind, see "Cost"), ``rewards``
    (dict), ``waypoint`` (world frame [m]), ``t`` [s], ``is_success``. ``reset`` returns the
    same keys with neutral values (nothing designated, no reward, the distance at the start),
    as dataset recorders such as Minari's ``DataCollector`` expect. The same facts, as one
    frozen record, are :attr:`last_step` (a :class:`LastStep`; the renderer draws from it).

    ## Arguments

    ``gymnasium.make(ID, render_mode=None, **config)`` where ``config`` are the fields of
    :class:`~trajext_gym.envs.config.LeaderFollowConfig` (``dt``, ``m``, ``n``, ``v_max``,
    ``c_max``, ``v_curv``, ``omega_max``, ``objective``, ``continuity``, ``action_scale``,
    ``stop_action``, ``collision_check``, ``follow_distance``, ``sight_range``,
    ``lost_distance``, ``lost_time``, ``track_sigma``, ``success_tolerance``, ``reward``) or of
    :class:`~trajext_gym.world.WorldConfig` (``lidar_rays``, ``lidar_range``,
    ``leader_speed_max``, ...). Unknown keys and bad values raise ``ValueError``. The config is
    fixed at construction (``env.unwrapped.config``). ``render_mode`` is ``"rgb_array"`` or
    ``"human"`` (pygame, ``pip install trajext-gym[render]``).

    What-if queries (no state change), used by search heuristics: :meth:`check_waypoint` and the
    vectorised :meth:`check_waypoints`. Read-only inspection (plots, tests; a policy should use
    the observation): :attr:`world`, :attr:`extender` (its ``trajectory`` is the driven path),
    :attr:`robot_position`, :attr:`heading`, :attr:`anchor`, :attr:`last_step`, :attr:`config`,
    :attr:`codec`.

    Determinism: the same seed and actions give the same episode bit for bit, in one process or
    many, with or without the JIT, and on any Linux x86-64 machine whatever its BLAS kernel or
    numpy's CPU dispatch (no BLAS call and no CPU-dispatched numpy ufunc is on the step's path;
    the extension maps are exact rationals rounded once); tested with numpy 1.26-2.4 and
    numba 0.68, and :class:`trajext_gym._platform.PortabilityWarning` names what breaks it.

    Snapshots (for planning and research, not for training): :meth:`get_state` returns an
    :class:`EnvState`, a pickle-able opaque object, and :meth:`set_state` restores it, into this
    env or another one with the same config; the restored env then continues bit for bit as the
    original did from that point (same observations, rewards, ``info``). It covers everything
    that determines the future: the world (obstacles, robot; its pymunk space is built from
    them when needed), the leader (its planned legs, pauses, yield bookkeeping), the extender
    and its trajectory, the observation memory (last seen leader, previous action, ...), the
    episode's counters and ``np_random``'s bit generator state. Not covered: the wrappers'
    state (a ``TimeLimit`` keeps counting its steps; :attr:`EnvState.steps` says how many the
    snapshot's episode had taken), the action and observation spaces' own samplers, and the
    renderer. Taking a snapshot changes nothing in the env; a snapshot shares nothing mutable
    with any live env.

    ## Version History

    * v0: initial version.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 4}  # noqa: RUF012

    def __init__(self, render_mode: str | None = None, **config_kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.config = LeaderFollowConfig.from_kwargs(**config_kwargs)
        cfg = self.config
        self.render_mode = render_mode
        self.solver = ExtensionSolver(
            n=cfg.n, m=cfg.m, dt=cfg.dt, objective=cfg.objective, continuity=cfg.continuity
        )
        self.restrictions = Restrictions(
            v_max=cfg.v_max, c_max=cfg.c_max, v_curv=cfg.v_curv, omega_max=cfg.omega_max
        )
        self.world = World(cfg.world_config)
        self.codec = ObservationCodec(cfg)
        self.obs_layout: dict[str, slice] = dict(self.codec.layout)
        self.observation_space = spaces.Box(self.codec.low, self.codec.high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (cfg.action_dim,), dtype=np.float32)
        self._ext: TrajectoryExtender | None = None
        self._renderer: Renderer | None = None
        self._no_wps = np.zeros((0, 2))
        self._no_violations = np.zeros(len(VIOLATION_NAMES), dtype=np.bool_)
        self._no_prev = np.zeros((1, 2))  # (the candidate kernel's unused argument on restarts)
        self._no_prev.setflags(write=False)  # (the type of the segments' read-only coeffs)
        self._no_coeffs = np.zeros((0, 2))  # (drive_and_walk: no segment, the robot stands)
        self._no_coeffs.setflags(write=False)
        wc = cfg.world_config
        reach = wc.robot_radius + wc.leader_radius  # (World.leader_contact's contact distance)
        self._contact2 = reach * reach
        self._scene_cache: tuple[Geometry, tuple[tuple[Any, ...], tuple[Any, ...]]] | None = None
        codec = self.codec  # (its encoding kernel's tables, for sense_and_encode)
        self._codec_tables = (codec._start, codec._scale, codec._bounds)
        self._action_shape = (cfg.action_dim,)
        self._weights = weight_values(cfg.reward)  # (the reward's, in the order of REWARD_TERMS)
        # per-episode state (_EPISODE_ATTRS; set by reset)
        self._heading = 0.0  # heading of the robot frame [rad]
        self._pos = np.zeros(2)  # robot position and velocity at the decision time
        self._vel = np.zeros(2)
        self._seen_position = np.zeros(2)  # the leader when last seen, and when
        self._seen_velocity = np.zeros(2)
        self._seen_time = 0.0
        self._err_sum = 0.0  # sum of |distance - follow_distance| over the steps (is_success)
        self._n_steps = 0
        self._last_step = self._reset_record(np.zeros(cfg.world_config.lidar_rays))

    # ------------------------------------------------------------------------------------------
    # gymnasium API
    # ------------------------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Rebuild the world from the seed; the robot starts at rest (STOP) facing the leader.

        ``options`` is not used: it must be None or empty (anything else raises ``ValueError``).
        The info has the keys of ``step``'s, with neutral values (nothing designated yet).
        """
        if options:
            raise ValueError(f"reset options are not supported, got keys {sorted(options)}")
        super().reset(seed=seed)
        world = self.world
        world.reset(self.np_random)
        p0, leader = world.robot_position, world.leader
        lp = leader.position
        self._heading = math.atan2(float(lp[1] - p0[1]), float(lp[0] - p0[0]))
        validator = _SweepValidator(world) if self.config.collision_check else None
        self._ext = TrajectoryExtender(
            self.solver, self.restrictions, start_position=p0, t0=0.0, validator=validator
        )
        self._pos, self._vel = p0.copy(), np.zeros(2)
        self._seen_position, self._seen_velocity = lp.copy(), leader.velocity.copy()
        self._seen_time = 0.0
        self._err_sum, self._n_steps = 0.0, 0
        self._last_step = self._reset_record(world.lidar(self._pos, self._heading))
        obs, info = self._observe(), self._info()
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(
        self, action: ArrayLike
    ) -> tuple[NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        """Designate the next waypoint and simulate Δt (see the class docstring).

        The stages, in order: Algorithm 1's decision (:meth:`_designate`), Δt of motion of the
        robot and the leader (:meth:`_drive_and_walk`), sensing and the observation
        (:meth:`_sense`), the reward terms (:meth:`_reward_terms`); the outcome is recorded in
        :attr:`last_step`, from which ``info`` is read. Each of the first three is one compiled
        call in the common case (:mod:`trajext_gym.envs._kernels`); when the leader plans new
        legs, crosses a leg's end or yields, its advance is :meth:`World.step_leader`'s.
        """
        self._require()
        obs, reward, terminated, truncated, info = self._step_clipped(self._clip_values(action))
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, info

    def _step_clipped(
        self, a: list[float]
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """:meth:`step` for an action already checked and clipped to [-1, 1], as a list of
        ``action_dim`` Python floats (no validation, no human rendering): for vector envs, which
        check and clip all their actions at once. Anything else is undefined behaviour."""
        ext = self._require()
        t0 = ext.t
        waypoint, candidate, reason, violations, jump = self._designate(ext, a)
        rejected = reason == "rejected"  # (a NONE or coasting rejects nothing)
        collision_with = self._drive_and_walk(ext, t0)
        action = np.array(a)
        obs, distance, visible, lost, lidar = self._sense(ext, action, rejected)
        rewards = self._reward_terms(distance, rejected, jump, collision_with != "", lost)
        self._err_sum += abs(distance - self.config.follow_distance)
        self._n_steps += 1
        self._last_step = LastStep(  # (positional, in the fields' order: a third of the cost)
            action,
            np.array(waypoint),
            reason in ACCEPTED_REASONS,  # accepted
            rejected,
            violations if rejected else (),  # failed_checks
            candidate if rejected else None,  # rejected_segment
            reason == "none",  # voluntary_stop
            reason == "coasting",  # coasting
            collision_with,
            distance,  # distance_to_leader
            visible,  # leader_visible
            lost,  # leader_lost
            self._seen_position,  # leader_seen_position
            lidar,
            rewards,
        )
        return obs, sum(rewards.values()), self._last_step.terminated, False, self._info()

    def render(self) -> NDArray[np.uint8] | None:
        """``rgb_array``: an ``(H, W, 3)`` uint8 frame of fixed shape; ``human``: a pygame window."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' or 'human' "
                "to gymnasium.make"
            )
            return None
        if self._renderer is None:
            self._renderer = Renderer(self.config, self.render_mode, self.metadata["render_fps"])
        return self._renderer.draw(self)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------------------------------
    # inspection and action mapping (public helpers)
    # ------------------------------------------------------------------------------------------
    @property
    def last_step(self) -> LastStep:
        """What the last step did (:class:`LastStep`; after a reset, a neutral record)."""
        self._require()
        return self._last_step

    @property
    def extender(self) -> TrajectoryExtender:
        """The Algorithm 1 state machine of the current episode (read it; do not drive it).

        Its ``trajectory`` is the driven (resultant) trajectory, ``current_segment`` the last
        committed segment, ``state``/``stop_time``/``stop_position`` the stop bookkeeping.
        """
        return self._require()

    @property
    def heading(self) -> float:
        """Heading of the robot frame at the current decision time [rad]."""
        return self._heading

    @property
    def robot_position(self) -> FloatArray:
        """Robot position at the current decision time, world frame [m]."""
        self._require()
        return self._pos.copy()

    @property
    def anchor(self) -> FloatArray:
        """The anchor (the current segment's stop point), world frame [m]."""
        return self._require().stop_position

    def action_to_waypoint(self, action: ArrayLike) -> FloatArray:
        """World-frame waypoint [m] that ``action`` designates now (clipped; stop component ignored).

        ``waypoint = anchor + R(heading) · action_scale · clip(a[:2], -1, 1)``.
        """
        self._require()
        return self._waypoint(self._clip_action(action)[:2])

    def waypoint_to_action(self, waypoint: ArrayLike) -> NDArray[np.float32]:
        """The action designating the world-frame ``waypoint`` [m] (clipped to the box).

        Inverse of :meth:`action_to_waypoint` inside the box; with ``stop_action`` the third
        component is -1 (go).
        """
        self._require()
        w = np.asarray(waypoint, dtype=np.float64)
        if w.shape != (2,) or not np.all(np.isfinite(w)):
            raise ValueError(f"waypoint must be a finite array of shape (2,), got {w!r}")
        c, s = math.cos(self._heading), math.sin(self._heading)
        d = (w - self.anchor) / self.config.action_scale
        a = np.clip(np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]]), -1.0, 1.0)
        if self.config.stop_action:
            a = np.append(a, -1.0)
        return a.astype(np.float32)

    # ------------------------------------------------------------------------------------------
    # what-if queries
    # ------------------------------------------------------------------------------------------
    def check_waypoint(self, action: ArrayLike) -> WaypointCheck:
        """Would ``step(action)`` accept its waypoint? The same test, no state change.

        Raises ``ValueError`` for a NaN/inf or wrongly shaped action (clipped like ``step``).
        """
        ext = self._require()
        a = self._clip_action(action)
        if self.config.stop_action and a[2] > 0.0:
            return WaypointCheck(True, (), self.anchor, None, None, stop=True)
        wp = self._waypoint(a[:2])
        ev = ext.evaluate(wp)
        return WaypointCheck(
            ok=bool(ev.ok),
            violations=tuple(ev.violations),
            waypoint=wp,
            segment=ev.segment,
            check=ev.check,
        )

    def check_waypoints(self, actions: ArrayLike) -> WaypointBatchCheck:
        """Vectorised :meth:`check_waypoint` for ``actions`` of shape ``(K, action_dim)``.

        One batched restrictions check and one batched sweep for all K candidates.
        """
        ext = self._require()
        acts = np.asarray(actions, dtype=np.float64)
        dim = self.config.action_dim
        if acts.ndim != 2 or acts.shape[1] != dim:
            raise ValueError(f"actions must have shape (K, {dim}), got {acts.shape}")
        if not np.all(np.isfinite(acts)):
            bad = np.flatnonzero(~np.all(np.isfinite(acts), axis=1))
            raise ValueError(f"actions must be finite; rows {bad[:10].tolist()} are not")
        acts = np.clip(acts, -1.0, 1.0)
        k = acts.shape[0]
        stop = acts[:, 2] > 0.0 if self.config.stop_action else np.zeros(k, dtype=bool)
        wps = self._waypoints(acts[:, :2])
        mask = np.zeros((k, len(VIOLATION_NAMES)), dtype=bool)
        max_speed = np.zeros(k)
        max_curv = np.zeros(k)
        go = ~stop
        if go.any():
            ev = ext.evaluate_batch(wps[go])
            mask[go] = self._batch_mask(ev, int(go.sum()))
            if ev.check is not None:
                max_speed[go] = ev.check.max_speed
                max_curv[go] = ev.check.max_curvature
        wps[stop] = self.anchor
        ok: NDArray[np.bool_] = np.logical_not(mask.any(axis=1))
        return WaypointBatchCheck(ok, wps, stop, mask, max_speed, max_curv)

    # ------------------------------------------------------------------------------------------
    # snapshots
    # ------------------------------------------------------------------------------------------
    def get_state(self) -> EnvState:
        """A snapshot of the episode (see "Snapshots" in the class docstring); changes nothing.

        Raises ``gymnasium.error.ResetNeeded`` before the first :meth:`reset`.

        Implementation: one ``copy.deepcopy`` of the world, the extender, the per-episode
        attributes and ``np_random`` (so the leader's generator, which *is* ``np_random``,
        stays that one object). Immutable parts are shared instead of copied: the solver, the
        restrictions, the configs, the compiled obstacle geometry, the obstacles and the
        trajectory's polynomial segments. The pymunk space is not copied: a world builds it
        from the obstacles on first use (``World.space``), and :meth:`set_state` keeps this
        env's own when the snapshot is of the scene it holds.
        """
        ext = self._require()
        w = self.world
        wv = vars(w)
        memo = self._shared_memo(self.world, ext)
        for a in _SCENE_ATTRS:  # (the snapshot's world builds its own space when asked)
            if wv[a] is not None:
                memo[id(wv[a])] = {} if isinstance(wv[a], dict) else None
        rng = self._np_random  # (the leader's generator too: the same object)
        assert rng is not None
        memo[id(rng)] = _copy_generator(rng)
        src: dict[str, Any] = {a: getattr(self, a) for a in _EPISODE_ATTRS}
        src.update(world=w, ext=ext, np_random=self._np_random, np_random_seed=self._np_random_seed)
        payload = copy.deepcopy(src, memo)
        return EnvState(self.config, float(ext.t), int(self._n_steps), payload)

    def set_state(self, state: EnvState) -> None:
        """Restore a snapshot from :meth:`get_state` (of this env or one with an equal config).

        The env then continues exactly as the env the snapshot was taken from did; the
        snapshot itself is left unchanged (restore it as often as you like). :attr:`world`
        stays the same object (its contents are replaced).

        The bare env (this class, or ``env.unwrapped`` stepped on its own) restores even if it
        was never reset. An env from ``gymnasium.make`` that was never reset: reset it first
        (``env.reset()``, any seed), then restore. Its wrappers start an episode only in their
        own ``reset``, which this method cannot reach (``OrderEnforcing`` refuses ``step``
        with ``ResetNeeded``, ``TimeLimit`` has no step count yet); the restore then replaces
        that reset's episode.

        Raises:
            ValueError: ``state`` is not an :class:`EnvState`, or it was taken from an env with
                a different config (the message names the differing fields).
        """
        if not isinstance(state, EnvState):
            raise ValueError(
                f"set_state needs an EnvState from get_state(), got {type(state).__name__}"
            )
        if state.config != self.config:
            diff = _config_diff(state.config, self.config)
            raise ValueError(
                "set_state: the snapshot was taken from an env with a different config; "
                f"differing fields: {', '.join(diff) if diff else '(none found)'}"
            )
        p = state._payload
        sw = p["world"]
        swv = vars(sw)
        w = self.world
        wv = vars(w)
        memo = self._shared_memo(sw, p["ext"])
        # the live world object stays: the leader's clear-path query and the sweep validator
        # are bound to it; the live env's own solver, restrictions and constants are used
        memo[id(sw)] = w
        memo[id(p["ext"].solver)] = self.solver
        memo[id(p["ext"].restrictions)] = self.restrictions
        for a in ("config", "_ray_angles", "_ray_units", "_ray_deltas"):
            memo[id(swv[a])] = wv[a]
        memo[id(p["np_random"])] = _copy_generator(p["np_random"])
        # this world's pymunk space serves the snapshot's scene if it is that scene's
        scene = {a: wv[a] for a in _SCENE_ATTRS} if wv["_geometry"] is swv["_geometry"] else {}
        src: dict[str, Any] = {k: v for k, v in p.items() if k != "world"}
        src["world_vars"] = swv
        new = copy.deepcopy(src, memo)
        wv.clear()
        wv.update(new.pop("world_vars"))
        wv.update(scene)
        wv["_dirty"] = True  # re-sync the pymunk bodies before any pymunk query
        self._ext = new.pop("ext")
        self._np_random = new.pop("np_random")
        self._np_random_seed = new.pop("np_random_seed")
        for a in _EPISODE_ATTRS:
            setattr(self, a, new[a])

    @staticmethod
    def _shared_memo(world: World, ext: TrajectoryExtender) -> dict[int, Any]:
        """A ``deepcopy`` memo mapping the immutable objects of an episode to themselves."""
        wv = vars(world)
        shared: list[Any] = [
            ext.solver,
            ext.restrictions,
            world.config,
            wv["_geometry"],
            *wv["_obstacles"],
            *ext.trajectory.segments,
        ]
        return {id(x): x for x in shared}

    # ------------------------------------------------------------------------------------------
    # internals
    # ------------------------------------------------------------------------------------------
    # -- the stages of a step ------------------------------------------------------------------
    def _designate(
        self, ext: TrajectoryExtender, a: list[float]
    ) -> tuple[tuple[float, float], PolySegment | None, str, tuple[str, ...], float]:
        """Algorithm 1's decision for the clipped action ``a``: ``(waypoint, candidate, reason,
        violations, jump)``, ``reason`` that of :meth:`TrajectoryExtender.extend`.

        A NONE (``stop_action`` and ``a[2] > 0``) designates the anchor and stops (reason
        ``"none"``). Otherwise the waypoint is ``anchor + R(heading) · S · a[:2]`` and its
        candidate is solved, checked and swept in one compiled call
        (:func:`~trajext_gym.envs._kernels.evaluate_candidate`: the extender's
        ``evaluate`` with the collision validator, the same floats), then the extender applies
        the decision (``TrajectoryExtender._apply``); while coasting there is no candidate.
        ``violations`` names what a rejected candidate failed; ``jump`` is the acceleration
        jump [m/s²] at the junction of an accepted candidate (the new segment's acceleration
        against what the robot was doing, 0 at rest), else 0.
        """
        if self.config.stop_action and a[2] > 0.0:
            waypoint = ext.stop_point
            return waypoint, None, ext._apply(None, accepted=False), (), 0.0
        waypoint = self._waypoint_xy(a[0], a[1])
        current = ext.current_segment
        t = ext.t
        if ext.state is ExtenderState.EXECUTE:
            assert current is not None
            restart, t0 = False, current.t0 + self.solver.dt
        elif ext.at_rest:
            restart, t0 = True, t
        else:
            return waypoint, None, ext._apply(None, accepted=False, coasting=True), (), 0.0
        if current is None:
            prev, prev_t0, prev_live = self._no_prev, 0.0, False
        else:
            prev, prev_t0, prev_live = current.coeffs, current.t0, t < current.t_end
        wx, wy = waypoint
        out = np.empty((self.config.n + 1, 2))
        verdict = OVERFLOW
        if math.isfinite(wx) and math.isfinite(wy):
            rx, ry = ext.stop_point
            args = self._scene_args()[0]
            verdict, jx, jy, ex, ey = evaluate_candidate(
                restart, prev, prev_t0, prev_live, t, rx, ry, wx, wy, t0, out, *args
            )
        if verdict == OVERFLOW:  # the extender's own path raises the ValueError naming it
            ext.extend(waypoint)
            raise AssertionError(f"the extender accepted waypoint {waypoint} (unreachable)")
        candidate = PolySegment._trusted(t0, self.solver.duration, out)
        if verdict == 0:
            reason = ext._apply(candidate, accepted=True, rest_xy=(ex, ey))
            return waypoint, candidate, reason, (), math.hypot(jx, jy)
        reason = ext._apply(candidate, accepted=False)
        failed = ("collision",) if verdict == COLLISION else _NAMES_BY_CODE[verdict]
        return waypoint, candidate, reason, failed, 0.0

    def _scene_args(self) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
        """The constant arguments of :func:`evaluate_candidate` (the solver's maps, the
        restrictions' limits, the obstacle tables, the sweep's settings) and of
        :func:`sense_and_encode` (the obstacle tables, the lidar's rays) for the current scene,
        built once per scene."""
        world = self.world
        geom = world.geometry
        cached = self._scene_cache
        if cached is not None and cached[0] is geom:
            return cached[1]
        solver, wc = self.solver, self.config.world_config
        candidate = (
            solver._Gk,
            solver._gk,
            solver._rk_pos,
            solver._rk_wp,
            solver.duration,
            *self.restrictions._kernel_args,
            bool(self.config.collision_check),
            *geom._kernel_tables,
            float(wc.robot_radius),
            wc.sweep_tolerance,
            wc.sweep_min_chords,
            wc.sweep_max_chords,
            geom.width,
            geom.height,
        )
        sense = (
            *geom._kernel_tables,
            world._ray_units,
            wc.lidar_range,
            geom.width,
            geom.height,
        )
        self._scene_cache = (geom, (candidate, sense))
        return candidate, sense

    def _drive_and_walk(self, ext: TrajectoryExtender, t0: float) -> str:
        """Δt of motion from ``t0``: the robot drives its committed trajectory while the leader
        walks (yielding to the robot's path); returns what the robot touched (``""``: nothing).

        Leaves the robot's position, velocity and heading at the new decision time.
        """
        cfg, world = self.config, self.world
        t1 = t0 + cfg.dt
        rng = self.np_random
        t_prev, sub, n, legs, i, reach2 = world.leader._walk_ahead(cfg.dt, rng)
        seg = ext.current_segment
        hx, hy = ext.stop_point
        robot_path, velocity, leader_path = np.empty((n, 2)), np.zeros(2), np.empty((n, 2))
        heading, k0, k_end, drop, contact = drive_and_walk(
            self._no_coeffs if seg is None else seg.coeffs,
            0.0 if seg is None else seg.t0,
            0.0 if seg is None else seg.t_end,
            hx,
            hy,
            t1,
            self._contact2,
            t_prev,
            sub,
            n,
            legs,
            i,
            reach2,
            self._heading,
            _HEADING_SPEED,
            robot_path,
            velocity,
            leader_path,
        )
        if k0 == -1:
            world._leader_walked(rng, t_prev, leader_path, k_end, drop)
        else:  # the leader yields: the general advance (it walks the same legs again)
            _, leader_path = world.step_leader(cfg.dt, rng, robot_path=robot_path)
            contact = world.leader_contact(robot_path, leader_path)
        collision_with = "leader" if contact else ""
        end = robot_path[-1]
        if not cfg.collision_check:  # the driven path is not swept in advance: sweep it now
            hit = self._sweep_driven(t0, t1)
            if hit is not None:
                collision_with, end = hit.what, hit.point
        world._put_robot(end)  # (a point of the driven path: finite float64)
        self._pos, self._vel, self._heading = end.copy(), velocity, heading
        return collision_with

    def _sense(
        self, ext: TrajectoryExtender, action: FloatArray, rejected: bool
    ) -> tuple[NDArray[np.float32], float, bool, bool, FloatArray]:
        """What the robot senses at the decision time and the observation it gets:
        ``(observation, distance to the leader [m], leader visible, leader lost, lidar ranges
        [m])``, ``action`` and ``rejected`` being this step's (the observation's previous
        action); remembers where (and when) the leader was last seen.

        The distance, the line of sight, the lidar and the encoding are one compiled call
        (:func:`~trajext_gym.envs._kernels.sense_and_encode`: the world's queries and the
        codec's kernel on the floats :meth:`_observe` gives them).
        """
        cfg, leader = self.config, self.world.leader
        t = ext.t
        lp, lv = leader.position, leader.velocity
        heading = self._heading
        ax, ay = ext.stop_point
        start, scale, bounds = self._codec_tables
        tables, edges, discs, rays, length, width, height = self._scene_args()[1]
        obs = np.empty(self.codec.size, dtype=np.float32)
        lidar = np.empty(rays.shape[0])
        distance, visible = sense_and_encode(
            self._pos,
            self._vel,
            lp,
            lv,
            cfg.sight_range,
            math.cos(heading),
            math.sin(heading),
            tables,
            edges,
            discs,
            rays,
            length,
            width,
            height,
            obs,
            start,
            scale,
            bounds,
            ax,
            ay,
            self._seen_position,
            self._seen_velocity,
            t - self._seen_time,
            1.0 if ext.state is ExtenderState.STOP else 0.0,
            max(0.0, ext.stop_time - t),
            1.0 if rejected else 0.0,
            action,
            self._waypoints_ahead(ext, t),
            lidar,
        )
        if visible:
            self._seen_position = lp.copy()
            self._seen_velocity = lv.copy()
            self._seen_time = t
        lost = distance > cfg.lost_distance or (t - self._seen_time) > cfg.lost_time
        return obs, distance, visible, lost, lidar

    def _reward_terms(
        self, distance: float, rejected: bool, jump: float, collision: bool, lost: bool
    ) -> dict[str, float]:
        """The weighted reward terms of the step (``info["rewards"]``; see ``reward.py``)."""
        return step_terms(
            self.config,
            self._weights,
            distance,
            rejected,
            self._require().at_rest,
            self.world.leader.is_standing,
            jump,
            collision,
            lost,
        )

    def _reset_record(self, lidar: FloatArray) -> LastStep:
        """The neutral :class:`LastStep` of a reset: nothing designated, the leader in sight."""
        px, py = self._pos.tolist()
        lx, ly = self._seen_position.tolist()
        return LastStep(
            action=np.zeros(self.config.action_dim),
            waypoint=self._pos.copy(),
            accepted=False,
            rejected=False,
            failed_checks=(),
            rejected_segment=None,
            voluntary_stop=False,
            coasting=False,
            collision_with="",
            distance_to_leader=math.hypot(lx - px, ly - py),
            leader_visible=True,
            leader_lost=False,
            leader_seen_position=self._seen_position,
            lidar=lidar,
            rewards=dict.fromkeys(REWARD_TERMS, 0.0),
        )

    def _info(self) -> dict[str, Any]:
        """The ``info`` dict of the last step (of the reset: the same keys, neutral values)."""
        ext, cfg, last = self._require(), self.config, self._last_step
        collision = last.collision
        error = abs(last.distance_to_leader - cfg.follow_distance)
        mean_error = self._err_sum / self._n_steps if self._n_steps else math.inf
        return {
            "t": ext.t,
            "accepted": last.accepted,
            "restriction_failed": last.rejected,
            "violation_mask": (
                violation_mask(last.failed_checks)
                if last.failed_checks
                else self._no_violations.copy()
            ),
            "voluntary_stop": last.voluntary_stop,
            "coasting": last.coasting,
            "stopped": ext.at_rest,
            "state": ext.state.name,
            "collision": collision,
            "collision_with": last.collision_with,
            "leader_lost": last.leader_lost,
            "leader_visible": last.leader_visible,
            "distance_to_leader": last.distance_to_leader,
            "distance_error": error,
            "cost": 1.0 if (last.rejected or collision) else 0.0,
            "costs": {
                "contact": 1.0 if collision else 0.0,
                "rejection": 1.0 if last.rejected else 0.0,
                "stop": 1.0 if last.voluntary_stop else 0.0,
            },
            "rewards": dict(last.rewards),
            "waypoint": last.waypoint.copy(),
            "is_success": not (collision or last.leader_lost)
            and mean_error < cfg.success_tolerance,
        }

    # -- helpers -----------------------------------------------------------------------------
    def _require(self) -> TrajectoryExtender:
        if self._ext is None:
            raise gym.error.ResetNeeded("call reset() before using the environment")
        return self._ext

    def _clip_values(self, action: ArrayLike) -> list[float]:
        """The action as floats clipped to [-1, 1] (the one validation of an action).

        Accepted: a real-valued numeric array of shape ``(action_dim,)`` — float or integer
        ndarrays, lists and tuples of real numbers (numpy scalars included). Anything else
        raises a one-line ``ValueError`` naming the problem, before any state changes: a wrong
        shape or a ragged sequence, NaN/inf, and values that are not real numbers — booleans
        (a mask, not a coordinate: refused rather than read as 0/1), complex numbers (even
        with a zero imaginary part), strings and bytes (even numeric ones such as ``"0.5"``),
        dicts, sets, None and other objects.
        """
        values = self._action_floats(action, self._action_shape)
        if not all(map(math.isfinite, values)):
            raise ValueError(f"action must be finite, got {values}")
        return [min(max(x, -1.0), 1.0) for x in values]

    @staticmethod
    def _action_floats(action: Any, shape: tuple[int, ...]) -> list[float]:
        """:meth:`_clip_values`' checks: the values as Python floats (unclipped, maybe NaN/inf),
        or a one-line ``ValueError``."""
        arr = action if isinstance(action, np.ndarray) else LeaderFollowEnv._as_array(action, shape)
        kind = arr.dtype.kind
        if kind not in "fiu":
            refused = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes"}
            what = refused.get(kind, "objects" if kind == "O" else f"dtype {arr.dtype}")
            raise LeaderFollowEnv._bad_action(
                shape, f"{what} ({type(action).__name__} of dtype {arr.dtype})"
            )
        if arr.shape != shape:
            raise ValueError(f"action must have shape ({shape[0]},), got {arr.shape}")
        values: list[float] = arr.astype(np.float64).tolist()  # (float32 -> float64 is exact)
        return values

    @staticmethod
    def _as_array(action: Any, shape: tuple[int, ...]) -> NDArray[Any]:
        """A non-array action (a list, a tuple, a number, ...) as an array, refusing what numpy
        would convert silently: strings, bytes, dicts, sets, None, bools among numbers."""
        if action is None or isinstance(action, (str, bytes, bytearray, dict, set, frozenset)):
            raise LeaderFollowEnv._bad_action(shape, type(action).__name__)
        if isinstance(action, (list, tuple)):  # numpy would read a bool among numbers as 0/1
            for x in action:
                if isinstance(x, (bool, np.bool_)) or (
                    isinstance(x, np.ndarray) and x.dtype.kind == "b"
                ):
                    raise LeaderFollowEnv._bad_action(shape, f"a bool in {type(action).__name__}")
        try:
            return np.asarray(action)
        except Exception as exc:  # ragged sequences, a failing __array__, ...
            why = " ".join(str(exc).split())[:160]
            raise LeaderFollowEnv._bad_action(shape, f"{type(action).__name__} ({why})") from exc

    @staticmethod
    def _bad_action(shape: tuple[int, ...], got: str) -> ValueError:
        """The one-line error for an action that is not a real-valued numeric array."""
        return ValueError(
            f"action must be a real-valued numeric array of shape ({shape[0]},), got {got}"
        )

    def _clip_action(self, action: ArrayLike) -> FloatArray:
        return np.array(self._clip_values(action))

    def _waypoint_xy(self, a0: float, a1: float) -> tuple[float, float]:
        """``anchor + R(heading) · action_scale · (a0, a1)`` as two floats [m]."""
        c, s = math.cos(self._heading), math.sin(self._heading)
        S = self.config.action_scale
        x, y = a0 * S, a1 * S
        ax, ay = self._require().stop_point
        return ax + c * x - s * y, ay + s * x + c * y

    def _waypoint(self, a2: FloatArray) -> FloatArray:
        return np.array(self._waypoint_xy(float(a2[0]), float(a2[1])))

    def _waypoints(self, a2: FloatArray) -> FloatArray:
        """:meth:`_waypoint_xy` of each row ``(K, 2)``, the same floats."""
        c, s = math.cos(self._heading), math.sin(self._heading)
        S = self.config.action_scale
        x, y = a2[:, 0] * S, a2[:, 1] * S
        ax, ay = self._require().stop_point
        return np.stack((ax + c * x - s * y, ay + s * x + c * y), axis=1)

    @staticmethod
    def _batch_mask(ev: BatchEvaluation, k: int) -> NDArray[np.bool_]:
        """(k, len(VIOLATION_NAMES)) mask from the extender's batch evaluation: the limit
        columns straight from the check, the names of the other failures (the collision
        sweep, coasting) only for the candidates that passed the limits."""
        mask = np.zeros((k, len(VIOLATION_NAMES)), dtype=bool)
        if ev.check is not None:
            mask[:, : len(LIMIT_NAMES)] = ev.check.violation_mask
            others = np.flatnonzero(ev.check.ok & ~ev.ok).tolist()
        else:
            others = np.flatnonzero(~ev.ok).tolist()
        for i in others:  # (their limit columns are all False)
            mask[i] = violation_mask(ev.violations[i])
        return mask

    def _sweep_driven(self, t0: float, t1: float) -> SweepHit | None:
        """Sweep the path actually driven over [t0, t1] (``collision_check=False`` only)."""
        seg = self._require().current_segment
        if seg is None or seg.degree == 0:
            return None
        lo, hi = max(t0, seg.t0), min(t1, seg.t_end)
        if hi - lo <= 1e-9:
            return None  # standing still at a point that was reached without contact
        return self.world.sweep(seg, lo, hi)

    @staticmethod
    def _drive(
        ext: TrajectoryExtender, times: FloatArray, t: float
    ) -> tuple[FloatArray, FloatArray]:
        """Robot positions ``(N, 2)`` at ``times`` and velocity ``(2,)`` at ``t`` [m/s], all
        >= the last junction (no earlier); one compiled call.

        From the last committed segment alone: it is driven from its junction to its end, and
        the robot holds its end point afterwards (the extender's invariant; tested against
        ``TrajectoryExtender.position``/``velocity``) — cheaper than querying the piecewise
        trajectory. The held end point is bit for bit the stop position.
        """
        seg = ext.current_segment
        if seg is None:
            out = np.empty((times.shape[0], 2))
            out[:] = ext.stop_point
            return out, np.zeros(2)
        return held_path(seg.coeffs, seg.t0, seg.t_end, times, t)

    def _positions(self, times: FloatArray) -> FloatArray:
        """Robot positions ``(N, 2)`` at ``times`` >= the last junction (see :meth:`_drive`)."""
        return self._drive(self._require(), np.asarray(times, dtype=np.float64), math.inf)[0]

    def _waypoints_ahead(self, ext: TrajectoryExtender, t: float) -> FloatArray:
        """The observation's other carried-over waypoints ``(m-2, 2)``: the robot's positions
        at ``t + dt, ..., t + (m-2) dt`` relative to it (none for ``m = 2``)."""
        cfg = self.config
        if cfg.m < 3:
            return self._no_wps
        times = t + cfg.dt * np.arange(1, cfg.m - 1, dtype=np.float64)
        return self._positions(times) - self._pos[None, :]

    def _observe(self) -> NDArray[np.float32]:
        """The observation at the current decision time."""
        ext, last = self._require(), self._last_step
        t = ext.t
        px, py = self._pos.tolist()
        ax, ay = ext.stop_point
        sx, sy = self._seen_position.tolist()
        return self.codec.encode(
            heading=self._heading,
            velocity=self._vel,
            anchor=(ax - px, ay - py),
            waypoints=self._waypoints_ahead(ext, t),
            leader_position=(sx - px, sy - py),
            leader_velocity=self._seen_velocity,
            leader_visible=last.leader_visible,
            leader_age=t - self._seen_time,
            lidar=last.lidar,
            stopped=ext.state is ExtenderState.STOP,
            time_to_stop=max(0.0, ext.stop_time - t),
            prev_action=last.action,
            prev_rejected=last.rejected,
        )
