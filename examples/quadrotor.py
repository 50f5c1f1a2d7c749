"""The example quadrotor: PX4's none_iris airframe as a manta craft.

Geometry and turning directions follow PX4's `10016_none_iris` (PX4 body FRD converted to manta's
FLU: y flips). Mass 1.5 kg, inertia (0.029125, 0.029125, 0.055225) kg m^2, 7 N maximum thrust
per rotor, thrust quadratic in the command (hover at about 0.725), rotor reaction torque
`KM * thrust` with KM = 0.016 m (a CCW rotor pushes the body clockwise). IMU, magnetometer and a
10 Hz GPS-like PositionSensor with realistic noise (PX4 refuses to arm on noise-free sensors).
`build(ground=True)` adds four landing legs (Colliders) 5 cm above a ground plane: the craft
still starts airborne at the origin, and with the motors off (PX4 booting, disarmed) it settles on
its legs instead of falling forever. PX4 SITL needs that: `examples/px4_quadrotor.py`.

It also says how to fly it (docs/models.md): `controller` climbs to 2 m and hovers, so
`manta run examples/quadrotor.py` shows that flight; `dispersions` (mass, rotor thrust, gyro
bias) and `metrics` (altitude error after 10 s, peak tilt, settling time) make
`manta campaign examples/quadrotor.py` a Monte Carlo of the same flight.

Run it: `python examples/quadrotor.py` climbs 2 m, hovers and writes `out/quadrotor.png`; its
`controller` runs in the tick there (`add_controller`), and from Python in `climb_and_hover`.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from manta import Craft, DensityField, GravityField, MagneticField, World
from manta.control import ops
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
    world = environment(ground=ground)
    add_quadrotor(world, "quad", noise=noise, legs=ground)
    return world


def environment(*, ground: bool) -> World:
    """Gravity, air and Earth's magnetic field; with `ground`, the ground plane at GROUND_Z."""
    world = World()
    world.add(GravityField(g=(0.0, 0.0, -G)))
    world.add(DensityField(rho=1.225))
    world.add(MagneticField(B=EARTH_FIELD_ENU))
    if ground:
        world.add(CollisionField(planes=[Plane(point=(0.0, 0.0, GROUND_Z),
                                               normal=(0.0, 0.0, 1.0))]))
    return world


def add_quadrotor(world: World, name: str, *, position=(0.0, 0.0, 0.0), noise: bool = True,
                  legs: bool = False) -> Craft:
    """The example quadrotor as craft `name` of `world`, at `position` (world ENU, m); with
    `legs`, four landing legs LEG_LENGTH below its origin."""
    quad = world.add(Craft(name, position=position))
    quad.add(Mass("body", mass=MASS, moi=INERTIA))
    s = 1.0 if noise else 0.0
    for rotor, x, y, spin in ROTORS:
        quad.add(Thruster(rotor, transform=(x, y, 0.0),
                          force_quadratic=(0.0, 0.0, MAX_THRUST),
                          torque_quadratic=(0.0, 0.0, -spin * KM * MAX_THRUST)))
    if legs:
        for i, (x, y) in enumerate(((0.15, 0.15), (0.15, -0.15), (-0.15, 0.15), (-0.15, -0.15))):
            quad.add(Collider(f"leg{i + 1}", transform=(x, y, -LEG_LENGTH), friction=20.0))
    quad.add(DragSurface.isotropic_quadratic("airframe", area=0.05, drag_coefficient=1.0))
    quad.add(IMU("imu", gyro_noise_sigma=0.003 * s, accel_noise_sigma=0.03 * s,
                 gyro_bias_sigma=1e-4 * s, accel_bias_sigma=1e-3 * s))
    quad.add(Magnetometer("mag", B_noise_sigma=1e-7 * s))
    quad.add(PositionSensor("gps", rate=10.0, position_noise_sigma=0.3 * s))
    return quad


def throttles(u: float) -> dict[str, float]:
    return {f"quad.{name}.throttle": u for name, *_ in ROTORS}


