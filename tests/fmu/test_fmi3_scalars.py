"""FMI 3.0 for tools that read no arrays (the default, `fmi3_arrays=False`): vectors as
scalars `name[1]`, ... with the FMI 2.0 value references; the same values as the FMI 2.0 FMU
(co-simulation bit for bit, model exchange too) and a valid model description."""
from __future__ import annotations

import numpy as np
import pytest

from fmu_helpers import QUAD_DT

import fmpy  # the FMI peer of these tests (a dependency of manta)
from fmpy import read_model_description


def _start(quad_module):
    hv = quad_module.hover_throttle()
    thr = {f"quad.m{i}.throttle": hv * 1.02 for i in range(1, 5)}
    thr["quad.m1.throttle"] = hv * 1.04
    return thr


def test_scalars_are_valid_and_named_as_fmi2(quad3_scalars, quad_fmu):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(quad3_scalars)) == []
    md3, md2 = read_model_description(str(quad3_scalars)), read_model_description(str(quad_fmu))
    assert md3.fmiVersion == "3.0"
    assert not any(v.dimensions for v in md3.modelVariables)
    v2 = {v.name: v.valueReference for v in md2.modelVariables}
    v3 = {v.name: v.valueReference for v in md3.modelVariables if v.name != "time"}
    assert v3 == v2      # the same names and references, derivatives included
    assert md3.numberOfContinuousStates == md2.numberOfContinuousStates == 13


@pytest.mark.parametrize("noise", [False, True])
def test_cosimulation_equals_fmi2_bit_for_bit(quad3_scalars, quad_fmu, quad_module, noise):
    outs = [v.name for v in read_model_description(str(quad_fmu)).modelVariables
            if v.causality == "output"]
    start = dict(_start(quad_module), noise_enabled=noise, noise_seed=3)
    r2 = fmpy.simulate_fmu(str(quad_fmu), stop_time=100 * QUAD_DT, output=outs,
                           start_values=start)
    r3 = fmpy.simulate_fmu(str(quad3_scalars), stop_time=100 * QUAD_DT, output=outs,
                           start_values=start)
    for n in outs:
        np.testing.assert_array_equal(r3[n], r2[n])


def test_model_exchange_equals_fmi2(quad3_scalars, quad_fmu, quad_module):
    names = ["quad.position[1]", "quad.position[2]", "quad.position[3]", "quad.imu.gyro[3]"]
    kw = dict(fmi_type="ModelExchange", solver="Euler", step_size=QUAD_DT,
              output_interval=QUAD_DT, stop_time=0.5, output=names,
              start_values=dict(_start(quad_module), noise_enabled=False))
    r2, r3 = fmpy.simulate_fmu(str(quad_fmu), **kw), fmpy.simulate_fmu(str(quad3_scalars), **kw)
    for n in names:
        np.testing.assert_array_equal(r3[n], r2[n])


BALL = ("from manta import Craft, GravityField, World\n"
        "from manta.parts import Mass\n\n\n"
        "def build():\n"
        "    w = World()\n"
        "    w.add(GravityField(g=(0.0, 0.0, -9.81)))\n"
        "    c = w.add(Craft('ball', position=(0.0, 0.0, 100.0)))\n"
        "    c.add(Mass('body', mass=0.5, moi=(0.002, 0.002, 0.002)))\n"
        "    return w\n")


def test_scalars_are_the_fmi3_default_and_arrays_an_option(tmp_path, capsys):
    """`manta fmu export --fmi 3` writes scalars (what every FMI 3.0 importer checked reads:
    fmu/fmi3_scalars.py); `--fmi3-arrays` writes arrays; the summary says which."""
    from manta.cli import main
    model = tmp_path / "ball.py"
    model.write_text(BALL)
    common = ["fmu", "export", str(model), "--dt", "0.01", "--fmi", "3", "--kinds", "cs",
              "--platforms", "x86_64-linux"]
    assert main([*common, "-o", str(tmp_path / "s.fmu")]) == 0
    assert "FMI 3.0 vectors: scalars name[1]" in capsys.readouterr().out
    md = read_model_description(str(tmp_path / "s.fmu"))
    assert not any(v.dimensions for v in md.modelVariables)
    assert {"ball.position[1]", "ball.position[3]"} <= {v.name for v in md.modelVariables}
    assert main([*common, "-o", str(tmp_path / "a.fmu"), "--fmi3-arrays"]) == 0
    assert "FMI 3.0 vectors: arrays with <Dimension>" in capsys.readouterr().out
    arrays = {v.name: v for v in read_model_description(str(tmp_path / "a.fmu")).modelVariables}
    assert "ball.position[1]" not in arrays
    assert int(arrays["ball.position"].dimensions[0].start) == 3


def test_arrays_asked_of_fmi2_are_refused_naming_the_fix(osc_tick, tmp_path, capsys):
    import fmu
    from fmu.errors import ExportError
    from manta.cli import main
    with pytest.raises(ExportError, match=r"fmi_version = 2: .* pass fmi_version=3"):
        fmu.export_tick(osc_tick, tmp_path / "x.fmu", fmi3_arrays=True)
    model = tmp_path / "ball.py"
    model.write_text(BALL)
    assert main(["fmu", "export", str(model), "--fmi3-arrays", "-o", str(tmp_path / "b.fmu")]
                ) != 0
    assert "add --fmi 3, or drop --fmi3-arrays" in capsys.readouterr().err
    assert not (tmp_path / "b.fmu").exists()


def test_the_export_help_names_both_layouts(capsys):
    from manta.cli import main
    with pytest.raises(SystemExit):
        main(["fmu", "export", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--fmi3-arrays, --no-fmi3-arrays" in text
    assert "scalars name[1], name[2], ..." in text and "not by OMSimulator" in text
