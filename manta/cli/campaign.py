"""`manta campaign MODEL.py --runs N --duration T`: a Monte-Carlo campaign from the command line.

MODEL.py follows the one contract of `manta.model_file` (docs/models.md): `build() -> World`,
optionally `inputs` (a dict) or `controller(t, outputs, state)`, `dispersions` and `metrics`.
Writes each chunk's rows to `--out`/results/ as they arrive (Parquet, one file per chunk:
`manta.campaign.store`), then `results.csv` (one row per run), `summary.png` (metric
histograms) and `report.txt`. `--resume OUT` finishes a campaign that was stopped (killed, a
lost machine): it reruns only the chunks OUT/results lacks, with the settings OUT/campaign.json
recorded, and its table equals an undisturbed campaign's.
"""
from __future__ import annotations

import argparse
import warnings
from pathlib import Path
from typing import Any

from .command import DEFAULT_DT
from .errors import CommandError, user_errors


def register(sub: Any) -> None:
    """Add `campaign` to the `manta` command's subparsers (entry point `manta.commands:
    campaign`)."""
    p = sub.add_parser("campaign", help="Monte-Carlo campaign of MODEL.py on Dask (a local "
                       "cluster by default): results table and metric histograms")
    p.add_argument("model", help="a Python file defining build() -> World (and optionally "
                   "dispersions, metrics, inputs)")
    p.add_argument("--runs", type=int, default=None, help="number of runs (default 1000)")
    p.add_argument("--duration", type=float, default=None, help="seconds per run (default 10)")
    p.add_argument("--dt", type=float, default=None,
                   help=f"tick in seconds (default {DEFAULT_DT})")
    p.add_argument("--seed", type=int, default=None, help="run k uses noise stream seed + k "
                   "(default 0)")
    p.add_argument("--scheduler", default=None, help="a Dask scheduler address "
                   "(tcp://host:8786); default: a local cluster of worker processes")
    p.add_argument("--workers", type=int, default=None, help="local cluster size (default: "
                   "the CPU count, at most 8)")
    p.add_argument("--serial", action="store_true", help="run in this process, without Dask")
    p.add_argument("--chunk", type=int, default=None, help="runs per batched chunk")
    from ..runtime.backend import choices as backends   # the one registry of backend names
    p.add_argument("--backend", choices=backends(batch=True), default=None,
                   help="(default auto)")
    p.add_argument("--out", default=None, help="output folder (default out/campaign); each "
                   "chunk's rows are written to OUT/results/ as they arrive")
    p.add_argument("--resume", metavar="OUT", default=None, help="finish the campaign started "
                   "in OUT (stopped or killed): run only the chunks OUT/results lacks, with the "
                   "settings OUT/campaign.json recorded")
    p.set_defaults(func=_main)


#: the settings a campaign records (`store.Manifest` field -> option, its default)
_SETTINGS = {"runs": ("--runs", 1000), "duration": ("--duration", 10.0),
             "dt": ("--dt", DEFAULT_DT), "seed": ("--seed", 0), "chunk": ("--chunk", None),
             "backend": ("--backend", "auto")}


def _settings(args: argparse.Namespace) -> dict[str, Any]:
    """The campaign's settings: the options given, else (with --resume) what the campaign
    recorded, else the defaults. An option that contradicts the recorded campaign is a
    CommandError naming both values."""
    if args.resume is None:
        return {k: default if getattr(args, k) is None else getattr(args, k)
                for k, (_, default) in _SETTINGS.items()}
    from ..campaign.store import Manifest, ResumeError
    if args.out is not None and Path(args.out).resolve() != Path(args.resume).resolve():
        raise CommandError(f"--out {args.out} and --resume {args.resume} name two folders; a "
                           f"resumed campaign writes where it was started: drop --out")
    try:
        recorded = Manifest.read(Path(args.resume))
    except ResumeError as e:
        raise CommandError(str(e)) from None
    settings, clash = {}, []
    for k, (flag, _) in _SETTINGS.items():
        was, given = getattr(recorded, k), getattr(args, k)
        if given is not None and given != was:
            clash.append(f"{flag} {given} (it was started with {was})")
        settings[k] = was
    if clash:
        raise CommandError(f"--resume {args.resume}: " + "; ".join(clash) + ". Drop those "
                           f"options (the recorded ones are used), or start a new campaign "
                           f"with another --out")
    return settings


def _main(args: argparse.Namespace) -> int:
    from ..campaign import CampaignFailureWarning, summary_plot
    from ..model_file import load_model
    with user_errors():
        model = load_model(args.model)
        model.world()  # a world that cannot run: said here, once, not by every chunk
    settings = _settings(args)
    out = Path(args.resume or args.out or "out/campaign")
    client = "serial" if args.serial else args.scheduler
    from ..campaign.store import ResumeError
    with warnings.catch_warnings():  # failed chunks are in the report printed below, once
        warnings.simplefilter("ignore", CampaignFailureWarning)
        try:
            result = model.campaign(**settings, client=client, workers=args.workers,
                                    progress=True, out=out, resume=args.resume is not None)
        except ResumeError as e:
            raise CommandError(str(e)) from None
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
