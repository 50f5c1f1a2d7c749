"""The FMU's variables: one FMI scalar per component of every slot of a tick's layouts.

Naming (the one convention used everywhere, see fmu/README.md):

- a slot of size 1 keeps its name (`quad.m1.throttle`); a vector slot is split per component
  as `name[1]` .. `name[n]` (FMI "structured" convention, 1-based), as in docs/interfaces.md;
- inputs, outputs and promoted parameters are named by their slot;
- the state is readable as locals named by the state slot (`quad.position[1]`);
- the initial state is a fixed parameter named `<state slot>_start` (`quad.position_start[1]`);
- each noise channel's per-tick sigma is a tunable parameter named after the part's own keyword
  (`IMU(accel_noise_sigma=...)` -> `quad.imu.accel_noise_sigma[1]`; a random walk's driver
  `quad.imu.accel_bias_driver` -> `quad.imu.accel_bias_sigma`); a channel left at sigma 0 is not
  in the tick, so it has none;
- `noise_seed` (Integer) and `noise_enabled` (Boolean) are fixed parameters.

Real value references are assigned in the order inputs, outputs, parameters, starts, states,
sigmas (contiguous ranges: the C wrapper finds a variable's vector and index from its reference);
`noise_seed` and `noise_enabled` follow. ModelVariables list the variables in the same order.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
import numpy as np

from manta import _deprecated as deprecated

from .errors import ExportError

START_SUFFIX = "_start"
SIGMA_SUFFIX = "_sigma"
_DRIVER_SUFFIX = "_driver"   # manta.parts' RandomWalkNoise.driver_input_name
NOISE_SEED = "noise_seed"
NOISE_ENABLED = "noise_enabled"
RANGES = ("input", "output", "param", "start", "state", "sigma")
_COMPONENTS = {"R3": ("x", "y", "z"), "SO3": ("w", "x", "y", "z")}
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


@dataclass(frozen=True)
class Variable:
    """One FMI ScalarVariable."""

    name: str
    vr: int
    type: str                # "Real" | "Integer" | "Boolean"
    causality: str           # "input" | "output" | "parameter" | "local"
    variability: str         # "continuous" | "tunable" | "fixed"
    initial: str | None      # None (inputs), "exact", "calculated"
    start: float | int | bool | None
    unit: str = ""
    description: str = ""
    range: str = ""          # one of RANGES for Reals, "" otherwise
    index: int = 0           # component index within its range's vector


@dataclass(frozen=True)
class VariableTable:
    """All variables, in ModelVariables order, and the sizes of the Real ranges."""

    variables: tuple[Variable, ...]
    sizes: dict[str, int]

    def by_range(self, name: str) -> list[Variable]:
        return [v for v in self.variables if v.range == name]

    @property
    def n_real(self) -> int:
        return sum(self.sizes.values())

    def first_vr(self, name: str) -> int:
        return sum(self.sizes[r] for r in RANGES[: RANGES.index(name)])

    def __getitem__(self, name: str) -> Variable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(f"FMU has no variable {name!r}")


_KINDS = {
    # range: (causality, variability, initial, description prefix)
    "input": ("input", "continuous", None, ""),
    "output": ("output", "continuous", "calculated", ""),
    "param": ("parameter", "tunable", "exact", ""),
    "start": ("parameter", "fixed", "exact", "initial value of "),
    "state": ("local", "continuous", "calculated", "state "),
    "sigma": ("parameter", "tunable", "exact", "sigma of "),
}


def _layouts(tick) -> dict:
    return {"input": tick.inputs, "output": tick.output, "param": tick.params,
            "start": tick.state, "state": tick.state, "sigma": tick.noise}


def sigma_name(slot) -> str:
    """The sigma parameter of noise slot `slot`: the part's keyword (`<channel>_sigma`)."""
    base = slot.name
    if _random_walk(slot) and base.endswith(_DRIVER_SUFFIX):
        base = base[: -len(_DRIVER_SUFFIX)]
    return base + SIGMA_SUFFIX


def slot_variable_name(slot, rng: str) -> str:
    """The FMI name of `slot` in range `rng` (before any `[i]`)."""
    if rng == "start":
        return slot.name + START_SUFFIX
    if rng == "sigma":
        return sigma_name(slot)
    return slot.name


