"""Gymnasium environments: a thin layer of spaces, config, observation and reward on the world.

``import trajext_gym`` registers the ids (see :mod:`trajext_gym`); this package holds the classes.
"""

from trajext_gym.envs.config import LEVELS, LeaderFollowConfig, RewardWeights
from trajext_gym.envs.leader_follow import (
    VIOLATION_NAMES,
    LeaderFollowEnv,
    WaypointBatchCheck,
    WaypointCheck,
    violation_mask,
    violation_names,
)
from trajext_gym.envs.observation import ObservationCodec, target_to_action
from trajext_gym.envs.reward import REWARD_TERMS
from trajext_gym.envs.wrappers import DiscreteWaypoints, PolarWaypoints, SafetyGymnasiumAPI

__all__ = [
    "LEVELS",
    "REWARD_TERMS",
    "VIOLATION_NAMES",
    "DiscreteWaypoints",
    "LeaderFollowConfig",
    "LeaderFollowEnv",
    "ObservationCodec",
    "PolarWaypoints",
    "RewardWeights",
    "SafetyGymnasiumAPI",
    "WaypointBatchCheck",
    "WaypointCheck",
    "target_to_action",
    "violation_mask",
    "violation_names",
]
