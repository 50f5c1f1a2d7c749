"""Render the model-specific C of an FMU: casadi's code for the tick and the model table.

Pure functions of the tick: the same tick gives byte-identical C (cacheable by hash). The C
wrapper in `fmu/c/` is model-independent and calls `manta_step` / `manta_outputs` (casadi's
generated functions, hidden from the FMU's exported symbols) and reads `manta_model_info`.
"""
from __future__ import annotations

import math
import os
import tempfile
from importlib import resources
from typing import Mapping

import casadi

from manta import _deprecated as deprecated
from manta.runtime.backend import renamed
from manta.stepping.noise import noise_rates
from manta.trace.layout import rate_runs as _rate_runs   # (fmu.codegen.rate_runs: the deprecated twin)

from .errors import ExportError
from .variables import RANGES, VariableTable

CORE_SOURCES = ("manta_instance.c", "manta_values.c", "manta_state.c", "manta_derivatives.c",
                "manta_core.c", "manta_me.c")
# One thin wrapper per FMI version over the same core (manta_api.h).
VERSION_SOURCES = {2: "manta_fmi2.c", 3: "manta_fmi3.c"}
WRAPPER_SOURCES = (VERSION_SOURCES[2],) + CORE_SOURCES  # the FMI 2.0 set (kept for callers)
WRAPPER_HEADERS = ("manta_fmu.h", "manta_tick_config.h", "manta_api.h")
FMI3_HEADERS = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")
RNG_HEADER = "manta_rng.h"  # the core's C form of manta.runtime.rng (manta/runtime/csrc), one copy for both
SCHEDULE_HEADER = "manta_schedule.h"  # the rate schedule (manta.stepping.rates), Sim's own copy
TICK_C, TICK_H, MODEL_C = "manta_tick.c", "manta_tick.h", "manta_model.c"
DERIV_C = "manta_tick_derivatives.c"
_SIGNATURE = ("t", "x", "u", "w", "p")


def check_tick(tick) -> None:
    """Refuse a tick whose functions do not have the documented signature (docs/interfaces.md)."""
    sizes = {"t": 1, "x": tick.state.size, "u": tick.inputs.size, "w": tick.noise.size,
             "p": tick.params.size}
    problems = []
    for fname, f, n_out in (("step", tick.step, 2), ("outputs", tick.outputs, 1)):
        if f.n_in() != 5 or f.n_out() != n_out:
            problems.append(f"tick.{fname} takes {f.n_in()} inputs and gives {f.n_out()} outputs;"
                            f" expected (t, x, u, w, p) -> {n_out} outputs")
            continue
        for i, name in enumerate(_SIGNATURE):
            got = f.size_in(i)
            if got != (sizes[name], 1) and not (sizes[name] == 0 and 0 in got):
                problems.append(f"tick.{fname} input {i} ({name}) has shape {got}, the layout "
                                f"says ({sizes[name]}, 1)")
    outs = [("step", tick.step, 0, tick.state.size), ("step", tick.step, 1, tick.output.size),
            ("outputs", tick.outputs, 0, tick.output.size)]
    for fname, f, i, n in outs:
        if f.n_out() > i and f.size_out(i)[0] * f.size_out(i)[1] != n:
            problems.append(f"tick.{fname} output {i} has shape {f.size_out(i)}, expected ({n}, 1)")
    if problems:
        raise ExportError("the tick does not match the documented signature:\n  "
                          + "\n  ".join(problems))


def render_tick(tick) -> dict[str, str]:
    """casadi's C for `manta_step` and `manta_outputs` (manta_tick.c) and for the outputs'
    derivatives (manta_tick_derivatives.c, a second unit so the two compile in parallel);
    double precision, with headers."""
    check_tick(tick)
    outputs = renamed(tick.outputs, "manta_outputs")
    files = _generate(TICK_C, "manta_tick_", [renamed(tick.step, "manta_step"), outputs])
    files.update(_generate(DERIV_C, "manta_dtick_", derivative_functions(outputs)))
    return with_direct_step(files)


