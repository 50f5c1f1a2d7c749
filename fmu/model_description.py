"""Render modelDescription.xml and sources/buildDescription.xml (pure: same input, same bytes)."""
from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from .variables import ArrayVariable, Variable, VariableTable

LOG_CATEGORIES = (("logEvents", "lifecycle and information messages (debug logging on)"),
                  ("logStatusError", "errors: refused calls and failed steps"))


class _Flags:
    """A dataclass of <CoSimulation> flags as XML attribute pairs, in declaration order."""

    def attributes(self) -> list[tuple[str, str]]:
        out = []
        for name, value in self.__dict__.items():
            out.append((name, ("true" if value else "false") if isinstance(value, bool)
                        else str(value)))
        return out


@dataclass(frozen=True)
class Capabilities(_Flags):
    """The <CoSimulation> flags this wrapper implements."""

    needsExecutionTool: bool = False
    canHandleVariableCommunicationStepSize: bool = True
    canInterpolateInputs: bool = False
    maxOutputDerivativeOrder: int = 0
    canRunAsynchronuously: bool = False
    canBeInstantiatedOnlyOncePerProcess: bool = False
    canNotUseMemoryManagementFunctions: bool = False
    canGetAndSetFMUstate: bool = True
    canSerializeFMUstate: bool = True
    providesDirectionalDerivative: bool = True


def _attrs(pairs) -> str:
    return " ".join(f"{k}={quoteattr(str(v))}" for k, v in pairs if v is not None and v != "")


def _fmt_real(v: float) -> str:
    return repr(float(v))


def _variable(v: Variable) -> str:
    head = _attrs([("name", v.name), ("valueReference", v.vr), ("description", v.description),
                   ("causality", v.causality), ("variability", v.variability),
                   ("initial", v.initial)])
    if v.type == "Real":
        start = None if v.start is None else _fmt_real(v.start)
        body = f"<Real {_attrs([('unit', v.unit), ('start', start)])}/>"
    elif v.type == "Integer":
        body = f"<Integer start=\"{int(v.start or 0)}\"/>"
    else:
        body = f"<Boolean start=\"{'true' if v.start else 'false'}\"/>"
    return f"    <ScalarVariable {head}>\n      {body.replace(' />', '/>')}\n    </ScalarVariable>"


def _common_sections(units: list[str], dt: float) -> list[str]:
    """UnitDefinitions, LogCategories and DefaultExperiment (the same in FMI 2.0 and 3.0)."""
    lines = []
    if units:
        lines += ["  <UnitDefinitions>",
                  *[f"    <Unit name={quoteattr(u)}/>" for u in units],
                  "  </UnitDefinitions>"]
    return lines + [
        "  <LogCategories>",
        *[f"    <Category {_attrs([('name', n), ('description', d)])}/>"
          for n, d in LOG_CATEGORIES],
        "  </LogCategories>",
        f"  <DefaultExperiment startTime=\"0.0\" stepSize={quoteattr(_fmt_real(dt))}/>"]


