"""The `manta` command: its parser, built from the subcommands registered in the
`manta.commands` entry-point group (manta's own `run` and `campaign`, and the packages that
view the tick, `fmu` and `bridge`: manta imports neither), and `main`, which runs one and
prints what a user must fix in one line (`CommandError`)."""
from __future__ import annotations

import argparse
import functools
import sys
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from .errors import CommandError

#: manta's own subcommands: an install whose metadata lacks them predates them (reinstall)
OWN_COMMANDS = ("run", "campaign")

#: the tick every subcommand defaults `--dt` to (run, campaign, fmu export)
DEFAULT_DT = 0.004


class CommandParser(argparse.ArgumentParser):
    """A parser that names itself in its defaults (`command_prog`: `manta fmu export`), and so
    do its subcommands' parsers (argparse makes them of their parent's class): the one prefix
    `main` puts before a CommandError (the innermost command's default wins)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.set_defaults(command_prog=self.prog)


@functools.cache
def commands() -> tuple[EntryPoint, ...]:
    """The registered subcommands (`manta.commands` entry points), read once per process:
    each is `register(subparsers)`, which adds its parser and sets `func` on it."""
    # The same entry point twice is one (the metadata of a checkout installed before the
    # distribution was renamed manta-sim may linger beside the new one); two that differ still
    # fail, as argparse's conflicting subparser.
    return tuple({(ep.name, ep.value): ep for ep in entry_points(group="manta.commands")}.values())


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__
    ap = CommandParser(prog="manta", description="manta: crafts as trees of parts, "
                       "traced into one tick (Sim, EKF, FMU, SITL).")
    ap.add_argument("--version", action="version", version=f"manta {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    found = commands()
    missing = [name for name in OWN_COMMANDS if name not in {ep.name for ep in found}]
    if missing:
        raise CommandError(f"the installed metadata of manta registers no {missing} command "
                           f"(entry points `manta.commands`): it predates this checkout; "
                           f"reinstall it (pip install -e .)")
    for ep in sorted(found, key=_order):
        try:
            register = ep.load()
        except ImportError as e:  # a view package that is not installed: say so, don't die
            sub.add_parser(ep.name, help=f"(unavailable: {e})")
            continue
        register(sub)
    return ap


def _order(ep: EntryPoint) -> tuple[int, str]:
    """manta's own commands first (in OWN_COMMANDS order), then the others by name."""
    own = OWN_COMMANDS.index(ep.name) if ep.name in OWN_COMMANDS else len(OWN_COMMANDS)
    return own, ep.name


def main(argv: list[str] | None = None) -> int:
    """Run `manta ARGS`; the exit status. A bare `manta` prints the help and exits 2 (a usage
    error, as argparse's own are); a CommandError prints one line after its command's name."""
    try:
        ap = build_parser()
    except CommandError as e:
        print(f"manta: {e}", file=sys.stderr)
        return e.code
    args = ap.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        ap.print_help(sys.stderr)
        return 2
    try:
        return int(func(args) or 0)
    except CommandError as e:
        print(f"{args.command_prog}: {e}", file=sys.stderr)
        return e.code
