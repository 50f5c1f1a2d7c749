"""`manta run MODEL.py`: one run of a model under its inputs or controller; its final states,
its campaign metrics, a plot of its main states and, with `--rrd`, a Rerun recording."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .command import DEFAULT_DT
from .errors import CommandError, user_errors


def register(sub: Any) -> None:
    """Add `run` to the `manta` command's subparsers (entry point `manta.commands: run`)."""
    run = sub.add_parser("run", help="simulate MODEL.py (defines build() -> World, and its "
                         "inputs or controller): final states, metrics and a plot")
    run.add_argument("model", help="a Python file defining build() -> World "
                     "(`manta docs models`)")
    run.add_argument("--duration", type=float, default=10.0, help="seconds (default 10)")
    run.add_argument("--dt", type=float, default=DEFAULT_DT,
                     help=f"tick in seconds (default {DEFAULT_DT})")
    run.add_argument("--seed", type=int, default=0)
    from ..runtime.backend import choices as backends   # the one registry of backend names
    run.add_argument("--backend", choices=backends(), default="auto",
                     help="auto (default): generated C where a compiler exists, else the VM")
    run.add_argument("--plot", default=None, help="where the plot of the main states goes "
                     "(default out/<model>_run.png)")
    run.add_argument("--no-plot", action="store_true", help="write no plot")
    run.add_argument("--rrd", default=None, help="also write a Rerun recording (3D view; "
                     "needs the view extra: pip install 'manta-sim[view]'); open with `rerun FILE`")
    run.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from ..model_file import load_model
    if args.rrd:
        _require_view()  # before the run, not after it
    from ..campaign.loop import in_tick
    with user_errors():
        model = load_model(args.model)
        sim, plan = model.simulator(args.dt, seed=args.seed, backend=args.backend)
    if plan is not None:
        print(f"controller {plan.line}", file=sys.stderr)
    if in_tick(plan):
        from ..control.traced import run_in_tick
        traj = run_in_tick(sim, args.duration, progress=True)
    else:
        traj = sim.run(args.duration, inputs=model.drive(sim), progress=True)
    for k, v in traj.states.items():
        print(f"{k:40s} {v[-1]}")
    for name, value in run_metrics(model, traj).items():
        print(f"metric {name:33s} {value:.6g}")
    stem = Path(args.model).stem
    if not args.no_plot:
        from ..view.plot import plot_run
        how = "its controller" if callable(model.inputs) else (
            "its inputs" if model.inputs else "no inputs")
        png = plot_run(traj, args.plot or Path("out") / f"{stem}_run.png",
                       title=f"manta run {stem}: {args.duration:g} s under {how}")
        print(f"plot  {png}")
    if args.rrd:
        print(f"rerun {traj.to_rerun(args.rrd, world=sim.world)}  (open: rerun {args.rrd})")
    return 0


def _require_view() -> None:
    """Refuse `--rrd` at once when Rerun (the view extra) is not installed."""
    from ..view import RERUN_MISSING
    try:
        import rerun  # noqa: F401
    except ImportError as e:
        raise CommandError(f"--rrd: {RERUN_MISSING}") from e


def run_metrics(model: Any, traj: Any) -> dict[str, float]:
    """The model's campaign metrics on this one run (seen as a batch of one, the shape they
    get in a campaign)."""
    if model.metrics is None:
        return {}
    from ..campaign import metric_columns
    from ..stepping.batch import BatchTrajectory
    states, outputs, inputs = ({k: v[None] for k, v in d.items()} for d in
                               (traj.states, traj.outputs, traj.inputs))
    one = BatchTrajectory(traj.t, states, outputs, inputs, dict(traj.fresh), dt=traj.dt,
                          seeds=np.array([traj.seed]), diverged=np.zeros(1, dtype=bool))
    return {k: float(v[0]) for k, v in metric_columns(model.metrics, one).items()}
