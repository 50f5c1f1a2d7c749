"""The FMI 3.0 functions (arrays, derivatives, state) of the shipped sources under
AddressSanitizer + UBSan (leaks included), as test_c_sanitize.py does for FMI 2.0."""
from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from tests.fmu.test_c_sanitize import sanitized_run

HARNESS = Path(__file__).parent / "fmu3_harness.c"


@pytest.mark.slow
@pytest.mark.parametrize("which", ["osc_fmu3", "quad_fmu3"])
def test_fmi3_calls_are_clean_under_sanitizers(which, request, tmp_path):
    from fmpy import read_model_description
    path = request.getfixturevalue(which)
    with zipfile.ZipFile(path) as zf:
        zf.extractall(tmp_path)
        listed = [n[len("sources/"):] for n in zf.namelist()
                  if n.startswith("sources/") and n.endswith(".c")]
    md = read_model_description(str(path))

    def first(causality, kind=None):
        v = next(v for v in md.modelVariables if v.causality == causality
                 and v.type == "Float64" and (kind is None or kind in v.name))
        return v.valueReference, int(v.dimensions[0].start) if v.dimensions else 1
    out, start = first("output"), first("parameter", "attitude_start")
    inp = first("input")
    out = sanitized_run(tmp_path, HARNESS, listed,
                        [md.guid, str(md.defaultExperiment.stepSize),
                         *[str(x) for x in (*out, *inp, *start)]])
    assert out.split() == ["3.0"]
