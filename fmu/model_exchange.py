"""Model Exchange: the tick's continuous dynamics for an importer's own solver (FMI 2.0, 3.0).

The archive holds one binary for both interfaces (`kinds`, default co-simulation and model
exchange); the C core is fmu/c/manta_core.c under fmu/c/manta_me.c.

- Continuous states: every component of the state slots the integrators integrate (the rigid
  body and joint coordinates and rates, `SlotRole.is_continuous`), named as the state locals
  (`quad.position[1]`); their derivatives `der(quad.position[1])` are
  `tick.dynamics(t, x, u, w, p)[0]`, the function the tick's RK4 stages call (the same graph).
- Everything else a tick does happens at time events on the tick grid t0 + n dt: discrete
  part states take `tick.dynamics(...)[1]` computed at the start of the tick (as in Sim), the
  quaternions are renormalised (`valuesOfContinuousStatesChanged`), rated inputs are latched,
  rated outputs published and the noise block n + 1 is drawn by the counter-based generator.
  Between events, unrated inputs act at once and unrated outputs are evaluated at (t, x).
- Directional derivatives: casadi's forward mode of `tick.dynamics` (`manta_dynamics_fwd`).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi

from . import codegen
from .errors import ExportError
from .variables import ArrayVariable, Variable, VariableTable

KINDS = ("cs", "me")
ME_C, ME_H = "manta_me_tick.c", "manta_me_tick.h"
DER = "der({})"


def check_kinds(kinds, tick) -> tuple[str, ...]:
    """The interfaces to export, in KINDS order; refuses unknown names and ME without dynamics."""
    if isinstance(kinds, str):
        kinds = [k.strip() for k in kinds.split(",") if k.strip()]
    chosen = tuple(dict.fromkeys(kinds or ()))
    bad = [k for k in chosen if k not in KINDS]
    if bad or not chosen:
        raise ExportError(f"kinds = {list(kinds or ())!r}: an FMU offers co-simulation 'cs' "
                          f"and/or model exchange 'me'; pass e.g. kinds=('cs', 'me') "
                          f"(`--kinds cs,me`)")
    controllers = tuple(getattr(tick, "controllers", None) or ())
    if "me" in chosen and controllers:
        raise ExportError(
            f"model exchange: the tick has controllers in it ({', '.join(controllers)}: a "
            f"ClosedLoopTick, manta/trace/closed_loop.py). They run once per tick on the state "
            f"at t_n and hold their commands until t_n+1, which a continuous-time model "
            f"exchange FMU cannot express yet (the commands would be discrete states set at "
            f"the same time event that reads them); this FMU offers co-simulation only. Export "
            f"it with kinds=('cs',) (`--kinds cs`), or export the world without its "
            f"ControlPart and close the loop in the importer, around a model exchange FMU")
    if "me" in chosen and getattr(tick, "dynamics", None) is None:
        raise ExportError("model exchange needs tick.dynamics (t, x, u, w, p) -> (xdot, "
                          "x_discrete, y), which World.compile gives; this tick has none: "
                          "export it with kinds=('cs',)")
    return tuple(k for k in KINDS if k in chosen)


def continuous_components(tick) -> list[int]:
    """State components integrated in continuous time, in state order."""
    from manta.trace.layout import SlotRole
    out: list[int] = []
    for s in tick.state.slots:
        if SlotRole(s.role).is_continuous:
            out += range(s.offset, s.offset + s.size)
    return out


@dataclass(frozen=True)
class MEInfo:
    """What model exchange adds to the variable table: the derivative variables."""

    xc: tuple[int, ...]                  # state component of each continuous state
    first_der: int                       # value reference of der(first continuous state)
    derivatives: tuple[Variable, ...]    # FMI 2.0 scalars, one per continuous state
    arrays: tuple[ArrayVariable, ...]    # FMI 3.0, one per continuous state slot


def me_info(tick, table: VariableTable, *, scalar: bool = False) -> MEInfo:
    """Derivative variables after noise_seed, noise_enabled and (FMI 3.0) time; `scalar`:
    FMI 3.0 derivatives one per component (fmu/fmi3_scalars.py)."""
    from manta.trace.layout import SlotRole
    first = table.n_real + 3
    xc = continuous_components(tick)
    pos = {i: k for k, i in enumerate(xc)}
    states = {v.index: v for v in table.by_range("state")}
    ders = tuple(Variable(DER.format(states[i].name), first + k, "Real", "local", "continuous",
                          "calculated", None, unit=_der_unit(states[i].unit),
                          description=f"time derivative of {states[i].name}",
                          range="der", index=i)
                 for k, i in enumerate(xc))
    arrays = []
    if scalar:
        arrays = [ArrayVariable(d.name, d.vr, "Float64", "local", "continuous", "calculated",
                                None, unit=d.unit, description=d.description, range="der",
                                index=d.index) for d in ders]
    for s in (() if scalar else tick.state.slots):
        if SlotRole(s.role).is_continuous:
            arrays.append(ArrayVariable(DER.format(s.name), first + pos[s.offset], "Float64",
                                        "local", "continuous", "calculated", None, size=s.size,
                                        unit=_der_unit(s.unit or ""),
                                        description=f"time derivative of {s.name}",
                                        range="der", index=s.offset))
    return MEInfo(tuple(xc), first, ders, tuple(arrays))


def _der_unit(unit: str) -> str:
    """The unit of a derivative: `m` -> `m/s`; '' when the state has none."""
    if not unit:
        return ""
    return f"{unit}/s" if unit != "1" else "1/s"


def render_me_tick(tick) -> dict[str, str]:
    """casadi's C for `manta_dynamics` (t, x, u, w, p) -> (xdot, x_discrete, y), its forward
    mode `manta_dynamics_fwd`, and `manta_xdot` (t, x, u, w, p) -> xdot, the part of the graph
    a solver's right-hand side needs (manta_me_tick.c)."""
    dyn = _dense(tick.dynamics, "manta_dynamics")
    fwd = _dense(dyn.forward(1), "manta_dynamics_fwd")
    args = [casadi.SX.sym(dyn.name_in(i), dyn.sparsity_in(i)) for i in range(dyn.n_in())]
    xdot = casadi.Function("manta_xdot", args, [dyn.call(args)[0]],
                           [dyn.name_in(i) for i in range(dyn.n_in())], ["xdot"],
                           {"cse": True})
    return codegen.generate_c(ME_C, "manta_metick_", [dyn, fwd, xdot])


