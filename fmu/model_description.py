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
           structure=None, capabilities: Capabilities = Capabilities()) -> str:
    """modelDescription.xml of the FMU (FMI 2.0); `structure` (fmu.structure.Structure) gives
    the initial unknowns' dependencies, without it they are left open (may depend on all)."""
    units = sorted({v.unit for v in table.variables if v.unit})
    index = {v.name: i + 1 for i, v in enumerate(table.variables)}
    by_vr = {v.vr: i + 1 for i, v in enumerate(table.variables)}
    outputs = [index[v.name] for v in table.variables if v.causality == "output"]
    cs = _attrs([("modelIdentifier", model_identifier)] + capabilities.attributes())
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<fmiModelDescription " + _attrs([
            ("fmiVersion", "2.0"), ("modelName", model_name), ("guid", guid),
            ("description", description), ("generationTool", f"manta {version}"),
            ("variableNamingConvention", "structured"),
            ("numberOfEventIndicators", 0)]) + ">",
        f"  <CoSimulation {cs}>",
        "    <SourceFiles>",
        *[f"      <File name={quoteattr(s)}/>" for s in sources],
        "    </SourceFiles>",
        "  </CoSimulation>",
    ]
    lines += _common_sections(units, dt)
    lines += ["  <ModelVariables>",
              *[_variable(v) for v in table.variables],
              "  </ModelVariables>",
              "  <ModelStructure>"]
    if outputs:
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


def _initial_unknown(i: int, table: VariableTable, structure, by_vr) -> str:
    if structure is None:
        return f"      <Unknown index=\"{i}\"/>"
    v = table.variables[i - 1]
    deps = " ".join(str(by_vr[vr]) for vr in structure.initial_vrs(table, v.index))
    return f"      <Unknown index=\"{i}\" dependencies=\"{deps}\"/>"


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
            structure, capabilities: Capabilities3 = Capabilities3()) -> str:
    """modelDescription.xml of the FMI 3.0 FMU: one variable per slot (arrays), the same
    structure as FMI 2.0 (`render`) by value reference (source files are listed in
    sources/buildDescription.xml, as FMI 3.0 asks)."""
    units = sorted({v.unit for v in variables if v.unit})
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
        f"  <CoSimulation {cs}/>",
    ]
    lines += _common_sections(units, dt)
    lines += ["  <ModelVariables>",
              *[_variable3(v) for v in variables],
              "  </ModelVariables>",
              "  <ModelStructure>",
              # Held outputs: no dependency at a communication point (see fmu/structure.py).
              *[f"    <Output valueReference=\"{v.vr}\" dependencies=\"\"/>" for v in outputs]]
    for v in outputs:
        deps: set[int] = set()
        for k in range(v.size):
            deps |= {first.get(vr, vr) for vr in structure.initial_vrs(table, v.index + k)}
        lines.append(f"    <InitialUnknown valueReference=\"{v.vr}\" "
                     f"dependencies=\"{' '.join(str(d) for d in sorted(deps))}\"/>")
    lines += ["  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(lines)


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
