"""Loading a user's MODEL.py (a file that defines `build() -> World`)."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from typing import Any


def load_world(path: str | Path, **kwargs: Any) -> Any:
    """Import MODEL.py by path and return `build(**kwargs)`; errors say what to fix."""
    from .world import World
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"manta: model file {str(p)!r} does not exist")
    spec = importlib.util.spec_from_file_location(f"manta_model_{p.stem}", p)
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(p.parent.resolve()))
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.pop(0)
    build = getattr(module, "build", None)
    if not callable(build):
        raise AttributeError(f"manta: {p} must define build() -> World")
    world = build(**kwargs)
    if not isinstance(world, World):
        raise TypeError(f"manta: {p}: build() must return a manta.World, got {type(world).__name__}")
    return world
