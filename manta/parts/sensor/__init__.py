"""Sensors: IMU, DVL, magnetometer, position (GPS / mocap), airspeed, rangefinder."""
from .airspeed import AirspeedSensor
from .dvl import DVL
from .imu import IMU
from .magnetometer import Magnetometer
from .position import PositionSensor
from .rangefinder import Rangefinder

__all__ = ["AirspeedSensor", "IMU", "DVL", "Magnetometer", "PositionSensor", "Rangefinder"]
