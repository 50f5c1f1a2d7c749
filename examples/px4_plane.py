"""A fixed-wing for PX4 SITL, modelled on PX4's `gazebo-classic_plane` airframe:

    manta sitl examples/px4_plane.py --map examples/px4_plane.toml --home 47.397742,8.545594,0
    # then, in PX4-Autopilot: PX4_SIM_MODEL=gazebo-classic_plane build/px4_sitl_default/bin/px4
    # and the ground station: python examples/px4_plane_mission.py --arm-after 30
    # (a sea-level home: docs/sitl.md says why)

Mass, inertia, wing, tail and control-surface geometry come from PX4-SITL_gazebo-classic's
`models/plane/plane.sdf.jinja` (1.5 kg; inertia 0.197563, 0.1458929, 0.1477 kg m^2), converted
from its LiftDrag plugins to manta parts (body FLU, x forward, the centre of mass at the origin):

- each wing half is two Naca00xx panels of 0.6 m^2 (Gazebo's `*_wing` and `*_flap` plugins, at
  y = +-0.45 and +-0.15 m, 5 cm behind and 5 cm above the centre of mass) set at Gazebo's
  incidence a0 = 0.0598 rad; Naca00xx's lift slope 2 CL_max matches the plugins' cla = 4.7528;
- the ailerons, the elevator and the rudder are Naca00xx surfaces on Servo joints (saturating
  RevoluteJoints under a real servo's position loop: 8 Hz, 10.5 rad/s, +-0.53 rad as the
  Gazebo joints), each sized so that its lift per radian of deflection is the plugin's
  `control_joint_rad_to_cl` times its area (aileron -0.3 x 0.6, elevator -4.0 x 0.01, rudder
  0.8 x 0.02 m^2), carved out of the panel it belongs to (the elevator: a flap at zero
  incidence beside the whole tail, see add_airframe); the tail (0.01 m^2 at a0 = -0.2 rad)
  and the fin (0.02 m^2) are 0.5 m behind;
- the propeller is Gazebo's motor model: thrust 8.54858e-06 (3500 u)^2 (105 N at full
  throttle, PX4 limits it to FW_THR_MAX 0.6), a reaction torque of 0.01 m per newton, the
  first-order motor lag of 0.0125 s up / 0.025 s down, and its thrust lapse (the force falls
  linearly with the airspeed along the axis, to 0 at 25 m/s: without it full throttle's 105 N
  drove the plane to 64 m/s on PX4's runway takeoff); mounted at x = 0.3 m (CA_ROTOR0_PX);
- three wheels (Colliders with a wheel's rolling resistance, C_rr 0.05, and a little viscous
  friction) on a ground plane for the runway takeoff and the rollout, their dampers together
  critically damping the plane's heave on their springs (3 c = 2 sqrt(3 k m): a touchdown
  does not bounce, as Gazebo's inelastic ODE contacts do not), and skids (Colliders) at the wing tips, the tail and the top of the fuselage;
- IMU, magnetometer and 10 Hz GPS with noise (PX4 will not arm without); an AirspeedSensor with
  Gazebo's 0.01 hPa differential-pressure noise (HIL_SENSOR `diff_pressure`); the barometer is
  the bridge's (ISA at the truth altitude, 1.5 Pa noise);
- a downward lidar (a Rangefinder 15 cm above the centre of mass, 0.06 .. 35 m, 20 Hz, 2 cm
  noise: the Gazebo model `plane_lidar`'s, sent as DISTANCE_SENSOR; Gazebo's lidar plugin
  also reports only 0.2 .. 15 m, left out here): at airframe 1030's defaults PX4 aborts
  a mission landing when it has no distance to the ground 10 s into the approach
  (FW_LND_USETER 1 with FW_LND_ABORT bit 0: "Holding at 30 m above landing waypoint").

PX4's actuator outputs (airframe 1030_gazebo-classic_plane: PWM_MAIN_FUNC3..9) arrive in
HIL_ACTUATOR_CONTROLS: controls[2] rudder, [4] the motor, [5] left aileron, [6] right aileron,
[7] elevator ([3] and [8] are the flaps, which this model leaves out), each surface's control
in [-1, 1] commanding that many radians of deflection (Gazebo's input_scaling 1), positive
trailing edge up (rudder: trailing edge right). `ACTUATORS` holds that map; px4_plane.toml is it
for `manta sitl --map`.

Run it: `python examples/px4_plane.py` glides it from 100 m, motor off, and writes
`out/px4_plane.png` (altitude, airspeed, attitude, surfaces).
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from manta import Craft, DensityField, GravityField, MagneticField, World
from manta.fields import CollisionField, Plane
from manta.parts import (IMU, AirspeedSensor, Collider, DragSurface, Magnetometer, Mass,
                         Naca00xx, PositionSensor, Rangefinder, Servo, Thruster)

G, RHO = 9.81, 1.225
MASS = 1.5                                       # kg, plane.sdf base_link
INERTIA = (0.197563, 0.1458929, 0.1477)          # kg m^2
CLA = 4.752798721                                # LiftDrag cla (per rad)
CL_MAX = CLA / 2                                 # Naca00xx: CL = CL_max sin 2a, slope 2 CL_max
CD_0, INDUCED_K = 0.01, 0.3
WING_INCIDENCE = 0.05984281113                   # rad, leading edge up (Gazebo a0)
TAIL_INCIDENCE = -0.2                            # rad (Gazebo elevator a0)
PANEL_AREA = 0.6                                 # m^2, each of the four wing plugins
AILERON_AREA = 0.3 * PANEL_AREA / CLA            # m^2: CL per rad of deflection x area
ELEVATOR_AREA = 4.0 * 0.01 / CLA
RUDDER_AREA = 0.8 * 0.02 / CLA
TAIL_AREA, FIN_AREA = 0.01, 0.02
TAIL_X = -0.5
MAX_THRUST = 8.54858e-06 * 3500.0 ** 2           # N: motorConstant * maxRotVelocity^2
MOMENT_CONSTANT = 0.01                           # m
SPIN_UP_TIME, SPIN_DOWN_TIME = 0.0125, 0.025     # s
ZERO_THRUST_SPEED = 25.0                         # m/s: Gazebo's motor model lapses thrust to 0
SURFACE_TRAVEL = 0.53                            # rad (the Gazebo joints' limits)
SERVO = dict(max_deflection=SURFACE_TRAVEL, bandwidth=8.0, rate_limit=math.radians(60) / 0.1,
             stiffness=2.0, damping=0.02, stall_torque=1.0)
SURFACE_MASS, SURFACE_MOI = 0.005, 1e-4          # kg, kg m^2 (about the hinge) of each surface
TOTAL_MASS = MASS + 4 * SURFACE_MASS             # the airframe and its four moving surfaces
WHEEL_Z = -0.15                                  # m below the centre of mass
GROUND_Z = WHEEL_Z - 0.02                        # starts 2 cm above the runway
NOSE_WHEEL_UP = 0.035                            # m: a shorter nose strut (see WHEELS)
#: (name, x, y, z): the mains 6 cm behind the centre of mass, the nose wheel 3.5 cm higher so
#: that the plane sits 6.4 deg nose down and, approaching at ~-5.5 deg, touches down on its
#: mains (behind the centre of mass, they pitch the nose down onto the runway) and not on
#: its nose wheel (ahead of it: that pitched the nose up and the large wing lifted it off)
WHEELS = (("nose_wheel", 0.25, 0.0, WHEEL_Z + NOSE_WHEEL_UP), ("left_wheel", -0.06, 0.2, WHEEL_Z),
          ("right_wheel", -0.06, -0.2, WHEEL_Z))
#: rad: its attitude on the runway, nose down (the wheels' springs aside)
GROUND_PITCH = -math.atan2(NOSE_WHEEL_UP, WHEELS[0][1] - WHEELS[1][1])
WHEEL_FRICTION = 0.02                            # N s/m: viscous (bearings)
WHEEL_ROLLING_RESISTANCE = 0.05                  # C_rr: a small hard wheel on a runway
WHEEL_STIFFNESS = 5e3                            # N/m (the Collider's default)
#: N s/m: the three dampers critically damp the heave, 3 c = 2 sqrt(3 k m) (~100)
WHEEL_DAMPING = 2 * math.sqrt(3 * WHEEL_STIFFNESS * TOTAL_MASS) / 3
#: skids where a hard landing or a ground loop touches down first: the wing tips (a 2 m span),
#: the tail and the top of the fuselage (so a plane on its back rests on the runway)
SKIDS = (("left_tip_skid", -0.05, 1.0, 0.0), ("right_tip_skid", -0.05, -1.0, 0.0),
         ("tail_skid", -0.55, 0.0, -0.05), ("top_skid", 0.0, 0.0, 0.12))
SKID_FRICTION = 2.0                              # N s/m: they scrape
LIDAR_RATE = 20.0                                # Hz (Gazebo lidar's update_rate)
LIDAR_AT = (0.0, 0.0, 0.15)                      # m: plane_lidar's mount, 15 cm up
EARTH_FIELD_ENU = (0.008e-4, 0.215e-4, -0.427e-4)  # T, PX4's default home

#: PX4 HIL_ACTUATOR_CONTROLS index -> (input, min, max), from 1030_gazebo-classic_plane
ACTUATORS = {2: ("plane.rudder.deflection_cmd", -1.0, 1.0),
             4: ("plane.propeller.throttle", 0.0, 1.0),
             5: ("plane.left_aileron.deflection_cmd", -1.0, 1.0),
             6: ("plane.right_aileron.deflection_cmd", -1.0, 1.0),
             7: ("plane.elevator.deflection_cmd", -1.0, 1.0)}


def pitched(angle: float) -> dict[str, tuple]:
    """Chord and normal of a horizontal surface with its leading edge `angle` rad up."""
    c, s = math.cos(angle), math.sin(angle)
    return {"chord_axis": (c, 0.0, s), "normal_axis": (-s, 0.0, c)}


def panel(name: str, area: float, *, at=(0.0, 0.0, 0.0), incidence: float = 0.0,
          vertical: bool = False) -> Naca00xx:
    axes = {"normal_axis": (0.0, 1.0, 0.0)} if vertical else pitched(incidence)
    return Naca00xx(name, area=area, CL_max=CL_MAX, CD_0=CD_0, induced_k=INDUCED_K,
                    transform=at, **axes)


def control_surface(craft: Craft, name: str, *, hinge, axis, area: float, incidence: float = 0.0,
                    vertical: bool = False) -> Servo:
    """A Servo at `hinge` turning a surface panel whose aerodynamic centre is on the hinge line
    (no aerodynamic hinge moment for the servo to hold)."""
    servo = craft.add(Servo(name, transform=hinge, axis=axis, **SERVO))
    servo.add(Mass(f"{name}_mass", mass=SURFACE_MASS, moi=(SURFACE_MOI,) * 3))
    servo.add(panel(f"{name}_panel", area, incidence=incidence, vertical=vertical))
    return servo


def build(noise: bool = True) -> World:
    """The world: gravity, air, Earth's field, a runway, and the plane `plane` on it."""
    world = World()
    world.add(GravityField(g=(0.0, 0.0, -G)))
    world.add(DensityField(rho=RHO))
    world.add(MagneticField(B=EARTH_FIELD_ENU))
    world.add(CollisionField(planes=[Plane(point=(0.0, 0.0, GROUND_Z), normal=(0.0, 0.0, 1.0))]))
    plane = world.add(Craft("plane"))
    plane.add(Mass("body", mass=MASS, moi=INERTIA))
    add_airframe(plane)
    for name, x, y, z in WHEELS:
        plane.add(Collider(name, transform=(x, y, z), friction=WHEEL_FRICTION,
                           rolling_resistance=WHEEL_ROLLING_RESISTANCE,
                           stiffness=WHEEL_STIFFNESS, damping=WHEEL_DAMPING))
    for name, x, y, z in SKIDS:
        plane.add(Collider(name, transform=(x, y, z), friction=SKID_FRICTION))
    s = 1.0 if noise else 0.0
    plane.add(IMU("imu", gyro_noise_sigma=0.003 * s, accel_noise_sigma=0.03 * s,
                  gyro_bias_sigma=1e-4 * s, accel_bias_sigma=1e-3 * s))
    plane.add(Magnetometer("mag", B_noise_sigma=1e-7 * s))
    plane.add(PositionSensor("gps", rate=10.0, position_noise_sigma=0.3 * s))
    plane.add(AirspeedSensor("airspeed", pressure_noise_sigma=1.0 * s))   # 0.01 hPa
    plane.add(Rangefinder("lidar", transform=LIDAR_AT, rate=LIDAR_RATE,
                          distance_noise_sigma=0.02 * s))
    return world


