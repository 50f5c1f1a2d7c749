"""Any FMI 2.0 or 3.0 co-simulation FMU as a Stepper, driven through fmpy."""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Mapping

from .base import Role, Signal, dt_to_us

_COMPONENT = re.compile(r"^(?P<base>.+)\[(?P<i>\d+)\]$")
_ROLES = {"input": Role.INPUT, "output": Role.OUTPUT, "local": Role.STATE}
_REAL = {"Real", "Float64"}


@dataclass
class _Group:
    name: str
    role: Role
    refs: list[int]
    unit: str | None = None


class FmuStepper:
    """Steps an FMU from an integer tick count (no float drift): tick n is [n dt, (n + 1) dt).

    Variables named `name[1]`, `name[2]`, ... (and an FMI 3 array) are one signal `name` of
    that size; an input vector's components are also inputs `name[i]` of their own. Real
    (Float64) variables of causality input, output and local become inputs, outputs and states.
    `start_values` (name -> value) are set before initialisation, e.g. a noise seed parameter.

    The bridge's tick `dt_us` and the FMU's own communication step `step_us` (default: its
    DefaultExperiment stepSize) may differ: several steps per tick where the step divides the
    tick; one step per several ticks where the tick divides the step (the values are held in
    between); where neither divides the other, an FMU that can vary its step is stepped at the
    tick, any other is refused with a ValueError.
    `reset()` restores the state saved after initialisation where the FMU can get and set its
    state, and re-instantiates it where it cannot (fmi2Reset is often left undone by tools).
    """

    def __init__(self, path: str, *, dt_us: int | None = None, step_us: int | None = None,
                 start_values: Mapping[str, float] | None = None,
                 instance_name: str = "manta_bridge") -> None:
        from fmpy import extract, read_model_description

        self.path = str(path)
        md = read_model_description(self.path)
        if md.coSimulation is None:
            raise ValueError(f"FMU {self.path!r} has no co-simulation interface. The bridge "
                             "steps co-simulation FMUs (FMI 2.0 or 3.0) only; re-export it as "
                             "co-simulation.")
        self.fmi_version = str(md.fmiVersion)
        self._md, self._instance_name = md, instance_name
        self.dt_us, self.step_us, self._per_tick, self._ticks_per_step = _plan(
            md, self.path, dt_us, step_us)
        declared = getattr(md.defaultExperiment, "stepSize", None) if md.defaultExperiment \
            else None
        self._declared_us = None if declared is None else round(float(declared) * 1e6)
        self._vars = {v.name: v for v in md.modelVariables}
        self._groups = _group(md.modelVariables)
        self.signals = _signals(self._groups)
        self._start = dict(start_values or {})
        self._unzip = extract(self.path)
        self.can_save_state = bool(getattr(md.coSimulation, "canGetAndSetFMUstate", False))
        self._read_refs = [r for g in self._groups.values() if g.role is not Role.INPUT
                           for r in g.refs]
        # FMI 3: an array is one value reference for all its values
        self._read_refs3 = [r for g in self._groups.values() if g.role is not Role.INPUT
                            for r in dict.fromkeys(g.refs)]
        self._all_slices = _slices(g for g in self._groups.values() if g.role is not Role.INPUT)
        self._slices = self._all_slices
        self._input_ref = _input_refs(self._groups)
        self._fmu: Any = None
        self._saved: Any = None
        self.instantiations = 0
        self.n = 0
        self._start_instance()

    # -- life cycle ------------------------------------------------------------------------------
    def _start_instance(self) -> None:
        md = self._md
        if self._v3:
            from fmpy.fmi3 import FMU3Slave as Slave
        else:
            from fmpy.fmi2 import FMU2Slave as Slave
        # fmpy keeps FMI 3's instantiationToken in `guid`
        self._fmu = Slave(guid=md.guid, unzipDirectory=self._unzip,
                          instanceName=self._instance_name,
                          modelIdentifier=md.coSimulation.modelIdentifier)
        self._fmu.instantiate()
        self.instantiations += 1
        self._initialise()
        if self.can_save_state:
            self._saved = self._fmu.getFMUState() if self._v3 else self._fmu.getFMUstate()
        self._after_reset()

    @property
    def _v3(self) -> bool:
        return self.fmi_version.startswith("3")

    def _initialise(self) -> None:
        if self._v3:
            self._apply_start_values()
            self._fmu.enterInitializationMode(startTime=0.0)
        else:
            self._fmu.setupExperiment(startTime=0.0)
            self._apply_start_values()
            self._fmu.enterInitializationMode()
        self._fmu.exitInitializationMode()

    def _after_reset(self) -> None:
        self.n = 0
        self._steps = 0
        self._inputs_set = False
        self._cache = self._read()

    def reset(self) -> None:
        """Back to time 0 as just initialised (state restore, or a new instance)."""
        if self._steps == 0 and not self._inputs_set:
            return                      # as initialised still: nothing to undo
        if self._saved is not None:
            if self._v3:
                self._fmu.setFMUState(self._saved)
            else:
                self._fmu.setFMUstate(self._saved)
            self._after_reset()
            return
        self._free()
        self._start_instance()

    def _apply_start_values(self) -> None:
        for name, value in self._start.items():
            var = self._vars.get(name)
            if var is None:
                raise KeyError(f"FMU {self.path!r}: no variable {name!r} to set a start value on.")
            ref = [var.valueReference]
            if var.type in ("Integer", "Enumeration", "Int32", "Int64"):
                setter = (self._fmu.setInteger if not self._v3 else
                          self._fmu.setInt32 if var.type == "Int32" else self._fmu.setInt64)
                setter(ref, [int(value)])
            elif var.type == "Boolean":
                self._fmu.setBoolean(ref, [bool(value)])
            else:
                self._set(ref, [float(value)])

    def _read(self) -> list[float]:
        if not self._read_refs:
            return []
        if self._v3:
            return list(self._fmu.getFloat64(self._read_refs3, nValues=len(self._read_refs)))
        return self._fmu.getReal(self._read_refs)

    def _set(self, refs: list[int], values: list[float]) -> None:
        if self._v3:
            self._fmu.setFloat64(refs, values)
        else:
            self._fmu.setReal(refs, values)

    # -- stepping --------------------------------------------------------------------------------
    def step(self, inputs: Mapping[str, float]) -> None:
        if inputs:
            self._set([self._input_ref[k] for k in inputs], [float(v) for v in inputs.values()])
            self._inputs_set = True
        if self._ticks_per_step == 1 or self.n % self._ticks_per_step == 0:
            for _ in range(self._per_tick):
                self._do_step()
        self.n += 1
        self._cache = self._read()

    def _do_step(self) -> None:
        h = self.step_us * 1e-6
        t = self._steps * h
        if self._v3:
            _, terminate, early, _ = self._fmu.doStep(currentCommunicationPoint=t,
                                                      communicationStepSize=h)
            status = "terminateSimulation" if terminate else "earlyReturn" if early else 0
        else:
            status = self._fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        if status not in (0, None):
            raise RuntimeError(f"FMU {self.path!r}: doStep at t = {t:.6f} s (tick {self.n}) "
                               f"returned {status}. See the FMU's log for the cause.")
        self._steps += 1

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

    def describe(self) -> list[str]:
        """How the FMU is driven, for the printed mapping."""
        if self._per_tick > 1:
            drive = (f"{self._per_tick} doStep of {self.step_us} us per {self.dt_us} us bridge "
                     "tick")
        elif self._ticks_per_step > 1:
            drive = (f"one doStep of {self.step_us} us every {self._ticks_per_step} bridge ticks "
                     f"of {self.dt_us} us (values held in between)")
        else:
            drive = f"one doStep of {self.step_us} us per bridge tick"
            if self._declared_us not in (None, self.step_us):
                drive += (f" (its DefaultExperiment step of {self._declared_us} us is a "
                          "suggestion: it takes any step)")
        restart = ("restores its initial state" if self._saved is not None else
                   "is re-instantiated (it cannot get and set its state)")
        return [f"FMU {self.path} (FMI {self.fmi_version} co-simulation): {drive}; a new "
                f"session {restart}"]

    def _free(self) -> None:
        fmu, self._fmu, self._saved = self._fmu, None, None
        if fmu is None:
            return
        try:
            fmu.terminate()
        finally:
            fmu.freeInstance()

    def close(self) -> None:
        self._free()


