"""Steppers: what the lockstep scheduler advances. They know nothing of MAVLink or sockets."""
from .base import Role, Signal, Stepper, dt_to_us
from .sim import SimStepper
from .fmu import FmuStepper
from .substeps import Substeps

__all__ = ["Role", "Signal", "Stepper", "dt_to_us", "SimStepper", "FmuStepper", "Substeps"]
