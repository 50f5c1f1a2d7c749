"""Two bodies in orbit, each pulling the other through a GravitySource.

The Earth and the Moon (GM 3.986e14 and 4.905e12 m^3/s^2), started at the Moon's perigee on an
orbit of semi-major axis 384,400 km and eccentricity 0.0549, with the barycentre at rest at the
origin. Each craft carries a GravitySource that every *other* craft feels; no uniform gravity
field is needed (free space). The relative orbit is a Kepler ellipse with mu = GM_E + GM_M,
period T = 2 pi sqrt(a^3 / mu) (27.3 days); after one period the bodies are back where they
started, which main() checks, and the barycentre never moves.

Run it: `python examples/two_body_orbit.py` writes `out/two_body_orbit.png`.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from manta import Craft, Sim, World
from manta.parts import GravitySource, Mass, PositionSensor

G_CONST = 6.674e-11
GM_EARTH, GM_MOON = 3.986004418e14, 4.9048695e12
R_EARTH, R_MOON = 6.371e6, 1.737e6
A, E = 3.844e8, 0.0549                                  # m, relative orbit
MU = GM_EARTH + GM_MOON
PERIOD = 2 * math.pi * math.sqrt(A ** 3 / MU)           # s
STEPS_PER_ORBIT = 2000


def initial_conditions() -> dict[str, np.ndarray]:
    """Perigee of the relative orbit, split about the barycentre (x towards the Moon)."""
    rp = A * (1 - E)
    vp = math.sqrt(MU * (1 + E) / rp)
    f_e, f_m = GM_MOON / MU, GM_EARTH / MU             # each body's share of the separation
    return {"earth.position": np.array([-f_e * rp, 0.0, 0.0]),
            "earth.velocity": np.array([0.0, -f_e * vp, 0.0]),
            "moon.position": np.array([f_m * rp, 0.0, 0.0]),
            "moon.velocity": np.array([0.0, f_m * vp, 0.0])}


def build() -> World:
    """The world: two crafts, each a Mass and a GravitySource (softened by 1 km); a daily
    position fix of the Moon."""
    world = World()
    x0 = initial_conditions()
    for name, gm, radius in (("earth", GM_EARTH, R_EARTH), ("moon", GM_MOON, R_MOON)):
        m = gm / G_CONST
        body = world.add(Craft(name, position=x0[f"{name}.position"],
                               velocity=x0[f"{name}.velocity"]))
        body.add(Mass("body", mass=m, moi=(0.4 * m * radius ** 2,) * 3))
        body.add(GravitySource("gravity", GM=gm, eps=1e3))
    world.craft("moon").add(PositionSensor("tracker", rate=1.0 / 86400))   # a daily fix
    return world


def closure(traj) -> dict[str, float]:
    """Relative position error after exactly one period, per body."""
    i = STEPS_PER_ORBIT
    sep = np.linalg.norm(traj["moon.position"][0] - traj["earth.position"][0])
    return {name: float(np.linalg.norm(traj[f"{name}.position"][i]
                                       - traj[f"{name}.position"][0]) / sep)
            for name in ("earth", "moon")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the plot")
    ap.add_argument("--orbits", type=int, default=3, help="periods to simulate")
    args = ap.parse_args()
    sim = Sim(build(), dt=PERIOD / STEPS_PER_ORBIT)
    traj = sim.run(args.orbits * PERIOD)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot(traj, out / "two_body_orbit.png")
    err = closure(traj)
    print(f"period {PERIOD / 86400:.3f} days; position error after one period (relative to the "
          f"separation): earth {err['earth']:.2e}, moon {err['moon']:.2e}; plot "
          f"{out / 'two_body_orbit.png'}")


def plot(traj, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    pe, pm = traj["earth.position"] / 1e3, traj["moon.position"] / 1e3
    bary = (GM_EARTH * pe + GM_MOON * pm) / MU
    fig, ax = plt.subplots(1, 2, figsize=(12, 5.5))
    ax[0].plot(pm[:, 0], pm[:, 1], lw=0.8, label="moon")
    ax[0].plot(pe[:, 0], pe[:, 1], lw=0.8, label="earth")
    ax[0].plot(bary[:, 0], bary[:, 1], "k+", label="barycentre")
    ax[0].set(xlabel="x (km)", ylabel="y (km)", title="orbits about the barycentre")
    ax[0].axis("equal")
    ax[0].legend()
    sep = np.linalg.norm(pm - pe, axis=1)
    ax[1].plot(traj.t / 86400, sep)
    ax[1].axhline(A * (1 - E) / 1e3, ls=":", c="k")
    ax[1].axhline(A * (1 + E) / 1e3, ls=":", c="k")
    ax[1].set(xlabel="t (days)", ylabel="separation (km)",
              title="perigee / apogee a(1 -/+ e) dotted")
    fig.suptitle("manta two-body orbit: GravitySource on each craft")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
