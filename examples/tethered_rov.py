"""A tethered ROV under a surface buoy: a Tether coupling two crafts through the water.

The buoy floats at the free surface (a PointBuoy in the DensityField's surface layer, its
ballast below the float so it stays upright) and carries the tether's top end on its keel. The
ROV, a touch heavy in the water with its float above its centre of mass, hangs on the other
end from an eye on its back. It dives to 8 m, then drives away at half thrust: once the 12 m
line comes taut it holds the ROV back and drags the buoy along the surface. The tether only
pulls (taut-only, smooth), with equal and opposite forces at the two eyes; a 0.2 m/s current
sets both drifting.

Run it: `python examples/tethered_rov.py` writes `out/tethered_rov.png`.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from manta import Craft, DensityField, FlowField, GravityField, Sim, Tether, World
from manta.ir import quat_to_matrix
from manta.parts import IMU, DragSurface, Mass, PointBuoy, TetherEndpoint, Thruster

G, RHO = 9.81, 1025.0
CURRENT = (0.0, 0.2, 0.0)                      # m/s, world ENU
BUOY_MASS, BUOY_VOLUME = 8.0, 0.03             # kg, m^3 (floats with ~22 kg to spare)
ROV_MASS = 15.0
ROV_VOLUME = ROV_MASS * 0.995 / RHO            # 0.5 % heavy
KEEL, EYE = (0.0, 0.0, -0.5), (0.0, 0.0, 0.2)  # tether ends, each craft's frame
LENGTH, STIFFNESS, DAMPING = 12.0, 3000.0, 150.0
DEPTH = 8.0
MAX_PUSH, MAX_LIFT = 40.0, 30.0                # N


def build(noise: bool = True) -> World:
    """The world: gravity, sea water under a surface at z = 0, a current, `buoy`, `rov` and
    the tether between them. Returned with the tether reachable as `world.couplings[0]`."""
    world = World()
    world.add(GravityField(g=(0.0, 0.0, -G)))
    world.add(DensityField(rho=RHO, surface=0.0, rho_above=1.225, thickness=0.05))
    world.add(FlowField(velocity=CURRENT))
    buoy = world.add(Craft("buoy", position=(0.0, 0.0, 0.02)))
    buoy.add(Mass("hull", mass=BUOY_MASS, moi=(0.6, 0.6, 0.5), transform=(0.0, 0.0, -0.3)))
    buoy.add(PointBuoy("float", volume=BUOY_VOLUME))
    buoy.add(DragSurface("heave", force=(-0.05, -0.05, -0.2), transform=(0.0, 0.0, -0.2)))
    keel = buoy.add(TetherEndpoint("keel", transform=KEEL))
    rov = world.add(Craft("rov", position=(0.0, 0.0, -2.0)))
    rov.add(Mass("hull", mass=ROV_MASS, moi=(0.4, 0.6, 0.6)))
    rov.add(PointBuoy("float", volume=ROV_VOLUME, transform=(0.0, 0.0, 0.1)))
    # drag split fore and aft (and above and below), so it damps the turning too
    for name, at in (("fore", (0.3, 0.0, 0.0)), ("aft", (-0.3, 0.0, 0.0))):
        rov.add(DragSurface.directional_quadratic(name, areas=(0.05, 0.1, 0.12),
                                                  drag_coefficient=1.0, transform=at))
    for name, at in (("top", (0.0, 0.0, 0.2)), ("keel", (0.0, 0.0, -0.2))):
        rov.add(DragSurface(name, force=(-0.01, -0.01, -0.01), transform=at))
    rov.add(Thruster("push", force=(MAX_PUSH, 0.0, 0.0), transform=(-0.3, 0.0, 0.0)))
    rov.add(Thruster("lift", force=(0.0, 0.0, MAX_LIFT)))
    s = 1.0 if noise else 0.0
    rov.add(IMU("imu", gyro_noise_sigma=0.002 * s, accel_noise_sigma=0.02 * s))
    eye = rov.add(TetherEndpoint("eye", transform=EYE))
    world.add(Tether(keel, eye, length=LENGTH, stiffness=STIFFNESS, damping=DAMPING,
                     smoothing=0.01))
    return world


def mission(sim: Sim, duration: float = 60.0):
    """Depth hold at 8 m (PD on the true depth); half thrust ahead after 15 s."""
    def command(t: float, outputs) -> dict:
        x = sim.state
        z, vz = x["rov.position"][2], x["rov.velocity"][2]
        lift = 60.0 * (-DEPTH - z) - 60.0 * vz
        return {"rov.lift.throttle": float(np.clip(lift / MAX_LIFT, -1.0, 1.0)),
                "rov.push.throttle": 0.5 if t > 15.0 else 0.0}

    return sim.run(duration, inputs=command)


def end_states(traj, craft: str, r) -> tuple[np.ndarray, np.ndarray]:
    """World position and velocity of a point fixed on a craft, per sample."""
    R = np.array([quat_to_matrix(q) for q in traj[f"{craft}.attitude"]])
    r = np.asarray(r, dtype=float)
    w = traj[f"{craft}.angular_velocity"]
    return (traj[f"{craft}.position"] + R @ r,
            traj[f"{craft}.velocity"] + np.einsum("nij,nj->ni", R, np.cross(w, r)))


def tension(traj, tether: Tether) -> np.ndarray:
    pa, va = end_states(traj, "buoy", KEEL)
    pb, vb = end_states(traj, "rov", EYE)
    return np.array([tether.tension_between(*s) for s in zip(pa, pb, va, vb)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the plot")
    ap.add_argument("--duration", type=float, default=60.0, help="seconds to simulate")
    args = ap.parse_args()
    world = build()
    sim = Sim(world, dt=0.005, seed=1)
    traj = mission(sim, args.duration)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    T = tension(traj, world.couplings[0])
    plot(traj, T, out / "tethered_rov.png")
    print(f"ROV at {np.round(traj['rov.position'][-1], 2)} m, buoy at "
          f"{np.round(traj['buoy.position'][-1], 2)} m; peak tension {T.max():.1f} N; plot "
          f"{out / 'tethered_rov.png'}")


def plot(traj, T: np.ndarray, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = traj.t
    pa, _ = end_states(traj, "buoy", KEEL)
    pb, _ = end_states(traj, "rov", EYE)
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    ax[0, 0].plot(traj["rov.position"][:, 0], traj["rov.position"][:, 2], label="ROV")
    ax[0, 0].plot(traj["buoy.position"][:, 0], traj["buoy.position"][:, 2], label="buoy")
    for i in np.linspace(0, len(t) - 1, 7).astype(int):
        ax[0, 0].plot([pa[i, 0], pb[i, 0]], [pa[i, 2], pb[i, 2]], c="0.6", lw=0.8)
    ax[0, 0].axhline(0.0, c="b", lw=0.5)
    ax[0, 0].set(xlabel="east (m)", ylabel="z (m)", title="side view (grey: the line)")
    ax[0, 0].legend()
    ax[0, 1].plot(t, T)
    ax[0, 1].set(xlabel="t (s)", ylabel="tension (N)", title="taut-only tether (never < 0)")
    ax[1, 0].plot(t, traj["buoy.position"][:, 2] * 100)
    ax[1, 0].set(xlabel="t (s)", ylabel="buoy heave (cm)", title="buoy at the surface")
    ax[1, 1].plot(t, np.linalg.norm(pb - pa, axis=1))
    ax[1, 1].axhline(LENGTH, ls=":", c="k")
    ax[1, 1].set(xlabel="t (s)", ylabel="eye-to-keel distance (m)",
                 title="the line comes taut (dotted: length)")
    fig.suptitle("manta: tethered ROV under a surface buoy")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
