"""The paper's trajectory-extension method (Kawabata 2016), numpy only.

Importing this package must not import gymnasium, pymunk, torch, pygame or matplotlib.
"""

from trajext_gym.core.cases import CASES, INITIAL_SEGMENT, CaseResult, PaperCase, Phase, run_case
from trajext_gym.core.extender import (
    BatchEvaluation,
    Evaluation,
    ExtenderState,
    ExtensionResult,
    TrajectoryExtender,
)
from trajext_gym.core.polynomial import PiecewiseTrajectory, PolySegment, derivative_coeffs
from trajext_gym.core.restrictions import LIMIT_NAMES, BatchCheckResult, CheckResult, Restrictions
from trajext_gym.core.solver import CONTINUITIES, OBJECTIVES, ExtensionSolver

__all__ = [
    "CASES",
    "CONTINUITIES",
    "INITIAL_SEGMENT",
    "LIMIT_NAMES",
    "OBJECTIVES",
    "BatchCheckResult",
    "BatchEvaluation",
    "CaseResult",
    "CheckResult",
    "Evaluation",
    "ExtenderState",
    "ExtensionResult",
    "ExtensionSolver",
    "PaperCase",
    "Phase",
    "PiecewiseTrajectory",
    "PolySegment",
    "Restrictions",
    "TrajectoryExtender",
    "derivative_coeffs",
    "run_case",
]
