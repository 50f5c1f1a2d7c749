"""The command line's part of signal maps: `--map`, `--write-map` and what is printed about the
model (shared by the PX4 and ArduPilot branches of `manta sitl`)."""
from __future__ import annotations

import argparse
import sys

from ..maps.mapping import write_map_template


def add_map_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--map", help="TOML map per craft: overrides (imu, mag, gps, actuators), "
                                 "autopilot and port, signal maps (frames, units, forms); "
                                 "`manta docs sitl`")
    p.add_argument("--write-map", action="store_true", help="write MODEL.map.toml next to the "
                   "model (the guessed signal map, to edit) and exit")


def write_map(stepper, model: str) -> int:
    """--write-map: the guessed signal map as MODEL.map.toml next to the model; exit code."""
    try:
        path = write_map_template(stepper, model)
    except FileExistsError as e:
        print(f"manta sitl: {e}", file=sys.stderr)
        return 2
    print(f"wrote {path}: check each line, then fly with --map {path}")
    return 0


def print_model(stepper) -> None:
    """How the model is driven and which signals a signal map converts (FMU, SignalView)."""
    for who in (getattr(stepper, "inner", None), stepper):
        describe = getattr(who, "describe", None)
        if describe is not None:
            print("\n".join(describe()))