def add_airframe(plane: Craft) -> None:
    """Wings, tail, control surfaces, fuselage drag and the propeller."""
    for side, sign in (("left", 1.0), ("right", -1.0)):
        plane.add(panel(f"{side}_wing", PANEL_AREA - AILERON_AREA, at=(-0.05, 0.45 * sign, 0.05),
                        incidence=WING_INCIDENCE))
        plane.add(panel(f"{side}_inner_wing", PANEL_AREA, at=(-0.05, 0.15 * sign, 0.05),
                        incidence=WING_INCIDENCE))
        control_surface(plane, f"{side}_aileron", hinge=(-0.05, 0.45 * sign, 0.05),
                        axis=(0.0, 1.0, 0.0), area=AILERON_AREA, incidence=WING_INCIDENCE)
    # the elevator is a flap at zero incidence beside the whole tail, not a piece carved out
    # of it at the tail's -0.2 rad: carved, full up elevator took its panel past Naca00xx's
    # 45 deg peak and kept 42 % of the LiftDrag plugin's linear control_joint_rad_to_cl (the
    # tail's force at full travel: 63 %, the nose held up only above ~10.5 m/s); here 72 %
    # (the tail's: 91 %, the nose held down to ~8.8 m/s, Gazebo's ~8.4), for 0.0084 m^2 more
    # tail area (3 % more pitch stiffness: the wing's dominates)
    plane.add(panel("tail", TAIL_AREA, at=(TAIL_X, 0.0, 0.0), incidence=TAIL_INCIDENCE))
    control_surface(plane, "elevator", hinge=(TAIL_X, 0.0, 0.0), axis=(0.0, 1.0, 0.0),
                    area=ELEVATOR_AREA)
    plane.add(panel("fin", FIN_AREA - RUDDER_AREA, at=(TAIL_X, 0.0, 0.05), vertical=True))
    control_surface(plane, "rudder", hinge=(TAIL_X, 0.0, 0.05), axis=(0.0, 0.0, 1.0),
                    area=RUDDER_AREA, vertical=True)
    plane.add(DragSurface.isotropic_quadratic("fuselage", area=0.02, drag_coefficient=0.4))
    # a clockwise propeller (seen from behind) pushes the body the other way: roll left (-x)
    plane.add(Thruster("propeller", transform=(0.3, 0.0, 0.0),
                       force_quadratic=(MAX_THRUST, 0.0, 0.0),
                       torque_quadratic=(-MOMENT_CONSTANT * MAX_THRUST, 0.0, 0.0),
                       spin_up_time=SPIN_UP_TIME, spin_down_time=SPIN_DOWN_TIME,
                       zero_thrust_speed=ZERO_THRUST_SPEED))


