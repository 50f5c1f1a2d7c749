"""FMI 3.0 without arrays: every vector slot written as scalars `name[1]`, ..., as in FMI 2.0.

FMI 3.0 tools that read no arrays (OMSimulator v3.0.0 reads an array as one value: it simulated
the FMI 3.0 quadrotor writing only time and the throttles) get the FMI 2.0 naming and value
references: one `Float64` per component, its reference that of the FMI 2.0 component, so the
C core needs nothing else (`manta_fmi3_info.sizes` is 1 everywhere). The default stays arrays
(`fmi3_arrays=True`, `--fmi3-arrays`): fmpy and the Reference-FMUs' fmusim read them, and
they are FMI 3.0's own form; `fmi3_arrays=False` (`--no-fmi3-arrays`) writes scalars.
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
    """`--fmi3-arrays/--no-fmi3-arrays` of `manta fmu export`."""
    import argparse
    parser.add_argument("--fmi3-arrays", action=argparse.BooleanOptionalAction, default=True,
                        help="FMI 3.0: vector slots as arrays (default) or, with "
                             "--no-fmi3-arrays, as scalars name[1], ... for tools that read no "
                             "arrays (OMSimulator)")
