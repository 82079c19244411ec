"""Configuration of the leader-following environments: one frozen, validated dataclass.

Every field carries its unit and its accepted range. ``LeaderFollowConfig.from_kwargs(**kw)``
is what ``gymnasium.make(ID, **kw)`` ends up calling: an unknown key, a value of the wrong type,
NaN, inf or a value out of its range raises a one-line ``ValueError`` naming the field and the
value, and so do two fields that contradict each other (the message names both); nothing is
applied later (the config is fixed at construction). The ranges lie well above realistic use and
bound the work: any accepted config builds its solver in milliseconds and resets its world well
under a second (see :mod:`trajext_gym.world.config`).
"""

from __future__ import annotations

import dataclasses
import numbers
from dataclasses import dataclass, field, fields
from typing import Any

from trajext_gym.core.solver import ExtensionSolver
from trajext_gym.world.config import FieldChecker, WorldConfig, real_in, show

__all__ = [
    "LEVELS",
    "MAX_LEADER_SUBSTEPS",
    "MAX_REWARD_WEIGHT",
    "LeaderFollowConfig",
    "RewardWeights",
]

LEVELS: tuple[int, ...] = (0, 1, 2)
"""Obstacle levels: 0 = open arena, 1 = some obstacles, 2 = cluttered."""

MAX_REWARD_WEIGHT = 1e6
"""Largest accepted reward weight: with every weight <= 1e6 every step reward is finite."""

MAX_LEADER_SUBSTEPS = 1000
"""Largest accepted ``dt / world.leader_substep``: the leader's substeps per env step."""

_OBJECTIVES = ("min-norm", "min-acceleration", "min-jerk")
_CONTINUITIES = ("C1", "C2")


def _level(name: str, value: Any) -> int:
    """``value`` as an int of :data:`LEVELS` (an int, not a float, bool or str)."""
    if (
        not isinstance(value, numbers.Integral)
        or isinstance(value, bool)
        or int(value) not in LEVELS
    ):
        raise ValueError(f"{name} must be the int 0, 1 or 2, got {show(value)}")
    return int(value)


def _choice(name: str, value: Any, choices: tuple[str, ...]) -> None:
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {show(value)}")


def _boolean(name: str, value: Any) -> None:
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be a bool, got {show(value)}")


def _weight(default: float, kind: str) -> Any:
    """A reward weight field; ``kind`` is ``"bonus"`` (earned on non-terminal steps),
    ``"penalty"`` (paid on any step) or ``"terminal"`` (paid on the terminal step)."""
    return field(default=default, metadata={"kind": kind})


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the named reward terms (all in [0, 1e6]), one field per term.

    ``info["rewards"][k] = w_k · term_k`` with the unweighted terms of
    :func:`trajext_gym.envs.reward.unweighted_terms` (bonuses in [0, 1], penalties in [-1, 0]);
    the step reward is their sum. Validation requires ``alive >=`` the sum of the ``"penalty"``
    weights (``rejection + stop + smoothness``) so that every non-terminal step earns >= 0:
    ending the episode by crashing or losing the leader is then never better than carrying on.
    """

    alive: float = _weight(0.3, "bonus")
    """Per-step bonus for a step that does not terminate [reward units]."""
    tracking: float = _weight(1.0, "bonus")
    """Weight of the follow-distance tracking term, itself in [0, 1]."""
    rejection: float = _weight(0.1, "penalty")
    """Penalty when the designated waypoint is rejected (restrictions or sweep)."""
    stop: float = _weight(0.1, "penalty")
    """Penalty per step spent at rest (STOP state, current segment run out) while the leader moves."""
    smoothness: float = _weight(0.05, "penalty")
    """Penalty weight on the acceleration jump at an accepted junction, normalised to [0, 1]."""
    collision: float = _weight(10.0, "terminal")
    """Terminal penalty for a collision with an obstacle, the arena wall or the leader."""
    leader_lost: float = _weight(10.0, "terminal")
    """Terminal penalty when the leader is lost (too far or out of sight too long)."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = real_in(f"reward.{f.name}", getattr(self, f.name), 0.0, MAX_REWARD_WEIGHT)
            object.__setattr__(self, f.name, value)
        penalties = [f.name for f in fields(self) if f.metadata["kind"] == "penalty"]
        worst = sum(getattr(self, name) for name in penalties)
        if self.alive + 1e-12 < worst:
            names = " + ".join(f"reward.{name}" for name in penalties)
            raise ValueError(
                f"reward.alive must be >= {names} (got {self.alive} < {worst}) so that a "
                "non-terminal step is never worse than ending the episode"
            )

    @classmethod
    def from_value(cls, value: RewardWeights | dict[str, Any]) -> RewardWeights:
        """Build from an instance or a dict of field names (unknown key → ``ValueError``)."""
        if isinstance(value, RewardWeights):
            return value
        if not isinstance(value, dict):
            raise ValueError(
                f"reward must be a RewardWeights or a dict, got {type(value).__name__}"
            )
        names = {f.name for f in fields(cls)}
        unknown = sorted((k for k in value if k not in names), key=repr)
        if unknown:
            raise ValueError(
                f"unknown reward weight(s) {show(unknown, 200)}; known: {sorted(names)}"
            )
        return cls(**value)


