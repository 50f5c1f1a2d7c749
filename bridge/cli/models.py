"""The model a SITL session flies: an FMU or a MODEL.py (by manta's one model loader), as a
stepper, with the note a model without ground deserves."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def load_stepper(args: argparse.Namespace):
    """The model of `args.model`: an FMU (at `--dt-us`, default its own step) or a MODEL.py's
    World as a Sim at `--dt-us`."""
    path = Path(args.model)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such model file. Pass a .py with build() or a .fmu")
    if path.suffix == ".fmu":
        from ..steppers import FmuStepper
        start = {"noise_seed": args.seed} if args.seed else {}
        if args.no_noise:
            start["noise_enabled"] = 0
        return FmuStepper(str(path), dt_us=args.dt_us, start_values=start)
    from ..steppers import SimStepper
    world = load_world(path, noise=not args.no_noise)
    warn_if_no_ground(world, path)
    return SimStepper.from_world(world, dt_us=args.dt_us, seed=args.seed,
                                 backend=getattr(args, "backend", "vm"))


def warn_if_no_ground(world, path: Path) -> None:
    """An autopilot boots disarmed with the motors off: without ground the craft free-falls."""
    from manta.fields import CollisionField
    if CollisionField not in world.fields:
        print(f"note: {path} has no ground (no CollisionField): while the autopilot boots with the "
              f"motors off the craft free-falls and it will not arm. Add a CollisionField and "
              f"Colliders (`manta docs sitl`, \"A ground to boot on\").", file=sys.stderr)


def load_world(path: Path, *, noise: bool = True):
    """`build()` of a model file (called as build(noise=False) for --no-noise), by manta's one
    model loader: its errors (ModelFileError, a ValueError) name the file and the line."""
    from manta.model_file import load_world as load_model_world
    return load_model_world(path) if noise else load_model_world(path, noise=False)
