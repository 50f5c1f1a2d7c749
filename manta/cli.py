"""The `manta` command. Subcommands come from the `manta.commands` entry-point group, so the
packages that view the tick (`fmu`, `bridge`) register themselves and manta imports neither."""
from __future__ import annotations

import argparse
import sys
from importlib.metadata import entry_points


def _run(args: argparse.Namespace) -> int:
    from .cli_model import load_world
    from .sim import Sim
    world = load_world(args.model)
    sim = Sim(world, args.dt, seed=args.seed, backend=args.backend)
    traj = sim.run(args.duration, progress=True)
    last = {k: v[-1] for k, v in traj.states.items()}
    for k, v in last.items():
        print(f"{k:40s} {v}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="manta", description="manta: crafts as trees of parts, "
                                 "traced into one tick (Sim, EKF, FMU, SITL).")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    run = sub.add_parser("run", help="simulate MODEL.py (defines build() -> World) and print "
                         "the final state")
    run.add_argument("model", help="a Python file defining build() -> World")
    run.add_argument("--duration", type=float, default=10.0, help="seconds (default 10)")
    run.add_argument("--dt", type=float, default=0.004, help="tick in seconds (default 0.004)")
    run.add_argument("--seed", type=int, default=0)
    run.add_argument("--backend", choices=("vm", "c"), default="vm")
    run.set_defaults(func=_run)
    from .campaign_cli import register as register_campaign
    register_campaign(sub)
    for ep in entry_points(group="manta.commands"):
        try:
            register = ep.load()
        except ImportError as e:  # a view package that is not installed: say so, don't die
            sub.add_parser(ep.name, help=f"(unavailable: {e})")
            continue
        register(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    if not getattr(args, "func", None):
        ap.print_help()
        return 0 if args.command is None else 2
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
