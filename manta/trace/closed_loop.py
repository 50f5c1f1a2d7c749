"""Controllers in the tick: a world's ControlParts composed with its open-loop tick.

`close(world, tick)` returns `tick` itself for a world without a `manta.parts.control.ControlPart`,
else a `ClosedLoopTick`: one pure step `(t, x, u, w, p) -> (x_next, y)` that first runs every
controller on the state and the outputs of tick n, writes its commands into the inputs it names,
steps the open-loop tick with them and advances the controllers' States. It is a Tick like any
other: Sim, BatchSim, the generated C runtime, the EKF, trim/LQR and the FMU step it unchanged.

The timing is the Python closed loop's (`sim.run(inputs=lambda t, outputs: ...)`), so the two
give the same runs: the controller reads the outputs published at tick n. Those are the previous
step's, kept in the state as `<controller>.held_<output>` slots (the outputs a controller reads,
and only those), with a flag `<controller>.primed`. Right after a reset the flag is 0 and the
step reads the outputs of the reset state computed without noise (the reset's own outputs read
noise block 0, which the step from tick 0 does not receive); `manta.control.start(sim, state)`
resets and then writes the reset's published outputs into the held slots (flag 1), which makes
the first command the Python loop's exactly, noise included. A controller that reads only
states and inputs has neither.

What the tick cannot do is refused when the world compiles, naming the controller: reading a
rated output (it is sample-and-held by the runtime, between ticks, not in the step), commanding
a rated input (latched by the runtime) and two controllers commanding one input.
Every command is also an output, `<controller>.<input>` (the own craft's prefix dropped:
`quad.ctl.m1_throttle`): the command the step from that tick applies, as a trajectory records
the inputs of the Python loop.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from ..ir.errors import tracing_part
from ..ir.frames import CraftFrame
from ..ir.values import Scalar, Vec3
from ..parts.control import ControlContext, ControlPart, ControlUpdate, sx
from .layout import Layout, Slot, SlotRole
from .tick import Tick

if TYPE_CHECKING:  # pragma: no cover
    from ..craft import Craft
    from ..world import World


class ControlTraceError(ValueError):
    """A controller asks for what the tick cannot do (a rated output, a rated input, a name
    the tick lacks, one input commanded twice); the message names the controller."""


class ClosedLoopTick(Tick):
    """A Tick with its controllers inside (see the module docstring). Besides a Tick's:
    `open_loop` (the tick without them), `controllers` (their names), `commanded` (input name ->
    controller), `held` ((output name, held state slot) pairs) and `primed` (the flag's slot,
    None when no controller reads an output)."""

    open_loop: Tick
    controllers: tuple[str, ...]
    commanded: dict[str, str]
    held: tuple[tuple[str, str], ...]
    primed: str | None
    command_outputs: dict[str, str]


@dataclass
class _Traced:
    """One controller traced: its commands and next States as expressions of the open tick's
    t, x, u, p and the read outputs' placeholders."""

    name: str
    part: ControlPart
    craft: Craft
    commands: dict[str, Any]
    new_state: dict[str, Any]


class _Symbols:
    """The open tick's symbols and the placeholders of the outputs the controllers read."""

    def __init__(self, tick: Tick) -> None:
        self.tick = tick
        self.t = ca.SX.sym("t")
        self.x = ca.SX.sym("x", tick.state.size)
        self.u = ca.SX.sym("u", tick.inputs.size)
        self.w = ca.SX.sym("w", tick.noise.size)
        self.p = ca.SX.sym("p", tick.params.size)
        self.y: dict[str, ca.SX] = {}         # output name -> placeholder
        self.readers: dict[str, str] = {}     # output name -> first controller reading it

    def reader(self, who: str) -> Any:
        """`read(kind, name)` of a ControlContext for the controller `who`."""
        layouts = {"state": (self.tick.state, self.x), "input": (self.tick.inputs, self.u),
                   "parameter": (self.tick.params, self.p), "output": (self.tick.output, None)}

        def read(kind: str, slot_name: str) -> ca.SX:
            layout, vec = layouts[kind]
            if slot_name not in layout:
                raise ControlTraceError(f"{who}: control(ctx) reads the {kind} {slot_name!r}, "
                                        f"which the tick does not have. "
                                        f"{layout.describe_unknown(slot_name)}")
            slot = layout[slot_name]
            if vec is not None:
                return vec[slot.offset:slot.offset + slot.size]
            if slot.rate is not None:
                raise ControlTraceError(
                    f"{who}: control(ctx) reads the output {slot_name!r}, published at "
                    f"{slot.rate:g} Hz; the runtime holds a rated output between publications, "
                    f"outside the tick, so a controller in the tick cannot read it. Read an "
                    f"unrated output or the state, or run this controller in Python "
                    f"(sim.run(inputs=...)).")
            if slot_name not in self.y:
                self.y[slot_name] = ca.SX.sym(slot_name.replace(".", "_"), slot.size)
                self.readers[slot_name] = who
            return self.y[slot_name]
        return read


