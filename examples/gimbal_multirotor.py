"""A camera gimbal (pan-tilt) on a multirotor: a joint on a joint, coupled to the airframe.

The quadrotor of `examples/quadrotor.py` (PX4's none_iris) carries a two-axis gimbal 8 cm below
its centre: a `pan` RevoluteJoint about body z holding a yoke, and on it a `tilt` RevoluteJoint
about the yoke's y axis holding the camera (an IMU rides it, reading in the camera frame). Both
joints are saturating torque motors with a little friction. A PD loop per joint points the
camera; a PD attitude loop and an altitude loop (through the X mixer) hold the airframe, which
visibly yaws against every pan move: the gimbal motor's reaction.

Run it: `python examples/gimbal_multirotor.py` writes `out/gimbal_multirotor.png`.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from manta import Craft, GravityField, MagneticField, Sim, World
from manta.ir import quat_to_matrix
from manta.parts import IMU, Mass, RevoluteJoint, Thruster

import quadrotor as quad  # examples/quadrotor.py: the airframe constants

CAMERA_MASS, YOKE_MASS = 0.15, 0.05           # kg
GIMBAL_AT = (0.0, 0.0, -0.08)                 # m below the body centre
CAMERA_AT = (0.02, 0.0, 0.0)                  # m from the tilt axis, tilt frame
STALL = 0.15                                  # N m, both gimbal motors
TOTAL_MASS = quad.MASS + CAMERA_MASS + YOKE_MASS


def build(noise: bool = True) -> World:
    """The world: gravity, Earth's field and the quadrotor `quad` with its pan-tilt gimbal."""
    world = World()
    world.add(GravityField(g=(0.0, 0.0, -quad.G)))
    world.add(MagneticField(B=quad.EARTH_FIELD_ENU))
    craft = world.add(Craft("quad"))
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
    tilt = pan.add(RevoluteJoint("tilt", axis=(0, 1, 0), transform=(0.0, 0.0, -0.04),
                                 mode="saturating", stall_torque=STALL, damping=2e-4))
    tilt.add(Mass("camera", mass=CAMERA_MASS, moi=(1.5e-4, 1.2e-4, 1.5e-4),
                  transform=CAMERA_AT))
    tilt.add(IMU("cam_imu", transform=CAMERA_AT, gyro_noise_sigma=0.003 * s))
    return world


def gimbal_targets(t: float) -> tuple[float, float]:
    """(pan, tilt) set points, rad: look down 45 degrees, then sweep left and back."""
    tilt = math.radians(45.0) if t > 0.5 else 0.0
    pan = math.radians(90.0) if 3.0 < t < 7.0 else 0.0
    return pan, tilt


def mixer() -> np.ndarray:
    """Rotor thrusts f from [total thrust, roll, pitch, yaw torque]: the inverse X mixer."""
    A = np.array([[1.0, 1.0, 1.0, 1.0],
                  [y for _, _, y, _ in quad.ROTORS],
                  [-x for _, x, _, _ in quad.ROTORS],
                  [-spin * quad.KM for *_, spin in quad.ROTORS]])
    return np.linalg.inv(A)


def controller(sim: Sim):
    """Closed loop: attitude PD (level, yaw 0), altitude hold at 1 m, gimbal PD per joint."""
    mix = mixer()
    J = np.array(quad.INERTIA)

    def command(t: float, outputs) -> dict:
        x = sim.state
        q, w = x["quad.attitude"], x["quad.angular_velocity"]
        err = 2.0 * np.sign(q[0]) * q[1:]           # small-angle attitude error, body
        tau = J * (-36.0 * err - 12.0 * w)
        R = quat_to_matrix(q)
        z, vz = x["quad.position"][2], x["quad.velocity"][2]
        thrust = TOTAL_MASS * (quad.G + 4.0 * (1.0 - z) - 3.0 * vz) / max(R[2, 2], 0.5)
        f = np.clip(mix @ np.array([thrust, *tau]), 0.0, quad.MAX_THRUST)
        cmd = {f"quad.{name}.throttle": float(math.sqrt(fi / quad.MAX_THRUST))
               for (name, *_), fi in zip(quad.ROTORS, f)}
        pan_t, tilt_t = gimbal_targets(t)
        tilt = float(x["quad.tilt.angle"])
        # the camera sits 2 cm forward of the tilt axis: feed its weight's torque forward
        hold = {"pan": 0.0, "tilt": -CAMERA_MASS * quad.G * CAMERA_AT[0] * math.cos(tilt)}
        for joint, target, kp, kd in (("pan", pan_t, 0.5, 0.03), ("tilt", tilt_t, 0.5, 0.02)):
            e = target - float(x[f"quad.{joint}.angle"])
            cmd[f"quad.{joint}.torque_cmd"] = (kp * e - kd * float(x[f"quad.{joint}.rate"])
                                               + hold[joint])
        return cmd

    return command


def fly(duration: float = 10.0, *, noise: bool = True, seed: int = 1):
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
    ap.add_argument("--duration", type=float, default=10.0, help="seconds to simulate")
    args = ap.parse_args()
    traj = fly(args.duration)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot(traj, out / "gimbal_multirotor.png")
    pan, tilt = traj["quad.pan.angle"][-1], traj["quad.tilt.angle"][-1]
    print(f"final pan {math.degrees(pan):.1f} deg, tilt {math.degrees(tilt):.1f} deg, altitude "
          f"{traj['quad.position'][-1, 2]:.3f} m; plot {out / 'gimbal_multirotor.png'}")


def plot(traj, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = traj.t
    targets = np.array([gimbal_targets(ti) for ti in t])
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for i, joint in enumerate(("pan", "tilt")):
        ax[0, 0].plot(t, np.degrees(traj[f"quad.{joint}.angle"]), label=f"{joint}")
        ax[0, 0].plot(t, np.degrees(targets[:, i]), ":", c="k", lw=0.8)
    ax[0, 0].set(ylabel="gimbal angle (deg)", title="pan-tilt tracking (dotted: set points)")
    ax[0, 0].legend()
    ax[0, 1].plot(t, traj["quad.pan.torque"], label="pan motor")
    ax[0, 1].plot(t, traj["quad.tilt.torque"], label="tilt motor")
    ax[0, 1].axhline(STALL, ls=":", c="k", lw=0.8)
    ax[0, 1].axhline(-STALL, ls=":", c="k", lw=0.8)
    ax[0, 1].set(ylabel="applied torque (N m)", title="saturating motors (dotted: stall)")
    ax[0, 1].legend()
    ax[1, 0].plot(t, np.degrees(yaw_of(traj["quad.attitude"])))
    ax[1, 0].set(xlabel="t (s)", ylabel="airframe yaw (deg)",
                 title="the airframe yaws against every pan move")
    ax[1, 1].plot(t, traj["quad.cam_imu.gyro"], lw=0.6)
    ax[1, 1].set(xlabel="t (s)", ylabel="camera gyro (rad/s)", title="IMU on the camera (its frame)")
    fig.suptitle("manta: pan-tilt gimbal on a quadrotor")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
