"""The FMU's variables: one FMI scalar per component of every slot of a tick's layouts.

Naming (the one convention used everywhere, see fmu/README.md):

- a slot of size 1 keeps its name (`quad.m1.throttle`); a vector slot is split per component
  as `name[1]` .. `name[n]` (FMI "structured" convention, 1-based), as in docs/interfaces.md;
- inputs, outputs and promoted parameters are named by their slot;
- the state is readable as locals named by the state slot (`quad.position[1]`);
- the initial state is a fixed parameter named `<state slot>_start` (`quad.position_start[1]`);
- `noise_seed` (Integer) and `noise_enabled` (Boolean) are fixed parameters.

Real value references are assigned in the order inputs, outputs, parameters, starts, states
(contiguous ranges: the C wrapper finds a variable's vector and index from its reference);
`noise_seed` and `noise_enabled` follow. ModelVariables list the variables in the same order.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .errors import ExportError

START_SUFFIX = "_start"
NOISE_SEED = "noise_seed"
NOISE_ENABLED = "noise_enabled"
RANGES = ("input", "output", "param", "start", "state")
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
}


def build_table(tick, *, seed: int = 0, noise: bool = True) -> VariableTable:
    """The variables of a tick (duck-typed: `.inputs`, `.output`, `.params`, `.state` layouts);
    `seed` and `noise` are the start values of noise_seed and noise_enabled."""
    layouts = {"input": tick.inputs, "output": tick.output, "param": tick.params,
               "start": tick.state, "state": tick.state}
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
                              description="seed of the noise generator (manta.rng); the same "
                              "seed as Sim(seed=...) gives the same noisy run"))
    variables.append(Variable(NOISE_ENABLED, vr + 1, "Boolean", "parameter", "fixed", "exact",
                              bool(noise), description="draw the noise channels (false: all noise 0)"))
    return VariableTable(tuple(variables), sizes)


def _component_names(slot, rng: str) -> list[str]:
    base = slot.name + START_SUFFIX if rng == "start" else slot.name
    if slot.size == 1:
        return [base]
    return [f"{base}[{i + 1}]" for i in range(slot.size)]


def _real(rng: str, slot, k: int, name: str, vr: int) -> Variable:
    causality, variability, initial, prefix = _KINDS[rng]
    start = float(np.asarray(slot.default, dtype=float).reshape(-1)[k]) \
        if initial in (None, "exact") else None
    return Variable(name, vr, "Real", causality, variability, initial, start,
                    unit=slot.unit or "", description=_description(slot, k, prefix, rng),
                    range=rng, index=slot.offset + k)


def _description(slot, k: int, prefix: str, rng: str) -> str:
    text = slot.description or slot.name
    comps = _COMPONENTS.get(slot.kind)
    if slot.size > 1:
        label = comps[k] if comps and len(comps) == slot.size else str(k + 1)
        text = f"{text} ({label})"
    if slot.frame:
        text = f"{text} [{slot.frame}]"
    rate = getattr(slot, "rate", None)
    if rate is not None and rng == "output":
        text = f"{text}; published at {rate:g} Hz and held in between"
    if rate is not None and rng == "input":
        text = f"{text}; latched at {rate:g} Hz"
    return prefix + text


def _check_names(layouts) -> None:
    problems: list[str] = []
    seen: dict[str, str] = {}
    reserved = {NOISE_SEED: "the noise seed parameter", NOISE_ENABLED: "the noise switch"}
    for rng in ("input", "output", "param", "state"):
        for slot in layouts[rng].slots:
            names = [slot.name] + ([slot.name + START_SUFFIX] if rng == "state" else [])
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


def expand_rates(slots: Sequence) -> np.ndarray:
    """Per-component rates in Hz, 0 for slots that refresh every tick."""
    out: list[float] = []
    for s in slots:
        out += [float(s.rate) if getattr(s, "rate", None) is not None else 0.0] * s.size
    return np.asarray(out, dtype=float)


def expand_sigma(slots: Sequence) -> np.ndarray:
    """Per-component per-tick noise sigma of the noise layout."""
    out: list[float] = []
    for s in slots:
        sig = getattr(s, "sigma", None)
        sig = np.zeros(s.size) if sig is None else np.broadcast_to(
            np.asarray(sig, dtype=float).reshape(-1), (s.size,))
        out += [float(v) for v in sig]
    return np.asarray(out, dtype=float)
