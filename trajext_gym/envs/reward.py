"""Reward of the leader-following environments: named terms, weighted, summed (HighwayEnv-style).

:func:`unweighted_terms` computes one term per name, each in [-1, 1] (a bonus >= 0, a penalty
<= 0); :func:`weighted_terms` multiplies each by its weight in
:class:`~trajext_gym.envs.config.RewardWeights`; :func:`step_terms`, which the env's step calls,
does both in one pass (the same products). The env reports the weighted terms in
``info["rewards"]`` every step, and the step reward is their sum::

    reward = sum(w[k] * term[k] for k in REWARD_TERMS)

To add a term: a weight field in ``RewardWeights`` (its default, its ``kind``: the alive-bonus
invariant reads it), a line in :func:`step_terms`, and a sentence in the env docstring's
Rewards section; the tests check that the three name the same terms.

With the validated weights every non-terminal step earns >= 0 and a terminal failure only
subtracts, so carrying on is never worse than crashing or losing the leader. Every weight is at
most 1e6 and every unweighted term lies in [-1, 1], so every term and the step reward are finite
(|reward| <= 3e6).
"""

from __future__ import annotations

import math
from dataclasses import fields

from trajext_gym.envs.config import LeaderFollowConfig, RewardWeights

__all__ = [
    "REWARD_TERMS",
    "step_terms",
    "unweighted_terms",
    "weight_values",
    "weighted_terms",
]

REWARD_TERMS: tuple[str, ...] = tuple(f.name for f in fields(RewardWeights))
"""Keys of ``info["rewards"]``, always all present: the fields of ``RewardWeights``, in order."""


def unweighted_terms(
    config: LeaderFollowConfig,
    *,
    distance: float,
    rejected: bool,
    at_rest: bool,
    leader_standing: bool,
    accel_jump: float,
    collision: bool,
    leader_lost: bool,
) -> dict[str, float]:
    """The reward terms of one step before weighting, keyed by :data:`REWARD_TERMS`.

    Args:
        config: the env's config (``follow_distance``, ``track_sigma``, ``v_max``, ``dt``).
        distance: robot–leader centre distance at the end of the step [m].
        rejected: the designated waypoint was rejected.
        at_rest: the robot stands in the STOP state at the end of the step.
        leader_standing: the leader stands still (no stop penalty then).
        accel_jump: acceleration jump at an accepted junction [m/s²] (0 otherwise).
        collision: the robot touched an obstacle, a wall or the leader.
        leader_lost: the leader got too far or was out of sight too long.

    A terminal step (collision or leader lost) earns neither the alive bonus nor tracking.
    Tracking is exp(−(d − follow_distance)² / 2σ²); smoothness is the acceleration jump over
    ``v_max / dt``, capped at 1.
    """
    return step_terms(
        config,
        _UNIT_WEIGHTS,
        distance,
        rejected,
        at_rest,
        leader_standing,
        accel_jump,
        collision,
        leader_lost,
    )


def weight_values(weights: RewardWeights) -> tuple[float, ...]:
    """The weights in the order of :data:`REWARD_TERMS` (for :func:`step_terms`)."""
    return tuple(getattr(weights, name) for name in REWARD_TERMS)


_UNIT_WEIGHTS = (1.0,) * len(REWARD_TERMS)


def weighted_terms(terms: dict[str, float], weights: RewardWeights) -> dict[str, float]:
    """``{k: w[k] · terms[k]}``: the signed terms of ``info["rewards"]`` (their sum is the reward)."""
    return {name: getattr(weights, name) * value for name, value in terms.items()}


def step_terms(
    config: LeaderFollowConfig,
    w: tuple[float, ...],
    distance: float,
    rejected: bool,
    at_rest: bool,
    leader_standing: bool,
    accel_jump: float,
    collision: bool,
    leader_lost: bool,
) -> dict[str, float]:
    """``weighted_terms(unweighted_terms(config, ...), weights)`` in one pass, for the env's
    step: ``w`` is :func:`weight_values` of the weights (all 1.0: the unweighted terms, since
    ``1.0 * x == x``), the facts are positional. The same products, bit for bit."""
    terminal = collision or leader_lost
    e = (distance - config.follow_distance) / config.track_sigma
    a_ref = config.v_max / config.dt
    jump = min(accel_jump / a_ref, 1.0) if accel_jump > 0.0 else 0.0
    return {
        "alive": w[0] * (0.0 if terminal else 1.0),
        "tracking": w[1] * (0.0 if terminal else math.exp(-0.5 * e * e)),
        "rejection": w[2] * (-1.0 if rejected else 0.0),
        "stop": w[3] * (-1.0 if (at_rest and not leader_standing) else 0.0),
        "smoothness": w[4] * -jump,
        "collision": w[5] * (-1.0 if collision else 0.0),
        "leader_lost": w[6] * (-1.0 if leader_lost else 0.0),
    }
