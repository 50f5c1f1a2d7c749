"""FMI 3.0 vector layout: scalars `name[1]`, ..., as in FMI 2.0 (the default), or arrays.

By default every vector slot of an FMI 3.0 FMU is written as scalars with the FMI 2.0 naming
and value references: one `Float64` per component, its reference that of the FMI 2.0
component, so the C core needs nothing else (`manta_fmi3_info.sizes` is 1 everywhere) and a run
equals the FMI 2.0 FMU's bit for bit. `fmi3_arrays=True` (`manta fmu export --fmi 3
--fmi3-arrays`) writes each vector slot as one `Float64` array with `<Dimension>` instead.

The default follows what the importers read (checked with the exported quadrotor, both
interfaces):

| importer | FMI 3.0 scalars | FMI 3.0 arrays |
|---|---|---|
| fmpy 0.3 (`simulate_fmu`, `FMU3Slave`/`FMU3Model`) | yes | yes |
| Reference-FMUs' fmusim 0.0.39 | yes | yes (one CSV column per array) |
| OMSimulator (OpenModelica, its sources of 2026-01-28, 287953c4) | a scalar tick yes; the quadrotor refused at load: it reads FMI 3.0 `dependencies` as FMI 2.0 1-based indices, not value references (its value reference 0 is "index 0") | no: it reads every variable as one value (`fmi3_getFloat64(..., nValues = 1)`, no `<Dimension>` read) |
| the FMU Compliance Checker (FMI Library 2.0.3) | no FMI 3.0 at all | no FMI 3.0 at all |

Scalars are read by fmpy and fmusim, and by OMSimulator where no dependency names value
reference 0 or one past its variable count (its FMI 3.0 dependency bug, above; the runs are
tests/fmu/test_export_omsimulator.py, strict xfails for the quadrotor); arrays by fmpy and
fmusim only.
"""
from __future__ import annotations

from .variables import ArrayVariable, VariableTable, fmi3_trailing


def scalar_variables(table: VariableTable) -> tuple[ArrayVariable, ...]:
    """The FMI 3.0 variables as scalars, in the FMI 2.0 order and numbering of `table`, then
    noise_seed (Int32), noise_enabled and `time` (as `fmi3_variables` orders them)."""
    out: list[ArrayVariable] = []
    for v in table.variables:
        if v.type != "Real":
            continue
        start = None if v.start is None else (float(v.start),)
        out.append(ArrayVariable(v.name, v.vr, "Float64", v.causality, v.variability, v.initial,
                                 start, size=1, unit=v.unit, description=v.description,
                                 range=v.range, index=v.index))
    return (*out, *fmi3_trailing(table))


def add_arrays_option(parser) -> None:
    """`--fmi3-arrays/--no-fmi3-arrays` of `manta fmu export` (default: scalars)."""
    import argparse
    parser.add_argument("--fmi3-arrays", action=argparse.BooleanOptionalAction, default=False,
                        help="with --fmi 3: write each vector slot as one FMI 3.0 array with "
                             "<Dimension> (read by fmpy and fmusim, not by OMSimulator). "
                             "Default (--no-fmi3-arrays): scalars name[1], name[2], ... with "
                             "the FMI 2.0 names and value references, read by every FMI 3.0 "
                             "importer checked (fmpy, fmusim, OMSimulator)")
