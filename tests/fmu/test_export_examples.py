"""Every example that defines build() -> World exports to a valid FMU that reproduces its Sim."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from fmu_helpers import ROOT

EXAMPLES = sorted(p for p in (ROOT / "examples").glob("*.py")
                  if "def build(" in p.read_text(encoding="utf-8"))
DT, STEPS = 0.004, 60


def _load(example: Path):
    spec = importlib.util.spec_from_file_location(f"example_{example.stem}", example)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
@pytest.mark.parametrize("example", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_every_example_exports_a_valid_fmu_that_matches_sim(example: Path, quad_module,
                                                            ctypes_host, tmp_path):
    import fmu
    import manta
    from fmpy.validation import validate_fmu
    module = _load(example)
    path = tmp_path / f"{example.stem}.fmu"
    # win64: test_build_platforms; co-simulation only: this test steps it (each example's model
    # exchange is checked on the quadrotor and the falling ball, test_model_exchange.py)
    fmu.export(module.build(), path, dt=DT, platforms=["linux64"], kinds=("cs",))
    assert validate_fmu(str(path)) == []
    h = ctypes_host.FMU(ctypes_host.unzip(str(path), str(tmp_path / "x")))
    c = h.instantiate()
    assert h.start(c, {"noise_seed": 4}) == 0, h.messages
    states = h.md.names("local")
    vrs = [h.md.vr(n) for n in h.md.names("output") + states]
    got = []
    for k in range(STEPS):
        assert h.do_step(c, k * DT, DT) == 0, h.messages
        got.append(h.get_reals(c, vrs)[1])
    h.free(c)
    sim = manta.Sim(module.build(), DT, seed=4, parameters="all")
    want = []
    for _ in range(STEPS):
        y = sim.step()
        want.append(np.concatenate(
            [np.atleast_1d(y[s.name]) for s in sim.tick.output.slots]
            + [sim.tick.state.pack(sim.state)]))
    np.testing.assert_allclose(np.array(got), np.array(want), rtol=1e-12, atol=1e-12)
