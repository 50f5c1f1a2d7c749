"""Any FMI 2.0 co-simulation FMU as a Stepper, driven through fmpy."""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Mapping

from .base import Role, Signal, dt_to_us

_COMPONENT = re.compile(r"^(?P<base>.+)\[(?P<i>\d+)\]$")
_ROLES = {"input": Role.INPUT, "output": Role.OUTPUT, "local": Role.STATE}


@dataclass
class _Group:
    name: str
    role: Role
    refs: list[int]


class FmuStepper:
    """Steps an FMU with `doStep(n * dt, dt)` from an integer tick count (no float drift).

    Variables named `name[1]`, `name[2]`, ... are one signal `name` of that size. Real
    variables of causality input, output and local become inputs, outputs and states.
    `start_values` (name -> value) are set before initialisation, e.g. a noise seed parameter.
    """

    def __init__(self, path: str, *, dt_us: int | None = None,
                 start_values: Mapping[str, float] | None = None,
                 instance_name: str = "manta_bridge") -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.path = str(path)
        md = read_model_description(self.path)
        if md.coSimulation is None:
            raise ValueError(f"FMU {self.path!r} has no co-simulation interface. "
                             "The bridge steps FMI 2.0 co-simulation FMUs only.")
        self.dt_us = dt_us if dt_us is not None else _default_dt_us(md, self.path)
        self._vars = {v.name: v for v in md.modelVariables}
        self._groups = _group(md.modelVariables)
        self.signals = {g.name: Signal(g.name, len(g.refs), g.role) for g in self._groups.values()}
        self._start = dict(start_values or {})
        self._unzip = extract(self.path)
        self._fmu = FMU2Slave(guid=md.guid, unzipDirectory=self._unzip,
                              modelIdentifier=md.coSimulation.modelIdentifier,
                              instanceName=instance_name)
        self._fmu.instantiate()
        self._read_refs = [r for g in self._groups.values() if g.role is not Role.INPUT
                           for r in g.refs]
        self._all_slices = _slices(g for g in self._groups.values() if g.role is not Role.INPUT)
        self._slices = self._all_slices
        self._input_ref = {g.name: g.refs[0] for g in self._groups.values()
                           if g.role is Role.INPUT and len(g.refs) == 1}
        self._initialised = False
        self.n = 0
        self.reset()

    def reset(self) -> None:
        if self._initialised:
            self._fmu.reset()
        self._fmu.setupExperiment(startTime=0.0)
        self._apply_start_values()
        self._fmu.enterInitializationMode()
        self._fmu.exitInitializationMode()
        self._initialised = True
        self.n = 0
        self._cache = self._fmu.getReal(self._read_refs)

    def _apply_start_values(self) -> None:
        for name, value in self._start.items():
            var = self._vars.get(name)
            if var is None:
                raise KeyError(f"FMU {self.path!r}: no variable {name!r} to set a start value on.")
            if var.type in ("Integer", "Enumeration"):
                self._fmu.setInteger([var.valueReference], [int(value)])
            elif var.type == "Boolean":
                self._fmu.setBoolean([var.valueReference], [bool(value)])
            else:
                self._fmu.setReal([var.valueReference], [float(value)])

    def step(self, inputs: Mapping[str, float]) -> None:
        if inputs:
            refs = [self._input_ref[k] for k in inputs]
            self._fmu.setReal(refs, [float(v) for v in inputs.values()])
        dt = self.dt_us * 1e-6
        status = self._fmu.doStep(currentCommunicationPoint=self.n * dt,
                                  communicationStepSize=dt)
        if status not in (0, None):
            raise RuntimeError(f"FMU {self.path!r}: doStep at tick {self.n} returned status "
                               f"{status}. See the FMU's log for the cause.")
        self.n += 1
        self._cache = self._fmu.getReal(self._read_refs)

    def select(self, names) -> None:
        """Narrow `values()` to `names`."""
        names = list(dict.fromkeys(names))
        unknown = [n for n in names if n not in self._all_slices]
        if unknown:
            raise KeyError(f"FMU {self.path!r}: no readable signals {unknown}")
        self._slices = {n: self._all_slices[n] for n in names}

    def values(self) -> Mapping[str, list[float]]:
        c = self._cache
        return {name: c[a:b] for name, (a, b) in self._slices.items()}

    def close(self) -> None:
        try:
            self._fmu.terminate()
        finally:
            self._fmu.freeInstance()


def _default_dt_us(md: Any, path: str) -> int:
    step = getattr(md.defaultExperiment, "stepSize", None) if md.defaultExperiment else None
    if step is None:
        raise ValueError(f"FMU {path!r} declares no DefaultExperiment stepSize. Pass dt_us=... "
                         "(e.g. 4000 for PX4's 250 Hz IMU).")
    return dt_to_us(float(step), who=f"FMU {path!r}")


def _group(variables: Any) -> dict[str, _Group]:
    groups: dict[str, _Group] = {}
    for v in variables:
        role = _ROLES.get(v.causality)
        if role is None or v.type != "Real":
            continue
        m = _COMPONENT.match(v.name)
        base, index = (m.group("base"), int(m.group("i"))) if m else (v.name, 1)
        groups.setdefault(base, _Group(base, role, [])).refs.append((index, v.valueReference))
    for g in groups.values():
        g.refs = [ref for _, ref in sorted(g.refs)]
    return groups


def _slices(groups: Any) -> dict[str, tuple[int, int]]:
    out, off = {}, 0
    for g in groups:
        out[g.name] = (off, off + len(g.refs))
        off += len(g.refs)
    return out
