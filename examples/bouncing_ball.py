"""A bouncing ball: a Collider against a CollisionField with the ground and a boulder.

A 0.5 kg ball of radius 0.1 m is thrown from 1.5 m up towards a boulder (a fixed sphere of radius
0.5 m). Its Collider sits at the ball's centre, and the geometry it presses on is grown by the
ball's radius (the ground plane raised by r, the boulder's radius increased by r): a sphere
touches a surface exactly when its centre touches the surface offset by its radius, and the
contact force then acts through the centre whatever the spin.

The contact is the Collider's default penalty spring (5e3 N/m) with a light normal damping
(10 N s/m: damping ratio 0.1, restitution about 0.78 at this mass; the default 50 N s/m gives
a dull bounce) and a little viscous friction, all smooth. The ball
bounces off the ground and the boulder and comes to rest on the ground, its centre at
r - delta, delta the penetration where the contact spring carries the weight, which main()
checks against the closed form.

Run it: `python examples/bouncing_ball.py` writes `out/bouncing_ball.png`.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from manta import Craft, GravityField, Sim, World
from manta.fields import CollisionField, Plane, Sphere
from manta.parts import IMU, Collider, Mass

G = 9.81
MASS, RADIUS = 0.5, 0.1
BOULDER_CENTER, BOULDER_RADIUS = (2.0, 0.0, 0.0), 0.5
STIFFNESS = 5e3                             # the Collider default
DAMPING = 10.0                              # N s/m: lively (the default 50 is a dead bounce)
SMOOTHING = 1e-4                            # the CollisionField default


def build() -> World:
    """The world: gravity, the ground and a boulder (grown by the ball's radius), the ball."""
    world = World()
    world.add(GravityField(g=(0.0, 0.0, -G)))
    world.add(CollisionField(planes=[Plane((0.0, 0.0, RADIUS), (0.0, 0.0, 1.0))],
                             spheres=[Sphere(BOULDER_CENTER, BOULDER_RADIUS + RADIUS)]))
    ball = world.add(Craft("ball", position=(-1.5, 0.0, 1.5), velocity=(2.5, 0.0, 0.0)))
    i = 0.4 * MASS * RADIUS ** 2
    ball.add(Mass("body", mass=MASS, moi=(i, i, i)))
    ball.add(Collider("contact", damping=DAMPING, friction=1.0))
    ball.add(IMU("imu"))                    # feels the contact: zero in flight, spikes at bounces
    return world


def rest_height() -> float:
    """Where k s softplus(delta / s) = m g: the centre height of the resting ball."""
    delta = SMOOTHING * math.log(math.expm1(MASS * G / (STIFFNESS * SMOOTHING)))
    return RADIUS - delta


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the plot")
    ap.add_argument("--duration", type=float, default=8.0, help="seconds to simulate")
    args = ap.parse_args()
    sim = Sim(build(), dt=0.002)
    traj = sim.run(args.duration)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot(traj, out / "bouncing_ball.png")
    p, v = traj["ball.position"][-1], traj["ball.velocity"][-1]
    print(f"at rest: centre height {p[2]:.6f} m (closed form {rest_height():.6f} m), speed "
          f"{np.linalg.norm(v):.1e} m/s; lowest centre {traj['ball.position'][:, 2].min():.4f} m "
          f"(no tunnelling); plot {out / 'bouncing_ball.png'}")


def plot(traj, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    p, v = traj["ball.position"], traj["ball.velocity"]
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.8))
    ax[0].plot(p[:, 0], p[:, 2], lw=0.9)
    ax[0].add_patch(plt.Circle((BOULDER_CENTER[0], BOULDER_CENTER[2]), BOULDER_RADIUS,
                               color="0.6"))
    ax[0].axhline(0.0, c="k", lw=1)
    ax[0].set(xlabel="x (m)", ylabel="z (m)", title="path of the ball's centre")
    ax[0].axis("equal")
    energy = 0.5 * np.sum(v * v, axis=1) + G * (p[:, 2] - RADIUS)
    ax[1].plot(traj.t, p[:, 2], label="centre height (m)")
    ax[1].plot(traj.t, energy / G, label="energy / (m g) (m)")
    ax[1].set(xlabel="t (s)", title="bounces die out")
    ax[1].legend()
    ax[2].plot(traj.t, np.linalg.norm(traj["ball.imu.accel"], axis=1) / G)
    ax[2].set(xlabel="t (s)", ylabel="|specific force| / g", title="IMU: the contact pushes")
    fig.suptitle("manta bouncing ball: Collider + CollisionField")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