def with_direct_step(files: dict[str, str]) -> dict[str, str]:
    """`files` (render_tick's) with `manta_step_direct(t, x, u, w, p, x_next, y)` added to
    manta_tick.c where the step is straight-line code: casadi's lines of `manta_step` as one
    function of restrict pointers (`manta.runtime.c_build.tick_body`, the form Sim's C runtime
    compiles: no pointer table, no null test per number), returning the finite check of what
    it wrote (0 exactly when all is finite). The same lines in the same order, so the same
    numbers as `manta_step`; the core's doStep calls it where manta_tick.h defines
    MANTA_STEP_DIRECT (fmu/c/manta_core.c). Otherwise `files` unchanged (casadi's call)."""
    from manta.runtime.c_build import tick_body
    src = files[TICK_C]
    start = src.find("static int casadi_f0(")
    end = src.find("\n}\n", start)
    if start < 0 or end < 0 or "/* manta_step:" not in src[max(start - 200, 0):start]:
        return files
    body = tick_body(src[start:end + 3], "manta_step_body")
    if body is None:
        return files
    ins = ", ".join(f"const casadi_real *A{k}" for k in range(5))
    out = dict(files)
    out[TICK_C] = (src + "\n/* manta_step's lines inlined (fmu/codegen.py with_direct_step) */\n"
                   + body + f"CASADI_SYMBOL_EXPORT double manta_step_direct({ins}, "
                   "casadi_real *R0, casadi_real *R1) {\n"
                   "  return manta_step_body(A0, A1, A2, A3, A4, R0, R1);\n}\n")
    out[TICK_H] = files[TICK_H] + (
        "\n/* manta_step as one function (t, x, u, w, p) -> (x_next, y): 0 where all is finite */"
        "\n#define MANTA_STEP_DIRECT 1\n#ifdef __cplusplus\nextern \"C\"\n#endif\n"
        f"double manta_step_direct({ins}, casadi_real *R0, casadi_real *R1);\n")
    return out


def _generate(name: str, prefix: str, functions) -> dict[str, str]:
    cg = casadi.CodeGenerator(name, {"with_header": True, "casadi_real": "double",
                                     "with_export": True, "prefix": prefix})
    cg.add_include("manta_tick_config.h", True)
    try:
        for f in functions:
            cg.add(f)
        with tempfile.TemporaryDirectory(prefix="manta_cg_") as tmp:
            cg.generate(tmp + os.sep)
            return {n: _read(os.path.join(tmp, n)) for n in (name, name[:-2] + ".h")}
    except RuntimeError as e:
        raise ExportError(f"casadi cannot generate C for this tick ({e}); every node of the "
                          f"tick must support code generation (no external or callback "
                          f"functions)") from e


def generate_c(name: str, prefix: str, functions) -> dict[str, str]:
    """casadi's C for `functions` (already under their C names) as `name` and its header, as
    render_tick generates its units: the public form for fmu/model_exchange.py."""
    return _generate(name, prefix, functions)


def c_array(ctype: str, name: str, values, fmt) -> str:
    """A static const C array (public form, for fmu/model_exchange.py)."""
    return _c_array(ctype, name, values, fmt)


def derivative_functions(outputs: casadi.Function) -> tuple[casadi.Function, casadi.Function]:
    """casadi's forward and reverse modes of the outputs, as `manta_outputs_fwd`
    (t, x, u, w, p, y, dt, dx, du, dw, dp) -> dy and `manta_outputs_adj`
    (t, x, u, w, p, y, ay) -> (at, ax, au, aw, ap): one directional or adjoint derivative
    each, at the cost of a few output evaluations (fmu/c/manta_derivatives.c calls them)."""
    return (renamed(outputs.forward(1), "manta_outputs_fwd"),
            renamed(outputs.reverse(1), "manta_outputs_adj"))


