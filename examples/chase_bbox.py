"""A chase drone films a target drone and measures its bounding box.

The target (craft `target`) flies a circle of radius `R` at `OMEGA` rad/s, bobbing up and down;
the chaser (craft `chaser`) flies the same circle `LAG` rad behind and a little lower, always
yawed at the target, with a `BBoxCamera` on its nose. Both follow their paths through
`TrajectoryEndpoint` springs under gravity, so the camera also sees the small pointing errors
of real tracking. The target's hull is an `OpticalSource` ellipsoid, round in plan view
(semi-axes 0.4, 0.4, 0.12 m), so the box width gives the range: `d ~ 2 f r / width`.
`main()` writes `out/chase_bbox.png`: the box edges over time, the range from the box against
the true range, and a few boxes drawn in the image.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import casadi as ca
import numpy as np

from manta import Craft, GravityField, World
from manta.ir import Vec3, WorldFrame
from manta.parts import (BBoxCamera, Mass, OpticalSource, TrajectoryEndpoint,
                         TrajectorySample)

DT = 0.01
DURATION = 30.0
R = 15.0           # m, circle radius
OMEGA = 0.2        # rad/s
LAG = 0.6          # rad the chaser trails the target along the circle, on average
LAG_SWING = 0.3    # rad, how far it drops back and closes in
LAG_W = 0.25       # rad/s
PAN = 0.12         # rad, slow pan of the chaser's heading
PAN_W = 0.4        # rad/s
ALT = 10.0         # m, target mean altitude
BOB = 1.0          # m, target vertical bob amplitude
BOB_W = 0.5        # rad/s
HULL = (0.4, 0.4, 0.12)
WIDTH, HEIGHT = 640.0, 480.0
BBOX_SIGMA = 1.0   # px
MASS = 1.5         # kg, each drone
MOI = (0.03, 0.03, 0.05)


def _yaw_quat(yaw):
    """(w, x, y, z) of a pure yaw (a Scalar expression), level attitude."""
    half = yaw * 0.5
    return ca.vertcat(half.cos().sx, 0.0, 0.0, half.sin().sx)


def _circle(th, thd, thdd, z, zd, zdd, yaw, yaw_rate) -> TrajectorySample:
    """The sample on the circle at angle th(t) (with its rates), height z(t), heading yaw."""
    c, s = th.cos(), th.sin()
    V = Vec3[WorldFrame]
    return TrajectorySample(
        position=V([c * R, s * R, z]),
        velocity=V([s * (-R) * thd, c * R * thd, zd]),
        acceleration=V([s * (-R) * thdd - c * R * thd * thd,
                        c * R * thdd - s * R * thd * thd, zdd]),
        attitude=_yaw_quat(yaw), angular_velocity=V([0.0, 0.0, yaw_rate]))


def target_path(t) -> TrajectorySample:
    """Angle OMEGA t, bobbing BOB m about ALT, nose along the velocity."""
    th = t * OMEGA
    zb = (t * BOB_W).sin() * BOB
    return _circle(th, OMEGA, 0.0, zb + ALT, (t * BOB_W).cos() * (BOB * BOB_W),
                   zb * (-BOB_W ** 2), th + math.pi / 2, OMEGA)


def chaser_path(t) -> TrajectorySample:
    """LAG(t) = LAG + LAG_SWING sin(LAG_W t) behind the target, 0.5 m lower, yawed at it along
    the chord (heading = mean of both angles + 90 deg) plus a slow pan of PAN rad."""
    lag = (t * LAG_W).sin() * LAG_SWING + LAG
    lag_d = (t * LAG_W).cos() * (LAG_SWING * LAG_W)
    lag_dd = (t * LAG_W).sin() * (-LAG_SWING * LAG_W ** 2)
    th = t * OMEGA - lag
    pan = (t * PAN_W).sin() * PAN
    pan_d = (t * PAN_W).cos() * (PAN * PAN_W)
    yaw = t * OMEGA - lag * 0.5 + math.pi / 2 + pan
    return _circle(th, -lag_d + OMEGA, -lag_dd, ALT - 0.5, 0.0, 0.0, yaw,
                   -lag_d * 0.5 + OMEGA + pan_d)


def _start(trajectory) -> dict:
    """The craft state at t = 0 on `trajectory`, so it starts on its path."""
    from manta.ir import Scalar
    smp = trajectory(Scalar(0.0))
    num = lambda v: tuple(float(x) for x in np.array(ca.evalf(getattr(v, "sx", v))).ravel())  # noqa: E731
    return {"position": num(smp.position), "velocity": num(smp.velocity),
            "attitude": num(smp.attitude), "angular_velocity": num(smp.angular_velocity)}


def _drone(name: str, trajectory) -> Craft:
    c = Craft(name, **_start(trajectory))
    c.add(Mass("body", mass=MASS, moi=MOI))
    c.add(TrajectoryEndpoint("autopilot", trajectory=trajectory, kp_pos=30.0, kd_pos=2 *
                             math.sqrt(30.0 * MASS), kp_att=2.0, kd_att=0.5, mass=MASS))
    return c


def build() -> World:
    """Target and chaser on their circles, the camera on the chaser's nose."""
    w = World()
    w.add(GravityField())
    target = w.add(_drone("target", target_path))
    target.add(OpticalSource("hull", semi_axes=HULL, label=7))
    chaser = w.add(_drone("chaser", chaser_path))
    chaser.add(BBoxCamera("cam", width=WIDTH, height=HEIGHT, hfov_deg=60.0,
                          bbox_sigma=BBOX_SIGMA, rate=30.0, transform=(0.15, 0.0, 0.0)))
    return w


