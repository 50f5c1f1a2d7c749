"""A glider: a Naca00xx wing, a horizontal tail and a fin, gliding down through still air.

A 1 kg model glider (body x forward, z up). The wing (0.25 m^2) sits 3 cm behind the centre
of mass; the tail (0.05 m^2) 0.7 m behind it is set 6 degrees leading-edge-down, so the
glider trims nose-up at a positive angle of attack and is statically stable in pitch (the
tail's lift behind the centre of mass restores it), and the fin weathervanes it into the wind.
Launched level at 15 m/s from 150 m, it pitches over into its trimmed glide (a phugoid that dies
out) and settles on a glide path whose slope is drag over lift at the trim angle of attack.

The airfoil model (Naca00xx): CL = CL_max sin(2 alpha), CD = CD_0 + induced_k sin^2(alpha),
lift perpendicular to the wind in the chord/normal plane, drag along it.

Run it: `python examples/glider.py` writes `out/glider.png`.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from manta import Craft, DensityField, GravityField, Sim, World
from manta.parts import DragSurface, IMU, Mass, Naca00xx

G, RHO = 9.81, 1.225
MASS = 1.0
TAIL_INCIDENCE = math.radians(6.0)        # leading edge down
LAUNCH_SPEED, LAUNCH_HEIGHT = 15.0, 150.0


def pitched_axes(angle: float) -> dict[str, tuple]:
    """Chord and normal of a surface turned by `angle` about body y (positive: leading edge
    down, i.e. it sees the flow at alpha - angle)."""
    c, s = math.cos(angle), math.sin(angle)
    return {"chord_axis": (c, 0.0, -s), "normal_axis": (s, 0.0, c)}


def build() -> World:
    """The world: gravity, air, and the glider `glider` launched level."""
    world = World()
    world.add(GravityField(g=(0.0, 0.0, -G)))
    world.add(DensityField(rho=RHO))
    glider = world.add(Craft("glider", position=(0.0, 0.0, LAUNCH_HEIGHT),
                             velocity=(LAUNCH_SPEED, 0.0, 0.0)))
    glider.add(Mass("body", mass=MASS, moi=(0.04, 0.06, 0.09)))
    glider.add(Naca00xx("wing", area=0.25, CL_max=1.2, CD_0=0.01, induced_k=0.1,
                        transform=(-0.03, 0.0, 0.0)))
    glider.add(Naca00xx("tail", area=0.05, CL_max=1.2, CD_0=0.01, induced_k=0.1,
                        transform=(-0.7, 0.0, 0.0), **pitched_axes(TAIL_INCIDENCE)))
    glider.add(Naca00xx("fin", area=0.03, CL_max=1.2, CD_0=0.01, induced_k=0.1,
                        normal_axis=(0.0, 1.0, 0.0), transform=(-0.7, 0.0, 0.08)))
    glider.add(DragSurface.isotropic_quadratic("fuselage", area=0.01, drag_coefficient=0.5))
    glider.add(IMU("imu"))
    return world


def flight_angles(traj) -> dict[str, np.ndarray]:
    """Angle of attack of the wing, pitch and flight-path angle (rad), airspeed (m/s)."""
    from manta.ir import quat_to_matrix
    alpha, pitch = [], []
    for q, v in zip(traj["glider.attitude"], traj["glider.velocity"]):
        R = quat_to_matrix(q)
        wind = R.T @ (-v)
        alpha.append(math.atan2(wind[2], -wind[0]))
        pitch.append(math.asin(max(-1.0, min(1.0, R[2, 0]))))
    v = traj["glider.velocity"]
    gamma = np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1]))
    return {"alpha": np.array(alpha), "pitch": np.array(pitch), "gamma": gamma,
            "speed": np.linalg.norm(v, axis=1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the plot")
    ap.add_argument("--duration", type=float, default=40.0, help="seconds to simulate")
    args = ap.parse_args()
    sim = Sim(build(), dt=0.005)
    traj = sim.run(args.duration)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot(traj, out / "glider.png")
    a = flight_angles(traj)
    late = traj.t >= traj.t[-1] / 2                   # the phugoid has mostly died out
    p = traj["glider.position"][late]
    ratio = np.linalg.norm(p[-1, :2] - p[0, :2]) / (p[0, 2] - p[-1, 2])
    print(f"trimmed glide: alpha {math.degrees(a['alpha'][-1]):.2f} deg, speed "
          f"{a['speed'][-1]:.2f} m/s, glide ratio {ratio:.2f} over the second half; plot "
          f"{out / 'glider.png'}")


def plot(traj, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    p = traj["glider.position"]
    a = flight_angles(traj)
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    ax[0, 0].plot(p[:, 0], p[:, 2])
    ax[0, 0].set(xlabel="distance (m)", ylabel="height (m)", title="flight path")
    ax[0, 1].plot(traj.t, a["speed"])
    ax[0, 1].set(xlabel="t (s)", ylabel="airspeed (m/s)", title="phugoid dies out")
    for k, lab in (("alpha", "angle of attack"), ("pitch", "pitch"), ("gamma", "flight path")):
        ax[1, 0].plot(traj.t, np.degrees(a[k]), label=lab)
    ax[1, 0].set(xlabel="t (s)", ylabel="deg", title="angles")
    ax[1, 0].legend()
    alphas = np.radians(np.linspace(-180, 180, 361))
    wing = Naca00xx("curve", CL_max=1.2, CD_0=0.01, induced_k=0.1)
    cl, cd = wing.coefficients(alphas)
    ax[1, 1].plot(np.degrees(alphas), cl, label="CL")
    ax[1, 1].plot(np.degrees(alphas), cd, label="CD")
    ax[1, 1].axvline(math.degrees(a["alpha"][-1]), ls=":", c="k", label="trim")
    ax[1, 1].set(xlabel="alpha (deg)", title="Naca00xx curves")
    ax[1, 1].legend()
    fig.suptitle("manta glider: Naca00xx wing, tail and fin")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
