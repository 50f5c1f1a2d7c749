"""The README's campaign on 1 vs 2 local Dask workers, measured in the same run: the example
quadrotor under its controller, dispersed (mass, rotor thrust, gyro bias), 4000 runs x 30 s.

    python bench/campaign.py [--runs 4000 --duration 30 --dt 0.004 --repeat 1]

Each campaign runs in a fresh Python process, as `manta campaign` does (so each starts its own
cluster and fork server; the process's wall time, Python's start and imports included, is
printed beside the campaign's). Prints, for each campaign, its wall time in three phases (until the first chunk starts: cluster
start, dispersions, dispatch; while chunks run; after the last ends: table, cluster close), the
work split (chunks and CPU seconds per worker, the part of that spent building simulators, each
worker process's CPU in all) and the CPU seconds of this (the client's) process. Then:

- the wall-time speedup of 2 workers over 1 (target >= 1.8x on this 2-core machine), best of
  `--repeat` alternating pairs, with the load average, which says how shared the machine was;
- what does not depend on that: the steady-state throughput in craft-steps per CPU second,
  the split of the chunks' CPU seconds (2.00 = even), the serial share of the main process,
  and the range of speedups those CPU seconds allow on 2 idle cores.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from manta.model_file import load_model

QUAD = Path(__file__).resolve().parents[1] / "examples" / "quadrotor.py"


def one(*, runs: int, duration: float, dt: float, workers: int) -> dict:
    """One campaign in this process (the child's side of `measure`)."""
    model = load_model(QUAD)
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    result = model.campaign(runs=runs, duration=duration, dt=dt, workers=workers,
                            progress=False, seed=1)
    wall = time.perf_counter() - t0
    rep = result.report
    shares = list(rep.work.values())
    return {"workers": workers, "wall": wall, "phases": rep.phases(),
            "chunk_cpu": sum(w.cpu_seconds for w in shares),
            "busiest_cpu": max(w.cpu_seconds for w in shares),
            "build": sum(w.build_seconds for w in shares),
            "builds": [w.build_seconds for w in shares],
            "process_cpu": [w.process_cpu for w in shares], "main_cpu": rep.main_cpu,
            "split": rep.work_split(), "chunks": rep.chunks, "chunk_size": rep.chunk_size,
            "load": (load, os.getloadavg()[0]), "ok": int((result["status"] == "ok").sum())}


def measure(args: argparse.Namespace, workers: int) -> dict:
    """One campaign in a fresh process; its figures, and that process's wall time."""
    cmd = [sys.executable, __file__, "--one", str(workers), "--runs", str(args.runs),
           "--duration", str(args.duration), "--dt", str(args.dt)]
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    r = json.loads(out.strip().splitlines()[-1])
    r["process_wall"] = time.perf_counter() - t0
    return r


def describe(r: dict, steps: int) -> str:
    start, chunks, finish = r["phases"]
    return (f"{r['workers']} worker(s): {r['process_wall']:.1f} s process wall; campaign "
            f"{r['wall']:.1f} s = {start:.1f} s start + "
            f"{chunks:.1f} s chunks + {finish:.1f} s finish; {r['chunks']} chunks of "
            f"<= {r['chunk_size']}, {r['ok']} runs ok; {r['chunk_cpu']:.1f} CPU s in chunks "
            f"({r['build']:.1f} s of it building), {steps / (r['chunk_cpu'] - r['build']) / 1e6:.2f}"
            f" M craft-steps per CPU s stepping; main process {r['main_cpu']:.1f} CPU s "
            f"(load average {r['load'][0]:.1f} -> {r['load'][1]:.1f})\n"
            f"  fixed cost {start + max(r['builds']):.2f} s = {start:.2f} s start (cluster, the "
            f"fork server building the first simulator, dispatch) + {max(r['builds']):.2f} s "
            f"a worker's own first build (most of any worker; target <= 2 s)\n{r['split']}")


def cpu_bounds(one_w: dict, two_w: dict) -> tuple[float, float]:
    """The range of speedups the measured CPU seconds allow on 2 idle cores. At most: 1 worker
    as slow as its process's and the main process's CPU seconds one after the other, 2 workers
    as fast as the busier worker process, or as all CPU seconds spread over both cores. At
    least: 1 worker as fast as the busier of its process and the main one, 2 workers as slow as
    the busier worker plus the main process. (The main process's CPU grows with the wall time:
    Dask's housekeeping, about 3 % of a core; a loaded machine inflates it.)"""
    main1, main2 = one_w["main_cpu"], two_w["main_cpu"]
    w1, w2 = sum(one_w["process_cpu"]), two_w["process_cpu"]
    high = (main1 + w1) / max(max(w2), (main2 + sum(w2)) / 2)
    low = max(main1, w1) / (max(w2) + main2)
    return low, high


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=4000)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--dt", type=float, default=0.004)
    ap.add_argument("--repeat", type=int, default=1, help="pairs of campaigns (1 then 2 "
                    "workers), alternating; the best wall time of each is compared")
    ap.add_argument("--one", type=int, default=None, help=argparse.SUPPRESS)  # the child
    args = ap.parse_args()
    if args.one is not None:
        print(json.dumps(one(runs=args.runs, duration=args.duration, dt=args.dt,
                             workers=args.one)))
        return
    # compile the kernel once into the disk cache, so neither timing pays for the C compiler
    load_model(QUAD).campaign(runs=4, duration=0.04, dt=args.dt, client="serial",
                              progress=False)
    steps = args.runs * round(args.duration / args.dt)
    print(f"{args.runs} runs x {args.duration:g} s at dt {args.dt:g} s ({steps / 1e6:.0f} M "
          f"craft-steps) on {os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.1f}")
    runs = {1: [], 2: []}
    for _ in range(args.repeat):
        for w in (1, 2):
            r = measure(args, w)
            runs[w].append(r)
            print(describe(r, steps), flush=True)
    one_w, two_w = (min(runs[w], key=lambda r: r["wall"]) for w in (1, 2))
    print(f"speedup 2 vs 1 worker (campaign wall, best of {args.repeat}): "
          f"{one_w['wall'] / two_w['wall']:.2f}x (target >= 1.8x; load average now "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs); whole processes "
          f"{one_w['process_wall'] / two_w['process_wall']:.2f}x")
    print(f"  while chunks ran (wall): {one_w['phases'][1] / two_w['phases'][1]:.2f}x; the "
          f"start and finish phases took {sum(one_w['phases']) - one_w['phases'][1]:.1f} s "
          f"with 1 worker and {sum(two_w['phases']) - two_w['phases'][1]:.1f} s with 2")
    print(f"work split on 2 workers: {two_w['chunk_cpu'] / two_w['busiest_cpu']:.2f}x (CPU "
          f"seconds in all chunks / on the busiest worker; 2.00 = even)")
    total2 = two_w["main_cpu"] + sum(two_w["process_cpu"])
    print(f"main process: {one_w['main_cpu']:.1f} CPU s with 1 worker, {two_w['main_cpu']:.1f} "
          f"with 2 ({two_w['main_cpu'] / total2:.0%} of all CPU seconds); worker processes "
          f"{sum(one_w['process_cpu']):.1f} CPU s with 1, "
          f"{' + '.join(f'{c:.1f}' for c in two_w['process_cpu'])} with 2")
    low, high = cpu_bounds(one_w, two_w)
    print(f"speedup the CPU seconds allow on 2 idle cores: {low:.2f}x to {high:.2f}x")


if __name__ == "__main__":
    main()
