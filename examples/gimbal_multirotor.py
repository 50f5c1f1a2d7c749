"""A camera gimbal (pan-tilt) on a multirotor: a joint on a joint, coupled to the airframe.

The quadrotor of `examples/quadrotor.py` (PX4's none_iris) carries a two-axis gimbal 8 cm below
its centre: a `pan` RevoluteJoint about body z holding a yoke, and on it a `tilt` RevoluteJoint
about the yoke's y axis holding the camera: a Mass, a CentroidCamera (optical axis +x of its
frame) and an IMU, all in the camera frame. Both joints are saturating torque motors with a
little friction. The quadrotor hovers at 2 m (PD attitude and altitude loops through the X
mixer, holding its spot) while a ground rover (an OpticalSource driven round a 3 m circle by a
TrajectoryEndpoint) circles it; a PD loop per joint points the camera at the rover, so the
rover's centroid stays near the image centre. The airframe yaws against the pan motor: the
reaction torque of the gimbal.

Run it: `python examples/gimbal_multirotor.py` writes `out/gimbal_multirotor.png`.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from manta import Craft, GravityField, MagneticField, Sim, World
from manta.fields import OpticalField
from manta.ir import Vec3, WorldFrame, quat_to_matrix
from manta.parts import (IMU, CentroidCamera, Mass, OpticalSource, RevoluteJoint, Thruster,
                         TrajectoryEndpoint, TrajectorySample)

import quadrotor as quad  # examples/quadrotor.py: the airframe constants

CAMERA_MASS, YOKE_MASS = 0.15, 0.05           # kg
GIMBAL_AT = (0.0, 0.0, -0.08)                 # m below the body centre
CAMERA_AT = (0.02, 0.0, 0.0)                  # m from the tilt axis, tilt frame
STALL = 0.15                                  # N m, both gimbal motors
TILT_AT = (0.0, 0.0, -0.04)                   # m below the pan joint
TILT_AXIS_AT = (0.0, 0.0, -0.12)              # the tilt joint's origin, body frame
TOTAL_MASS = quad.MASS + CAMERA_MASS + YOKE_MASS
ALTITUDE = 2.0                                # m
ROVER_RADIUS, ROVER_PERIOD = 3.0, 12.0        # m, s: the rover's circle round the origin
IMAGE = (640.0, 480.0)                        # px


def rover_path(t):
    """The rover's reference: anticlockwise round the circle, on the ground (t symbolic)."""
    w = 2 * math.pi / ROVER_PERIOD
    c, s = (t * w).cos(), (t * w).sin()
    R, V = ROVER_RADIUS, Vec3[WorldFrame]
    return TrajectorySample(position=V([R * c, R * s, 0.0]),
                            velocity=V([-R * w * s, R * w * c, 0.0]),
                            acceleration=V([-R * w * w * c, -R * w * w * s, 0.0]))


