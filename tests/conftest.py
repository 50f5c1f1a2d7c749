"""Shared test setup: the example models and tests/ helper modules are importable."""
from __future__ import annotations

import os
import sys
from pathlib import Path

# The default backend ("auto") compiles every new tick to C (seconds each); the suite builds
# hundreds of small worlds and steps each briefly, so it runs on the VM unless told otherwise
# (tests of the default itself clear this; MANTA_BACKEND=c runs the suite compiled).
os.environ.setdefault("MANTA_BACKEND", "vm")

ROOT = Path(__file__).resolve().parents[1]
for _path in (ROOT / "examples", ROOT / "tests" / "support"):   # example models; test helpers
    if str(_path) not in sys.path:
        sys.path.insert(0, str(_path))
