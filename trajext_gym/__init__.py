"""trajext-gym: a policy designates the waypoints of an iteratively extended trajectory."""

__version__ = "0.1.0"
