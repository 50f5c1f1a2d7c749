"""A controller function in the tick where it can be traced, in Python where it cannot.

`FunctionController(name, fn)` is a ControlPart around `fn(t, outputs, state)` or
`fn(t, outputs, state, params)` (a MODEL.py `controller`, docs/models.md): traced with symbolic
arguments (mappings of slot name -> casadi symbol), so it compiles into the tick when it is
written with arithmetic, `manta.control.ops` or casadi operations. `plan(fn, world, dt)` tries
that and says which path the controller takes and why, in one line (`ControllerPlan.line`):
a numpy call, a Python `if` or a `float()` on a symbol stops the trace, and the line names the
function and the operation. `attach(world, plan)` puts a traced one on its craft, `prepare`
does both; `python_inputs(sim, fn)` is the Python path (`sim.run(inputs=...)`).

`run_in_tick(sim, duration)` runs it, recording each commanded input as the command applied.
`start(sim, state)` resets a Sim or BatchSim of a world with controllers and primes the outputs
they hold (`manta.trace.closed_loop`), so their first command reads the reset's published
outputs (noise included) exactly as the Python loop does.
"""
from __future__ import annotations

import inspect
import linecache
import os
import traceback
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Mapping

from ..parts.control import ControlContext, ControlPart, ControlUpdate
from ..trace.closed_loop import ClosedLoopTick, ControlTraceError, check

if TYPE_CHECKING:  # pragma: no cover
    from ..world import World


class _Slots:
    """`outputs` / `state` / `params` of a traced controller: name -> casadi symbol."""

    def __init__(self, read: Callable[[str], Any], what: str) -> None:
        self._read, self._what = read, what

    def __getitem__(self, name: str) -> Any:
        if not isinstance(name, str) or "." not in name:
            raise KeyError(f"{self._what}[{name!r}]: use the slot's full name, e.g. "
                           f"'quad.position'")
        return self._read(name)

    def get(self, name: str, default: Any = None) -> Any:
        try:
            return self[name]
        except KeyError:
            return default


class FunctionController(ControlPart):
    """`fn(t, outputs, state[, params]) -> {input name: value}` as a controller in the tick.

    `outputs`, `state` and `params` map full slot names to symbols while it is traced; `t` is
    the symbolic time. It commands the inputs its dict names (full names)."""

    def __init__(self, name: str, fn: Callable[..., Mapping[str, Any]], **overrides: Any
                 ) -> None:
        super().__init__(name, **overrides)
        if not callable(fn):
            raise TypeError(f"{self.who}: fn must be callable, got {fn!r}")
        self.fn = fn
        self.takes_params = _takes_params(fn, self.who)

    def control(self, ctx: ControlContext) -> ControlUpdate:
        args = [ctx.t, _Slots(ctx.output, "outputs"), _Slots(ctx.state, "state")]
        if self.takes_params:
            args.append(_Slots(ctx.parameter, "params"))
        commands = self.fn(*args)
        if not isinstance(commands, Mapping):
            raise TypeError(f"{_describe(self.fn)} returned {type(commands).__name__}; a "
                            f"controller returns a dict of input name -> value")
        return ControlUpdate(commands)


def _takes_params(fn: Callable, who: str) -> bool:
    try:
        params = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return False
    positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    if len(positional) < 3 and not any(p.kind is p.VAR_POSITIONAL for p in params):
        raise TypeError(f"{who}: a controller takes (t, outputs, state) or (t, outputs, state, "
                        f"params), got {_describe(fn)} with {len(positional)} argument(s)")
    return len(positional) >= 4


@dataclass
class ControllerPlan:
    """Where a controller function runs: `traced` (in the tick, `part` on `craft`) or not, and
    `reason` (why it runs in Python). `line` says it to the user in one line."""

    name: str
    traced: bool
    reason: str
    part: FunctionController | None = None
    craft: str | None = None

    @property
    def line(self) -> str:
        if self.traced:
            return f"{self.name}: traced into the tick (compiled with the step)"
        return f"{self.name}: runs in Python, not in the tick: {self.reason}"


def plan(fn: Callable[..., Mapping[str, Any]], world: World, dt: float, *,
         name: str = "controller") -> ControllerPlan:
    """Try tracing `fn` against `world`'s tick at `dt` (nothing is changed): a plan saying
    whether it runs in the tick, and why not where it cannot."""
    tick = world.compile(dt)
    if isinstance(tick, ClosedLoopTick):
        tick = tick.open_loop
    who = _describe(fn)
    try:
        part = FunctionController(_part_name(world, name), fn)
    except TypeError as e:
        return ControllerPlan(who, False, str(e))
    try:
        commands = check(tick, world.crafts[0], part)
    except Exception as e:  # anything the function does to a symbol that only numbers take
        return ControllerPlan(who, False, _why(fn, e))
    nan = _nan_commands(tick, commands)
    if nan:
        return ControllerPlan(who, False, f"traced, its command(s) {nan} are NaN at the start "
                                          f"(a float() of a symbol is NaN: compute with the "
                                          f"values themselves, or ops/casadi operations)")
    craft = next(iter(commands)).partition(".")[0]
    return ControllerPlan(who, True, "", part, craft)


