"""A hexacopter in PX4's Typhoon H480 layout (airframe `6011_gazebo-classic_typhoon_h480`,
Hexarotor x), standing on six legs, for PX4 SITL and the scenario of a motor failure:

    manta sitl examples/hexacopter.py --scenario examples/hexa_motor_out.toml   # PX4 started by hand:
    PX4_SIM_MODEL=gazebo-classic_typhoon_h480 build/px4_sitl_default/bin/px4 -i 0
    # or started for it: manta sitl examples/hexacopter.py --scenario ... --px4 <build>

The rotors sit where the airframe's control allocation puts them (`CA_ROTOR<i>_PX/PY`, scaled
to the Gazebo model's 0.243 m arms, as its SDF places them), turning as its `CA_ROTOR<i>_KM`
says (positive: counter-clockwise seen from above), in PX4's motor order: controls[i] is motor
i + 1. Each gives at most MAX_THRUST at throttle 1 (thrust ~ throttle^2, as the example
quadrotor) and lags its command as Gazebo's motor model (`timeConstantUp` 0.0125 s,
`timeConstantDown` 0.025 s). With one motor at 0 the other five carry 2.0 kg at throttle 0.63.
`dispersions` (mass, each rotor's thrust) as the quadrotor's, for a test over them.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quadrotor  # noqa: E402

from manta import Craft, World  # noqa: E402
from manta.parts import (IMU, Collider, DragSurface, Magnetometer, Mass,  # noqa: E402
                         PositionSensor, Thruster)

MASS = 2.0                          # kg
INERTIA = (0.03, 0.03, 0.05)        # kg m^2
MAX_THRUST = 10.0                   # N per rotor at throttle 1
KM = 0.05                           # m: the airframe's |CA_ROTOR_KM|
ARM = 0.243                         # m: the Gazebo model's rotor radius from the centre
SPIN_UP_TIME, SPIN_DOWN_TIME = 0.0125, 0.025
G = quadrotor.G

#: airframe 6011: (PX, PY) FRD on a unit circle, KM (+: CCW) -> (name, x, y FLU m, spin)
_CA = ((0.0, 1.0, -1), (0.0, -1.0, +1), (0.866025, -0.5, -1), (-0.866025, 0.5, +1),
       (0.866025, 0.5, +1), (-0.866025, -0.5, -1))
ROTORS = tuple((f"m{i + 1}", ARM * px, -ARM * py, spin) for i, (px, py, spin) in enumerate(_CA))


def hover_throttle(working: int = 6) -> float:
    """The throttle at which `working` rotors carry the weight."""
    return math.sqrt(MASS * G / (working * MAX_THRUST))


def build(noise: bool = True) -> World:
    world = quadrotor.environment(ground=True)
    hexa = world.add(Craft("hexa"))
    hexa.add(Mass("body", mass=MASS, moi=INERTIA))
    for name, x, y, spin in ROTORS:
        hexa.add(Thruster(name, transform=(x, y, 0.0), force_quadratic=(0.0, 0.0, MAX_THRUST),
                          torque_quadratic=(0.0, 0.0, -spin * KM * MAX_THRUST),
                          spin_up_time=SPIN_UP_TIME, spin_down_time=SPIN_DOWN_TIME))
    for i in range(6):
        a = math.radians(30 + 60 * i)
        hexa.add(Collider(f"leg{i + 1}", transform=(0.18 * math.cos(a), 0.18 * math.sin(a),
                                                    -quadrotor.LEG_LENGTH), friction=20.0))
    hexa.add(DragSurface.isotropic_quadratic("airframe", area=0.08, drag_coefficient=1.0))
    s = 1.0 if noise else 0.0
    hexa.add(IMU("imu", gyro_noise_sigma=0.003 * s, accel_noise_sigma=0.03 * s,
                 gyro_bias_sigma=1e-4 * s, accel_bias_sigma=1e-3 * s))
    hexa.add(Magnetometer("mag", B_noise_sigma=1e-7 * s))
    hexa.add(PositionSensor("gps", rate=10.0, position_noise_sigma=0.3 * s))
    return world


def dispersions() -> dict:
    """Mass (3 %) and each rotor's thrust (3 %, along its axis)."""
    from manta.campaign import normal
    thrust = normal((0.0, 0.0, MAX_THRUST), (0.0, 0.0, 0.03 * MAX_THRUST))
    out = {"hexa.body.mass": normal(MASS, 0.03 * MASS)}
    out.update({f"hexa.{name}.force_quadratic": thrust for name, *_ in ROTORS})
    return out