def build(noise: bool = True, rover: bool = True) -> World:
    """The world: gravity, Earth's field, the quadrotor `quad` with its pan-tilt gimbal and
    (with `rover`) the ground rover `rover` its camera watches."""
    world = World()
    world.add(GravityField(g=(0.0, 0.0, -quad.G)))
    world.add(MagneticField(B=quad.EARTH_FIELD_ENU))
    world.add(OpticalField())
    if rover:
        car = world.add(Craft("rover", position=(ROVER_RADIUS, 0.0, 0.0)))
        car.add(Mass("chassis", mass=1.0, moi=(0.05, 0.05, 0.05)))
        car.add(TrajectoryEndpoint("drive", trajectory=rover_path, mass=1.0, kp_pos=40.0,
                                   kd_pos=12.6))
        car.add(OpticalSource("shape", semi_axes=(0.3, 0.2, 0.15), label=1))
    craft = world.add(Craft("quad", position=(0.0, 0.0, ALTITUDE)))
    craft.add(Mass("body", mass=quad.MASS, moi=quad.INERTIA))
    for name, x, y, spin in quad.ROTORS:
        craft.add(Thruster(name, transform=(x, y, 0.0),
                           force_quadratic=(0.0, 0.0, quad.MAX_THRUST),
                           torque_quadratic=(0.0, 0.0, -spin * quad.KM * quad.MAX_THRUST)))
    s = 1.0 if noise else 0.0
    craft.add(IMU("imu", gyro_noise_sigma=0.003 * s, accel_noise_sigma=0.03 * s))
    pan = craft.add(RevoluteJoint("pan", axis=(0, 0, 1), transform=GIMBAL_AT,
                                  mode="saturating", stall_torque=STALL, damping=2e-4))
    pan.add(Mass("yoke", mass=YOKE_MASS, moi=(4e-5, 4e-5, 6e-5), transform=(0.0, 0.0, -0.02)))
    tilt = pan.add(RevoluteJoint("tilt", axis=(0, 1, 0), transform=TILT_AT,
                                 mode="saturating", stall_torque=STALL, damping=2e-4))
    tilt.add(Mass("camera", mass=CAMERA_MASS, moi=(1.5e-4, 1.2e-4, 1.5e-4),
                  transform=CAMERA_AT))
    tilt.add(IMU("cam_imu", transform=CAMERA_AT, gyro_noise_sigma=0.003 * s))
    tilt.add(CentroidCamera("cam", width=IMAGE[0], height=IMAGE[1], hfov_deg=60.0,
                            transform=CAMERA_AT, pixel_sigma=0.5 * s))
    return world


def gimbal_targets(state: dict) -> tuple[float, float]:
    """(pan, tilt) set points, rad, that point the camera at the rover: its bearing from the
    tilt axis in the body frame (positive tilt looks down)."""
    R = quat_to_matrix(state["quad.attitude"])
    d = R.T @ (state["rover.position"] - state["quad.position"]) - np.array(TILT_AXIS_AT)
    return math.atan2(d[1], d[0]), math.atan2(-d[2], math.hypot(d[0], d[1]))


def unwrap_near(angle: float, ref: float) -> float:
    """`angle` plus the whole turns that bring it nearest `ref` (the pan motor turns freely)."""
    return ref + math.remainder(angle - ref, 2 * math.pi)


def mixer() -> np.ndarray:
    """Rotor thrusts f from [total thrust, roll, pitch, yaw torque]: the inverse X mixer."""
    A = np.array([[1.0, 1.0, 1.0, 1.0],
                  [y for _, _, y, _ in quad.ROTORS],
                  [-x for _, x, _, _ in quad.ROTORS],
                  [-spin * quad.KM for *_, spin in quad.ROTORS]])
    return np.linalg.inv(A)


def controller(sim: Sim):
    """Closed loop: position hold over the origin through a PD attitude loop (yaw 0), altitude
    hold, and a PD loop per gimbal joint pointing the camera at the rover."""
    mix = mixer()
    J = np.array(quad.INERTIA)
    last: dict[str, float] = {}

    def command(t: float, outputs) -> dict:
        x = sim.state
        q, w = x["quad.attitude"], x["quad.angular_velocity"]
        # hold the spot above the origin: lean (roll, pitch) towards the wanted acceleration
        a = -1.0 * x["quad.position"][:2] - 1.6 * x["quad.velocity"][:2]
        lean = np.clip([-a[1] / quad.G, a[0] / quad.G, 0.0], -0.2, 0.2)
        err = 2.0 * np.sign(q[0]) * q[1:] - lean     # small-angle attitude error, body
        tau = J * (-36.0 * err - 12.0 * w)
        R = quat_to_matrix(q)
        z, vz = x["quad.position"][2], x["quad.velocity"][2]
        thrust = TOTAL_MASS * (quad.G + 4.0 * (ALTITUDE - z) - 3.0 * vz) / max(R[2, 2], 0.5)
        f = np.clip(mix @ np.array([thrust, *tau]), 0.0, quad.MAX_THRUST)
        cmd = {f"quad.{name}.throttle": float(math.sqrt(fi / quad.MAX_THRUST))
               for (name, *_), fi in zip(quad.ROTORS, f)}
        pan_t, tilt_t = gimbal_targets(x)
        pan_t = unwrap_near(pan_t, float(x["quad.pan.angle"]))
        tilt = float(x["quad.tilt.angle"])
        # the camera sits 2 cm forward of the tilt axis: feed its weight's torque forward
        hold = {"pan": 0.0, "tilt": -CAMERA_MASS * quad.G * CAMERA_AT[0] * math.cos(tilt)}
        for joint, target, kp, kd in (("pan", pan_t, 0.5, 0.03), ("tilt", tilt_t, 0.5, 0.02)):
            # the set point's rate (a difference over one tick) damps the error, not the motion
            rate_t = (target - last.get(joint, target)) / sim.dt
            last[joint] = target
            e = target - float(x[f"quad.{joint}.angle"])
            cmd[f"quad.{joint}.torque_cmd"] = (kp * e + kd * (rate_t - float(x[f"quad.{joint}.rate"]))
                                               + hold[joint])
        return cmd

    return command