def _nan_commands(tick: Any, commands: Mapping[str, Any]) -> list[str]:
    """The commands that are NaN at the tick's start (t = 0, the default state, inputs and
    parameters, the outputs read at 0): what a float() of a symbol leaves behind."""
    import casadi as ca
    import numpy as np
    start = {"x": tick.state.defaults(), "u": tick.inputs.defaults(), "p": tick.params.defaults()}

    def value_of(symbol: Any) -> float:
        vec, _, i = symbol.name().rpartition("_")
        return float(start[vec][int(i)]) if vec in start and i.isdigit() else 0.0

    bad = []
    for name, expr in commands.items():
        free = ca.symvar(expr)
        if free:
            value = ca.Function("c", free, [expr])(*[value_of(v) for v in free])
        else:
            value = ca.evalf(expr)
        if np.any(np.isnan(np.array(value, dtype=float))):
            bad.append(name)
    return bad


def attach(world: World, plan: ControllerPlan) -> None:
    """Put a traced plan's controller on its craft (the world compiles it into the tick)."""
    if not plan.traced or plan.part is None or plan.craft is None:
        raise ValueError(f"attach: {plan.line}; run it in Python: "
                         f"sim.run(inputs=python_inputs(sim, fn))")
    world.craft(plan.craft).add(plan.part)


def prepare(world: World, fn: Callable[..., Mapping[str, Any]], dt: float, *,
            name: str = "controller") -> ControllerPlan:
    """What a closed-loop runner calls once per world: `plan`, and a traceable controller
    attached (the world's tick now runs it: `Sim(world, dt).run(duration)` after `start`);
    one that cannot be traced is left to the Python loop (`python_inputs`). Tell the user
    `plan.line`."""
    p = plan(fn, world, dt, name=name)
    if p.traced:
        attach(world, p)
    return p


def python_inputs(sim: Any, fn: Callable[..., Mapping[str, Any]]) -> Callable:
    """The Python closed loop of `fn(t, outputs, state)`: `sim.run(duration, inputs=...)`."""
    return lambda t, outputs: fn(t, outputs, sim.state)


def start(sim: Any, state: Mapping[str, Any] | None = None, *, seed: int | None = None
          ) -> None:
    """`sim.reset(state)` (`sim.reseed(seed, state)` with `seed`), then the outputs the world's
    controllers read held at the reset's published values, so the first step's command is the
    Python loop's (noise included). A Sim of a world without controllers that read outputs is
    only reset."""
    if seed is None:
        sim.reset(state)
    else:
        sim.reseed(seed, state)
    tick = sim.tick
    if not isinstance(tick, ClosedLoopTick) or tick.primed is None:
        return
    y = sim.y
    values = dict(state or {})
    for output, slot in tick.held:
        values[slot] = y[..., tick.output[output].index].copy()
    values[tick.primed] = 1.0
    sim.reset(values)


def run_in_tick(sim: Any, duration: float, *, record: Any = None, **run_kwargs: Any) -> Any:
    """`sim.run(duration)` of a Sim or BatchSim whose tick holds its controllers, recorded as
    the Python loop records it: each commanded input's record is its controller's command
    (the output `tick.command_outputs[input]`, recorded with it), not the user's unused
    value. Start the sim first (`start`)."""
    tick = sim.tick
    commands = tick.command_outputs if isinstance(tick, ClosedLoopTick) else {}
    wanted = None if record is None else list(record)
    if wanted is not None:
        wanted += [commands[n] for n in wanted if n in commands and commands[n] not in wanted]
    traj = sim.run(duration, record=wanted, **run_kwargs)
    for name, output in commands.items():
        if name in traj.inputs and output in traj.outputs:
            traj.inputs[name] = traj.outputs[output].copy()
    return traj


def _part_name(world: World, name: str) -> str:
    taken = {p.name for c in world.crafts for p in c.parts()}
    if name not in taken:
        return name
    k = 2
    while f"{name}{k}" in taken:
        k += 1
    return f"{name}{k}"


def _describe(fn: Callable) -> str:
    """`name (file:line)` of a function."""
    name = getattr(fn, "__qualname__", None) or type(fn).__name__
    code = getattr(fn, "__code__", None)
    if code is None:
        return name
    return f"{name} ({_short_path(code.co_filename)}:{code.co_firstlineno})"


def _short_path(path: str) -> str:
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return path
    return path if rel.startswith("..") else rel


def _code(line: str) -> str:
    """A source line without its trailing comment (a `#` outside quotes)."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch == "#":
            return line[:i].strip()
    return line.strip()


def _why(fn: Callable, error: BaseException) -> str:
    """One line: the operation of `fn`'s source that stopped the trace, and the error."""
    msg = str(error).strip().splitlines()[0] if str(error).strip() else ""
    kind = type(error).__name__
    where = ""
    code = getattr(fn, "__code__", None)
    frames = traceback.extract_tb(error.__traceback__)
    own = [f for f in frames if code is not None and f.filename == code.co_filename]
    if own:
        f = own[-1]
        src = _code(f.line or linecache.getline(f.filename, f.lineno or 0))
        where = f"`{src}` (line {f.lineno}) "
    if isinstance(error, ControlTraceError):   # what the tick cannot do, said by manta
        text = " ".join(str(error).split())
        return f"{where}{text.split(': control(ctx) ', 1)[-1]}"
    if len(msg) > 120:
        msg = msg[:117] + "..."
    return (f"{where}cannot take a casadi symbol ({kind}: {msg}); write it with "
            f"manta.control.ops or casadi operations to trace it") if where else f"{kind}: {msg}"

