"""Loading a user's MODEL.py for the command line: `manta.model_file` is the one loader; this
module keeps the name `load_world` that `manta fmu export` imports."""
from __future__ import annotations

from .model_file import load_model, load_world

__all__ = ["load_model", "load_world"]
