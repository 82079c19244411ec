"""Configuration of the leader-following environments: one frozen, validated dataclass.

Every field carries its unit. ``LeaderFollowConfig.from_kwargs(**kw)`` is what
``gymnasium.make(ID, **kw)`` ends up calling: an unknown key or an out-of-range value raises a
``ValueError`` that names it, and nothing is applied later (the config is fixed at construction).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any

from trajext_gym.core.solver import ExtensionSolver
from trajext_gym.world.config import WorldConfig

__all__ = ["LEVELS", "LeaderFollowConfig", "RewardWeights"]

LEVELS: tuple[int, ...] = (0, 1, 2)
"""Obstacle levels: 0 = open arena, 1 = some obstacles, 2 = cluttered."""

_OBJECTIVES = ("min-norm", "min-acceleration", "min-jerk")
_CONTINUITIES = ("C1", "C2")


def _finite(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def _positive(name: str, value: Any) -> None:
    if _finite(name, value) <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")


def _non_negative(name: str, value: Any) -> None:
    if _finite(name, value) < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")


def _integer(name: str, value: Any, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{name} must be an int, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value!r}")


def _boolean(name: str, value: Any) -> None:
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be a bool, got {value!r}")


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the named reward terms (all >= 0; penalties are subtracted).

    The per-step reward is ``alive + tracking*track - rejection*[rejected] - stop*[stopped]
    - smoothness*jump`` where ``track`` and ``jump`` lie in [0, 1]; terminal steps add
    ``-collision`` or ``-leader_lost``. Validation requires ``alive >= rejection + stop +
    smoothness`` so that every non-terminal step earns >= 0: ending the episode by crashing or
    losing the leader is then never better than carrying on (DESIGN.md pitfalls).
    """

    alive: float = 0.3
    """Per-step bonus for a step that does not terminate [reward units]."""
    tracking: float = 1.0
    """Weight of the follow-distance tracking term, itself in [0, 1]."""
    rejection: float = 0.1
    """Penalty when the designated waypoint is rejected (restrictions or sweep)."""
    stop: float = 0.1
    """Penalty per step spent at rest (STOP state, current segment run out) while the leader moves."""
    smoothness: float = 0.05
    """Penalty weight on the acceleration jump at an accepted junction, normalised to [0, 1]."""
    collision: float = 10.0
    """Terminal penalty for a collision with an obstacle, the arena wall or the leader."""
    leader_lost: float = 10.0
    """Terminal penalty when the leader is lost (too far or out of sight too long)."""

    def __post_init__(self) -> None:
        for f in fields(self):
            _non_negative(f"reward.{f.name}", getattr(self, f.name))
        if self.alive + 1e-12 < self.rejection + self.stop + self.smoothness:
            raise ValueError(
                "reward.alive must be >= reward.rejection + reward.stop + reward.smoothness "
                f"(got {self.alive} < {self.rejection + self.stop + self.smoothness}) so that a "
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
        unknown = sorted(set(value) - names)
        if unknown:
            raise ValueError(f"unknown reward weight(s) {unknown}; known: {sorted(names)}")
        return cls(**value)


@dataclass(frozen=True)
class LeaderFollowConfig:
    """All parameters of :class:`~trajext_gym.envs.leader_follow.LeaderFollowEnv`.

    Trajectory method (the paper's notation): ``dt`` = Δt, ``m``, ``n``; restrictions ``v_max``,
    ``c_max`` (Eqs. 22–25, applied as in PAPER_NOTES.md: curvature only where speed > ``v_curv``,
    turn rate <= ``omega_max``).
    """

    # -- scene (the rest of the scene lives in ``world``) ---------------------------------------
    level: int = 1
    """Obstacle level: 0 open, 1 some obstacles, 2 cluttered."""

    # -- trajectory method -------------------------------------------------------------------
    dt: float = 2.0
    """Δt: decision period and simulated time of one env step [s]."""
    m: int = 2
    """Segments last m·Δt; m-1 waypoints are carried over at each extension."""
    n: int = 5
    """Polynomial degree of a segment."""
    objective: str = "min-norm"
    """How the solver fixes free coefficients: 'min-norm' (paper), 'min-acceleration', 'min-jerk'."""
    continuity: str = "C1"
    """Junction continuity: 'C1' (paper: position + velocity) or 'C2' (also acceleration)."""
    v_max: float = 0.4
    """Speed limit Vmax [m/s]."""
    c_max: float = 5.0
    """Curvature limit Cmax [1/m], checked only where speed > v_curv."""
    v_curv: float = 0.05
    """Speed below which curvature is not checked [m/s] (it diverges at every terminal stop)."""
    omega_max: float | None = 1.0
    """Turn-rate limit κ·|v| [rad/s]; None disables it."""

    # -- action ------------------------------------------------------------------------------
    action_scale: float = 0.8
    """S: half-width of the action box (waypoint = anchor + R(heading)·S·a) [m]. Calibrated
    (``benchmarks/bench_env.py --calibrate``) with the defaults: a restart from rest reaches
    0.78 m in any direction, an extension while cruising about 0.6 m ahead and 0.5 m sideways
    of the anchor, so 0.8 m lets the policy also ask for infeasible points."""
    stop_action: bool = False
    """Add a third action component; > 0 means NONE (voluntary stop at the end of the segment)."""

    # -- sensing (lidar rays and range are ``world.lidar_rays`` / ``world.lidar_range``) -------
    sight_range: float = 8.0
    """The leader is visible when within this distance [m] and in line of sight."""

    # -- task --------------------------------------------------------------------------------
    follow_distance: float = 1.0
    """Desired robot–leader distance [m]."""
    track_sigma: float = 0.5
    """Width of the tracking reward exp(-(d - follow_distance)²/(2σ²)) [m]."""
    lost_distance: float = 6.0
    """The leader is lost when farther than this [m] (terminates)."""
    lost_time: float = 20.0
    """The leader is lost when out of sight for longer than this [s] (terminates)."""
    success_tolerance: float = 0.75
    """`is_success` needs a mean |distance - follow_distance| below this [m] over the episode."""
    collision_check: bool = True
    """Sweep every candidate segment against the obstacles before accepting it (the oracle)."""
    reward: RewardWeights = field(default_factory=RewardWeights)
    """Reward weights (a RewardWeights or a dict of its fields)."""
    world: WorldConfig | None = None
    """The scene (arena, obstacles, leader motion, lidar): a WorldConfig or a dict of its fields;
    None = WorldConfig defaults. Its ``level`` always equals ``level`` above."""

    def __post_init__(self) -> None:
        if isinstance(self.level, bool) or self.level not in LEVELS:
            raise ValueError(f"level must be one of {LEVELS}, got {self.level!r}")
        for name in (
            "dt",
            "v_max",
            "c_max",
            "action_scale",
            "sight_range",
            "follow_distance",
            "track_sigma",
            "lost_distance",
            "lost_time",
            "success_tolerance",
        ):
            _positive(name, getattr(self, name))
        _non_negative("v_curv", self.v_curv)
        if self.omega_max is not None:
            _positive("omega_max", self.omega_max)
        _integer("m", self.m, 1)
        _integer("n", self.n, 1)
        _boolean("stop_action", self.stop_action)
        _boolean("collision_check", self.collision_check)
        if self.objective not in _OBJECTIVES:
            raise ValueError(f"objective must be one of {_OBJECTIVES}, got {self.objective!r}")
        if self.continuity not in _CONTINUITIES:
            raise ValueError(f"continuity must be one of {_CONTINUITIES}, got {self.continuity!r}")
        # impossible solver parameters (e.g. n too small for the constraint rows) raise here,
        # named by the solver; an unstable map (spectral radius >= 1: min-norm with spare
        # coefficients) would let a long episode's trajectory grow without bound
        solver = ExtensionSolver(
            n=self.n, m=self.m, dt=self.dt, objective=self.objective, continuity=self.continuity
        )
        if solver.spectral_radius >= 1.0:
            raise ValueError(
                f"objective={self.objective!r} with n={self.n}, m={self.m}, dt={self.dt}, "
                f"continuity={self.continuity!r} gives an unstable extension map (spectral "
                f"radius {solver.spectral_radius:.3g} >= 1): use objective='min-acceleration' or "
                f"'min-jerk', or fewer free coefficients (smaller n)"
            )
        world = self.world
        if world is None:
            world = WorldConfig(level=self.level)
        elif isinstance(world, dict):
            if "level" in world and world["level"] != self.level:
                raise ValueError("world['level'] conflicts with level: set level only at the top")
            world = WorldConfig.from_kwargs(**{**world, "level": self.level})
        elif not isinstance(world, WorldConfig):
            raise ValueError(f"world must be a WorldConfig or a dict, got {type(world).__name__}")
        elif world.level != self.level:
            raise ValueError(
                f"world.level ({world.level}) differs from level ({self.level}); set them equal"
            )
        object.__setattr__(self, "world", world)
        ratio = self.dt / world.leader_substep
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise ValueError(
                f"dt ({self.dt} s) must be a multiple of world.leader_substep "
                f"({world.leader_substep} s), the leader's time grid"
            )
        if world.leader_speed_max >= self.v_max:
            raise ValueError(
                f"world.leader_speed_max ({world.leader_speed_max} m/s) must be < v_max "
                f"({self.v_max} m/s), or the robot can never keep up"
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
        object.__setattr__(self, "reward", RewardWeights.from_value(self.reward))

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
