"""A satellite with three reaction wheels doing an attitude slew.

A 50 kg bus with a lopsided inertia carries three wheels (RevoluteJoints about body x, y and z,
off the centre, saturating at 0.05 N m). A quaternion PD loop asks for a body torque; the
wheels are commanded the opposite torque, so the bus turns by trading angular momentum with the
wheels — nothing external acts, and the total angular momentum stays zero throughout (the
plot shows it at the level of round-off, from independent kinematics).

The slew: 60 degrees about the axis (1, 2, 2)/3, starting at rest.

Run it: `python examples/satellite_slew.py` writes `out/satellite_slew.png`.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from manta import Craft, Sim, World
from manta.ir import quat_mul, quat_to_matrix
from manta.parts import Mass, RevoluteJoint

BUS_MASS, BUS_MOI = 50.0, (4.0, 5.0, 6.0)    # kg, kg m^2
WHEEL_MASS = 0.8                             # kg
WHEEL_MOI = (0.006, 0.006, 0.012)            # kg m^2 in the wheel frame (spin axis z)
STALL = 0.05                                 # N m
#: (name, spin axis, mount point m); each rotor is symmetric about its spin axis (`_wheel_moi`).
WHEELS = (("wx", (1.0, 0.0, 0.0), (0.25, 0.0, 0.0)),
          ("wy", (0.0, 1.0, 0.0), (0.0, 0.25, 0.0)),
          ("wz", (0.0, 0.0, 1.0), (0.0, 0.0, 0.25)))
SLEW_AXIS = np.array([1.0, 2.0, 2.0]) / 3.0
SLEW_ANGLE = math.radians(60.0)
KP, KD = 0.25, 2.2                           # PD on the attitude error (per unit inertia ~5)


def _wheel_moi(axis) -> tuple[float, float, float]:
    """The wheel's diagonal inertia with its spin axis along `axis` (one of x, y, z)."""
    k = int(np.argmax(np.abs(axis)))
    moi = [WHEEL_MOI[0]] * 3
    moi[k] = WHEEL_MOI[2]
    return tuple(moi)


def build() -> World:
    """The world (no fields: deep space) and the satellite `sat`."""
    world = World()
    sat = world.add(Craft("sat"))
    sat.add(Mass("bus", mass=BUS_MASS, moi=BUS_MOI))
    for name, axis, at in WHEELS:
        j = sat.add(RevoluteJoint(name, axis=axis, transform=at, mode="saturating",
                                  stall_torque=STALL, damping=1e-5))
        j.add(Mass(f"{name}_rotor", mass=WHEEL_MASS, moi=_wheel_moi(axis)))
    return world


def target_attitude() -> np.ndarray:
    h = SLEW_ANGLE / 2
    return np.concatenate([[math.cos(h)], math.sin(h) * SLEW_AXIS])


def controller(sim: Sim):
    """Body-torque PD on the attitude error; each wheel gets minus its axis' share."""
    qt_conj = target_attitude() * np.array([1.0, -1.0, -1.0, -1.0])

    def command(t: float, outputs) -> dict:
        x = sim.state
        q_err = quat_mul(qt_conj, x["sat.attitude"])  # target -> body
        e = 2.0 * np.sign(q_err[0]) * q_err[1:]
        tau = -KP * e * np.array(BUS_MOI) / 5.0 - KD * x["sat.angular_velocity"]
        return {f"sat.{name}.torque_cmd": -float(np.dot(axis, tau)) for name, axis, _ in WHEELS}

    return command


def angular_momentum(traj) -> np.ndarray:
    """Total angular momentum about the (fixed) system centre of mass, world frame, per sample:
    bus and wheels as rigid bodies, the wheels adding their spin I_axial * rate."""
    masses = [(BUS_MASS, np.zeros(3), np.diag(BUS_MOI))] + [
        (WHEEL_MASS, np.asarray(at), np.diag(_wheel_moi(axis))) for _, axis, at in WHEELS]
    m_tot = sum(m for m, _, _ in masses)
    c = sum(m * r for m, r, _ in masses) / m_tot
    I_c = sum(I + m * ((r - c) @ (r - c) * np.eye(3) - np.outer(r - c, r - c))
              for m, r, I in masses)
    H = []
    for i, q in enumerate(traj["sat.attitude"]):
        w = traj["sat.angular_velocity"][i]
        h = I_c @ w + sum(WHEEL_MOI[2] * np.asarray(axis) * traj[f"sat.{name}.rate"][i]
                          for name, axis, _ in WHEELS)
        H.append(quat_to_matrix(q) @ h)
    return np.array(H)


def slew_error(traj) -> np.ndarray:
    qt_conj = target_attitude() * np.array([1.0, -1.0, -1.0, -1.0])
    return np.array([2 * math.acos(min(1.0, abs(quat_mul(qt_conj, q)[0])))
                     for q in traj["sat.attitude"]])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the plot")
    ap.add_argument("--duration", type=float, default=80.0, help="seconds to simulate")
    args = ap.parse_args()
    sim = Sim(build(), dt=0.01)
    traj = sim.run(args.duration, inputs=controller(sim))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot(traj, out / "satellite_slew.png")
    H = np.linalg.norm(angular_momentum(traj), axis=1)
    print(f"slew error {math.degrees(slew_error(traj)[-1]):.3f} deg after {args.duration:.0f} s; "
          f"max |H| {H.max():.2e} N m s; plot {out / 'satellite_slew.png'}")


def plot(traj, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = traj.t
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    ax[0, 0].plot(t, np.degrees(slew_error(traj)))
    ax[0, 0].set(ylabel="attitude error (deg)", title="60 deg slew about (1, 2, 2)/3")
    for name, _, _ in WHEELS:
        ax[0, 1].plot(t, traj[f"sat.{name}.rate"], label=name)
        ax[1, 0].plot(t, traj[f"sat.{name}.torque"], label=name)
    ax[0, 1].set(ylabel="wheel rate (rad/s)", title="wheels store the momentum")
    ax[0, 1].legend()
    ax[1, 0].axhline(STALL, ls=":", c="k", lw=0.8)
    ax[1, 0].axhline(-STALL, ls=":", c="k", lw=0.8)
    ax[1, 0].set(xlabel="t (s)", ylabel="wheel torque (N m)", title="applied (dotted: stall)")
    ax[1, 0].legend()
    ax[1, 1].semilogy(t, np.linalg.norm(angular_momentum(traj), axis=1) + 1e-18)
    ax[1, 1].set(xlabel="t (s)", ylabel="|H| (N m s)", title="total angular momentum (zero)")
    fig.suptitle("manta: three-reaction-wheel satellite slew")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