# -- how `manta run` and `manta campaign` fly it (the MODEL.py contract, docs/models.md) ------
TARGET_ALTITUDE = 2.0           # m, commanded from STEP_TIME on
STEP_TIME = 1.0                 # s
SETTLE_BAND = 0.1               # m: 5 % of the 2 m step


def _mixer() -> np.ndarray:
    """(4, 4) matrix from (total thrust, roll, pitch, yaw torque) to the rotors' thrusts."""
    rows = [[1.0, y, -x, -spin * KM] for _, x, y, spin in ROTORS]  # thrust i -> wrench
    return np.linalg.inv(np.array(rows).T)


MIXER = _mixer()

# The cascade's gains: (x, y, z) position and velocity -> acceleration (world frame), then
# (roll, pitch, yaw) angle and body rate -> angular acceleration. Python floats: the controller
# multiplies them with casadi symbols when it is traced.
POSITION_GAIN = (1.5, 1.5, 4.0)   # 1/s^2
VELOCITY_GAIN = (2.0, 2.0, 3.0)   # 1/s
ANGLE_GAIN = (64.0, 64.0, 9.0)    # 1/s^2
RATE_GAIN = (11.0, 11.0, 6.0)     # 1/s
TILT_LIMIT = 0.3                  # rad: the largest commanded roll or pitch
INERTIA_AXES = INERTIA            # kg m^2, (roll, pitch, yaw) axes
MIXER_ROWS = tuple(tuple(float(v) for v in row) for row in MIXER)  # rotor i: its thrust's row


def controller(t, outputs, state):
    """Climb to TARGET_ALTITUDE at STEP_TIME and hover there, holding x = y = 0 and yaw 0.

    A cascade of PD loops on the nominal airframe: position and velocity from `state` (a
    perfect position estimate), attitude from `state`, body rates from the IMU's gyro (so its
    bias shows in the flight). No integral action: a mass or thrust error leaves a steady
    altitude error, which the campaign's metrics measure.

    Written with `manta.control.ops` (componentwise, elementwise), so it is one function for
    both paths: traced into the tick (`add_controller`, `manta.control.traced`: the whole
    closed loop runs as compiled code) or called from Python on arrays, where every value may
    carry a leading batch axis (a campaign's chunk: one call steps every run of it) and a
    run's commands do not depend on how many runs share the call.
    """
    c = ops.component
    p, v = state["quad.position"], state["quad.velocity"]
    q, w = state["quad.attitude"], outputs["quad.imu.gyro"]
    z_ref = ops.where(t >= STEP_TIME, TARGET_ALTITUDE, 0.0)
    kp, kv = POSITION_GAIN, VELOCITY_GAIN
    ax = kp[0] * (0.0 - c(p, 0)) - kv[0] * c(v, 0)
    ay = kp[1] * (0.0 - c(p, 1)) - kv[1] * c(v, 1)
    az = kp[2] * (z_ref - c(p, 2)) - kv[2] * c(v, 2)
    roll, pitch, yaw, upright = _attitude(q)
    roll_ref = ops.clip(ay * (-1.0 / G), -TILT_LIMIT, TILT_LIMIT)
    pitch_ref = ops.clip(ax * (1.0 / G), -TILT_LIMIT, TILT_LIMIT)
    thrust = MASS * (G + az) / ops.maximum(upright, 0.5)
    error = (roll_ref - roll, pitch_ref - pitch, 0.0 - yaw)
    torque = [INERTIA_AXES[i] * (ANGLE_GAIN[i] * error[i] - RATE_GAIN[i] * c(w, i))
              for i in range(3)]
    out = {}
    for (name, *_), m in zip(ROTORS, MIXER_ROWS):
        rotor = thrust * m[0] + torque[0] * m[1] + torque[1] * m[2] + torque[2] * m[3]
        out[f"quad.{name}.throttle"] = ops.sqrt(ops.clip(rotor, 0.0, MAX_THRUST)
                                                * (1.0 / MAX_THRUST))
    return out