#: the lifting panels as (name, area, incidence rad, x of the aerodynamic centre), for the
#: closed forms: every horizontal surface at zero deflection
HORIZONTAL = ([(f"{s}_wing", PANEL_AREA - AILERON_AREA, WING_INCIDENCE, -0.05) for s in
               ("left", "right")]
              + [(f"{s}_inner_wing", PANEL_AREA, WING_INCIDENCE, -0.05) for s in ("left", "right")]
              + [(f"{s}_aileron_panel", AILERON_AREA, WING_INCIDENCE, -0.05) for s in
                 ("left", "right")]
              + [("tail", TAIL_AREA, TAIL_INCIDENCE, TAIL_X),
                 ("elevator_panel", ELEVATOR_AREA, 0.0, TAIL_X)])
WING_AREA = 4 * PANEL_AREA


def aero_coefficients(alpha: float) -> tuple[float, float]:
    """(sum CL S, sum CD S) of every horizontal surface at body angle of attack `alpha`, no
    deflection (m^2): the plane's lift and drag per unit dynamic pressure, fin aside."""
    lift = drag = 0.0
    for _, area, incidence, _ in HORIZONTAL:
        a = alpha + incidence
        lift += area * CL_MAX * math.sin(2 * a)
        drag += area * (CD_0 + INDUCED_K * math.sin(a) ** 2)
    return lift, drag + FIN_AREA * CD_0


