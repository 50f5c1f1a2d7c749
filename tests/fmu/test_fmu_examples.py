"""Every example that defines build() -> World exports to a valid FMU."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from fmu_helpers import ROOT

EXAMPLES = sorted(p for p in (ROOT / "examples").glob("*.py")
                  if "def build(" in p.read_text(encoding="utf-8"))


@pytest.mark.slow
@pytest.mark.parametrize("example", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_every_example_exports_a_valid_fmu(example: Path, quad_module, tmp_path):
    import fmu
    from fmpy.validation import validate_fmu
    spec = importlib.util.spec_from_file_location(f"example_{example.stem}", example)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    path = tmp_path / f"{example.stem}.fmu"
    fmu.export(module.build(), path, dt=0.004)
    assert validate_fmu(str(path)) == []