def run(world: World, *, seed: int = 5):
    from manta import Sim
    sim = Sim(world, DT, seed=seed)
    return sim.run(DURATION, record=[
        "target.position", "chaser.position", "chaser.attitude", *(f"chaser.cam.target_hull_{k}" for k in
                                                ("xmin", "ymin", "xmax", "ymax", "vis"))])


def box_range(traj, fx: float) -> np.ndarray:
    """Range from the box width for a target round in plan view (radius r) near the optical
    axis: the box spans 2 f tan(a), sin(a) = r / d, so d = r sqrt(1 + (2 f / width)^2)."""
    width = traj["chaser.cam.target_hull_xmax"] - traj["chaser.cam.target_hull_xmin"]
    return HULL[0] * np.sqrt(1.0 + (2.0 * fx / np.maximum(width, 1e-9)) ** 2)


def camera_range(traj, mount) -> np.ndarray:
    """True range from the camera (at `mount` on the chaser) to the target's centre."""
    from scipy.spatial.transform import Rotation
    q = traj["chaser.attitude"]
    cam = traj["chaser.position"] + Rotation.from_quat(q[:, [1, 2, 3, 0]]).apply(mount)
    return np.linalg.norm(traj["target.position"] - cam, axis=1)


def plot(traj, fx: float, true_range: np.ndarray, path_png: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle
    t = traj.t
    box = {k: traj[f"chaser.cam.target_hull_{k}"] for k in ("xmin", "ymin", "xmax", "ymax")}
    fig, ax = plt.subplots(3, 1, figsize=(9, 11))
    for k, v in box.items():
        ax[0].plot(t, v, lw=0.8, label=k)
    ax[0].set_ylabel("box edge (px)")
    ax[0].invert_yaxis()
    ax[0].legend(ncol=4, loc="upper right")
    ax[1].plot(t, true_range, label="true range, camera to target")
    ax[1].plot(t, box_range(traj, fx), lw=0.7, label="from the box width, r sqrt(1 + (2 f / width)^2)")
    ax[1].set_ylabel("range (m)")
    ax[1].set_xlabel("t (s)")
    ax[1].legend(loc="upper right")
    ax[2].add_patch(Rectangle((0, 0), WIDTH, HEIGHT, fill=False, color="k"))
    for i in np.linspace(0, len(t) - 1, 12).astype(int):
        x0, y0 = box["xmin"][i], box["ymin"][i]
        ax[2].add_patch(Rectangle((x0, y0), box["xmax"][i] - x0, box["ymax"][i] - y0,
                                  fill=False, color=plt.cm.viridis(i / len(t))))
        ax[2].annotate(f"{t[i]:.0f}s", (box["xmax"][i], y0), fontsize=7)
    ax[2].set_xlim(0, WIDTH)
    ax[2].set_ylim(HEIGHT, 0)
    ax[2].set_aspect("equal")
    ax[2].set_xlabel("u (px)")
    ax[2].set_ylabel("v (px)")
    ax[2].set_title("target box in the chaser's image (12 captures)")
    fig.suptitle("Chase drone: BBoxCamera on the target")
    fig.tight_layout()
    fig.savefig(path_png, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the plot")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    world = build()
    traj = run(world)
    cam = world.craft("chaser").part("cam")
    fx, true_range = cam.fx, camera_range(traj, cam.transform)
    rel = np.abs(box_range(traj, fx) / true_range - 1)
    vis = traj["chaser.cam.target_hull_vis"]
    plot(traj, fx, true_range, out / "chase_bbox.png")
    print(f"target visible {100 * np.mean(vis):.1f}% of ticks; range from the box width within "
          f"{100 * np.median(rel):.1f}% (median) of the truth; plot {out / 'chase_bbox.png'}")


if __name__ == "__main__":
    main()
