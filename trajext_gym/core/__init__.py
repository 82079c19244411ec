"""The paper's trajectory-extension method (Kawabata 2016), numpy only.

Importing this package must not import gymnasium, pymunk, torch, pygame or matplotlib.
"""

from trajext_gym.core.cases import CASES, INITIAL_SEGMENT, CaseResult, PaperCase, Phase, run_case
from trajext_gym.core.polynomial import PiecewiseTrajectory, PolySegment, derivative_coeffs
from trajext_gym.core.solver import CONTINUITIES, OBJECTIVES, ExtensionSolver

__all__ = [
    "CASES",
    "CONTINUITIES",
    "INITIAL_SEGMENT",
    "OBJECTIVES",
    "CaseResult",
    "ExtensionSolver",
    "PaperCase",
    "Phase",
    "PiecewiseTrajectory",
    "PolySegment",
    "derivative_coeffs",
    "run_case",
]
