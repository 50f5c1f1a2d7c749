"""fmpy's FMU3Slave with the FMU's log collected, and values addressed by variable name
(arrays read and written whole): the FMI 3.0 host of the FMU tests."""
from __future__ import annotations

from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave


class Host:
    """One instantiated FMI 3.0 co-simulation FMU; `messages` holds (status, text)."""

    def __init__(self, path, *, name: str = "h", unzip: str | None = None) -> None:
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.unzip = unzip or extract(str(path))
        self.slave = FMU3Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=name)
        self.messages: list[tuple[int, str]] = []
        self.slave.instantiate(logMessage=self._log)

    def _log(self, env, status, category, message) -> None:
        self.messages.append((int(status), message.decode()))

    def vr(self, name: str) -> int:
        return self.vars[name].valueReference

    def size(self, name: str) -> int:
        v = self.vars[name]
        return int(v.dimensions[0].start) if v.dimensions else 1

    def get(self, *names: str) -> list[float]:
        return self.slave.getFloat64([self.vr(n) for n in names],
                                     sum(self.size(n) for n in names))

    def set(self, name: str, values) -> None:
        values = list(values) if hasattr(values, "__len__") else [values]
        self.slave.setFloat64([self.vr(name)], values)

    def names(self, causality: str) -> list[str]:
        return [v.name for v in self.md.modelVariables if v.causality == causality]

    def start(self, values: dict | None = None, *, t0: float = 0.0) -> None:
        self.slave.enterInitializationMode(startTime=t0)
        for k, v in (values or {}).items():
            if k == "noise_seed":
                self.slave.setInt32([self.vr(k)], [v])
            elif k == "noise_enabled":
                self.slave.setBoolean([self.vr(k)], [v])
            else:
                self.set(k, v)
        self.slave.exitInitializationMode()

    def free(self) -> None:
        self.slave.freeInstance()
