"""FMI 3.0 for tools that read no arrays (`fmi3_arrays=False`, `--no-fmi3-arrays`): vectors as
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