def _read(path: str) -> str:
    with open(path, encoding="utf-8") as fh:
        return fh.read()


def wrapper_files(fmi_version: int = 2) -> dict[str, str]:
    """The model-independent wrapper C files shipped in fmu/c/ for one FMI version, manta's
    noise generator and (FMI 3.0) the FMI 3.0 headers of the installed fmpy."""
    root = resources.files("fmu") / "c"
    names = (VERSION_SOURCES[fmi_version],) + CORE_SOURCES + WRAPPER_HEADERS
    files = {name: (root / name).read_text(encoding="utf-8") for name in names}
    files[RNG_HEADER] = rng_header()
    files[SCHEDULE_HEADER] = runtime_header(SCHEDULE_HEADER)
    if fmi_version == 3:
        files.update(fmi3_headers())
    return files


def fmi3_headers() -> dict[str, str]:
    """The FMI 3.0 headers shipped with fmpy (fmpy/c-code), by name, as text (they go into
    sources/ with the model's C; the FMI 2.0 ones, whose types the core uses, come from
    build.fmi_headers as for every FMU)."""
    from .errors import CompileError
    root = _fmpy_c_code()
    missing = [h for h in FMI3_HEADERS if not (root / h).is_file()]
    if missing:
        raise CompileError(f"fmpy at {root.parent} lacks the FMI 3.0 headers {missing}; "
                           f"upgrade fmpy (`pip install -U fmpy`, 0.3.x ships them)")
    return {h: (root / h).read_text(encoding="utf-8") for h in FMI3_HEADERS}


def _fmpy_c_code():
    from pathlib import Path
    import fmpy
    return Path(os.path.dirname(fmpy.__file__)) / "c-code"


def rng_header() -> str:
    """manta/runtime/csrc/manta_rng.h: the generator of manta/runtime/rng.py in C, bit for bit."""
    return runtime_header(RNG_HEADER)


def runtime_header(name: str) -> str:
    """A C header of manta's runtime (manta/runtime/csrc/`name`), shipped as it is so the FMU
    and Sim's C share one copy."""
    return (resources.files("manta.runtime") / "csrc" / name).read_text(encoding="utf-8")


def _c_double(v: float, what: str) -> str:
    v = float(v)
    if not math.isfinite(v):
        raise ExportError(f"{what} = {v!r} is not finite; give it a finite value before export")
    r = repr(v)
    return r if ("." in r or "e" in r) else r + ".0"


def _c_array(ctype: str, name: str, values, fmt) -> str:
    items = [fmt(v) for v in values] or ["0"]
    body = ",\n    ".join(", ".join(items[i:i + 6]) for i in range(0, len(items), 6))
    return f"static const {ctype} {name}[{len(items)}] = {{\n    {body}\n}};\n"


