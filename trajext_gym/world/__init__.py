"""The 2D world on pymunk: arena, obstacles, the leader, the robot, and fast queries.

No gymnasium here. ``World`` is the entry point; see ``docs/ARCHITECTURE.md``.
"""

from trajext_gym.world.config import LEADER_MODELS, OBSTACLE_KINDS, WorldConfig
from trajext_gym.world.leader import Leader
from trajext_gym.world.obstacles import Geometry, Obstacle, generate_layout
from trajext_gym.world.world import SweepHit, World

__all__ = [
    "LEADER_MODELS",
    "OBSTACLE_KINDS",
    "Geometry",
    "Leader",
    "Obstacle",
    "SweepHit",
    "World",
    "WorldConfig",
    "generate_layout",
]
