"""Attachment and disturbance parts: trajectory spring, tether end, process noise."""
from .process_noise import ProcessNoise
from .tether_endpoint import TetherEndpoint
from .trajectory_endpoint import TrajectoryEndpoint, TrajectorySample

__all__ = ["TrajectoryEndpoint", "TrajectorySample", "TetherEndpoint", "ProcessNoise"]
