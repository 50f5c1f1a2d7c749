"""A campaign of many short runs, its main process's memory measured along the way: the example
quadrotor at hover, dispersed mass, 100,000 runs of 5 ticks on a local cluster (as `manta
campaign` runs them), results written to a folder as they arrive.

    python bench/campaign_memory.py [--runs 100000 --workers 2 --ticks 5 --chunk 0]

Prints this process's RSS after every tenth of the runs was stored (the report's samples,
`CampaignReport.rss`: taken when each chunk is written), its growth per run after the first
quarter (the least-squares slope), its peak, and the RSS after the table was built (one row per
run in memory: what the caller asked for, not the campaign's own state). No target is asserted
here; tests/manta/campaign/test_store.py bounds the growth per run at a smaller N.

Measured (2026-12-25, 2 workers, this 2-core machine at load 19.8, 177 s): 100,000 runs in 391
chunks of <= 256; RSS 77.7 MB after the imports, 168.4 MB at 10,240 runs stored, 168.4 MB at
50,176, 168.7 MB at 90,112, 170.7 MB at 100,000 (the last, smaller chunk); growth 5.8 B per run
after the first quarter (+2.3 MB from 25 % to 100 %, 0.3 MB of it before the last chunk); 195.3
MB once the 100,000-row table was built.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(HERE / "examples"))

import quadrotor  # noqa: E402

from manta.campaign import monte_carlo, normal  # noqa: E402

HOVER = {f"quad.m{k}.throttle": quadrotor.hover_throttle() for k in range(1, 5)}


def build():
    world = quadrotor.build()
    world.craft("quad").position = np.array([0.0, 0.0, 5.0])
    return world


def final_z(traj):
    return traj["quad.position"][:, -1, 2]


def _rss() -> float:
    import psutil
    return psutil.Process().memory_info().rss / 2 ** 20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100_000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--ticks", type=int, default=5, help="steps per run (dt 0.004 s)")
    ap.add_argument("--chunk", type=int, default=0, help="runs per chunk (0: the default)")
    args = ap.parse_args()
    dt = 0.004
    before = _rss()
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        res = monte_carlo(build, runs=args.runs, duration=args.ticks * dt, dt=dt, inputs=HOVER,
                          dispersions={"quad.body.mass": normal(1.5, 0.05)},
                          metrics={"final_z": final_z}, workers=args.workers,
                          chunk=args.chunk or None, out=out, progress=False)
        wall = time.perf_counter() - t0
        after_table = _rss()
        parts = len(list((Path(out) / "results").glob("chunk-*.parquet")))
    rep = res.report
    print(f"{rep.runs} runs of {args.ticks} ticks in {rep.chunks} chunks of <= {rep.chunk_size} "
          f"on {rep.workers} worker(s), {wall:.1f} s; {parts} part files; load "
          f"{os.getloadavg()[0]:.1f}")
    print(f"RSS before the campaign {before:.1f} MB (imports)")
    runs, rss = (np.array(v, float) for v in zip(*rep.rss))
    print("  runs stored   RSS MB")
    for q in np.linspace(0.1, 1.0, 10):
        i = min(int(np.searchsorted(runs, q * runs[-1])), len(runs) - 1)
        print(f"  {int(runs[i]):11d} {rss[i] / 2 ** 20:8.1f}")
    print(f"growth {rep.growth_per_run():.2f} B per run after the first quarter "
          f"({(rss[-1] - rss[np.searchsorted(runs, 0.25 * runs[-1])]) / 2 ** 20:+.2f} MB from "
          f"25 % to 100 %); peak while storing {rss.max() / 2 ** 20:.1f} MB; after the table "
          f"({len(res)} rows) {after_table:.1f} MB")


if __name__ == "__main__":
    main()