def _attitude(q):
    """Roll, pitch, yaw (rad, ZYX) of quaternions (w, x, y, z) ((..., 4) arrays or a symbol),
    and how upright the body is: the vertical component of its z axis, cos(roll) cos(pitch)."""
    c = ops.component
    w, x, y, z = c(q, 0), c(q, 1), c(q, 2), c(q, 3)
    upright = 1.0 - 2.0 * (x * x + y * y)
    return (ops.arctan2(2.0 * (w * x + y * z), upright),
            ops.arcsin(ops.clip(2.0 * (w * y - z * x), -1.0, 1.0)),
            ops.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)),
            upright)


def add_controller(world: World) -> World:
    """`controller` in the tick of `world` (of `build()`): a `FunctionController` on the quad,
    so `Sim(world, dt).run(duration)` flies the whole closed loop as compiled code (start it
    with `manta.control.start(sim)` for the Python loop's first command, noise included)."""
    from manta.control import FunctionController
    world.craft("quad").add(FunctionController("controller", controller))
    return world


def _rotor_thrust(sigma: float):
    """Each rotor's maximum thrust dispersed by a factor N(1, sigma), along its axis."""
    def draw(gen, runs):
        return np.outer(gen.normal(1.0, sigma, runs), (0.0, 0.0, MAX_THRUST))
    return draw


def dispersions() -> dict:
    """What a campaign varies: mass (3 %), each rotor's thrust (3 %), the gyro's bias."""
    from manta.campaign import normal
    out = {"quad.body.mass": normal(MASS, 0.03 * MASS),
           "quad.imu.gyro_bias": normal(np.zeros(3), np.full(3, 0.01))}
    out.update({f"quad.{name}.force_quadratic": _rotor_thrust(0.03) for name, *_ in ROTORS})
    return out


def altitude_error(traj):
    """Mean |altitude - target| from 10 s on (m); NaN for runs shorter than 10 s."""
    late = traj.t >= 10.0 - 1e-9
    err = np.abs(traj["quad.position"][..., 2] - TARGET_ALTITUDE)
    return err[..., late].mean(axis=-1) if late.any() else np.full(err.shape[:-1], np.nan)


def peak_tilt(traj):
    """Largest angle between the body's z axis and the vertical over the run (degrees)."""
    q = traj["quad.attitude"]
    cos_tilt = 1.0 - 2.0 * (q[..., 1] ** 2 + q[..., 2] ** 2)
    return np.degrees(np.arccos(np.clip(cos_tilt, -1.0, 1.0))).max(axis=-1)


def settling_time(traj):
    """Seconds from the step until the altitude stays within SETTLE_BAND of the target
    (NaN when it never settles in the run)."""
    outside = np.abs(traj["quad.position"][..., 2] - TARGET_ALTITUDE) > SETTLE_BAND
    outside = outside & (traj.t >= STEP_TIME)  # before the step the target is the start
    last = np.where(outside.any(axis=-1),
                    outside.shape[-1] - 1 - np.argmax(outside[..., ::-1], axis=-1), 0)
    settled = last < outside.shape[-1] - 1
    t_settle = traj.t[np.minimum(last + 1, len(traj.t) - 1)] - STEP_TIME
    return np.where(settled, t_settle, np.nan)


metrics = {"altitude_error_m": altitude_error, "peak_tilt_deg": peak_tilt,
           "settling_time_s": settling_time}
record = ["quad.position", "quad.attitude"]  # what the metrics read: a campaign keeps only these


def climb_and_hover(sim, duration: float = 8.0):
    """Fly `sim` (of `build()`) under `controller` for `duration` s, called from Python before
    every step (the Python path): climb 2 m and hover."""
    return sim.run(duration, inputs=lambda t, outputs: controller(t, outputs, sim.state))


def climb_and_hover_traced(sim, duration: float = 8.0):
    """Fly `sim` (of `add_controller(build())`: `controller` in its tick) for `duration` s,
    from `manta.control.start`: the same flight as `climb_and_hover`, without Python."""
    from manta.control import run_in_tick, start
    start(sim)
    return run_in_tick(sim, duration)


def main() -> None:
    from manta import Sim
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the plot")
    args = ap.parse_args()
    sim = Sim(add_controller(build()), dt=0.004, seed=1)
    traj = climb_and_hover_traced(sim)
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