def render(table: VariableTable, *, model_name: str, model_identifier: str, guid: str,
           description: str, dt: float, sources: list[str], version: str,
           structure=None, capabilities: Capabilities = Capabilities(), me=None) -> str:
    """modelDescription.xml of the FMU (FMI 2.0); `structure` (fmu.structure.Structure) gives
    the initial unknowns' dependencies, without it they are left open (may depend on all);
    `me` (fmu.model_exchange.MEParts) adds model exchange and says which interfaces exist."""
    kinds = me.kinds if me is not None else ("cs",)
    info = me.info if me is not None else None
    ders = list(info.derivatives) if info is not None else []
    units = sorted({v.unit for v in table.variables if v.unit} | {v.unit for v in ders if v.unit})
    variables = list(table.variables) + ders
    index = {v.name: i + 1 for i, v in enumerate(variables)}
    by_vr = {v.vr: i + 1 for i, v in enumerate(variables)}
    outputs = [index[v.name] for v in table.variables if v.causality == "output"]
    cs = _attrs([("modelIdentifier", model_identifier)] + capabilities.attributes())
    me_attrs = _attrs([("modelIdentifier", model_identifier)] + CapabilitiesME().attributes())
    sources_xml = ["    <SourceFiles>",
                   *[f"      <File name={quoteattr(s)}/>" for s in sources],
                   "    </SourceFiles>"]
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<fmiModelDescription " + _attrs([
            ("fmiVersion", "2.0"), ("modelName", model_name), ("guid", guid),
            ("description", description), ("generationTool", f"manta {version}"),
            ("variableNamingConvention", "structured"),
            ("numberOfEventIndicators", 0)]) + ">",
    ]
    if "me" in kinds:
        lines += [f"  <ModelExchange {me_attrs}>", *sources_xml, "  </ModelExchange>"]
    if "cs" in kinds:
        lines += [f"  <CoSimulation {cs}>", *sources_xml, "  </CoSimulation>"]
    lines += _common_sections(units, dt)
    state_vr = {v.index: v.vr for v in table.by_range("state")}
    lines += ["  <ModelVariables>",
              *[_variable(v) for v in table.variables],
              *[_der_variable(d, by_vr[state_vr[d.index]]) for d in ders],
              "  </ModelVariables>",
              "  <ModelStructure>"]
    if info is not None:
        lines += _me_structure2(table, me, by_vr, index, outputs, structure)
    elif outputs:
        # After fmi2DoStep the outputs are those of the tick just run; setting an input does
        # not change them before the next step: no direct feedthrough, so no dependencies.
        lines += ["    <Outputs>",
                  *[f"      <Unknown index=\"{i}\" dependencies=\"\"/>" for i in outputs],
                  "    </Outputs>",
                  "    <InitialUnknowns>",
                  *[_initial_unknown(i, table, structure, by_vr) for i in sorted(outputs)],
                  "    </InitialUnknowns>"]
    lines += ["  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def _me_structure2(table: VariableTable, me, by_vr, index, outputs, structure) -> list[str]:
    """FMI 2.0 ModelStructure with model exchange: Outputs and Derivatives depend on the
    continuous states and the unrated inputs (the graph's sparsity); InitialUnknowns are the
    outputs, the derivatives and the continuous states, on inputs, parameters and starts."""
    info, st = me.info, me.structure
    state_vr = {v.index: v.vr for v in table.by_range("state")}
    in_first = table.first_vr("input")

    def idx(r: str, i: int) -> int:
        return by_vr[state_vr[info.xc[i]]] if r == "state" else by_vr[in_first + i]
    out_rows = [f"      <Unknown index=\"{i}\" dependencies=\"{_me_deps(st.out[k], idx)}\"/>"
                for k, i in enumerate(outputs)]
    der_idx = [by_vr[d.vr] for d in info.derivatives]
    der_rows = [f"      <Unknown index=\"{i}\" dependencies=\"{_me_deps(st.der[k], idx)}\"/>"
                for k, i in enumerate(der_idx)]
    initial: dict[int, list[int]] = {}
    for k, i in enumerate(outputs):
        initial[i] = structure.initial_vrs(table, table.variables[i - 1].index) \
            if structure is not None else []
    for k, i in enumerate(der_idx):
        initial[i] = _me_initial(st.der_initial[k], table)
    for k, x in enumerate(info.xc):
        initial[by_vr[state_vr[x]]] = _state_starts(table, x, st.so3)
    init_rows = [f"      <Unknown index=\"{i}\" dependencies=\""
                 f"{' '.join(str(j) for j in sorted(by_vr[vr] for vr in initial[i]))}\"/>"
                 for i in sorted(initial)]
    return (["    <Outputs>", *out_rows, "    </Outputs>"] if outputs else []) + \
        (["    <Derivatives>", *der_rows, "    </Derivatives>"] if der_rows else []) + \
        ["    <InitialUnknowns>", *init_rows, "    </InitialUnknowns>"]


def _initial_unknown(i: int, table: VariableTable, structure, by_vr) -> str:
    if structure is None:
        return f"      <Unknown index=\"{i}\"/>"
    v = table.variables[i - 1]
    deps = " ".join(str(by_vr[vr]) for vr in structure.initial_vrs(table, v.index))
    return f"      <Unknown index=\"{i}\" dependencies=\"{deps}\"/>"


@dataclass(frozen=True)
class CapabilitiesME(_Flags):
    """The FMI 2.0 <ModelExchange> flags (fmu/c/manta_me.c)."""

    needsExecutionTool: bool = False
    completedIntegratorStepNotNeeded: bool = False
    canBeInstantiatedOnlyOncePerProcess: bool = False
    canNotUseMemoryManagementFunctions: bool = False
    canGetAndSetFMUstate: bool = True
    canSerializeFMUstate: bool = True
    providesDirectionalDerivative: bool = True


@dataclass(frozen=True)
class CapabilitiesME3(_Flags):
    """The FMI 3.0 <ModelExchange> attributes (fmu/c/manta_me.c)."""

    needsExecutionTool: bool = False
    canBeInstantiatedOnlyOncePerProcess: bool = False
    canGetAndSetFMUState: bool = True
    canSerializeFMUState: bool = True
    providesDirectionalDerivatives: bool = True
    providesAdjointDerivatives: bool = False
    providesPerElementDependencies: bool = False
    needsCompletedIntegratorStep: bool = True
    providesEvaluateDiscreteStates: bool = False


def _me_deps(deps, index_of) -> str:
    """Dependencies (range, i) of fmu.model_exchange.MEStructure as ModelVariables indices
    (FMI 2.0) or value references (FMI 3.0) through `index_of(range, i)`."""
    return " ".join(str(d) for d in sorted({index_of(r, i) for r, i in deps}))


def _me_initial(deps, table: VariableTable) -> list[int]:
    """Initial dependencies (range, i) as FMI 2.0 value references (noise: its sigma, the
    seed and the switch)."""
    from .structure import noise_vrs
    return noise_vrs(deps, table)


def _state_starts(table: VariableTable, state_index: int, so3) -> list[int]:
    """The `_start` value references a continuous state's initial value depends on."""
    first = table.first_vr("start")
    return [first + k for k in so3.get(state_index, (state_index,))]


def _der_variable(v: Variable, state_index: int) -> str:
    head = _attrs([("name", v.name), ("valueReference", v.vr), ("description", v.description),
                   ("causality", v.causality), ("variability", v.variability),
                   ("initial", v.initial)])
    real = _attrs([("unit", v.unit), ("derivative", state_index)])
    return f"    <ScalarVariable {head}>\n      <Real {real}/>\n    </ScalarVariable>"


@dataclass(frozen=True)
class Capabilities3(_Flags):
    """The <CoSimulation> attributes of the FMI 3.0 wrapper (fmu/c/manta_fmi3.c)."""

    needsExecutionTool: bool = False
    canBeInstantiatedOnlyOncePerProcess: bool = False
    canGetAndSetFMUState: bool = True
    canSerializeFMUState: bool = True
    providesDirectionalDerivatives: bool = True
    providesAdjointDerivatives: bool = True
    providesPerElementDependencies: bool = False
    canHandleVariableCommunicationStepSize: bool = True
    maxOutputDerivativeOrder: int = 0
    providesIntermediateUpdate: bool = False
    canReturnEarlyAfterIntermediateUpdate: bool = False
    hasEventMode: bool = False
    providesEvaluateDiscreteStates: bool = False


def _start3(v: ArrayVariable) -> str | None:
    if v.start is None:
        return None
    if v.type == "Boolean":
        return " ".join("true" if x else "false" for x in v.start)
    if v.type == "Int32":
        return " ".join(str(int(x)) for x in v.start)
    return " ".join(_fmt_real(x) for x in v.start)


def _variable3(v: ArrayVariable) -> str:
    head = _attrs([("name", v.name), ("valueReference", v.vr), ("description", v.description),
                   ("causality", v.causality), ("variability", v.variability),
                   ("initial", v.initial), ("unit", v.unit or None), ("start", _start3(v))])
    if v.size > 1:
        return f"    <{v.type} {head}>\n      <Dimension start=\"{v.size}\"/>\n    </{v.type}>"
    return f"    <{v.type} {head}/>"


def render3(variables: tuple[ArrayVariable, ...], table: VariableTable, *, model_name: str,
            model_identifier: str, guid: str, description: str, dt: float, version: str,
            structure, capabilities: Capabilities3 = Capabilities3(), me=None) -> str:
    """modelDescription.xml of the FMI 3.0 FMU: one variable per slot (arrays), the same
    structure as FMI 2.0 (`render`) by value reference (source files are listed in
    sources/buildDescription.xml, as FMI 3.0 asks)."""
    kinds = me.kinds if me is not None else ("cs",)
    info = me.info if me is not None else None
    der_arrays = list(info.arrays) if info is not None else []
    units = sorted({v.unit for v in variables if v.unit} | {v.unit for v in der_arrays if v.unit})
    first = {}  # component vr -> the vr of the array holding it
    for v in variables:
        if v.type == "Float64" and v.causality != "independent":
            first.update({v.vr + k: v.vr for k in range(v.size)})
    outputs = [v for v in variables if v.causality == "output"]
    cs = _attrs([("modelIdentifier", model_identifier)] + capabilities.attributes()
                + [("fixedInternalStepSize", _fmt_real(dt))])
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<fmiModelDescription " + _attrs([
            ("fmiVersion", "3.0"), ("modelName", model_name), ("instantiationToken", guid),
            ("description", description), ("generationTool", f"manta {version}"),
            ("variableNamingConvention", "structured")]) + ">",
    ]
    if "me" in kinds:
        lines.append("  <ModelExchange " + _attrs([("modelIdentifier", model_identifier)]
                                                  + CapabilitiesME3().attributes()) + "/>")
    if "cs" in kinds:
        lines.append(f"  <CoSimulation {cs}/>")
    lines += _common_sections(units, dt)
    lines += ["  <ModelVariables>",
              *[_variable3(v) for v in variables],
              *[_der_variable3(d, table) for d in der_arrays],
              "  </ModelVariables>",
              "  <ModelStructure>"]
    if info is not None:
        return "\n".join(lines + _me_structure3(variables, table, me, first, structure)
                         + ["  </ModelStructure>", "</fmiModelDescription>", ""])
    # Held outputs: no dependency at a communication point (see fmu/structure.py).
    lines += [f"    <Output valueReference=\"{v.vr}\" dependencies=\"\"/>" for v in outputs]
    for v in outputs:
        deps: set[int] = set()
        for k in range(v.size):
            deps |= {first.get(vr, vr) for vr in structure.initial_vrs(table, v.index + k)}
        lines.append(f"    <InitialUnknown valueReference=\"{v.vr}\" "
                     f"dependencies=\"{' '.join(str(d) for d in sorted(deps))}\"/>")
    lines += ["  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def _der_variable3(d: ArrayVariable, table: VariableTable) -> str:
    state_vr = table.first_vr("state") + d.index
    head = _attrs([("name", d.name), ("valueReference", d.vr), ("description", d.description),
                   ("causality", d.causality), ("variability", d.variability),
                   ("initial", d.initial), ("unit", d.unit or None), ("derivative", state_vr)])
    if d.size > 1:
        return f"    <Float64 {head}>\n      <Dimension start=\"{d.size}\"/>\n    </Float64>"
    return f"    <Float64 {head}/>"


def _me_structure3(variables, table: VariableTable, me, first, structure) -> list[str]:
    """FMI 3.0 ModelStructure with model exchange, by array value reference (see
    `_me_structure2`)."""
    info, st = me.info, me.structure
    state_first = table.first_vr("state")
    in_first = table.first_vr("input")

    def vr_of(r: str, i: int) -> int:
        vr = state_first + info.xc[i] if r == "state" else in_first + i
        return first.get(vr, vr)

    def initial_of(vrs) -> str:
        return " ".join(str(d) for d in sorted({first.get(vr, vr) for vr in vrs}))
    out = []
    outputs = [v for v in variables if v.causality == "output"]
    for v in outputs:
        deps = [d for k in range(v.size) for d in st.out[v.index + k]]
        out.append(f"    <Output valueReference=\"{v.vr}\" dependencies=\"{_me_deps(deps, vr_of)}\"/>")
    pos = {x: k for k, x in enumerate(info.xc)}
    for d in info.arrays:
        deps = [e for k in range(d.size) for e in st.der[pos[d.index + k]]]
        out.append(f"    <ContinuousStateDerivative valueReference=\"{d.vr}\" "
                   f"dependencies=\"{_me_deps(deps, vr_of)}\"/>")
    initial: dict[int, str] = {}
    for v in outputs:
        initial[v.vr] = initial_of([vr for k in range(v.size)
                                    for vr in structure.initial_vrs(table, v.index + k)])
    for d in info.arrays:
        initial[d.vr] = initial_of([vr for k in range(d.size)
                                    for vr in _me_initial(st.der_initial[pos[d.index + k]], table)])
        initial[state_first + d.index] = initial_of(
            [vr for k in range(d.size) for vr in _state_starts(table, d.index + k, st.so3)])
    out += [f"    <InitialUnknown valueReference=\"{vr}\" dependencies=\"{deps}\"/>"
            for vr, deps in sorted(initial.items())]
    return out


def render_build_description(*, model_identifier: str, sources: list[str]) -> str:
    """sources/buildDescription.xml (the FMI 3.0 build description, read by FMI 2.0.4 tools)."""
    return "\n".join([
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<fmiBuildDescription fmiVersion="3.0">',
        f"  <BuildConfiguration modelIdentifier={quoteattr(model_identifier)}>",
        '    <SourceFileSet language="C99">',
        *[f"      <SourceFile name={quoteattr(s)}/>" for s in sources],
        "    </SourceFileSet>",
        "  </BuildConfiguration>",
        "</fmiBuildDescription>",
        "",
    ])
