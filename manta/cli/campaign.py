"""`manta campaign MODEL.py --runs N --duration T`: a Monte-Carlo campaign from the command line.

MODEL.py follows the one contract of `manta.model_file` (docs/models.md): `build() -> World`,
optionally `inputs` (a dict) or `controller(t, outputs, state)`, `dispersions` and `metrics`.
Writes `results.csv` (one row per run), `summary.png` (metric histograms) and
`report.txt` to `--out`.
"""
from __future__ import annotations

import argparse
import warnings
from pathlib import Path
from typing import Any

from .command import DEFAULT_DT
from .errors import user_errors


def register(sub: Any) -> None:
    """Add `campaign` to the `manta` command's subparsers (entry point `manta.commands:
    campaign`)."""
    p = sub.add_parser("campaign", help="Monte-Carlo campaign of MODEL.py on Dask (a local "
                       "cluster by default): results table and metric histograms")
    p.add_argument("model", help="a Python file defining build() -> World (and optionally "
                   "dispersions, metrics, inputs)")
    p.add_argument("--runs", type=int, default=1000, help="number of runs (default 1000)")
    p.add_argument("--duration", type=float, default=10.0, help="seconds per run (default 10)")
    p.add_argument("--dt", type=float, default=DEFAULT_DT,
                   help=f"tick in seconds (default {DEFAULT_DT})")
    p.add_argument("--seed", type=int, default=0, help="run k uses noise stream seed + k")
    p.add_argument("--scheduler", default=None, help="a Dask scheduler address "
                   "(tcp://host:8786); default: a local cluster of worker processes")
    p.add_argument("--workers", type=int, default=None, help="local cluster size (default: "
                   "the CPU count, at most 8)")
    p.add_argument("--serial", action="store_true", help="run in this process, without Dask")
    p.add_argument("--chunk", type=int, default=None, help="runs per batched chunk")
    from ..runtime.backend import choices as backends   # the one registry of backend names
    p.add_argument("--backend", choices=backends(batch=True), default="auto")
    p.add_argument("--out", default="out/campaign", help="output folder (default out/campaign)")
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    from ..campaign import CampaignFailureWarning, summary_plot
    from ..model_file import load_model
    with user_errors():
        model = load_model(args.model)
        model.world()  # a world that cannot run: said here, once, not by every chunk
    client = "serial" if args.serial else args.scheduler
    with warnings.catch_warnings():  # failed chunks are in the report printed below, once
        warnings.simplefilter("ignore", CampaignFailureWarning)
        result = model.campaign(runs=args.runs, duration=args.duration, dt=args.dt,
                                client=client, seed=args.seed, chunk=args.chunk,
                                workers=args.workers, backend=args.backend, progress=True)
    out = Path(args.out)
    csv = result.to_csv(out / "results.csv")
    png = summary_plot(result, out / "summary.png")
    report = result.report
    start, chunks, finish = report.phases()
    text = (f"{report}\n{start:.1f} s until the first chunk, {chunks:.1f} s of chunks, "
            f"{finish:.1f} s after the last; work split (main process "
            f"{report.main_cpu:.1f} CPU s):\n{report.work_split()}\n{result.summary()}")
    (out / "report.txt").write_text(text + "\n")
    print(text)
    print(f"table {csv}\nplot  {png}")
    return 1 if report.failed else 0
