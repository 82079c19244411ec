"""Waypoint designators for the trajext-gym environments (heuristic and learned).

``REGISTRY`` maps a name to a factory ``factory(env, *, seed=None, **kwargs)``; use
``make_designator(name, env, **kwargs)``. Names: ``random``, ``pursuit``, ``feasible_search``
(observation + the env's what-if query), ``planner`` (search over sampled leader futures on env
snapshots) and ``oracle`` (the same search on the true state: privileged, for analysis only).
Trained policies are loaded from their model bundles with :func:`load_policy` (``evaluate.py
--model``).
"""

from agents.base import REGISTRY, BaseDesignator, Designator, make_designator, register
from agents.heuristic import (
    FeasibleSearchDesignator,
    PursuitDesignator,
    PursuitParams,
    RandomDesignator,
    SearchParams,
)
from agents.learned import SB3Designator, load_policy
from agents.planner import OracleDesignator, PlannerDesignator, PlannerParams

__all__ = [
    "REGISTRY",
    "BaseDesignator",
    "Designator",
    "FeasibleSearchDesignator",
    "OracleDesignator",
    "PlannerDesignator",
    "PlannerParams",
    "PursuitDesignator",
    "PursuitParams",
    "RandomDesignator",
    "SB3Designator",
    "SearchParams",
    "load_policy",
    "make_designator",
    "register",
]
