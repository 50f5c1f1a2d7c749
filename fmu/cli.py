"""`manta fmu export MODEL.py -o quad.fmu --dt 0.004`: the FMU exporter on the command line.

The `manta` console script discovers this through the entry point `manta.commands: fmu` and
calls `register(subparsers)`, then `args.func(args)`.
"""
from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

from .errors import CompileError, ExportError


def register(subparsers) -> argparse.ArgumentParser:
    """Add `fmu` (with its `export` sub-command) to the `manta` command's subparsers."""
    fmu = subparsers.add_parser("fmu", help="export a World as an FMI 2.0 co-simulation FMU",
                                description="FMI 2.0 co-simulation FMUs of manta models.")
    fmu.set_defaults(func=lambda args: (fmu.print_help(), 2)[1])
    sub = fmu.add_subparsers(dest="fmu_command", metavar="COMMAND")
    exp = sub.add_parser("export", help="compile MODEL.py's World and write an .fmu",
                         description="Compile the World that MODEL.py's build() returns and "
                                     "write it as a standalone FMU (C only, no Python inside).")
    exp.add_argument("model", type=Path, help="a Python file defining build() -> World")
    exp.add_argument("-o", "--output", type=Path, default=None,
                     help="the .fmu to write (default: MODEL's name with .fmu)")
    exp.add_argument("--dt", type=float, required=True, help="the FMU's fixed step in seconds")
    exp.add_argument("--model-identifier", default=None,
                     help="C identifier of the FMU (default: the output file's stem)")
    exp.add_argument("--integrator", default="rk4", choices=("rk4", "euler"))
    exp.add_argument("--seed", type=int, default=0, help="start value of noise_seed")
    exp.add_argument("--no-noise", action="store_true", help="noise_enabled starts false")
    exp.add_argument("--no-cache", action="store_true", help="always recompile the C")
    exp.set_defaults(func=run_export)
    return fmu


def load_model(path: Path):
    """Import MODEL.py by path and return its build() -> World."""
    path = Path(path)
    if not path.is_file():
        raise ExportError(f"model file {str(path)!r} does not exist; pass a Python file that "
                          f"defines build() -> World")
    name = "manta_model_" + "".join(ch if ch.isalnum() else "_" for ch in path.stem)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(path.resolve().parent))
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.pop(0)
    build = getattr(module, "build", None)
    if not callable(build):
        raise ExportError(f"{path} defines no build() function; add `def build() -> World:` "
                          f"returning the world to export")
    return build


def run_export(args) -> int:
    from .export import export
    output = args.output or args.model.with_suffix(".fmu").name
    try:
        world = load_model(args.model)()
        report = export(world, output, dt=args.dt, model_identifier=args.model_identifier,
                        integrator=args.integrator, seed=args.seed, noise=not args.no_noise,
                        use_cache=not args.no_cache)
    except (ExportError, CompileError) as e:
        print(f"manta fmu export: {e}", file=sys.stderr)
        return 1
    print(report.summary())
    return 0


def main(argv: list[str] | None = None) -> int:
    """Standalone entry (`python -m fmu.cli fmu export ...`), the same as `manta fmu ...`."""
    parser = argparse.ArgumentParser(prog="manta")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
