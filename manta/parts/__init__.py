"""manta.parts: the declaration model and the stock parts."""
from ._declarations import (Input, Noise, Output, Parameter, PartUpdate, RandomWalkNoise, State,
                            WhiteNoise, DeclarationHost)
from .actuation.thruster import Thruster
from .aero.drag_surface import DragSurface
from .base import CompositePart, Part
from .sensor.imu import IMU
from .sensor.magnetometer import Magnetometer
from .sensor.position import PositionSensor
from .structure.mass import Mass

__all__ = ["Input", "Noise", "Output", "Parameter", "PartUpdate", "RandomWalkNoise", "State",
           "WhiteNoise", "DeclarationHost", "Part", "CompositePart", "Mass", "Thruster", "IMU",
           "Magnetometer", "PositionSensor", "DragSurface"]