def fly(duration: float = 16.0, *, noise: bool = True, seed: int = 1):
    sim = Sim(build(noise), dt=0.002, seed=seed)
    sim.reset({f"quad.{n}.throttle": math.sqrt(TOTAL_MASS * quad.G / (4 * quad.MAX_THRUST))
               for n, *_ in quad.ROTORS})
    return sim.run(duration, inputs=controller(sim))


def yaw_of(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q.T
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the plot")
    ap.add_argument("--duration", type=float, default=16.0, help="seconds to simulate")
    args = ap.parse_args()
    traj = fly(args.duration)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot(traj, out / "gimbal_multirotor.png")
    late = traj.t > 4.0
    off = np.hypot(traj["quad.cam.rover_shape_u"] - IMAGE[0] / 2,
                   traj["quad.cam.rover_shape_v"] - IMAGE[1] / 2)[late]
    print(f"rover centroid within {off.max():.1f} px of the image centre after 4 s "
          f"(median {np.median(off):.1f} px); pan turned {math.degrees(traj['quad.pan.angle'][-1]):.0f}"
          f" deg; plot {out / 'gimbal_multirotor.png'}")


def plot(traj, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = traj.t
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    for joint in ("pan", "tilt"):
        ax[0, 0].plot(t, np.degrees(traj[f"quad.{joint}.angle"]), label=joint)
    ax[0, 0].set(xlabel="t (s)", ylabel="gimbal angle (deg)",
                 title="pan follows the rover round, tilt looks down")
    ax[0, 0].legend()
    ax[0, 1].plot(t, traj["quad.pan.torque"], label="pan motor")
    ax[0, 1].plot(t, traj["quad.tilt.torque"], label="tilt motor")
    ax[0, 1].axhline(STALL, ls=":", c="k", lw=0.8)
    ax[0, 1].axhline(-STALL, ls=":", c="k", lw=0.8)
    ax[0, 1].set(xlabel="t (s)", ylabel="applied torque (N m)",
                 title="saturating motors (dotted: stall)")
    ax[0, 1].legend()
    ax[1, 0].plot(t, np.degrees(yaw_of(traj["quad.attitude"])))
    ax[1, 0].set(xlabel="t (s)", ylabel="airframe yaw (deg)",
                 title="the airframe yaws against the pan motor")
    seen = traj["quad.cam.rover_shape_vis"] > 0.5
    ax[1, 1].scatter(traj["quad.cam.rover_shape_u"][seen], traj["quad.cam.rover_shape_v"][seen],
                     c=t[seen], s=2, cmap="viridis")
    ax[1, 1].plot(IMAGE[0] / 2, IMAGE[1] / 2, "k+", ms=12)
    ax[1, 1].set(xlim=(0, IMAGE[0]), ylim=(IMAGE[1], 0), xlabel="u (px)", ylabel="v (px)",
                 title="rover centroid in the gimbal camera (colour: time)")
    ax[1, 1].set_aspect("equal")
    fig.suptitle("manta: pan-tilt gimbal on a quadrotor")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
