"""`manta fmu export MODEL.py -o quad.fmu [--dt 0.004]`: the FMU exporter on the command line.

The `manta` console script discovers this through the entry point `manta.commands: fmu` and
calls `register(subparsers)`, then `args.func(args)`.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from manta.cli.command import DEFAULT_DT

from .errors import CompileError, ExportError


def register(subparsers) -> argparse.ArgumentParser:
    """Add `fmu` (with its `export` sub-command) to the `manta` command's subparsers."""
    fmu = subparsers.add_parser("fmu", help="export a World as an FMI co-simulation FMU",
                                description="FMI 2.0 and 3.0 co-simulation FMUs of manta "
                                            "models.")
    fmu.set_defaults(func=lambda args: (fmu.print_help(), 2)[1])
    sub = fmu.add_subparsers(dest="fmu_command", metavar="COMMAND")
    exp = sub.add_parser("export", help="compile MODEL.py's World and write an .fmu",
                         description="Compile the World that MODEL.py's build() returns and "
                                     "write it as a standalone FMU (C only, no Python inside).")
    exp.add_argument("model", type=Path, help="a Python file defining build() -> World")
    exp.add_argument("-o", "--output", type=Path, default=None,
                     help="the .fmu to write (default: MODEL's name with .fmu)")
    exp.add_argument("--dt", type=float, default=DEFAULT_DT,
                     help=f"the FMU's fixed step in seconds (default {DEFAULT_DT}, as `manta run`)")
    exp.add_argument("--model-identifier", default=None,
                     help="C identifier of the FMU (default: the output file's stem)")
    exp.add_argument("--integrator", default="rk4", choices=("rk4", "euler"))
    exp.add_argument("--seed", type=int, default=0, help="start value of noise_seed")
    exp.add_argument("--no-noise", action="store_true", help="noise_enabled starts false")
    exp.add_argument("--no-cache", action="store_true", help="always recompile the C")
    add_platforms_option(exp)
    add_fmi_option(exp)
    from .model_exchange import add_kinds_option
    add_kinds_option(exp)
    exp.set_defaults(func=run_export)
    return fmu


def add_platforms_option(parser: argparse.ArgumentParser) -> None:
    """`--platforms linux64,win64`: the binaries/ folders to build (default: every platform
    whose compiler is installed; a missing cross compiler is named with its Debian package)."""
    from .build import PLATFORMS
    known = "; ".join(f"FMI {v}: {', '.join(t)}" for v, t in PLATFORMS.items())
    parser.add_argument("--platforms", type=_platform_list, default=None, metavar="P1,P2",
                        help=f"binaries to build, comma-separated ({known}); default: the "
                             f"host's and every platform whose cross compiler is installed")


def _platform_list(text: str) -> list[str]:
    names = [p.strip() for p in text.split(",") if p.strip()]
    if not names:
        raise argparse.ArgumentTypeError(f"{text!r} names no platform; e.g. linux64,win64")
    return names
def add_fmi_option(parser: argparse.ArgumentParser) -> None:
    """`--fmi {2,3}`: the FMI version of the exported FMU (2.0 stays the default)."""
    parser.add_argument("--fmi", type=int, choices=(2, 3), default=2, metavar="{2,3}",
                        help="FMI version of the co-simulation FMU: 2 (FMI 2.0, default) or "
                             "3 (FMI 3.0: adjoint derivatives; vectors as scalars name[i] "
                             "unless --fmi3-arrays)")


def run_export(args) -> int:
    """`manta fmu export`: a bad model file, world or option is a CommandError of one line
    (`manta.cli` prints it after `manta fmu export:`); an export that fails exits 1."""
    from manta.cli import CommandError, user_errors
    from manta.model_file import load_world

    from .export import export
    output = args.output or args.model.with_suffix(".fmu").name
    if not (math.isfinite(args.dt) and args.dt > 0):
        raise CommandError(f"--dt must be a positive number of seconds, got {args.dt}")
    arrays = _fmi3_arrays(args)
    try:
        with user_errors(code=1):
            world = load_world(args.model)
        report = export(world, output, dt=args.dt, model_identifier=args.model_identifier,
                        integrator=args.integrator, seed=args.seed, noise=not args.no_noise,
                        use_cache=not args.no_cache, fmi_version=args.fmi,
                        platforms=args.platforms, kinds=args.kinds,
                        fmi3_arrays=arrays)
    except (ExportError, CompileError) as e:
        raise CommandError(str(e), code=1) from e
    print(report.summary())
    return 0


def _fmi3_arrays(args) -> bool:
    """`--fmi3-arrays` is about FMI 3.0's arrays: with `--fmi 2` it is a one-line error."""
    from manta.cli import CommandError
    if args.fmi3_arrays and args.fmi != 3:
        raise CommandError("--fmi3-arrays writes FMI 3.0 arrays, but this is an FMI 2.0 export "
                           "(scalars only): add --fmi 3, or drop --fmi3-arrays")
    return bool(args.fmi3_arrays)


def main(argv: list[str] | None = None) -> int:
    """Standalone entry (`python -m fmu.cli fmu export ...`): the `manta` command itself."""
    from manta.cli import main as manta_main
    return manta_main(argv)


if __name__ == "__main__":
    sys.exit(main())
