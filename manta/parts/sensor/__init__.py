"""Sensors: IMU, DVL, magnetometer, position (GPS / mocap)."""
from .dvl import DVL
from .imu import IMU
from .magnetometer import Magnetometer
from .position import PositionSensor

__all__ = ["IMU", "DVL", "Magnetometer", "PositionSensor"]
