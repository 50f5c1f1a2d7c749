"""The README's campaign on 1 vs 2 local Dask workers: the example quadrotor under its
controller, dispersed (mass, rotor thrust, gyro bias), 4000 runs x 30 s by default.

    python bench/campaign.py [--runs 4000 --duration 30 --dt 0.004]

Prints the wall-time ratio (target >= 1.7x on 2 idle cores) and what does not depend on how
busy the machine is: each worker's share of the chunks and of the CPU seconds spent in them
(the work split), and the Dask overhead (wall time outside the busiest worker's chunks:
cluster start, dispatch, the table). The load average before and after says how shared the
machine was; a loaded machine lowers the wall ratio, not the split.
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from manta.model_file import load_model

QUAD = Path(__file__).resolve().parents[1] / "examples" / "quadrotor.py"


def one(model, *, runs: int, duration: float, dt: float, workers: int) -> dict:
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    result = model.campaign(runs=runs, duration=duration, dt=dt, workers=workers,
                            progress=False, seed=1)
    wall = time.perf_counter() - t0
    rep = result.report
    cpu = sum(w[2] for w in rep.work.values())
    busiest_cpu = max(w[2] for w in rep.work.values())
    return {"workers": workers, "wall": wall, "overhead": rep.overhead(), "cpu": cpu,
            "work": rep.work,
            "cpu_parallelism": cpu / busiest_cpu, "split": rep.work_split(),
            "chunks": rep.chunks, "chunk_size": rep.chunk_size, "load": load,
            "ok": int((result["status"] == "ok").sum())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=4000)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--dt", type=float, default=0.004)
    args = ap.parse_args()
    model = load_model(QUAD)
    # compile the kernel once into the disk cache, so neither timing pays for the C compiler
    model.campaign(runs=4, duration=0.04, dt=args.dt, client="serial", progress=False)
    steps = args.runs * round(args.duration / args.dt)
    res = {w: one(model, runs=args.runs, duration=args.duration, dt=args.dt, workers=w)
           for w in (1, 2)}
    for w, r in res.items():
        print(f"{w} worker(s): {r['wall']:.1f} s wall, {steps / r['wall'] / 1e6:.2f} M "
              f"craft-steps/s, {r['chunks']} chunks of <= {r['chunk_size']}, {r['ok']} runs ok, "
              f"{r['cpu']:.1f} CPU s in chunks, Dask overhead {r['overhead']:.1f} s "
              f"(load average {r['load']:.1f} at start)\n{r['split']}")
    one_w, two_w = res[1], res[2]
    print(f"speedup 2 vs 1 worker (wall): {one_w['wall'] / two_w['wall']:.2f}x (target >= 1.7x "
          f"on 2 idle cores; load average now {os.getloadavg()[0]:.1f} on {os.cpu_count()} "
          f"CPUs)")
    print(f"work split on 2 workers: {two_w['cpu_parallelism']:.2f}x (CPU seconds in all "
          f"chunks / on the busiest worker; 2.00 = even)")
    busiest = max(w[2] for w in two_w["work"].values())
    bound = (one_w["overhead"] + one_w["cpu"]) / (two_w["overhead"] + busiest)
    print(f"speedup that CPU seconds and overhead allow on 2 idle cores: {bound:.2f}x "
          f"(({one_w['overhead']:.1f} + {one_w['cpu']:.1f}) / ({two_w['overhead']:.1f} + "
          f"{busiest:.1f}); the overheads are wall seconds, inflated by the load)")
    print(f"CPU seconds per run: {one_w['cpu'] / args.runs * 1e3:.1f} ms on 1 worker, "
          f"{two_w['cpu'] / args.runs * 1e3:.1f} ms on 2 ({steps / one_w['cpu'] / 1e6:.2f} M "
          f"craft-steps per CPU second on 1)")

if __name__ == "__main__":
    main()