def _random_walk(slot) -> bool:
    return str(getattr(slot, "role", "")).endswith("random_walk")


def slot_unit(slot, rng: str) -> str:
    """A random walk's sigma is a density (the bias's unit per sqrt(s)): no FMI unit for it."""
    return "" if rng == "sigma" and _random_walk(slot) else (slot.unit or "")


def slot_starts(slot, rng: str):
    """The start values of `slot`'s components in range `rng` (a sigma: the tick's sigma)."""
    if rng == "sigma":
        from manta.trace.layout import component_sigmas
        return component_sigmas([slot])
    return np.asarray(slot.default, dtype=float).reshape(-1)


def build_table(tick, *, seed: int = 0, noise: bool = True) -> VariableTable:
    """The variables of a tick (duck-typed: `.inputs`, `.output`, `.params`, `.state` layouts);
    `seed` and `noise` are the start values of noise_seed and noise_enabled."""
    layouts = _layouts(tick)
    _check_names(layouts)
    variables: list[Variable] = []
    sizes: dict[str, int] = {}
    vr = 0
    for rng in RANGES:
        layout = layouts[rng]
        sizes[rng] = layout.size
        for slot in layout.slots:
            for k, name in enumerate(_component_names(slot, rng)):
                variables.append(_real(rng, slot, k, name, vr))
                vr += 1
    variables.append(Variable(NOISE_SEED, vr, "Integer", "parameter", "fixed", "exact", int(seed),
                              description="seed of the noise generator (manta.runtime.rng); the same "
                              "seed as Sim(seed=...) gives the same noisy run"))
    variables.append(Variable(NOISE_ENABLED, vr + 1, "Boolean", "parameter", "fixed", "exact",
                              bool(noise), description="draw the noise channels (false: all noise 0)"))
    return VariableTable(tuple(variables), sizes)


def _component_names(slot, rng: str) -> list[str]:
    base = slot_variable_name(slot, rng)
    if slot.size == 1:
        return [base]
    return [f"{base}[{i + 1}]" for i in range(slot.size)]


def _variability(rng: str, slot) -> str:
    """Sample-and-hold outputs (a rate) change only when published: discrete."""
    if rng == "output" and getattr(slot, "rate", None) is not None:
        return "discrete"
    return _KINDS[rng][1]


def _real(rng: str, slot, k: int, name: str, vr: int) -> Variable:
    causality, _, initial, prefix = _KINDS[rng]
    start = float(slot_starts(slot, rng)[k]) if initial in (None, "exact") else None
    return Variable(name, vr, "Real", causality, _variability(rng, slot), initial, start,
                    unit=slot_unit(slot, rng), description=_description(slot, k, prefix, rng),
                    range=rng, index=slot.offset + k)


@dataclass(frozen=True)
class ArrayVariable:
    """One FMI 3.0 variable: a whole slot (`Float64` with a `<Dimension>` when size > 1), or
    time, noise_seed (Int32) or noise_enabled (Boolean). A Float64 shares its value reference
    with the slot's first component in the FMI 2.0 numbering (`VariableTable`)."""

    name: str
    vr: int
    type: str                # "Float64" | "Int32" | "Boolean"
    causality: str           # "input" | "output" | "parameter" | "local" | "independent"
    variability: str
    initial: str | None
    start: tuple | None      # one value per component, None where initial="calculated"
    size: int = 1            # number of components; > 1 gets a <Dimension>
    unit: str = ""
    description: str = ""
    range: str = ""
    index: int = 0           # first component's index within its range's vector


TIME = "time"


