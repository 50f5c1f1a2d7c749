"""Batched ticks and campaigns: craft-steps/s of 1000 batched quadrotors against N times the
single-craft `Sim.step` loop, and a campaign on 1 vs 2 local Dask workers. Ratios in one run.

    python bench/batch.py [--batch 1000] [--runs 64] [--duration 2]

Targets: >= 10 M craft-steps/s for `Sim(world, dt, batch=1000)` with default arguments, noise
on, `sim.step(u)` dict in and out (issue 13), and >= 30x the single-craft loop (issue 10);
>= 1.7x from 1 to 2 workers (needs 2 idle cores). Under the batch rows, the floors of the
default step measured on the same sim: `advance()`, `run()`, the C tick and the bare kernel.

Then 1 vs 2 threads (issue 27: 2 threads >= 1.8x one at 10,000 copies on an idle 2-core
machine), at 1,000 and 10,000 copies (`--thread-copies`), both through `sim.step(u)` and
through `sim.run` (one C loop), measured alternately in the same windows, with the threads
`threads=None` (the default) picks. `--threads-only` prints only those rows.
"""
from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))

import quadrotor  # noqa: E402

from manta import Sim  # noqa: E402

DT = 0.004
HOVER = quadrotor.throttles(quadrotor.hover_throttle())


def _rate(fn, *, min_seconds: float = 1.2, windows: int = 15) -> float:
    """Calls of fn per second: the best of `windows` short windows (on a shared machine the
    best window is the one least disturbed by the rest of the load)."""
    fn()
    best = 0.0
    for _ in range(windows):
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < min_seconds / windows:
            fn()
            n += 1
        best = max(best, n / (time.perf_counter() - t0))
    return best


def bench_ticks(batch: int) -> dict[str, float]:
    world = quadrotor.build()
    out = {}
    for backend in ("vm", "c"):
        sim = Sim(world, DT, seed=1, backend=backend)
        sim.set_inputs(HOVER)
        out[f"single Sim.step ({backend})"] = _rate(sim.step)
    cpus = os.cpu_count() or 1
    cases = [("simd", 1), ("simd", cpus), ("c", 1), ("vm", 1)]
    for backend, threads in dict.fromkeys(cases):
        for noise in (True, False):
            sim = Sim(world, DT, batch=batch, seed=1, backend=backend, noise=noise,
                      threads=threads)
            sim.set_inputs(HOVER)
            label = f"batch {batch} {sim.backend}" + (f", {threads} threads" if threads > 1
                                                      else "")
            out[label + ("" if noise else ", noise off")] = _rate(
                lambda: sim.step(HOVER)) * batch
            if backend == "simd" and threads == 1 and sim.backend == "simd":
                out.update(_simd_floors(sim, label, noise, batch))
    return out


def _simd_floors(sim, label: str, noise: bool, batch: int) -> dict[str, float]:
    """What the default step is made of, on the same sim: `advance()` (no dicts), `run()`
    between samples (one C loop), the C tick, and the bare step kernel."""
    k, tag = sim.kernel, "" if noise else ", noise off"
    out = {f"{label}, advance(){tag}": _rate(sim.advance) * batch}
    ticks = 50
    out[f"{label}, run() per tick{tag}"] = _rate(lambda: sim.run(
        ticks * DT, record=["quad.position"], every=ticks)) * batch * ticks
    out[f"{label}, the C tick alone{tag}"] = _rate(k.tick_now) * batch
    if not noise:
        out[f"{label}, the bare step kernel"] = _rate(k) * batch
    return out


def _rate_pair(fns, *, min_seconds: float = 2.0, windows: int = 12) -> list[float]:
    """Calls per second of each of fns, the best of `windows` windows each, the windows taken
    in turn (so a change of load hits every one alike)."""
    for fn in fns:
        fn()
    best = [0.0] * len(fns)
    for _ in range(windows):
        for j, fn in enumerate(fns):
            n, t0 = 0, time.perf_counter()
            while time.perf_counter() - t0 < min_seconds / windows / len(fns):
                fn()
                n += 1
            best[j] = max(best[j], n / (time.perf_counter() - t0))
    return best


