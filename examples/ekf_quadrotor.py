"""EKF on the example quadrotor: IMU + magnetometer every tick, GPS at 10 Hz.

The truth is the noisy Sim; the filter is `manta.estimation.EKF` on the same world's tick
(error state on the tangent space, IMU random-walk biases as states, Q from the bias drivers,
R from each sensor's Noise declaration). `ekf.step(inputs, outputs)` folds in every output that
is due, so each GPS fix is used once. The quadrotor climbs and hovers under the example's
altitude loop while the filter starts 0.5 m, 3 degrees and a bias off.

Run it: `python examples/ekf_quadrotor.py` writes `out/ekf_quadrotor.png`.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quadrotor as quadmodel  # noqa: E402

from manta import Sim  # noqa: E402
from manta.estimation import EKF  # noqa: E402

DT = 0.01
ALTITUDE = 10.0  # m: the flight starts here (clear of the ground) and climbs 2 m
P0_STD = {"quad.position": 0.5, "quad.velocity": 0.2, "quad.attitude": 0.05,
          "quad.angular_velocity": 0.02, "quad.imu.gyro_bias": 0.005,
          "quad.imu.accel_bias": 0.05}


def run(duration: float = 10.0, *, seed: int = 1, backend: str = "c") -> dict:
    """Fly and filter; returns time series of truth, estimate, errors, 3-sigma and NIS."""
    world = quadmodel.build()
    world.craft("quad").position = (0.0, 0.0, ALTITUDE)
    sim = Sim(world, DT, seed=seed)
    sim.reset({"quad.imu.gyro_bias": [0.003, -0.004, 0.002],
               "quad.imu.accel_bias": [0.05, -0.03, 0.04]})
    ekf = EKF(world, DT, P0={k: v ** 2 for k, v in P0_STD.items()}, backend=backend)
    ekf.reset({"quad.position": [0.4, -0.3, ALTITUDE + 0.2]})  # the filter starts 0.5 m off
    u0, log = quadmodel.hover_throttle(), {k: [] for k in ("t", "err", "sig", "pos", "est")}
    log["nis"] = {}
    for k in range(int(round(duration / DT))):
        t = sim.t
        z, vz = sim.state["quad.position"][2], sim.state["quad.velocity"][2]
        target = ALTITUDE + (2.0 if t > 1.0 else 0.0)
        thrust = quadmodel.MASS * (quadmodel.G + 4.0 * (target - z) - 3.0 * vz)
        u = quadmodel.throttles(float(np.clip(np.sqrt(max(thrust, 0.0) / 28.0), 0, 1))
                                if t > 0 else u0)
        for name, inn in ekf.step(u, sim.step(u)).items():
            log["nis"].setdefault(name, []).append(inn.nis)
        log["t"].append(sim.t)
        log["err"].append(ekf.error(sim.state))
        log["sig"].append(np.sqrt(np.diag(ekf.covariance)))
        log["pos"].append(sim.state["quad.position"])
        log["est"].append(ekf.state["quad.position"])
    out = {k: np.asarray(v) for k, v in log.items() if k != "nis"}
    out["nis"] = {k: np.asarray(v) for k, v in log["nis"].items()}
    out["layout"] = ekf.layout
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the plot")
    args = ap.parse_args()
    r = run()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    L, t = r["layout"], r["t"]
    blocks = [("quad.position", 1.0, "position error (m)"),
              ("quad.attitude", 180 / np.pi, "attitude error (deg)"),
              ("quad.imu.gyro_bias", 1.0, "gyro bias error (rad/s)"),
              ("quad.imu.accel_bias", 1.0, "accel bias error (m/s^2)")]
    fig = plt.figure(figsize=(9, 12))
    ax = [fig.add_subplot(len(blocks) + 1, 1, 1)]
    ax += [fig.add_subplot(len(blocks) + 1, 1, i + 2, sharex=ax[0]) for i in range(len(blocks) - 1)]
    ax.append(fig.add_subplot(len(blocks) + 1, 1, len(blocks) + 1))
    for a, (name, scale, label) in zip(ax, blocks):
        sl = L[name].index
        for i, c in enumerate("rgb"):
            a.plot(t, scale * r["err"][:, sl][:, i], c, lw=0.8)
            a.plot(t, 3 * scale * r["sig"][:, sl][:, i], c + ":", lw=0.6)
            a.plot(t, -3 * scale * r["sig"][:, sl][:, i], c + ":", lw=0.6)
        a.set_ylabel(label, fontsize=8)
    for name, v in r["nis"].items():
        ax[-1].plot(np.convolve(v, np.ones(50) / 50, mode="valid"), label=name)
    ax[-1].axhline(3.0, color="k", lw=0.5)
    ax[-1].set_ylabel("NIS (50-sample mean)")
    ax[-1].set_xlabel("update number")
    ax[-1].legend(fontsize=7)
    ax[-2].set_xlabel("t (s)")
    fig.suptitle("manta EKF on the quadrotor: errors and 3-sigma bounds")
    fig.tight_layout()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "ekf_quadrotor.png", dpi=100)
    plt.close(fig)
    final = r["err"][-1]
    print(f"final position error {np.linalg.norm(final[L['quad.position'].index]):.3f} m, "
          f"attitude {np.degrees(np.linalg.norm(final[L['quad.attitude'].index])):.3f} deg; "
          f"mean NIS " + ", ".join(f"{k}: {v.mean():.2f}" for k, v in r["nis"].items())
          + f"; plot {out / 'ekf_quadrotor.png'}")


if __name__ == "__main__":
    main()