def stall_speed() -> float:
    """The slowest level flight the wing allows: Naca00xx's lift peaks at CL_max (45 deg), so
    V_s = sqrt(2 m g / (rho S_wing CL_max))."""
    return math.sqrt(2 * TOTAL_MASS * G / (RHO * WING_AREA * CL_MAX))


def flight_angles(traj) -> dict[str, np.ndarray]:
    """Roll, pitch, heading, angle of attack and flight-path angle (rad), truth airspeed."""
    from manta.ir import quat_to_matrix
    roll, pitch, yaw, alpha = [], [], [], []
    for q, v in zip(traj["plane.attitude"], traj["plane.velocity"]):
        R = quat_to_matrix(q)
        wind = R.T @ (-v)
        alpha.append(math.atan2(wind[2], -wind[0]))
        pitch.append(math.asin(max(-1.0, min(1.0, R[2, 0]))))
        roll.append(math.atan2(R[2, 1], R[2, 2]))
        yaw.append(math.atan2(R[1, 0], R[0, 0]))
    v = traj["plane.velocity"]
    return {"roll": np.array(roll), "pitch": np.array(pitch), "yaw": np.array(yaw),
            "alpha": np.array(alpha),
            "gamma": np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1])),
            "speed": np.linalg.norm(v, axis=1)}