@dataclass(frozen=True)
class LeaderFollowConfig:
    """All parameters of :class:`~trajext_gym.envs.leader_follow.LeaderFollowEnv`.

    Trajectory method (the paper's notation): ``dt`` = Δt, ``m``, ``n``; restrictions ``v_max``,
    ``c_max`` (Eqs. 22–25, applied as in docs/method.md, "CheckRestrictions": curvature only where speed > ``v_curv``,
    turn rate <= ``omega_max``).
    """

    # -- scene (the rest of the scene lives in ``world``) ---------------------------------------
    level: int = 1
    """Obstacle level: 0 open, 1 some obstacles, 2 cluttered (an int; not a float or bool)."""

    # -- trajectory method -------------------------------------------------------------------
    dt: float = 2.0
    """Δt: decision period and simulated time of one env step [s, [0.01, 60]]; a multiple of
    ``world.leader_substep``, at most 1000 substeps (:data:`MAX_LEADER_SUBSTEPS`)."""
    m: int = 2
    """Segments last m·Δt; m-1 waypoints are carried over at each extension [int, [1, 8]]."""
    n: int = 5
    """Polynomial degree of a segment [int, [1, 15]]; the solver needs n >= m + 2 (C1) or
    m + 3 (C2), and a large n with a long or very short m·Δt makes its constraint rows numerically
    dependent (refused, naming dt, n, m, objective and continuity)."""
    objective: str = "min-norm"
    """How the solver fixes free coefficients: 'min-norm' (paper), 'min-acceleration', 'min-jerk'."""
    continuity: str = "C1"
    """Junction continuity: 'C1' (paper: position + velocity) or 'C2' (also acceleration)."""
    v_max: float = 0.4
    """Speed limit Vmax [m/s, (0, 10]]; must exceed ``world.leader_speed_max``."""
    c_max: float = 5.0
    """Curvature limit Cmax [1/m, (0, 1000]], checked only where speed > v_curv."""
    v_curv: float = 0.05
    """Speed below which curvature is not checked [m/s, [0, v_max)] (it diverges at every
    terminal stop; v_curv >= v_max would never check it)."""
    omega_max: float | None = 1.0
    """Turn-rate limit κ·|v| [rad/s, (0, 1000]]; None disables it."""

    # -- action ------------------------------------------------------------------------------
    action_scale: float = 0.8
    """S: half-width of the action box (waypoint = anchor + R(heading)·S·a) [m, (0, 100]]. Calibrated
    (``benchmarks/bench_env.py --calibrate``) with the defaults: a restart from rest reaches
    0.78 m in any direction, an extension while cruising about 0.6 m ahead and 0.5 m sideways
    of the anchor, so 0.8 m lets the policy also ask for infeasible points."""
    stop_action: bool = False
    """Add a third action component; > 0 means NONE (voluntary stop at the end of the segment)."""

    # -- sensing (lidar rays and range are ``world.lidar_rays`` / ``world.lidar_range``) -------
    sight_range: float = 8.0
    """The leader is visible when within this distance [m, (0, 1000]] and in line of sight;
    at least ``follow_distance`` and ``world.robot_start_distance`` (the robot starts seeing the
    leader)."""

    # -- task --------------------------------------------------------------------------------
    follow_distance: float = 1.0
    """Desired robot–leader distance [m, (0, 100]]; more than ``world.robot_radius +
    world.leader_radius`` (contact) and less than ``lost_distance``."""
    track_sigma: float = 0.5
    """Width of the tracking reward exp(-(d - follow_distance)²/(2σ²)) [m, [0.001, 100]]; at
    most ``lost_distance - follow_distance`` (else the term hardly varies before the leader is
    lost)."""
    lost_distance: float = 6.0
    """The leader is lost when farther than this [m, (0, 1000]] (terminates); more than
    ``follow_distance`` and ``world.robot_start_distance``."""
    lost_time: float = 20.0
    """The leader is lost when out of sight for longer than this [s, (0, 1e6]] (terminates);
    at least ``dt`` (sight is sampled once per step)."""
    success_tolerance: float = 0.75
    """`is_success` needs a mean |distance - follow_distance| below this [m, (0, 1000]] over the
    episode; below the largest error a running episode can have, max(follow_distance - contact,
    lost_distance - follow_distance), else it is always met."""
    collision_check: bool = True
    """Sweep every candidate segment against the obstacles before accepting it (the oracle)."""
    reward: RewardWeights = field(default_factory=RewardWeights)
    """Reward weights (a RewardWeights or a dict of its fields)."""
    world: WorldConfig | None = None
    """The scene (arena, obstacles, leader motion, lidar): a WorldConfig or a dict of its fields;
    None = WorldConfig defaults. Its ``level`` always equals ``level`` above."""

    def __post_init__(self) -> None:
        check = FieldChecker(self)
        check.put("level", _level("level", self.level))
        self._check_robot(check)
        self._check_solver()
        world = self._world_config()
        check.put("world", world)
        check.put("reward", RewardWeights.from_value(self.reward))
        self._check_fields_agree(world)

    def _check_robot(self, check: FieldChecker) -> None:
        """The solver's parameters (the solver is built from them next), the limits, the
        action, sensing and task distances, the flags."""
        check.real("dt", 0.01, 60.0, "s")
        check.integer("m", 1, 8)
        check.integer("n", 1, 15)
        _choice("objective", self.objective, _OBJECTIVES)
        _choice("continuity", self.continuity, _CONTINUITIES)
        check.real("v_max", 0.0, 10.0, "m/s", lo_open=True)
        check.real("c_max", 0.0, 1000.0, "1/m", lo_open=True)
        check.real("v_curv", 0.0, 10.0, "m/s")
        if self.omega_max is not None:
            check.real("omega_max", 0.0, 1000.0, "rad/s", lo_open=True)
        check.real("action_scale", 0.0, 100.0, "m", lo_open=True)
        check.real("sight_range", 0.0, 1000.0, "m", lo_open=True)
        check.real("follow_distance", 0.0, 100.0, "m", lo_open=True)
        check.real("track_sigma", 0.001, 100.0, "m")
        check.real("lost_distance", 0.0, 1000.0, "m", lo_open=True)
        check.real("lost_time", 0.0, 1e6, "s", lo_open=True)
        check.real("success_tolerance", 0.0, 1000.0, "m", lo_open=True)
        _boolean("stop_action", self.stop_action)
        _boolean("collision_check", self.collision_check)

    def _check_solver(self) -> None:
        """Impossible solver parameters (e.g. n too small for the constraint rows, or rows that
        are numerically dependent at this time scale) raise here, naming all the solver's
        fields; so does an unstable map (spectral radius >= 1: min-norm with spare
        coefficients), which would let a long episode's trajectory grow without bound."""
        params = (
            f"dt={self.dt} s, n={self.n}, m={self.m}, objective={self.objective!r}, "
            f"continuity={self.continuity!r}"
        )
        try:
            solver = ExtensionSolver(
                n=self.n, m=self.m, dt=self.dt, objective=self.objective, continuity=self.continuity
            )
            stable = solver.is_stable
        except (ValueError, ArithmeticError) as exc:  # (numpy's LinAlgError is a ValueError)
            hint = ""
            if "linearly dependent" in str(exc):
                hint = (
                    f"; at this time scale (m*dt = {self.m * self.dt:g} s) the degree-{self.n} "
                    "constraint rows are numerically dependent: lower n or m, or bring m*dt "
                    "nearer 1 s"
                )
            raise ValueError(f"no extension solver for {params}: {exc}{hint}") from exc
        if not stable:
            raise ValueError(
                f"objective={self.objective!r} with n={self.n}, m={self.m}, dt={self.dt}, "
                f"continuity={self.continuity!r} gives an unstable extension map (an "
                f"eigenvalue on or outside the unit circle; spectral radius about "
                f"{solver.spectral_radius:.3g}): use objective='min-acceleration' or "
                f"'min-jerk', or fewer free coefficients (smaller n)"
            )

    def _world_config(self) -> WorldConfig:
        """``world`` as a WorldConfig at this ``level`` (None: the defaults; a dict: its fields)."""
        world = self.world
        if world is None:
            return WorldConfig(level=self.level)
        if isinstance(world, dict):
            bad_keys = [k for k in world if not isinstance(k, str)]
            if bad_keys:
                raise ValueError(f"world keys must be field names (str), got {show(bad_keys)}")
            if "level" in world and _level("world['level']", world["level"]) != self.level:
                raise ValueError("world['level'] conflicts with level: set level only at the top")
            return WorldConfig.from_kwargs(**{**world, "level": self.level})
        if not isinstance(world, WorldConfig):
            raise ValueError(f"world must be a WorldConfig or a dict, got {type(world).__name__}")
        if world.level != self.level:
            raise ValueError(
                f"world.level ({world.level}) differs from level ({self.level}); set them equal"
            )
        return world

    def _check_fields_agree(self, world: WorldConfig) -> None:
        """Cross-field checks; each message names both fields and their values."""
        ratio = self.dt / world.leader_substep
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise ValueError(
                f"dt ({self.dt} s) must be a multiple of world.leader_substep "
                f"({world.leader_substep} s), the leader's time grid"
            )
        if round(ratio) > MAX_LEADER_SUBSTEPS:
            raise ValueError(
                f"dt / world.leader_substep ({self.dt} s / {world.leader_substep} s = "
                f"{round(ratio)} substeps per step) must be <= {MAX_LEADER_SUBSTEPS}: "
                "raise leader_substep or lower dt"
            )
        if world.leader_speed_max >= self.v_max:
            raise ValueError(
                f"world.leader_speed_max ({world.leader_speed_max} m/s) must be < v_max "
                f"({self.v_max} m/s), or the robot can never keep up"
            )
        if self.v_curv >= self.v_max:
            raise ValueError(
                f"v_curv ({self.v_curv} m/s) must be < v_max ({self.v_max} m/s), or the "
                "curvature limit c_max is never checked"
            )
        contact = world.robot_radius + world.leader_radius
        if self.follow_distance <= contact:
            raise ValueError(
                f"follow_distance ({self.follow_distance} m) must exceed robot_radius + "
                f"leader_radius ({contact} m)"
            )
        if self.lost_distance <= self.follow_distance:
            raise ValueError(
                f"lost_distance ({self.lost_distance} m) must exceed follow_distance "
                f"({self.follow_distance} m)"
            )
        start = world.robot_start_distance
        if self.lost_distance <= start:
            raise ValueError(
                f"lost_distance ({self.lost_distance} m) must exceed robot_start_distance "
                f"({start} m), or the leader is lost at the first step"
            )
        if self.sight_range < start:
            raise ValueError(
                f"sight_range ({self.sight_range} m) must be >= robot_start_distance ({start} m): "
                "the robot starts seeing the leader"
            )
        if self.sight_range < self.follow_distance:
            raise ValueError(
                f"sight_range ({self.sight_range} m) must be >= follow_distance "
                f"({self.follow_distance} m), or the leader is out of sight where the robot "
                "should be"
            )
        if self.lost_time < self.dt:
            raise ValueError(
                f"lost_time ({self.lost_time} s) must be >= dt ({self.dt} s): sight is sampled "
                "once per step"
            )
        spread = self.lost_distance - self.follow_distance
        if self.track_sigma > spread:
            raise ValueError(
                f"track_sigma ({self.track_sigma} m) must be <= lost_distance - follow_distance "
                f"({self.lost_distance} - {self.follow_distance} = {spread:g} m), or the "
                "tracking term hardly varies before the leader is lost"
            )
        worst = max(self.follow_distance - contact, spread)
        if self.success_tolerance >= worst:
            raise ValueError(
                f"success_tolerance ({self.success_tolerance} m) must be < max(follow_distance - "
                f"(robot_radius + leader_radius), lost_distance - follow_distance) = {worst:g} m, "
                "the largest distance error of a running episode, or is_success is always true"
            )

    # -- construction --------------------------------------------------------------------------
    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> LeaderFollowConfig:
        """Validated config from keyword arguments; unknown key or bad value → ``ValueError``.

        Keys are this class's fields, or any :class:`~trajext_gym.world.WorldConfig` field
        (e.g. ``lidar_rays``, ``leader_speed_max``), which go into ``world``.
        ``config=LeaderFollowConfig(...)`` passes a ready instance (other keys then override it).
        ``reward`` may be a dict of :class:`RewardWeights` fields.
        """
        base = kwargs.pop("config", None)
        if base is not None and not isinstance(base, LeaderFollowConfig):
            raise ValueError(f"config must be a LeaderFollowConfig, got {type(base).__name__}")
        if "level" in kwargs:
            kwargs["level"] = _level("level", kwargs["level"])
        if base is not None and "level" in kwargs and kwargs["level"] != base.level:
            raise ValueError(
                f"level={kwargs['level']} (from the env id or the keywords) conflicts with "
                f"config.level={base.level}: use the id of that level or pass level explicitly"
            )
        names = set(cls.field_names())
        world_names = {f.name for f in fields(WorldConfig)} - {"level"}
        unknown = sorted(set(kwargs) - names - world_names)
        if unknown:
            raise ValueError(
                f"unknown LeaderFollowConfig key(s) {unknown}; known keys: {sorted(names)} "
                f"and the WorldConfig fields {sorted(world_names)}"
            )
        own = {k: v for k, v in kwargs.items() if k in names}
        world_kw = {k: v for k, v in kwargs.items() if k in world_names}
        if world_kw:
            if "world" in own:
                raise ValueError(
                    f"give the world either as world=... or as keys {sorted(world_kw)}, not both"
                )
            level = own.get("level", base.level if base is not None else cls.level)
            prior = base.world if base is not None else None
            if prior is None:
                own["world"] = WorldConfig.from_kwargs(**world_kw, level=level)
            else:
                own["world"] = prior.replace(**world_kw, level=level)
        if base is None:
            return cls(**own)
        if "level" in own and "world" not in own and base.world is not None:
            own["world"] = base.world.replace(level=own["level"])
        return dataclasses.replace(base, **own)

    @property
    def world_config(self) -> WorldConfig:
        """The validated :class:`WorldConfig` (never None after construction)."""
        assert self.world is not None
        return self.world

    @property
    def action_dim(self) -> int:
        """2, or 3 with ``stop_action``."""
        return 3 if self.stop_action else 2

    @property
    def segment_duration(self) -> float:
        """m·Δt [s]."""
        return self.m * self.dt

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (JSON-serialisable) for saving next to results."""
        return dataclasses.asdict(self)
