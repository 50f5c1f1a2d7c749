"""The model a SITL session flies: an FMU, a MODEL.py or an SDFormat vehicle (a `.sdf`, a
`.sdf.jinja`, a model folder, `model://name` on GZ_SIM_RESOURCE_PATH / GAZEBO_MODEL_PATH /
SDF_PATH), by manta's one model loader, as a stepper, with the note a model without ground
deserves."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def load_stepper(args: argparse.Namespace):
    """The model of `args.model`: an FMU (at `--dt-us`, default its own step), or a MODEL.py's
    or an SDF vehicle's World as a Sim at `--dt-us`."""
    check_model(args.model)
    path = Path(args.model)
    if path.suffix == ".fmu":
        from ..steppers import FmuStepper
        start = {"noise_seed": args.seed} if args.seed else {}
        if args.no_noise:
            start["noise_enabled"] = 0
        return FmuStepper(str(path), dt_us=args.dt_us, start_values=start)
    from ..steppers import SimStepper
    world = load_world(args.model, noise=not args.no_noise, dt_us=args.dt_us)
    warn_if_no_ground(world, path)
    return SimStepper.from_world(world, dt_us=args.dt_us, seed=args.seed,
                                 backend=getattr(args, "backend", "vm"))


def check_model(model: str) -> None:
    """FileNotFoundError naming what a model may be, unless `model` is one: an existing .py,
    .fmu or SDF file or folder, or a `model://` URI (resolved, with the paths searched, when
    loaded)."""
    from manta.sdf import is_sdf_path
    if str(model).startswith("model://"):
        return
    path = Path(model)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such model file or folder. Pass a .py with build(), "
                                "a .fmu, or an SDF vehicle (.sdf, .sdf.jinja, a model folder "
                                "with model.config, or model://name)")
    if path.is_dir() and not is_sdf_path(path):
        raise FileNotFoundError(f"{path} is a folder without model.config: pass its .sdf, or a "
                                "model folder (one with model.config)")


def warn_if_no_ground(world, path: Path) -> None:
    """An autopilot boots disarmed with the motors off: without ground the craft free-falls."""
    from manta.fields import CollisionField
    if CollisionField not in world.fields:
        print(f"note: {path} has no ground (no CollisionField): while the autopilot boots with the "
              f"motors off the craft free-falls and it will not arm. Add a CollisionField and "
              f"Colliders (`manta docs sitl`, \"A ground to boot on\").", file=sys.stderr)


def load_world(path: Path | str, *, noise: bool = True, dt_us: int | None = None):
    """`build()` of a model file (called as build(noise=False) for --no-noise), or an SDF
    vehicle's World (its IMU noise densities at the tick `dt_us`), by manta's one model loader:
    its errors (ModelFileError, SdfError, both ValueErrors) name the file and the line."""
    from manta.model_file import load_world as load_model_world
    from manta.sdf import is_sdf_path
    kwargs: dict = {} if noise else {"noise": False}
    if is_sdf_path(path) and dt_us:
        kwargs["dt"] = dt_us * 1e-6
    return load_model_world(path, **kwargs)


def model_exists(model: str) -> bool:
    """Whether `model` names something to load: an existing path, or a `model://` URI."""
    return str(model).startswith("model://") or Path(model).exists()


def use_sdf_actuator_map(args: argparse.Namespace) -> None:
    """An SDF vehicle flown without `--map` flies by its own channel list (the mavlink
    interface's `<control_channels>`, ArduPilotPlugin's `<control>`, the motor models'
    motorNumber): `args.map` becomes that map, written where `manta inspect MODEL --actuators
    map.toml` would write it (a temporary file here), and a note says so. Nothing for any other
    model, or when a map is given."""
    from manta.sdf import import_sdf, is_sdf_path
    if getattr(args, "map", None) or not is_sdf_path(args.model):
        return
    import tempfile
    dt = (args.dt_us or 4000) * 1e-6
    model = import_sdf(args.model, dt=dt, noise=not args.no_noise)
    if not model.actuators:
        return
    text = model.flight_map_toml()
    folder = Path(tempfile.mkdtemp(prefix="manta-sdf-map-"))
    path = folder / "actuators.toml"
    path.write_text(text, encoding="utf-8")
    args.map = str(path)
    print(f"note: {args.model} flies by its own actuator map ({len(model.actuators)} channels, "
          f"written to {path}; `manta inspect {args.model} --actuators map.toml` writes it to "
          f"edit, then --map map.toml)", file=sys.stderr)