def bench_threads(copies: list[int]) -> list[str]:
    """Rows: 1 vs 2 threads at each number of copies, `sim.step(u)` and `sim.run`, noise on."""
    from manta.runtime.batch_kernel import default_threads
    world = quadrotor.build()
    rows = []
    for n in copies:
        sims = [Sim(world, DT, batch=n, seed=1, threads=t) for t in (1, 2)]
        for sim in sims:
            sim.set_inputs(HOVER)
        ticks = max(10, 20000 // n)
        step = _rate_pair([lambda s=s: s.step(HOVER) for s in sims])
        run = _rate_pair([lambda s=s: s.run(ticks * DT, record=["quad.position"], every=ticks)
                          for s in sims])
        pick = default_threads(n)
        for what, (one, two) in (("sim.step(u)", step), (f"sim.run ({ticks} ticks)", run)):
            k = ticks if what.startswith("sim.run") else 1
            target = "  target >= 1.8x" if n >= 10000 else ""
            rows.append(f"  batch {n:>6,} {what:22s} 1 thread {one * n * k / 1e6:7.3f} M/s   "
                        f"2 threads {two * n * k / 1e6:7.3f} M/s   {two / one:5.2f}x{target}")
        rows.append(f"  batch {n:>6,} threads=None (default) picks {pick} thread(s)")
    return rows


def bench_campaign(runs: int, duration: float) -> dict[int, float]:
    from distributed import Client, LocalCluster

    from manta.campaign import monte_carlo
    out = {}
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=":0", silence_logs=logging.ERROR) as lc, \
                Client(lc) as client:
            kw = dict(build=quadrotor.build, duration=duration, dt=DT, inputs=HOVER,
                      client=client, chunk=max(1, runs // 16), progress=False)
            monte_carlo(runs=2 * workers, **{**kw, "chunk": 1})  # warm: imports, kernel build
            t0 = time.perf_counter()
            monte_carlo(runs=runs, **kw)
            out[workers] = runs / (time.perf_counter() - t0)
    return out


def _noise_targets(ticks: dict[str, float], batch: int) -> None:
    """Issue 27 item 2's noise rows, from the rows above (one run): the default step with
    noise against the bare kernel (target >= 0.85x), and the noise's cost per craft-step
    (the C tick with noise minus without) against the tick's own (target: less)."""
    label = f"batch {batch} simd"
    need = [label, f"{label}, the bare step kernel", f"{label}, the C tick alone",
            f"{label}, the C tick alone, noise off"]
    if not all(k in ticks for k in need):
        print("  noise targets: skipped (no simd batch kernel here)")
        return
    step, bare, tick_on, tick_off = (ticks[k] for k in need)
    ratio = step / bare
    noise_ns, tick_ns = 1e9 / tick_on - 1e9 / tick_off, 1e9 / tick_off
    print(f"  noise targets (issue 27 item 2): the step with noise {step / 1e6:.2f} M/s = "
          f"{ratio:.2f}x the bare kernel (target >= 0.85x: "
          f"{'met' if ratio >= 0.85 else 'missed'});")
    print(f"    the noise {noise_ns:.1f} ns a craft-step vs the tick's {tick_ns:.1f} ns "
          f"(target: cheaper than the tick: {'met' if noise_ns < tick_ns else 'missed'})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--runs", type=int, default=512)
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--no-campaign", action="store_true", help="only the tick rows")
    ap.add_argument("--thread-copies", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--threads-only", action="store_true", help="only the 1 vs 2 threads rows")
    args = ap.parse_args()
    print(f"bench/batch.py on {os.cpu_count()} CPU(s), load average {os.getloadavg()[0]:.2f}")
    if args.threads_only:
        _print_threads(args.thread_copies)
        return
    ticks = bench_ticks(args.batch)
    print(f"(load average after the tick rows: {os.getloadavg()[0]:.2f})")
    base = ticks["single Sim.step (c)"]
    print(f"\n1 quadrotor vs {args.batch} batched (craft-steps/s; baseline: N x the single "
          f"compiled Sim.step, {base:,.0f}/s)")
    for name, rate in ticks.items():
        print(f"  {name:44s} {rate / 1e6:8.3f} M/s   {rate / base:7.1f}x")
    _noise_targets(ticks, args.batch)
    _print_threads(args.thread_copies)
    if args.no_campaign:
        return
    camp = bench_campaign(args.runs, args.duration)
    print(f"\ncampaign of {args.runs} runs x {args.duration:g} s (batched chunks of "
          f"{max(1, args.runs // 16)}): runs/s")
    for w, rate in camp.items():
        print(f"  {w} worker(s) {rate:8.2f} runs/s   {rate / camp[1]:5.2f}x")


def _print_threads(copies: list[int]) -> None:
    print(f"\n1 vs 2 threads, noise on (craft-steps/s; load average {os.getloadavg()[0]:.2f})")
    for row in bench_threads(copies):
        print(row, flush=True)
    print(f"(load average after the thread rows: {os.getloadavg()[0]:.2f})")


if __name__ == "__main__":
    main()
