"""The first-build latency a user waits for: `Sim(world)` of the example quadrotor (its
controller traced into the tick) and of the plane (examples/px4_plane.py), cold and warm.

    python bench/build.py [--repeat 3] [--foreground]

Every figure is measured in a fresh Python process (the imports are not counted, they are
printed apart), each in its own empty cache folder for "cold":

- `trace`: `world.compile(dt)` alone, the baseline every ratio is against (the same process);
- `cold Sim`: `Sim(world, dt)` on an empty cache: until the sim can step (on casadi's VM while
  the C runtime builds in a detached process);
- `C ready`: from the start of `Sim(world)` until that background build is in
  (`sim.wait_build()`), and `steps meanwhile`: VM steps the sim made while it waited;
- `warm Sim`: `Sim(world, dt)` once the cache holds the build;
- with `--foreground`: `backend="c"` on an empty cache, which waits for the compiler (the
  behaviour before the background build; the plane takes a minute or more).

Each row prints the median, min and max over `--repeat` runs of wall seconds, the median CPU
seconds of the process (on a loaded machine wall time is CPU time times the load), and the
ratio to `trace` of the same runs. Nothing is asserted: the figures depend on the machine and
its load (`os.getloadavg` is printed).

Measured on 2026-12-25 on the shared 2-core VM at load 12-20 (wall times are CPU times
multiplied by the load; the CPU column is what an idle machine would wait), 3 runs each:

| | quadrotor (traced controller) | plane |
|---|---|---|
| before (main e270001): cold Sim | 14.4-15.4 s (0.15 s CPU + gcc 2.3-2.5 s) | 92 s (1.1 s CPU + gcc 18.5 s) |
| before: warm Sim | 0.46-0.94 s (0.12-0.19 s CPU) | 3.6 s (0.81 s CPU) |
| trace alone (the baseline) | 0.35-1.23 s (0.10-0.14 s CPU) | 2.0-5.1 s (0.56-0.63 s CPU) |
| after: cold Sim, steppable | 0.31-0.95 s (0.15-0.18 s CPU), 1.07-1.35x trace | 2.2-4.3 s (0.60-0.72 s CPU), 1.10-1.13x trace |
| after: C runtime in (background) | 6.1-10.7 s | 28-35 s (46-52 s before the scheduling rule) |
| after: warm Sim | 0.48-0.79 s (0.10-0.16 s CPU) | 2.2-3.9 s (0.57-0.64 s CPU) |
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# run in a child: builds the world, times the trace alone, then Sim (and its build)
_CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
sys.path.insert(0, {examples!r})
import numpy as np
from manta import Sim
imported = time.perf_counter() - t0
example, mode = {example!r}, {mode!r}
mod = __import__(example)
make = (lambda: mod.add_controller(mod.build())) if example == "quadrotor" else mod.build
def clock():
    return time.perf_counter(), time.process_time()
world = make(); world.finalize()
w0, c0 = clock(); world.compile(0.004); w1, c1 = clock()
out = {{"import": imported, "trace": w1 - w0, "trace_cpu": c1 - c0}}
world = make()
w0, c0 = clock()
sim = Sim(world, 0.004, backend="c" if mode == "foreground" else "auto")
w1, c1 = clock()
out["sim"], out["sim_cpu"] = w1 - w0, c1 - c0
out["runtime"] = type(sim.runtime).__name__
if mode == "cold":
    steps = 0
    while sim.building and steps < 200000:   # step on the VM as a user would
        sim.step(); steps += 1
        if steps % 50 == 0:
            sim.wait_build(0.0)
    ok = sim.wait_build()
    out["ready"], out["steps"], out["c"] = time.perf_counter() - w0, steps, ok
print(json.dumps(out))
"""


def child(example: str, mode: str, cache: str) -> dict:
    code = _CHILD.format(examples=str(ROOT / "examples"), example=example, mode=mode)
    env = {**os.environ, "MANTA_CACHE": cache}
    env.pop("MANTA_BACKEND", None)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          check=False)
    if proc.returncode != 0:
        raise SystemExit(f"bench/build.py: the {mode} run of {example} failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def row(name: str, runs: list[dict], key: str) -> str:
    wall = [r[key] for r in runs]
    cpu = [r.get(f"{key}_cpu") for r in runs]
    ratio = statistics.median(r[key] / r["trace"] for r in runs)
    cpu_s = f"{statistics.median(cpu):6.2f}" if None not in cpu else "     -"
    return (f"  {name:<22} {statistics.median(wall):7.2f} {min(wall):7.2f} {max(wall):7.2f}"
            f"  {cpu_s}  {ratio:6.2f}x")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--foreground", action="store_true",
                    help="also time backend='c' on a cold cache (waits for the compiler)")
    ap.add_argument("--examples", default="quadrotor,px4_plane")
    args = ap.parse_args()
    print(f"load average at start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    for example in args.examples.split(","):
        cold, warm, fore = [], [], []
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory(prefix="manta_bench_build_") as cache:
                cold.append(child(example, "cold", cache))
                warm.append(child(example, "warm", cache))
            if args.foreground:
                with tempfile.TemporaryDirectory(prefix="manta_bench_build_") as cache:
                    fore.append(child(example, "foreground", cache))
        print(f"\n{example}  (seconds: median min max, CPU s median, / trace)")
        print(row("trace (baseline)", cold + warm, "trace"))
        print(row("cold Sim (steppable)", cold, "sim"))
        print(row("C ready (background)", cold, "ready"))
        print(row("warm Sim", warm, "sim"))
        if fore:
            print(row("cold Sim, backend='c'", fore, "sim"))
        print(f"  steps meanwhile on the VM: {[r['steps'] for r in cold]}; on C after: "
              f"{all(r['c'] for r in cold)}; warm runtime {warm[0]['runtime']}; imports "
              f"{statistics.median(r['import'] for r in cold + warm):.2f} s (not counted)")
    print(f"\nload average at end: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