def _plan(md: Any, path: str, dt_us: int | None, step_us: int | None
          ) -> tuple[int, int, int, int]:
    """(tick us, FMU step us, steps per tick, ticks per step) or a ValueError naming both."""
    declared = getattr(md.defaultExperiment, "stepSize", None) if md.defaultExperiment else None
    own = step_us if step_us is not None else (
        dt_to_us(float(declared), who=f"FMU {path!r}") if declared is not None else None)
    tick = dt_us if dt_us is not None else own
    if tick is None:
        raise ValueError(f"FMU {path!r} declares no DefaultExperiment stepSize. Pass dt_us=... "
                         "(e.g. 4000 for PX4's 250 Hz IMU).")
    if own is None or own == tick:
        return tick, tick, 1, 1
    variable = bool(getattr(md.coSimulation, "canHandleVariableCommunicationStepSize", False))
    if tick % own == 0:
        return tick, own, tick // own, 1
    if own % tick == 0:                 # its own step (some FMUs take no other, whatever
        return tick, own, 1, own // tick    # canHandleVariableCommunicationStepSize says)
    if variable and step_us is None:
        return tick, tick, 1, 1         # neither divides the other: its step was a suggestion
    raise ValueError(f"FMU {path!r}: its communication step of {own} us and the bridge tick of "
                     f"{tick} us do not divide one another. Use a tick that divides the step, "
                     f"or a multiple of it (--dt-us {own}).")