def controllers_of(world: World) -> list[tuple[Craft, ControlPart]]:
    """The world's ControlParts with their crafts, in tree order."""
    return [(c, p) for c in world.crafts for p in c.parts() if isinstance(p, ControlPart)]


def close(world: World, tick: Tick) -> Tick:
    """`tick` with the world's controllers composed in (itself when there are none)."""
    found = controllers_of(world)
    if not found:
        return tick
    s = _Symbols(tick)
    traced = [_trace(s, craft, part) for craft, part in found]
    commanded = _check_commands(tick, traced)
    return _compose(world, tick, s, traced, commanded)


def check(tick: Tick, craft: Craft, part: ControlPart) -> dict[str, Any]:
    """Trace `part` (not yet on `craft`'s tree) against the open-loop `tick` and check its
    commands as `close` would; returns them (input name -> expression). Raises what `close`
    raises (the controller's own errors included)."""
    s = _Symbols(tick)
    traced = _trace(s, craft, part, q=f"{craft.name}.{part.name}", bind=False)
    _check_commands(tick, [traced])
    return traced.commands


# -- tracing one controller ---------------------------------------------------------------------
def _trace(s: _Symbols, craft: Craft, part: ControlPart, *, q: str | None = None,
           bind: bool = True) -> _Traced:
    q = craft.qualified(part) if q is None else q
    who = part.who
    ctx = ControlContext(t=s.t, dt=s.tick.dt, craft=craft.name, part=part, read=s.reader(who))
    saved = _bind(part, q, s) if bind else {}
    token = tracing_part.set(q)
    try:
        upd = part.control(ctx)
    finally:
        tracing_part.reset(token)
        for attr, v in saved.items():
            setattr(part, attr, v)
    if not isinstance(upd, ControlUpdate):
        raise TypeError(f"{who}: control(ctx) must return a ControlUpdate(commands, new_state), "
                        f"got {type(upd).__name__}.")
    declared = part.state_declarations()
    new_state = {}
    for k, v in upd.new_state.items():
        if k not in declared:
            raise ValueError(f"{who}: control(ctx) sets the state {k!r}, which it does not "
                             f"declare. Declared states: {sorted(declared)}.")
        new_state[f"{q}.{k}"] = _sized(who, f"state {k!r}", v, s.tick.state[f"{q}.{k}"].size)
    return _Traced(q, part, craft, dict(upd.commands), new_state)


def _bind(part: ControlPart, q: str, s: _Symbols) -> dict[str, Any]:
    """Bind the part's States, Inputs and promoted Parameters to the tick's symbols (as the
    trace binds them for update(ctx)); returns the values to restore."""
    saved: dict[str, Any] = {}
    tick = s.tick

    def bind(attr: str, layout: Layout, vec: Any, rotation: bool = False) -> None:
        slot = layout[f"{q}.{attr}"]
        v = vec[slot.offset:slot.offset + slot.size]
        saved[attr] = getattr(part, attr)
        setattr(part, attr, v if rotation or slot.size not in (1, 3)
                else Scalar(v) if slot.size == 1 else Vec3[CraftFrame](v))

    for k, d in part.state_declarations().items():
        bind(k, tick.state, s.x, rotation=d.manifold.is_rotation)
    for k in part.input_declarations():
        bind(k, tick.inputs, s.u)
    for k in part.parameter_declarations():
        if f"{q}.{k}" in tick.params:
            bind(k, tick.params, s.p)
    return saved


