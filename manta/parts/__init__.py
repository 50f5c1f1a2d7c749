"""manta.parts: the declaration model and the stock parts."""
from ._declarations import (Input, Noise, Output, Parameter, PartUpdate, RandomWalkNoise, State,
                            WhiteNoise, DeclarationHost)
from .actuation.servo import Servo
from .actuation.thruster import Thruster
from .aero import DragSurface, LiftDrag, Naca00xx
from .articulation import PrismaticJoint, RevoluteJoint
from .attachment import ProcessNoise, TetherEndpoint, TrajectoryEndpoint, TrajectorySample
from .base import CompositePart, Part
from .sensor.airspeed import AirspeedSensor
from .sensor.camera import BBoxCamera, CentroidCamera, ProjectiveCamera
from .sensor.dvl import DVL
from .sensor.imu import IMU
from .sensor.magnetometer import Magnetometer
from .sensor.position import PositionSensor
from .sensor.rangefinder import Rangefinder
from .sources import FieldSource, GravitySource, MagneticSource, OpticalSource
from .structure import Collider, Mass, PointBuoy, UUVHydrodynamics

__all__ = ["Input", "Noise", "Output", "Parameter", "PartUpdate", "RandomWalkNoise", "State",
           "WhiteNoise", "DeclarationHost", "Part", "CompositePart", "Mass", "PointBuoy",
           "Collider", "Thruster", "IMU", "DVL", "Magnetometer", "PositionSensor", "DragSurface",
           "Naca00xx", "LiftDrag", "FieldSource", "GravitySource", "MagneticSource", "OpticalSource",
           "TrajectoryEndpoint", "TrajectorySample", "TetherEndpoint", "ProcessNoise",
           "RevoluteJoint", "PrismaticJoint", "ProjectiveCamera", "BBoxCamera",
           "CentroidCamera", "Servo", "AirspeedSensor", "Rangefinder", "UUVHydrodynamics"]