def _group(variables: Any) -> dict[str, _Group]:
    groups: dict[str, _Group] = {}
    keyed: dict[str, list[tuple[tuple[int, int], int]]] = {}   # (component, k) -> reference
    for v in variables:
        role = _ROLES.get(v.causality)
        if role is None or v.type not in _REAL:
            continue
        m = _COMPONENT.match(v.name)
        base, index = (m.group("base"), int(m.group("i"))) if m else (v.name, 1)
        unit = getattr(v, "unit", None) or getattr(getattr(v, "declaredType", None), "unit",
                                                    None)
        g = groups.setdefault(base, _Group(base, role, [], unit))
        keyed.setdefault(base, []).extend(((index, k), v.valueReference)
                                          for k in range(_array_size(v)))
    for base, g in groups.items():
        g.refs = [ref for _, ref in sorted(keyed[base])]
    return groups


def _array_size(v: Any) -> int:
    """An FMI 3 array's fixed number of values (1 for a scalar)."""
    dims = getattr(v, "dimensions", None) or []
    sizes = [getattr(d, "start", None) for d in dims]
    if any(s is None for s in sizes):
        raise ValueError(f"FMU variable {v.name!r}: an array sized by a structural parameter is "
                         "not supported; give it fixed dimensions")
    return math.prod(int(s) for s in sizes if s is not None) if sizes else 1


def _signals(groups: Mapping[str, _Group]) -> dict[str, Signal]:
    out = {g.name: Signal(g.name, len(g.refs), g.role, unit=g.unit) for g in groups.values()}
    for g in groups.values():      # an input vector's components, each an input of its own
        if g.role is Role.INPUT and len(g.refs) > 1 and len(set(g.refs)) == len(g.refs):
            for i in range(len(g.refs)):
                name = f"{g.name}[{i + 1}]"
                out[name] = Signal(name, 1, Role.INPUT, unit=g.unit)
    return out


def _input_refs(groups: Mapping[str, _Group]) -> dict[str, int]:
    refs = {}
    for g in groups.values():
        if g.role is not Role.INPUT:
            continue
        if len(g.refs) == 1:
            refs[g.name] = g.refs[0]
        elif len(set(g.refs)) == len(g.refs):
            refs.update((f"{g.name}[{i + 1}]", r) for i, r in enumerate(g.refs))
    return refs


def _slices(groups: Any) -> dict[str, tuple[int, int]]:
    out, off = {}, 0
    for g in groups:
        out[g.name] = (off, off + len(g.refs))
        off += len(g.refs)
    return out
