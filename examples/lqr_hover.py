"""LQR hover: trim the example quadrotor, compute a tangent-space LQR, and catch a 20 degree tilt.

`trim` finds the hover throttle (the closed form is `quadrotor.hover_throttle()`), `lqr`
linearises the tick about hover on the tangent space (attitude as a 3-vector) and solves the
discrete Riccati equation; `closed_loop` flies the nonlinear Sim under `u = u0 - K (x [-] x0)`.

Run it: `python examples/lqr_hover.py` writes `out/lqr_hover.png`.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quadrotor as quadmodel  # noqa: E402

from manta import Sim  # noqa: E402
from manta.control import closed_loop, lqr, trim  # noqa: E402

DT = 0.01
ALTITUDE = 10.0  # m: hover well clear of the ground
Q = {"quad.position": 1.0, "quad.velocity": 1.0, "quad.attitude": 10.0,
     "quad.angular_velocity": 1.0}


def catch(tilt_deg: float = 20.0, duration: float = 6.0):
    """(trajectory, hover trim, LQR result) of a catch from `tilt_deg` of roll."""
    world = quadmodel.build(noise=False)
    world.craft("quad").position = (0.0, 0.0, ALTITUDE)
    names = [f"quad.{n}.throttle" for n, *_ in quadmodel.ROTORS]
    hover = trim(world, inputs=names)
    gain = lqr(world, hover.state, hover, Q, 1.0, dt=DT)
    a = math.radians(tilt_deg)
    sim = Sim(world, DT)
    sim.reset({"quad.attitude": [math.cos(a / 2), math.sin(a / 2), 0.0, 0.0]})
    return closed_loop(sim, gain, duration, limits=(0.0, 1.0)), hover, gain


def tilt_of(q: np.ndarray) -> np.ndarray:
    """Tilt (deg) of the body z axis from the vertical, for quaternions (w, x, y, z) rows."""
    return np.degrees(2 * np.arcsin(np.clip(np.linalg.norm(q[:, 1:3], axis=1), 0.0, 1.0)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the plot")
    args = ap.parse_args()
    traj, hover, gain = catch()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    ax[0].plot(traj.t, tilt_of(traj["quad.attitude"]))
    ax[0].set_ylabel("tilt (deg)")
    ax[1].plot(traj.t, traj["quad.position"], label=["x", "y", "z"])
    ax[1].set_ylabel("position (m)")
    ax[1].legend()
    for n, *_ in quadmodel.ROTORS:
        ax[2].plot(traj.t, traj[f"quad.{n}.throttle"], label=n)
    ax[2].axhline(quadmodel.hover_throttle(), color="k", lw=0.5)
    ax[2].set_ylabel("throttle")
    ax[2].set_xlabel("t (s)")
    ax[2].legend(ncol=4)
    fig.suptitle(f"LQR hover from a 20 deg tilt (max |closed-loop eig| "
                 f"{np.max(np.abs(gain.eigenvalues)):.4f})")
    fig.tight_layout()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "lqr_hover.png", dpi=110)
    plt.close(fig)
    print(f"hover throttle {float(hover['quad.m1.throttle']):.6f} (closed form "
          f"{quadmodel.hover_throttle():.6f}); final tilt {tilt_of(traj['quad.attitude'])[-1]:.3f}"
          f" deg; plot {out / 'lqr_hover.png'}")


if __name__ == "__main__":
    main()
