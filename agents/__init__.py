"""Waypoint designators for the trajext-gym environments (heuristic and learned).

``REGISTRY`` maps a name to a factory ``factory(env, *, seed=None, **kwargs)``; use
``make_designator(name, env, **kwargs)``. Names: ``random``, ``pursuit``, ``feasible_search``
(observation + the env's what-if query) and ``ppo`` (``model_path=`` a ``train.py`` model).
"""

from agents.base import REGISTRY, BaseDesignator, Designator, make_designator, register
from agents.heuristic import (
    FeasibleSearchDesignator,
    PursuitDesignator,
    PursuitParams,
    RandomDesignator,
    SearchParams,
)
from agents.learned import SB3Designator, find_vecnormalize, load_ppo

__all__ = [
    "REGISTRY",
    "BaseDesignator",
    "Designator",
    "FeasibleSearchDesignator",
    "PursuitDesignator",
    "PursuitParams",
    "RandomDesignator",
    "SB3Designator",
    "SearchParams",
    "find_vecnormalize",
    "load_ppo",
    "make_designator",
    "register",
]