def fmi3_variables(tick, table: VariableTable) -> tuple[ArrayVariable, ...]:
    """The FMI 3.0 variables of a tick: one per slot (no `[i]` split), in the value-reference
    order of `table`, then noise_seed, noise_enabled and the independent variable `time`."""
    layouts = _layouts(tick)
    clash = [s.name for lay in layouts.values() for s in lay.slots if s.name == TIME]
    if clash:
        raise ExportError(f"slot {TIME!r} collides with the FMI 3.0 independent variable "
                          f"{TIME!r}; rename the part or slot")
    out: list[ArrayVariable] = []
    for rng in RANGES:
        first = table.first_vr(rng)
        for slot in layouts[rng].slots:
            causality, _, initial, prefix = _KINDS[rng]
            start = tuple(float(v) for v in slot_starts(slot, rng)) \
                if initial in (None, "exact") else None
            name = slot_variable_name(slot, rng)
            out.append(ArrayVariable(name, first + slot.offset, "Float64", causality,
                                     _variability(rng, slot), initial, start, size=slot.size,
                                     unit=slot_unit(slot, rng),
                                     description=_description(slot, None, prefix, rng),
                                     range=rng, index=slot.offset))
    return (*out, *fmi3_trailing(table))


def fmi3_trailing(table: VariableTable) -> tuple[ArrayVariable, ...]:
    """The FMI 3.0 variables after the slots, in both forms (arrays and scalars): noise_seed,
    noise_enabled and the independent variable `time`."""
    seed, enabled = table[NOISE_SEED], table[NOISE_ENABLED]
    return (ArrayVariable(NOISE_SEED, seed.vr, "Int32", "parameter", "fixed", "exact",
                          (int(seed.start or 0),), description=seed.description),
            ArrayVariable(NOISE_ENABLED, enabled.vr, "Boolean", "parameter", "fixed",
                          "exact", (bool(enabled.start),), description=enabled.description),
            ArrayVariable(TIME, enabled.vr + 1, "Float64", "independent", "continuous",
                          None, None, unit="s", description="simulation time"))


def _description(slot, k: int | None, prefix: str, rng: str) -> str:
    """`k` is the component (FMI 2.0 scalars), None for a whole slot (FMI 3.0 arrays)."""
    text = slot.description or slot.name
    comps = _COMPONENTS.get(slot.kind)
    if slot.size > 1 and k is not None:
        label = comps[k] if comps and len(comps) == slot.size else str(k + 1)
        text = f"{text} ({label})"
    if slot.frame:
        text = f"{text} [{slot.frame}]"
    rate = getattr(slot, "rate", None)
    if rate is not None and rng == "output":
        text = f"{text}; published at {rate:g} Hz and held in between"
    if rate is not None and rng == "input":
        text = f"{text}; latched at {rate:g} Hz"
    if rng == "sigma":
        text += ("; a density (per sqrt(s)): bias_next = bias + sqrt(dt) sigma N(0, 1)"
                 if _random_walk(slot) else "; the standard deviation of each tick's draw")
    return prefix + text


def _check_names(layouts) -> None:
    problems: list[str] = []
    seen: dict[str, str] = {}
    reserved = {NOISE_SEED: "the noise seed parameter", NOISE_ENABLED: "the noise switch"}
    for rng in ("input", "output", "param", "state", "sigma"):
        for slot in layouts[rng].slots:
            names = ([sigma_name(slot)] if rng == "sigma" else [slot.name]) + \
                ([slot.name + START_SUFFIX] if rng == "state" else [])
            if not _NAME.match(slot.name):
                problems.append(f"{rng} slot {slot.name!r} is not a dotted identifier; rename "
                                f"the part or slot (letters, digits, '_', separated by '.')")
            for n in names:
                other = seen.get(n) or reserved.get(n)
                if other:
                    problems.append(f"{rng} slot {n!r} collides with {other}; rename the part "
                                    f"or slot")
                seen[n] = f"{rng} slot {n!r}"
    if problems:
        raise ExportError("cannot name the FMU variables:\n  " + "\n  ".join(problems))


#: fmu's moved names (manta never imports fmu: registered here, on import)
deprecated.register(names={
    ("fmu.variables", "expand_rates"): deprecated.Moved("manta.trace.layout:component_rates",
                                                        "0.3.0", "0.4.0"),
    ("fmu.variables", "expand_sigma"): deprecated.Moved("manta.trace.layout:component_sigmas",
                                                        "0.3.0", "0.4.0"),
    ("fmu.codegen", "rate_runs"): deprecated.Moved("manta.trace.layout:rate_runs", "0.3.0",
                                                   "0.4.0"),
})

__getattr__ = deprecated.module_getattr(__name__)
