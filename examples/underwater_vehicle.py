"""An underwater vehicle: buoyancy, hydrodynamic drag, thrusters, a DVL and an IMU.

A 20 kg torpedo-shaped hull (body x forward), 0.2 % positively buoyant with its buoy 5 cm above
the centre of mass (it rights itself), in sea water (1025 kg/m^3) below a free surface at z = 0
and a 0.3 m/s current along +y. Drag is quadratic and directional (slender body: small frontal
area), split fore and aft so the hull is also damped in pitch and yaw. Two stern thrusters push
and steer differentially; a vertical thruster holds depth.

The mission: dive from 2 m to 10 m depth, cruise, then turn to port. The DVL reads the
velocity over the seafloor in the body frame (the current shows as sideslip), at 5 Hz.

Run it: `python examples/underwater_vehicle.py` writes `out/underwater_vehicle.png`.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from manta import Craft, DensityField, FlowField, GravityField, Sim, World
from manta.parts import DVL, IMU, DragSurface, Mass, PointBuoy, Thruster

G = 9.81
RHO_SEA = 1025.0
MASS = 20.0                                   # kg
INERTIA = (0.3, 1.6, 1.6)                     # kg m^2 (slender along x)
VOLUME = MASS * 1.002 / RHO_SEA               # m^3: 0.2 % positively buoyant
CURRENT = (0.0, 0.3, 0.0)                     # m/s, world ENU
MAX_PUSH = 30.0                               # N per stern thruster at throttle 1
MAX_LIFT = 20.0                               # N, vertical thruster
START_DEPTH, TARGET_DEPTH = 2.0, 10.0


def build(noise: bool = True) -> World:
    """The world: gravity, sea water under a free surface, a current, and the vehicle `auv`."""
    world = World()
    world.add(GravityField(g=(0.0, 0.0, -G)))
    world.add(DensityField(rho=RHO_SEA, surface=0.0, rho_above=1.225, thickness=0.05))
    world.add(FlowField(velocity=CURRENT))
    auv = world.add(Craft("auv", position=(0.0, 0.0, -START_DEPTH)))
    auv.add(Mass("hull", mass=MASS, moi=INERTIA))
    auv.add(PointBuoy("buoy", volume=VOLUME, transform=(0.0, 0.0, 0.05)))
    for name, x in (("drag_fore", 0.5), ("drag_aft", -0.5)):
        auv.add(DragSurface.directional_quadratic(name, areas=(0.015, 0.15, 0.15),
                                                  drag_coefficient=1.0, transform=(x, 0, 0)))
    auv.add(Thruster("port", force=(MAX_PUSH, 0.0, 0.0), transform=(-0.6, 0.15, 0.0)))
    auv.add(Thruster("stbd", force=(MAX_PUSH, 0.0, 0.0), transform=(-0.6, -0.15, 0.0)))
    auv.add(Thruster("vert", force=(0.0, 0.0, MAX_LIFT)))
    s = 1.0 if noise else 0.0
    auv.add(DVL("dvl", velocity_noise_sigma=0.005 * s, rate=5.0, transform=(0.3, 0.0, -0.1)))
    auv.add(IMU("imu", gyro_noise_sigma=0.002 * s, accel_noise_sigma=0.02 * s))
    return world


def mission(sim: Sim, duration: float = 60.0):
    """Depth hold (PD on the true depth), cruise at 60 % thrust, turn to port after 35 s."""
    def command(t, outputs):
        x = sim.state
        z, vz = x["auv.position"][2], x["auv.velocity"][2]
        target = -START_DEPTH if t < 2.0 else -TARGET_DEPTH
        lift = 25.0 * (target - z) - 40.0 * vz
        push = 0.6 if t > 5.0 else 0.0
        turn = 0.15 if t > 35.0 else 0.0
        return {"auv.vert.throttle": float(np.clip(lift / MAX_LIFT, -1.0, 1.0)),
                "auv.port.throttle": push - turn, "auv.stbd.throttle": push + turn}

    return sim.run(duration, inputs=command)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the plot")
    ap.add_argument("--duration", type=float, default=60.0, help="seconds to simulate")
    args = ap.parse_args()
    sim = Sim(build(), dt=0.01, seed=1)
    traj = mission(sim, args.duration)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot(traj, out / "underwater_vehicle.png")
    p, v = traj["auv.position"][-1], traj["auv.dvl.velocity"][-1]
    print(f"final depth {-p[2]:.2f} m (target {TARGET_DEPTH} m); DVL body velocity "
          f"({v[0]:.2f}, {v[1]:.2f}, {v[2]:.2f}) m/s; plot {out / 'underwater_vehicle.png'}")


def body_velocity(traj) -> np.ndarray:
    from manta.ir import quat_to_matrix
    return np.array([quat_to_matrix(q).T @ v
                     for q, v in zip(traj["auv.attitude"], traj["auv.velocity"])])


def plot(traj, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    p = traj["auv.position"]
    ax[0, 0].plot(traj.t, -p[:, 2])
    ax[0, 0].axhline(TARGET_DEPTH, ls=":", c="k")
    ax[0, 0].invert_yaxis()
    ax[0, 0].set(xlabel="t (s)", ylabel="depth (m)", title="depth hold")
    ax[0, 1].plot(p[:, 0], p[:, 1])
    ax[0, 1].set(xlabel="east (m)", ylabel="north (m)", title="track (current 0.3 m/s north)")
    ax[0, 1].axis("equal")
    vb = body_velocity(traj)
    for i, lab in enumerate("xyz"):
        ax[1, 0].plot(traj.t, traj["auv.dvl.velocity"][:, i], ".", ms=1.5, label=f"DVL {lab}")
        ax[1, 0].plot(traj.t, vb[:, i], lw=0.8, label=f"truth {lab} (origin)")
    ax[1, 0].set(xlabel="t (s)", ylabel="body velocity (m/s)", title="DVL, 5 Hz, held")
    ax[1, 0].legend(fontsize=7, ncol=2)
    ax[1, 1].plot(traj.t, traj["auv.imu.gyro"], lw=0.6)
    ax[1, 1].set(xlabel="t (s)", ylabel="gyro (rad/s)", title="IMU body rates")
    fig.suptitle("manta underwater vehicle: buoyancy, drag, DVL, IMU")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
