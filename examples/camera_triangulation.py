"""Two CentroidCameras on a fixed rig triangulate a drifting drone with the EKF.

The rig (craft `rig`) holds two cameras `c0`, `c1` a `BASELINE` apart along its y axis, both
looking down +x. The drone (craft `drone`) carries an `OpticalSource`; it coasts through the
field of view and its autopilot's corrections are modelled as white force noise
(`ProcessNoise`), which the EKF's Q takes from the same declaration. Each camera measures the
drone's projected centre (u, v) at 10 Hz with 1 px noise; the filter folds in the four pixel
coordinates of each capture and estimates the drone's position and velocity (the rig's state
is known). `main()` writes `out/camera_triangulation.png`: truth, estimate and 3-sigma bands.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from manta import Craft, World
from manta.parts import CentroidCamera, Mass, OpticalSource, ProcessNoise

DT = 0.02
DURATION = 20.0
BASELINE = 3.0          # m between the two cameras
PIXEL_SIGMA = 1.0       # px
RATE = 10.0             # Hz capture rate
START = (30.0, -5.0, 2.0)
VELOCITY = (-0.4, 0.6, 0.1)
FORCE_SIGMA = 0.3       # N per tick on a 1.2 kg drone
KNOWN = ("rig.position", "rig.velocity", "rig.attitude", "rig.angular_velocity",
         "drone.attitude", "drone.angular_velocity")
MOI = (0.02, 0.02, 0.04)


def build(baseline: float = BASELINE) -> World:
    """The rig with its two cameras and the drone (zero gravity: the drone's hover thrust and
    gravity cancel, and what is left of its control is the force noise)."""
    w = World()
    rig = w.add(Craft("rig"))
    rig.add(Mass("frame", mass=20.0, moi=(2.0, 2.0, 2.0)))
    for k, y in enumerate((baseline / 2, -baseline / 2)):
        rig.add(CentroidCamera(f"c{k}", width=1280, height=720, hfov_deg=60.0,
                               pixel_sigma=PIXEL_SIGMA, rate=RATE, transform=(0.0, y, 1.0)))
    drone = w.add(Craft("drone", position=START, velocity=VELOCITY))
    drone.add(Mass("body", mass=1.2, moi=MOI))
    drone.add(OpticalSource("hull", semi_axes=(0.35, 0.35, 0.12), label=1))
    drone.add(ProcessNoise("autopilot", force_noise_sigma=FORCE_SIGMA))
    return w


def measurement_names() -> list[str]:
    return [f"rig.c{k}.drone_hull_{c}" for k in (0, 1) for c in ("u", "v")]


def run(world: World, *, seed: int = 3, guess_error=(-1.5, 1.0, -0.5)) -> dict:
    """Fly the truth in Sim and filter its camera outputs; returns the time series."""
    from manta import Sim
    from manta.estimation import EKF
    from manta.progress import progress_bar
    sim = Sim(world, DT, seed=seed)
    P0 = {**{k: 0.0 for k in KNOWN}, "drone.position": 4.0, "drone.velocity": 1.0}
    ekf = EKF(world, DT, P0=P0)
    ekf.reset({"drone.position": np.array(START) + np.array(guess_error),
               "drone.velocity": (0.0, 0.0, 0.0)}, P0=P0)
    names = measurement_names()
    pos = ekf.layout["drone.position"].index
    n = int(round(DURATION / DT))
    rec = {"t": [], "truth": [], "est": [], "sd": [], "u0": [], "u1": []}
    with progress_bar(n, "triangulation") as bar:
        for _ in range(n):
            y = sim.step()
            visible = all(y[f"rig.c{k}.drone_hull_vis"] == 1.0 for k in (0, 1))
            if visible:
                ekf.step(None, {m: y[m] for m in names})
            else:
                ekf.predict()
            rec["t"].append(sim.t)
            rec["truth"].append(sim.state["drone.position"])
            rec["est"].append(ekf.state["drone.position"])
            rec["sd"].append(np.sqrt(np.diag(ekf.covariance[pos, pos])))
            rec["u0"].append((y["rig.c0.drone_hull_u"], y["rig.c0.drone_hull_v"]))
            rec["u1"].append((y["rig.c1.drone_hull_u"], y["rig.c1.drone_hull_v"]))
            bar.update(1)
    return {k: np.array(v) for k, v in rec.items()}


def plot(rec: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(4, 1, figsize=(9, 11), sharex=False)
    t = rec["t"]
    for i, axis in enumerate("xyz"):
        err = rec["est"][:, i] - rec["truth"][:, i]
        ax[i].fill_between(t, -3 * rec["sd"][:, i], 3 * rec["sd"][:, i], alpha=0.3,
                           label="EKF 3 sigma")
        ax[i].plot(t, err, lw=1, label=f"estimate - truth, {axis}")
        ax[i].set_ylabel(f"{axis} error (m)")
        lim = 3 * np.percentile(rec["sd"][:, i], 90)
        ax[i].set_ylim(-lim, lim)
        ax[i].legend(loc="upper right")
    ax[2].set_xlabel("t (s)")
    for k, c in ((0, "C0"), (1, "C1")):
        uv = rec[f"u{k}"]
        ax[3].plot(uv[:, 0], uv[:, 1], ".", ms=1.5, color=c, label=f"camera c{k} centroid")
    ax[3].set_xlim(0, 1280)
    ax[3].set_ylim(720, 0)
    ax[3].set_aspect("equal")
    ax[3].set_xlabel("u (px)")
    ax[3].set_ylabel("v (px)")
    ax[3].legend(loc="upper right")
    fig.suptitle(f"Two-camera triangulation (baseline {BASELINE} m, {PIXEL_SIGMA} px, "
                 f"{RATE:g} Hz)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the plot")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rec = run(build())
    err = rec["est"] - rec["truth"]
    last = slice(len(err) // 2, None)
    rms = np.sqrt(np.mean(err[last] ** 2, axis=0))
    inside = np.mean(np.all(np.abs(err) < 3 * rec["sd"], axis=1))
    plot(rec, out / "camera_triangulation.png")
    print(f"position error RMS over the second half (x, y, z): {np.round(rms, 3)} m; "
          f"final 1-sigma {np.round(rec['sd'][-1], 3)} m; {100 * inside:.1f}% of ticks within "
          f"3 sigma; plot {out / 'camera_triangulation.png'}")


if __name__ == "__main__":
    main()