def _dense(f: casadi.Function, name: str) -> casadi.Function:
    """`f` (an SX function) under the C name `name`, its outputs dense."""
    args = [casadi.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    return casadi.Function(name, args, [casadi.densify(o) for o in f.call(args)],
                           [f.name_in(i) for i in range(f.n_in())],
                           [f.name_out(i) for i in range(f.n_out())])


def render_me_table(tick, info: MEInfo | None) -> str:
    """`manta_me_info` (manta_fmu.h), appended to manta_model.c: NULL functions without ME."""
    head = ("\n/* Model exchange: the continuous states and the dynamics (fmu/c/manta_me.c) */\n"
            "#if defined(__GNUC__) && !defined(_WIN32)\n#pragma GCC visibility push(hidden)\n"
            "#endif\n")
    tail = "#if defined(__GNUC__) && !defined(_WIN32)\n#pragma GCC visibility pop\n#endif\n"
    if info is None:
        return head + "const manta_me_model manta_me_info = {0, NULL, 0, NULL, NULL, NULL, " \
                      "NULL, NULL, NULL, NULL, NULL};\n" + tail
    nx = tick.state.size
    cont = [0] * nx
    for i in info.xc:
        cont[i] = 1
    sizes = [0] * max(len(info.xc), 1)
    for a in info.arrays:
        sizes[a.vr - info.first_der] = a.size
    return (head + f'#include "{ME_H}"\n'
            + codegen.c_array("int", "me_xc", info.xc, str)
            + codegen.c_array("int", "me_is_continuous", cont, str)
            + codegen.c_array("int", "me_der_sizes", sizes, str)
            + f"const manta_me_model manta_me_info = {{{len(info.xc)}, me_xc, {info.first_der}, "
              "me_is_continuous, me_der_sizes, manta_dynamics, manta_dynamics_fwd,\n"
              "    manta_dynamics_work, manta_dynamics_fwd_work, manta_xdot, manta_xdot_work};\n"
            + tail)


@dataclass(frozen=True)
class MEStructure:
    """Dependencies by (range, index) as in fmu.structure: for each derivative (continuous
    state k) and each output, in continuous time (continuous states 'state', unrated inputs
    'input') and at initialization ('input', 'param', 'start', 'noise')."""

    der: tuple[tuple[tuple[str, int], ...], ...]
    der_initial: tuple[tuple[tuple[str, int], ...], ...]
    out: tuple[tuple[tuple[str, int], ...], ...]
    so3: dict[int, tuple[int, ...]]          # state component -> its quaternion's components


def _rows(f: casadi.Function, out: int, arg: int) -> list[set[int]]:
    n = f.numel_out(out)
    rows: list[set[int]] = [set() for _ in range(n)]
    if n == 0 or f.numel_in(arg) == 0:
        return rows
    oi, ii = f.jac_sparsity(out, arg).get_triplet()
    for j, i in zip(oi, ii):
        rows[j].add(i)
    return rows


def me_structure(tick, info: MEInfo) -> MEStructure:
    """Exact sparsity of xdot and y w.r.t. the continuous states, inputs, parameters, noise."""
    from manta.trace.layout import component_rates
    f = _dense(tick.dynamics, "dynamics")
    rated_u = {j for j, r in enumerate(component_rates(tick.inputs.slots)) if r > 0}
    cont = set(info.xc)
    pos = {i: k for k, i in enumerate(info.xc)}
    blocks = {i: range(s.offset, s.offset + 4) for s in tick.state.slots
              if s.kind.is_rotation for i in range(s.offset, s.offset + 4)}

    def continuous(out: int, j_rows) -> list[tuple[tuple[str, int], ...]]:
        xs, us = _rows(f, out, 1), _rows(f, out, 2)
        return [tuple([("state", pos[i]) for i in sorted(xs[j]) if i in cont]
                      + [("input", i) for i in sorted(us[j]) if i not in rated_u])
                for j in j_rows]

    def initial(out: int, j_rows) -> list[tuple[tuple[str, int], ...]]:
        xs, us, ws, ps = (_rows(f, out, a) for a in (1, 2, 3, 4))
        rows = []
        for j in j_rows:
            starts: set[int] = set()
            for i in xs[j]:
                starts |= set(blocks.get(i, (i,)))
            rows.append(tuple([("input", i) for i in sorted(us[j])]
                              + [("param", i) for i in sorted(ps[j])]
                              + [("start", i) for i in sorted(starts)]
                              + [("noise", i) for i in sorted(ws[j])]))
        return rows
    return MEStructure(der=tuple(continuous(0, info.xc)), der_initial=tuple(initial(0, info.xc)),
                       out=tuple(continuous(2, range(tick.output.size))),
                       so3={i: tuple(r) for i, r in blocks.items()})


@dataclass(frozen=True)
class MEParts:
    """Everything model exchange adds to an export: C files, the model table's suffix, the
    derivative variables and their structure (None without model exchange)."""

    kinds: tuple[str, ...]
    files: dict[str, str]
    table_c: str
    info: MEInfo | None
    structure: MEStructure | None


def default_kinds(tick) -> tuple[str, ...]:
    """Both interfaces when the tick has its dynamics (World.compile), else co-simulation."""
    return KINDS if getattr(tick, "dynamics", None) is not None else ("cs",)


def me_parts(tick, table: VariableTable, kinds, *, scalar: bool = False) -> MEParts:
    kinds = check_kinds(default_kinds(tick) if kinds is None else kinds, tick)
    if "me" not in kinds:
        return MEParts(kinds, {}, render_me_table(tick, None), None, None)
    info = me_info(tick, table, scalar=scalar)
    return MEParts(kinds, render_me_tick(tick), render_me_table(tick, info), info,
                   me_structure(tick, info))


def add_kinds_option(parser) -> None:
    """`--kinds cs,me` of `manta fmu export`: the interfaces in the archive (default both),
    and `--fmi3-arrays/--no-fmi3-arrays` (FMI 3.0 vectors as arrays or, by default,
    scalars: fmu/fmi3_scalars.py)."""
    from .fmi3_scalars import add_arrays_option
    add_arrays_option(parser)
    parser.add_argument("--kinds", default=None, metavar="cs,me",
                        help="interfaces of the FMU, comma-separated: cs (co-simulation), me "
                             "(model exchange); default: both, in one archive")
