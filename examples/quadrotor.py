"""The example quadrotor: PX4's none_iris airframe as a manta craft.

Geometry and turning directions follow PX4's `10016_none_iris` (PX4 body FRD converted to manta's
FLU: y flips). Mass 1.5 kg, inertia (0.029125, 0.029125, 0.055225) kg m^2, 7 N maximum thrust
per rotor, thrust quadratic in the command (hover at about 0.725), rotor reaction torque
`KM * thrust` with KM = 0.016 m (a CCW rotor pushes the body clockwise). IMU, magnetometer and a
10 Hz GPS-like PositionSensor with realistic noise (PX4 refuses to arm on noise-free sensors).
`build(ground=True)` adds four landing legs (Colliders) 5 cm above a ground plane: the craft
still starts airborne at the origin, and with the motors off (PX4 booting, disarmed) it settles on
its legs instead of falling forever. PX4 SITL needs that: `examples/px4_quadrotor.py`.

Run it: `python examples/quadrotor.py` hovers, climbs 2 m and writes `out/quadrotor.png`.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from manta import Craft, DensityField, GravityField, MagneticField, World
from manta.fields import CollisionField, Plane
from manta.parts import IMU, Collider, DragSurface, Magnetometer, Mass, PositionSensor, Thruster

MASS = 1.5                      # kg
INERTIA = (0.029125, 0.029125, 0.055225)   # kg m^2
MAX_THRUST = 7.0                # N per rotor at throttle 1
KM = 0.016                      # m: reaction torque per newton of thrust
G = 9.81

#: (name, x, y) in FLU metres, and spin seen from above (+1 CCW) - PX4 motor order 1..4.
ROTORS = (("m1", 0.1515, -0.245, +1), ("m2", -0.1515, 0.1875, +1),
          ("m3", 0.1515, 0.245, -1), ("m4", -0.1515, -0.1875, -1))

LEG_LENGTH = 0.10               # m below the craft origin
GROUND_Z = -0.15                # m: 5 cm below the legs, so the start is airborne and exact

#: Earth's field at PX4's default home (0.215, 0.008, 0.427) gauss NED, as ENU tesla.
EARTH_FIELD_ENU = (0.008e-4, 0.215e-4, -0.427e-4)


def hover_throttle() -> float:
    """Throttle at which the four rotors carry the craft's weight."""
    return math.sqrt(MASS * G / (4 * MAX_THRUST))


def build(noise: bool = True, ground: bool = False) -> World:
    """The world: gravity, air, Earth's magnetic field and the quadrotor `quad`; with `ground`,
    a ground plane and four landing legs."""
    world = World()
    world.add(GravityField(g=(0.0, 0.0, -G)))
    world.add(DensityField(rho=1.225))
    world.add(MagneticField(B=EARTH_FIELD_ENU))
    quad = world.add(Craft("quad"))
    quad.add(Mass("body", mass=MASS, moi=INERTIA))
    s = 1.0 if noise else 0.0
    for name, x, y, spin in ROTORS:
        quad.add(Thruster(name, transform=(x, y, 0.0),
                          force_quadratic=(0.0, 0.0, MAX_THRUST),
                          torque_quadratic=(0.0, 0.0, -spin * KM * MAX_THRUST)))
    if ground:
        world.add(CollisionField(planes=[Plane(point=(0.0, 0.0, GROUND_Z),
                                               normal=(0.0, 0.0, 1.0))]))
        for i, (x, y) in enumerate(((0.15, 0.15), (0.15, -0.15), (-0.15, 0.15), (-0.15, -0.15))):
            quad.add(Collider(f"leg{i + 1}", transform=(x, y, -LEG_LENGTH), friction=20.0))
    quad.add(DragSurface.isotropic_quadratic("airframe", area=0.05, drag_coefficient=1.0))
    quad.add(IMU("imu", gyro_noise_sigma=0.003 * s, accel_noise_sigma=0.03 * s,
                 gyro_bias_sigma=1e-4 * s, accel_bias_sigma=1e-3 * s))
    quad.add(Magnetometer("mag", B_noise_sigma=1e-7 * s))
    quad.add(PositionSensor("gps", rate=10.0, position_noise_sigma=0.3 * s))
    return world


def throttles(u: float) -> dict[str, float]:
    return {f"quad.{name}.throttle": u for name, *_ in ROTORS}


def climb_and_hover(sim, duration: float = 8.0):
    """A gentle climb (2 m) then hover, by a small altitude loop around the hover throttle."""
    u0 = hover_throttle()

    def command(t, outputs):
        z = sim.state["quad.position"][2]
        vz = sim.state["quad.velocity"][2]
        target = 2.0 if t > 1.0 else 0.0
        thrust = MASS * (G + 4.0 * (target - z) - 3.0 * vz)
        u = math.sqrt(max(thrust, 0.0) / (4 * MAX_THRUST))
        return throttles(min(max(u, 0.0), 1.0) if t > 0.0 else u0)

    return sim.run(duration, inputs=command)


def main() -> None:
    from manta import Sim
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the plot")
    args = ap.parse_args()
    sim = Sim(build(), dt=0.004, seed=1)
    traj = climb_and_hover(sim)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot(traj, out / "quadrotor.png")
    z = traj["quad.position"][-1, 2]
    print(f"hover throttle {hover_throttle():.4f}; final altitude {z:.3f} m; plot {out / 'quadrotor.png'}")


def plot(traj, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    ax[0].plot(traj.t, traj["quad.position"][:, 2], label="truth z")
    ax[0].plot(traj.t, traj["quad.gps.position"][:, 2], ".", ms=2, label="GPS z (10 Hz, held)")
    ax[0].set_ylabel("altitude (m)")
    ax[0].legend()
    ax[1].plot(traj.t, traj["quad.imu.accel"])
    ax[1].set_ylabel("IMU specific force (m/s^2, FLU)")
    ax[2].plot(traj.t, traj["quad.m1.throttle"])
    ax[2].set_ylabel("throttle")
    ax[2].set_xlabel("t (s)")
    fig.suptitle("manta quadrotor: climb and hover")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