def launch(*, height: float, speed: float, pitch: float = 0.0) -> dict[str, tuple]:
    """The plane's state launched at `height` m and `speed` m/s, wings level, nose `pitch` rad
    up, flying east (for `Sim.reset(state)`)."""
    return {"plane.position": (0.0, 0.0, height), "plane.velocity": (speed, 0.0, 0.0),
            "plane.attitude": (math.cos(pitch / 2), 0.0, -math.sin(pitch / 2), 0.0)}


def main() -> None:
    from manta import Sim
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the plot")
    ap.add_argument("--duration", type=float, default=30.0, help="seconds to glide")
    args = ap.parse_args()
    sim = Sim(build(noise=False), dt=0.004)
    sim.reset(launch(height=100.0, speed=15.0))
    traj = sim.run(args.duration)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot(traj, out / "px4_plane.png", title="manta gazebo-classic_plane: motor-off glide")
    a = flight_angles(traj)
    print(f"trimmed glide: alpha {math.degrees(a['alpha'][-1]):.2f} deg, {a['speed'][-1]:.2f} "
          f"m/s, glide ratio {-1 / math.tan(a['gamma'][-1]):.2f}; stall speed "
          f"{stall_speed():.2f} m/s; plot {out / 'px4_plane.png'}")


def plot(traj, path: Path, *, title: str) -> None:
    """Altitude, airspeed, attitude and control surfaces against time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    a = flight_angles(traj)
    fig, ax = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    ax[0].plot(traj.t, traj["plane.position"][:, 2])
    ax[0].set_ylabel("altitude (m)")
    ax[1].plot(traj.t, a["speed"], label="truth")
    ax[1].plot(traj.t, traj["plane.airspeed.airspeed"], lw=0.6, label="airspeed sensor")
    ax[1].set_ylabel("airspeed (m/s)")
    ax[1].legend()
    for k in ("roll", "pitch", "alpha"):
        ax[2].plot(traj.t, np.degrees(a[k]), label=k)
    ax[2].set_ylabel("deg")
    ax[2].legend()
    for name in ("left_aileron", "right_aileron", "elevator", "rudder"):
        ax[3].plot(traj.t, np.degrees(traj[f"plane.{name}.angle"]), label=name)
    ax[3].set_ylabel("surface (deg, TE up)")
    ax[3].set_xlabel("t (s)")
    ax[3].legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