def _sized(who: str, what: str, value: Any, size: int) -> ca.SX:
    try:
        v = sx(value)
    except (TypeError, ValueError, NotImplementedError, RuntimeError) as e:
        raise TypeError(f"{who}: control(ctx) gives {what} a {type(value).__name__}, not a "
                        f"number or a casadi expression ({e}).") from None
    if v.numel() != size:
        raise ValueError(f"{who}: control(ctx) gives {what} {v.numel()} number(s); it takes "
                         f"{size}.")
    return v


def _check_commands(tick: Tick, traced: list[_Traced]) -> dict[str, str]:
    """Every command names an unrated input of the tick, once across the controllers, with
    the input's size; returns input name -> controller. Collects every problem."""
    owner: dict[str, str] = {}
    problems = []
    for tr in traced:
        who = tr.part.who
        if not tr.commands:
            problems.append(f"{who}: control(ctx) commands no input; a controller writes at "
                            f"least one (ControlUpdate(commands={{'quad.m1.throttle': ...}}))")
        for name, value in list(tr.commands.items()):
            if name not in tick.inputs:
                problems.append(f"{who}: commands {name!r}, which is not an input. "
                                f"{tick.inputs.describe_unknown(name)}")
                continue
            slot = tick.inputs[name]
            if slot.rate is not None:
                problems.append(f"{who}: commands {name!r}, latched at {slot.rate:g} Hz by the "
                                f"runtime (outside the tick); command an unrated input")
            if name in owner:
                problems.append(f"{who}: commands {name!r}, which {owner[name]} commands "
                                f"too; each input has one controller")
            owner[name] = who
            try:
                tr.commands[name] = _sized(who, f"the command {name!r}", value, slot.size)
            except (TypeError, ValueError) as e:
                problems.append(str(e))
    if problems:
        raise ControlTraceError("controllers in the tick:\n  " + "\n  ".join(problems))
    return {name: who for name, who in owner.items()}


# -- the closed-loop step -----------------------------------------------------------------------
def _short(tr: _Traced, name: str) -> str:
    """`name` with the controller's own craft prefix dropped, dots as underscores."""
    own = f"{tr.craft.name}."
    return (name[len(own):] if name.startswith(own) else name).replace(".", "_")


