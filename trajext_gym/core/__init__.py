"""The paper's trajectory-extension method (Kawabata 2016), numpy only.

Importing this package must not import gymnasium, pymunk, torch, pygame or matplotlib.
"""

from trajext_gym.core.polynomial import PiecewiseTrajectory, PolySegment, derivative_coeffs

__all__ = ["PiecewiseTrajectory", "PolySegment", "derivative_coeffs"]
