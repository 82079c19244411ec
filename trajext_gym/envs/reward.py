"""Named reward terms of the leader-following environments.

Every step reports all terms (weighted, signed) in ``info["rewards"]``; the step reward is their
sum. With the validated weights (:class:`~trajext_gym.envs.config.RewardWeights`) every
non-terminal step earns >= 0 and a terminal failure only subtracts, so carrying on is never worse
than crashing or losing the leader. Every weight is at most 1e6 and every unweighted term lies in
[0, 1], so every term and the step reward are finite (|reward| <= 3e6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from trajext_gym.envs.config import LeaderFollowConfig

__all__ = [
    "REWARD_TERMS",
    "StepOutcome",
    "reward_terms",
    "step_reward_terms",
    "tracking_score",
]

REWARD_TERMS: tuple[str, ...] = (
    "alive",
    "tracking",
    "rejection",
    "stop",
    "smoothness",
    "collision",
    "leader_lost",
)
"""Keys of ``info["rewards"]``, always all present."""


@dataclass(frozen=True)
class StepOutcome:
    """What happened during one step, as the reward sees it.

    Attributes:
        distance: robot–leader centre distance at the end of the step [m].
        rejected: the designated waypoint was rejected.
        at_rest: the robot is standing in the STOP state at the end of the step.
        leader_standing: the leader is standing still (no stop penalty then).
        accel_jump: acceleration discontinuity at an accepted junction [m/s²] (0 otherwise).
        collision: the robot hit an obstacle, a wall or the leader.
        leader_lost: the leader got too far or was out of sight too long.
    """

    distance: float
    rejected: bool
    at_rest: bool
    leader_standing: bool
    accel_jump: float
    collision: bool
    leader_lost: bool


def tracking_score(distance: float, config: LeaderFollowConfig) -> float:
    """exp(-(d - follow_distance)² / (2 σ²)) in [0, 1]; 1 at the follow distance."""
    e = (distance - config.follow_distance) / config.track_sigma
    return math.exp(-0.5 * e * e)


def reward_terms(outcome: StepOutcome, config: LeaderFollowConfig) -> dict[str, float]:
    """Weighted, signed reward terms for one step (keys :data:`REWARD_TERMS`).

    A terminal step (collision or leader lost) earns neither the alive bonus nor tracking.
    The smoothness term uses the acceleration jump normalised by ``v_max / dt`` and capped at 1.
    """
    o = outcome
    return step_reward_terms(
        o.distance,
        o.rejected,
        o.at_rest,
        o.leader_standing,
        o.accel_jump,
        o.collision,
        o.leader_lost,
        config,
    )


def step_reward_terms(
    distance: float,
    rejected: bool,
    at_rest: bool,
    leader_standing: bool,
    accel_jump: float,
    collision: bool,
    leader_lost: bool,
    config: LeaderFollowConfig,
) -> dict[str, float]:
    """:func:`reward_terms` from the :class:`StepOutcome` fields as arguments (the env's hot
    path: no outcome object); the same terms, the same floats."""
    w = config.reward
    terminal = collision or leader_lost
    a_ref = config.v_max / config.dt
    jump = min(accel_jump / a_ref, 1.0) if accel_jump > 0.0 else 0.0
    e = (distance - config.follow_distance) / config.track_sigma
    return {
        "alive": 0.0 if terminal else w.alive,
        "tracking": 0.0 if terminal else w.tracking * math.exp(-0.5 * e * e),
        "rejection": -w.rejection if rejected else 0.0,
        "stop": -w.stop if (at_rest and not leader_standing) else 0.0,
        "smoothness": -w.smoothness * jump,
        "collision": -w.collision if collision else 0.0,
        "leader_lost": -w.leader_lost if leader_lost else 0.0,
    }