def _c_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def render_model(tick, table: VariableTable, *, model_identifier: str, guid: str,
                 noise_enabled: bool = True, seed: int = 0) -> str:
    """manta_model.c: sizes, defaults, rates, sigma and names of one model."""
    dt = float(tick.dt)
    so3 = [s.offset for s in tick.state.slots if s.manifold.is_rotation]
    reals = [v for v in table.variables if v.type == "Real"]
    # the same runs, rates and sigmas Sim's C runtime is built from (manta.trace.layout)
    u_runs, y_runs = tick.inputs.rate_runs(), tick.output.rate_runs()
    # the noise channels by the rate of the ticks that read them (Sim's RT_W_RATE_INDEX):
    # doStep draws a rated channel only where it is due
    w_runs = _rate_runs(noise_rates(tick)) if tick.noise.size else []
    arrays = [
        _c_array("double", "x_start", tick.state.defaults(),
                 lambda v: _c_double(v, "an initial state value")),
        _c_array("double", "u_start", tick.inputs.defaults(),
                 lambda v: _c_double(v, "an input default")),
        _c_array("double", "p_start", tick.params.defaults(),
                 lambda v: _c_double(v, "a parameter default")),
        _c_array("double", "sigma", tick.noise.component_sigmas(),
                 lambda v: _c_double(v, "a noise sigma")),
        _c_array("manta_run", "u_runs", u_runs,
                 lambda r: f"{{{r[0]}, {r[1]}, {_c_double(r[2], 'an input rate')}}}"),
        _c_array("manta_run", "y_runs", y_runs,
                 lambda r: f"{{{r[0]}, {r[1]}, {_c_double(r[2], 'an output rate')}}}"),
        _c_array("manta_run", "w_runs", w_runs,
                 lambda r: f"{{{r[0]}, {r[1]}, {_c_double(r[2], 'a noise rate')}}}"),
        _c_array("int", "so3_offsets", so3, str),
        _c_array("char *const", "real_names", [v.name for v in reals], _c_string),
    ]
    first = ", ".join(str(table.first_vr(r)) for r in RANGES)
    n_real = table.n_real
    return (
        f"/* Generated by manta's FMU exporter: the model table of {model_identifier}. */\n"
        '#include "manta_fmu.h"\n\n'
        "#if defined(__GNUC__) && !defined(_WIN32)\n#pragma GCC visibility push(hidden)\n#endif\n\n"
        + "\n".join(arrays) +
        "\nconst manta_model manta_model_info = {\n"
        f"    {_c_string(model_identifier)},\n"
        f"    {_c_string(guid)},\n"
        f"    {_c_double(dt, 'dt')},\n"
        f"    {tick.state.size}, {tick.inputs.size}, {tick.output.size}, {tick.noise.size}, "
        f"{tick.params.size},\n"
        f"    {{{first}}},\n"
        f"    {n_real}, {n_real}, {n_real + 1},\n"
        "    x_start, u_start, p_start, sigma,\n"
        f"    {len(u_runs)}, {len(y_runs)}, u_runs, y_runs,\n"
        f"    {len(so3)}, so3_offsets,\n"
        "    real_names,\n"
        f"    {int(seed)}, {1 if noise_enabled else 0},\n"
        f"    {len(w_runs)}, w_runs\n"
        "};\n\n"
        "#if defined(__GNUC__) && !defined(_WIN32)\n#pragma GCC visibility pop\n#endif\n"
    )


def render_fmi3_table(table: VariableTable, variables) -> str:
    """The FMI 3.0 array table (`manta_fmi3_info`, manta_api.h), appended to manta_model.c of
    an FMI 3.0 FMU: the number of components at each array's first Real reference."""
    sizes = [0] * table.n_real
    vr_time = next(v.vr for v in variables if v.causality == "independent")
    for v in variables:
        if v.type == "Float64" and v.causality != "independent":
            sizes[v.vr] = v.size
    return (
        "\n/* FMI 3.0: the size of the array at each first component reference, 0 elsewhere */\n"
        "#if defined(__GNUC__) && !defined(_WIN32)\n#pragma GCC visibility push(hidden)\n#endif\n"
        '#include "manta_api.h"\n'
        + _c_array("int", "fmi3_sizes", sizes, str) +
        f"const manta_fmi3_model manta_fmi3_info = {{fmi3_sizes, {vr_time}}};\n"
        "#if defined(__GNUC__) && !defined(_WIN32)\n#pragma GCC visibility pop\n#endif\n"
    )


def all_sources(tick_files: Mapping[str, str], model_c: str, *, fmi_version: int = 2
                ) -> dict[str, str]:
    """Every file of sources/, by name, in a stable order."""
    files = dict(wrapper_files(fmi_version))
    files.update(tick_files)
    files[MODEL_C] = model_c
    return dict(sorted(files.items()))


def c_sources(files: Mapping[str, str]) -> list[str]:
    """The compilation units among `files` (what <SourceFiles> lists)."""
    return sorted(n for n in files if n.endswith(".c"))


__getattr__ = deprecated.module_getattr(__name__)  # rate_runs: registered by fmu.variables
