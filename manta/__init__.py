"""manta: crafts as trees of parts, traced into one symbolic tick.

The tick drives `Sim`, the estimators, the FMU exporter (`fmu`) and the SITL bridge (`bridge`).
"""
from . import _deprecated, fields, ir, parts
from .craft import Craft, RootPart
from .dynamics.coupling import Coupling
from .dynamics.tether import Tether
from .fields import DensityField, FlowField, GravityField, MagneticField
from .model_file import load_model, load_world
from .stepping.batch import BatchSim
from .stepping.noise import NoiseDriver
from .stepping.sim import Sim
from .stepping.trajectory import Trajectory
from .trace.context import TickContext
from .trace.layout import Layout, UnknownNameError
from .trace.tick import Tick
from .world import World

_deprecated.install()  # old module paths (manta.sim, manta.layout, ...) still import

__version__ = "0.3.0"

__all__ = ["fields", "ir", "parts", "Craft", "RootPart", "TickContext", "DensityField",
           "FlowField", "GravityField", "MagneticField", "NoiseDriver", "Sim", "BatchSim", "Tick",
           "Trajectory", "World", "Tether", "Coupling", "EKF", "trim", "lqr", "closed_loop", "Fit",
           "load_model", "load_world", "load_sdf", "Layout", "UnknownNameError"]

#: Views of the tick imported on first use (they pull in scipy): `manta.EKF`, `manta.lqr`, ...
_LAZY = {"EKF": "estimation", "trim": "control", "lqr": "control", "closed_loop": "control",
         "Fit": "fit", "load_sdf": "sdf"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'manta' has no attribute {name!r}")
