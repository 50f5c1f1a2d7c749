"""Any MODEL.py's FMU beside its Sim: export it, simulate the FMU with fmpy, plot every output.

    python -m fmu.demo examples/quadrotor.py --out out [--dt 0.004 --duration 4 --seed 0]

writes `out/<model>.fmu` and `out/<model>_fmu_vs_sim.png`, and prints the largest difference
between the FMU's and the Sim's outputs (0 up to rounding: they run the same tick). The model
runs under its `hover_inputs()` (or `throttles(hover_throttle())`) if it has them, else its
inputs' defaults. `make demo` is examples/demo.py: the quadrotor's climb and hover through Sim
and its FMU, one altitude plot; this is the same check for any model file and all outputs.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def _hover_inputs(module) -> dict[str, float]:
    """The model's `hover_inputs()` or `throttles(hover_throttle())` if it has them, else {}."""
    if hasattr(module, "hover_inputs"):
        return dict(module.hover_inputs())
    if hasattr(module, "throttles") and hasattr(module, "hover_throttle"):
        return dict(module.throttles(module.hover_throttle() * 1.02))
    return {}


def fmu_vs_sim(world_factory, fmu_path: Path, *, dt: float, duration: float, seed: int,
               inputs: dict[str, float]):
    """(times, {output component: (fmu values, sim values)}) for one run of each."""
    import fmpy

    import manta
    from .export import export
    export(world_factory(), fmu_path, dt=dt, seed=seed)
    sim = manta.Sim(world_factory(), dt, seed=seed)
    sim.reset(inputs)
    names = [c for s in sim.tick.output.slots for c in s.component_names()]
    steps = int(round(duration / dt))
    rows = [np.concatenate([np.atleast_1d(sim.outputs[s.name]) for s in sim.tick.output.slots])]
    for _ in range(steps):
        y = sim.step()
        rows.append(np.concatenate([np.atleast_1d(y[s.name]) for s in sim.tick.output.slots]))
    res = fmpy.simulate_fmu(str(fmu_path), stop_time=steps * dt, output_interval=dt,
                            start_values=dict(inputs, noise_seed=seed), output=names)
    sim_rows = np.array(rows)
    return res["time"], {n: (res[n], sim_rows[:, i]) for i, n in enumerate(names)}


def plot(times, series, png: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = len(series)
    cols = 3
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.2 * rows), sharex=True,
                             squeeze=False)
    for ax, (name, (f, s)) in zip(axes.flat, series.items()):
        ax.plot(times, s, lw=2.5, alpha=0.5, label="Sim")
        ax.plot(times, f, lw=0.8, ls="--", color="k", label="FMU (fmpy)")
        ax.set_title(name, fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)


def _load(path: Path):
    """The model file's module, by manta's one model loader (errors name the file and line)."""
    from manta.model_file import ModelFile, ModelFileError
    try:
        model = ModelFile(str(path))
        model.build_function()
    except (ModelFileError, FileNotFoundError) as e:
        raise SystemExit(f"python -m fmu.demo: {e}") from e
    return model.module()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fmu.demo", description=__doc__.splitlines()[0])
    ap.add_argument("model", type=Path, help="a Python file defining build() -> World")
    ap.add_argument("--out", type=Path, default=Path("out"))
    ap.add_argument("--dt", type=float, default=0.004)
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    module = _load(args.model)
    stem = args.model.stem
    fmu_path = args.out / f"{stem}.fmu"
    times, series = fmu_vs_sim(module.build, fmu_path, dt=args.dt, duration=args.duration,
                               seed=args.seed, inputs=_hover_inputs(module))
    worst = max(float(np.max(np.abs(f - s))) for f, s in series.values())
    png = args.out / f"{stem}_fmu_vs_sim.png"
    plot(times, series, png, f"{stem}: FMU (fmpy) vs Sim, seed {args.seed}, "
                             f"max |difference| {worst:.1e}")
    print(f"wrote {fmu_path} and {png}; max |FMU - Sim| over all outputs = {worst:.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
