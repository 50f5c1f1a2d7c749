"""Shared test setup: the example models and tests/ helper modules are importable."""
from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for _path in (ROOT / "examples", ROOT / "tests"):   # example models; shared test helpers
    if str(_path) not in sys.path:
        sys.path.insert(0, str(_path))
