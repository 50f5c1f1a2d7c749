"""A 1,000-run Monte Carlo of the EKF on the quadrotor: dispersed mass, initial state and sensor
biases, a fresh sensor-noise stream per run; NEES statistics against their chi-square bounds.

Each run: the truth is the example quadrotor (`examples/quadrotor.py`) hovering at 20 m on the
nominal hover throttle, with its mass drawn from N(1.5 kg, 3 %) and its initial state (position, velocity,
attitude, rates, IMU biases) from the filter's prior N(x0, P0). The filter, `manta.estimation.EKF`
on the nominal model, runs on the run's IMU, magnetometer and 10 Hz GPS outputs. The runs go as
batched chunks on a local Dask cluster (`manta.campaign.monte_carlo`); the metric runs the EKF
over each chunk's recorded outputs on the worker.

A consistent filter has NEES ~ chi-square with n = 18 (tangent) degrees of freedom. The mass
error is a model mismatch the filter does not know about (its model has no process noise on
the velocity to absorb it), so NEES grows with the square of the mass error: at 1 % mass
dispersion only runs within a few tenths of a sigma of the nominal mass stay consistent;
`--mass-sigma 0` is the model-matched reference (mean NEES ~ 18).

Run it: `python examples/monte_carlo_ekf.py [--runs 1000 --duration 3 --workers 2]`; it prints
the statistics and writes `out/monte_carlo_ekf.csv` and `out/monte_carlo_ekf.png`.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import quadrotor

DT = 0.01
ALTITUDE = 20.0  # m: hovering far above the ground, whatever the mass error
MASS_SIGMA = 0.01 * quadrotor.MASS
#: The filter's prior (tangent-space standard deviations), also the truth's dispersion.
P0_STD = {"quad.position": 0.5, "quad.velocity": 0.2, "quad.attitude": 0.03,
          "quad.angular_velocity": 0.02, "quad.imu.gyro_bias": 0.005,
          "quad.imu.accel_bias": 0.05}
HOVER = quadrotor.throttles(quadrotor.hover_throttle())


def build():
    """The example quadrotor, starting at ALTITUDE (clear of the ground)."""
    world = quadrotor.build()
    world.craft("quad").position = np.array([0.0, 0.0, ALTITUDE])
    return world


def small_rotations(gen: np.random.Generator, runs: int) -> np.ndarray:
    """Unit quaternions exp(d/2), d ~ N(0, sigma^2 I3): the attitude prior around level."""
    d = gen.normal(0.0, P0_STD["quad.attitude"], size=(runs, 3))
    angle = np.linalg.norm(d, axis=1, keepdims=True)
    axis = d / np.maximum(angle, 1e-300)
    return np.hstack([np.cos(angle / 2), np.sin(angle / 2) * axis])


def dispersions(mass_sigma: float = MASS_SIGMA) -> dict:
    from manta.campaign import normal
    out = {"quad.body.mass": normal(quadrotor.MASS, mass_sigma),
           "quad.attitude": small_rotations}
    mean = {"quad.position": np.array([0.0, 0.0, ALTITUDE])}
    for name, sd in P0_STD.items():
        if name != "quad.attitude":
            out[name] = normal(mean.get(name, np.zeros(3)), np.full(3, sd))
    return out


def _filter():
    from manta.estimation import EKF
    return EKF(build(), DT, P0={k: v ** 2 for k, v in P0_STD.items()})


def ekf_consistency(traj) -> dict:
    """Per run: the EKF over its outputs; time-averaged and final NEES, average GPS NIS."""
    from manta.campaign import worker_cache
    ekf = worker_cache(("monte_carlo_ekf", DT), _filter)  # built once per worker
    states, outputs = list(traj.states), list(traj.outputs)
    n_runs, n_ticks = traj.batch, len(traj.t) - 1
    nees = np.zeros((n_runs, n_ticks))
    nis_gps = np.full(n_runs, np.nan)
    for i in range(n_runs):
        ekf.reset(P0={k: v ** 2 for k, v in P0_STD.items()})
        gps = []
        for k in range(1, n_ticks + 1):
            y = {name: traj.outputs[name][i, k] for name in outputs}
            inn = ekf.step(HOVER, y)
            if "quad.gps.position" in inn:
                gps.append(inn["quad.gps.position"].nis)
            nees[i, k - 1] = ekf.nees({name: traj.states[name][i, k] for name in states})
        nis_gps[i] = np.mean(gps) if gps else np.nan
    return {"nees_mean": nees.mean(axis=1), "nees_final": nees[:, -1], "nis_gps": nis_gps}


def statistics(result, dof: int, mass_sigma: float) -> str:
    from scipy.stats import chi2
    ok = np.asarray(result["status"]) == "ok"
    final = result["nees_final"][ok]
    runs = int(ok.sum())
    lo, hi = chi2.ppf([0.025, 0.975], runs * dof) / runs
    dm = np.abs(result["quad.body.mass"][ok] - quadrotor.MASS) / max(mass_sigma, 1e-300)
    lines = [f"{runs} runs ok of {len(result)}; NEES dof {dof}",
             f"final NEES: mean {final.mean():.2f} (95% bounds for a consistent filter over "
             f"{runs} runs: [{lo:.2f}, {hi:.2f}]), median {np.median(final):.2f}",
             f"time-averaged NEES: mean {result['nees_mean'][ok].mean():.2f}",
             f"runs with final NEES above the 95% one-run bound {chi2.ppf(0.95, dof):.1f}: "
             f"{np.mean(final > chi2.ppf(0.95, dof)):.1%} (5% if consistent)"]
    for name, sel in (("|mass error| < 1 sigma", dm < 1), ("|mass error| > 2 sigma", dm > 2)):
        if sel.any() and mass_sigma > 0:
            lines.append(f"  {name}: {int(sel.sum())} runs, mean final NEES "
                         f"{final[sel].mean():.2f}")
    lines.append(f"GPS NIS (3 dof): mean {np.nanmean(result['nis_gps'][ok]):.2f}")
    return "\n".join(lines)


def plot(result, dof: int, mass_sigma: float, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy.stats import chi2
    ok = np.asarray(result["status"]) == "ok"
    final = result["nees_final"][ok]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    bins = np.logspace(np.log10(max(final.min(), 1e-2)) - 0.1, np.log10(final.max()) + 0.1, 50)
    ax[0].hist(final, bins=bins, alpha=0.7, label="final NEES over runs")
    expected = final.size * np.diff(chi2.cdf(bins, dof))
    ax[0].step(bins[:-1], expected, where="post", color="k",
               label=f"consistent filter (chi-square, {dof} dof)")
    ax[0].set_xscale("log")
    ax[0].set_xlabel("final NEES")
    ax[0].set_ylabel("runs")
    ax[0].legend(fontsize=8)
    dm = (result["quad.body.mass"][ok] - quadrotor.MASS) / max(mass_sigma, 1e-300)
    ax[1].semilogy(dm, final, ".", ms=3)
    ax[1].axhline(dof, color="k", lw=0.8)
    ax[1].set_xlabel("mass error (sigmas)")
    ax[1].set_ylabel("final NEES")
    fig.suptitle(f"EKF Monte Carlo on the quadrotor: {int(ok.sum())} runs")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    from manta.campaign import monte_carlo
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=3.0, help="seconds per run (default 3)")
    ap.add_argument("--workers", type=int, default=None, help="local Dask workers")
    ap.add_argument("--scheduler", default=None, help="a Dask scheduler address instead")
    ap.add_argument("--mass-sigma", type=float, default=MASS_SIGMA,
                    help=f"kg (default {MASS_SIGMA:g}: 1 %%); 0 for a model-matched filter")
    ap.add_argument("--out", default="out")
    args = ap.parse_args()
    result = monte_carlo(build, runs=args.runs, duration=args.duration, dt=DT,
                         dispersions=dispersions(args.mass_sigma), metrics=ekf_consistency,
                         inputs=HOVER,
                         client=args.scheduler, workers=args.workers, seed=2024, progress=True)
    dof = _filter().layout.size
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result.to_csv(out / "monte_carlo_ekf.csv")
    plot(result, dof, args.mass_sigma, out / "monte_carlo_ekf.png")
    print(result.report)
    print(statistics(result, dof, args.mass_sigma))
    print(f"table {out / 'monte_carlo_ekf.csv'}; plot {out / 'monte_carlo_ekf.png'}")


if __name__ == "__main__":
    main()
