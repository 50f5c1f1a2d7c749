"""Estimation on a world's tick: the error-state EKF (`EKF`) and its Innovation records."""
from .ekf import EKF, Innovation

__all__ = ["EKF", "Innovation"]