def _compose(world: World, tick: Tick, s: _Symbols, traced: list[_Traced],
             commanded: dict[str, str]) -> ClosedLoopTick:
    by_name = {tr.part.who: tr for tr in traced}
    read = [o.name for o in tick.output.slots if o.name in s.y]   # the output layout's order
    held_slots = []
    y0 = _default_outputs(tick)
    for name in read:
        tr = by_name[s.readers[name]]
        o = tick.output[name]
        held_slots.append(Slot(f"{tr.name}.held_{_short(tr, name)}", o.size, "Rn",
                               default=y0[o.index], unit=o.unit, part=tr.name,
                               role=SlotRole.PART_STATE,
                               description=f"{name} as published at this tick (read by "
                                           f"{tr.part.who})"))
    primed = None
    if read:
        tr = by_name[s.readers[read[0]]]
        primed = f"{tr.name}.primed"
        held_slots.append(Slot(primed, 1, "R1", default=np.zeros(1), part=tr.name,
                               role=SlotRole.PART_STATE,
                               description="1 once the held outputs are a published tick's "
                                           "(manta.control.start sets it at a reset)"))
    state = Layout(list(tick.state.slots) + held_slots, what="state")
    held = ca.SX.sym("held", sum(sl.size for sl in held_slots))
    X = ca.vertcat(s.x, held)
    n_read = state.size - tick.state.size - (1 if read else 0)
    latch, flag = held[:n_read], (held[n_read] if read else ca.SX(1.0))

    def commands_with(y_read: Any, t: Any = None, x: Any = None) -> tuple[Any, dict[str, Any]]:
        """(u as the step applies it, next controller states) when the controllers read
        the outputs `y_read` (stacked in `read` order), at time `t` and state `x` (default:
        the step's own); one simultaneous substitution."""
        ph = ca.vertcat(*[s.y[n] for n in read]) if read else ca.SX(0, 1)
        old = ca.vertcat(ph, s.t, s.x)
        new = ca.vertcat(y_read, s.t if t is None else t, s.x if x is None else x)

        def sub(e: Any) -> Any:
            return ca.substitute(e, old, new)
        parts = []
        for sl in tick.inputs.slots:
            tr = by_name.get(commanded.get(sl.name, ""))
            parts.append(sub(tr.commands[sl.name]) if tr else s.u[sl.offset:sl.offset + sl.size])
        u_eff = ca.vertcat(*parts) if parts else ca.SX(0, 1)
        nxt = {k: sub(v) for tr in traced for k, v in tr.new_state.items()}
        return u_eff, nxt

    def read_of(y: Any) -> Any:
        return ca.vertcat(*[y[tick.output[n].index] for n in read]) if read else ca.SX(0, 1)

    zero_w = ca.SX.zeros(tick.noise.size, 1)
    if read:
        fallback = read_of(tick.outputs(s.t, s.x, s.u, zero_w, s.p))
        y_step = ca.if_else(flag > 0.5, latch, fallback)
    else:
        y_step = ca.SX(0, 1)
    u_eff, nxt = commands_with(y_step)
    x_next, y_next = tick.step(s.t, s.x, u_eff, s.w, s.p)
    x_next = ca.SX(x_next)
    for k, v in nxt.items():
        sl = tick.state[k]
        x_next[sl.offset:sl.offset + sl.size] = v
    cmd_idx = [i for sl in tick.inputs.slots if sl.name in commanded
               for i in range(sl.offset, sl.offset + sl.size)]
    held_next = ca.vertcat(read_of(y_next), ca.SX.ones(1, 1)) if read else ca.SX(0, 1)
    X_next = ca.vertcat(x_next, held_next)
    # the command output at tick n + 1 is the one the next step applies (as a recorded input)
    u_then, _ = commands_with(read_of(y_next), s.t + tick.dt, x_next)
    Y_next = ca.vertcat(y_next, u_then[cmd_idx])
    # the outputs at a state read the noise they are given (a reset: block 0), so their
    # command is the one the next step applies after `start`
    y_here = tick.outputs(s.t, s.x, s.u, s.w, s.p)
    u_here, _ = commands_with(ca.if_else(flag > 0.5, latch, read_of(y_here)) if read
                              else ca.SX(0, 1))
    Y_here = ca.vertcat(y_here, u_here[cmd_idx])
    args = [s.t, X, s.u, s.w, s.p]
    names = ["t", "x", "u", "w", "p"]
    step = ca.Function("step", args, [X_next, Y_next], names, ["x_next", "y"], {"cse": True})
    outs = ca.Function("outputs", args, [Y_here], names, ["y"], {"cse": True})
    output = Layout(list(tick.output.slots) + _command_slots(tick, traced, commanded),
                    what="outputs")
    closed = ClosedLoopTick(world=world, dt=tick.dt, integrator=tick.integrator, step=step,
                            outputs=outs, state=state, inputs=tick.inputs, noise=tick.noise,
                            params=tick.params, output=output)
    closed.open_loop = tick
    closed.controllers = tuple(tr.name for tr in traced)
    closed.commanded = {n: by_name[w].name for n, w in commanded.items()}
    closed.held = tuple((n, sl.name) for n, sl in zip(read, held_slots))
    closed.primed = primed
    commands = [sl.name for sl in tick.inputs.slots if sl.name in commanded]
    closed.command_outputs = dict(zip(commands, [o.name for o in output.slots[-len(commands):]]))
    return closed


def _command_slots(tick: Tick, traced: list[_Traced], commanded: dict[str, str]) -> list[Slot]:
    by_name = {tr.part.who: tr for tr in traced}
    out = []
    for sl in tick.inputs.slots:
        if sl.name not in commanded:
            continue
        tr = by_name[commanded[sl.name]]
        out.append(Slot(f"{tr.name}.{_short(tr, sl.name)}", sl.size, "Rn", unit=sl.unit,
                        part=tr.name, role=SlotRole.OUTPUT,
                        description=f"{sl.name} as {tr.part.who} commands it"))
    return out


def _default_outputs(tick: Tick) -> np.ndarray:
    """The outputs at the default state and inputs, without noise (the held slots' default)."""
    if not tick.output.size:
        return np.zeros(0)
    y = tick.outputs(0.0, tick.state.defaults(), tick.inputs.defaults(),
                     np.zeros(tick.noise.size), tick.params.defaults())
    return np.array(y, dtype=float).reshape(-1)
