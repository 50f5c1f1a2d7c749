"""The main job end to end (what `make demo` runs):

1. build the example quadrotor (PX4 none_iris) and fly a climb-and-hover in `Sim`;
2. export the same world as a standalone FMI 2.0 Co-Simulation FMU;
3. simulate the FMU with fmpy (no Python inside it) under the same throttle schedule and seed;
4. write a plot of the FMU beside the Sim, and print how closely they agree.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quadrotor as q  # noqa: E402

DT = 0.004
DURATION = 6.0
SEED = 1


def schedule(t: np.ndarray) -> np.ndarray:
    """Throttle over time: hover, 1 s of boost, 1 s of the same thrust deficit, then hover:
    a climb that comes to rest (air drag leaves a slight drift)."""
    u0 = q.hover_throttle()
    boost = np.sqrt(1.1) * u0    # thrust is quadratic in throttle: +10 % thrust
    brake = np.sqrt(0.9) * u0    # -10 % thrust
    return np.where((t >= 1.0) & (t < 2.0), boost, np.where((t >= 2.0) & (t < 3.0), brake, u0))


def run_sim(world):
    from manta import Sim
    sim = Sim(world, DT, seed=SEED)
    n = int(round(DURATION / DT))
    t = np.arange(n + 1) * DT
    z = [sim.state["quad.position"][2]]
    for k in range(n):
        sim.step(q.throttles(float(schedule(np.array(t[k])))))
        z.append(sim.state["quad.position"][2])
    return t, np.array(z)


def run_fmu(path: Path):
    import fmpy
    t = np.arange(int(round(DURATION / DT)) + 1) * DT
    names = [f"quad.{name}.throttle" for name, *_ in q.ROTORS]
    signals = np.zeros(len(t), dtype=[("time", float)] + [(n, float) for n in names])
    signals["time"] = t
    for n in names:
        signals[n] = schedule(t)
    res = fmpy.simulate_fmu(str(path), stop_time=DURATION, output_interval=DT, input=signals,
                            start_values={"noise_seed": SEED},
                            output=["quad.position[3]", "quad.gps.position[3]"])
    return res["time"], res["quad.position[3]"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the FMU and the plot")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    print("1/4 Sim: climb and hover ...")
    t_sim, z_sim = run_sim(q.build())
    print(f"    final altitude {z_sim[-1]:.3f} m")

    print("2/4 exporting the FMU ...")
    import fmu
    report = fmu.export(q.build(), out / "quadrotor.fmu", dt=DT)
    print("    " + report.summary().replace("\n", "\n    "))

    print("3/4 fmpy: simulating the FMU ...")
    from fmpy.validation import validate_fmu
    problems = validate_fmu(str(out / "quadrotor.fmu"))
    print(f"    fmpy.validate_fmu: {'no problems' if not problems else problems}")
    t_fmu, z_fmu = run_fmu(out / "quadrotor.fmu")
    n = min(len(z_fmu), len(z_sim))
    gap = float(np.max(np.abs(z_fmu[:n] - z_sim[:n])))
    print(f"    max |z_fmu - z_sim| = {gap:.3e} m over {n} samples")

    print("4/4 plotting ...")
    plot(t_sim, z_sim, t_fmu, z_fmu, out / "demo.png")
    print(f"    wrote {out / 'demo.png'}")


def plot(t_sim, z_sim, t_fmu, z_fmu, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax[0].plot(t_sim, z_sim, lw=3, alpha=0.5, label="manta Sim")
    ax[0].plot(t_fmu, z_fmu, "--", label="exported FMU in fmpy")
    ax[0].set_ylabel("altitude (m)")
    ax[0].legend()
    n = min(len(z_sim), len(z_fmu))
    diff = z_fmu[:n] - z_sim[:n]
    ax[1].plot(t_sim[:n], diff)
    ax[1].set_ylabel("FMU - Sim altitude (m)")
    ax[1].set_title(f"max |FMU - Sim| = {np.max(np.abs(diff)):.1e} m (same tick, same seed)",
                    fontsize=10)
    ax[1].set_xlabel("t (s)")
    fig.suptitle("quadrotor: the same tick in manta.Sim and as an FMI 2.0 FMU")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
