"""Render modelDescription.xml and sources/buildDescription.xml (pure: same input, same bytes)."""
from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from .variables import Variable, VariableTable

LOG_CATEGORIES = (("logEvents", "lifecycle and information messages (debug logging on)"),
                  ("logStatusError", "errors: refused calls and failed steps"))


@dataclass(frozen=True)
class Capabilities:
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
    providesDirectionalDerivative: bool = False

    def attributes(self) -> list[tuple[str, str]]:
        out = []
        for name, value in self.__dict__.items():
            out.append((name, ("true" if value else "false") if isinstance(value, bool)
                        else str(value)))
        return out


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
        body = f"<Integer start=\"{int(v.start)}\"/>"
    else:
        body = f"<Boolean start=\"{'true' if v.start else 'false'}\"/>"
    return f"    <ScalarVariable {head}>\n      {body.replace(' />', '/>')}\n    </ScalarVariable>"


def render(table: VariableTable, *, model_name: str, model_identifier: str, guid: str,
           description: str, dt: float, sources: list[str], version: str,
           capabilities: Capabilities = Capabilities()) -> str:
    """modelDescription.xml of the FMU."""
    units = sorted({v.unit for v in table.variables if v.unit})
    index = {v.name: i + 1 for i, v in enumerate(table.variables)}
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
    if units:
        lines += ["  <UnitDefinitions>",
                  *[f"    <Unit name={quoteattr(u)}/>" for u in units],
                  "  </UnitDefinitions>"]
    lines += ["  <LogCategories>",
              *[f"    <Category {_attrs([('name', n), ('description', d)])}/>"
                for n, d in LOG_CATEGORIES],
              "  </LogCategories>",
              f"  <DefaultExperiment startTime=\"0.0\" stepSize={quoteattr(_fmt_real(dt))}/>",
              "  <ModelVariables>",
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
                  *[f"      <Unknown index=\"{i}\"/>" for i in sorted(outputs)],
                  "    </InitialUnknowns>"]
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
