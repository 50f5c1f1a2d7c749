"""A minimal FMI 2.0 co-simulation host in pure stdlib ctypes.

It runs under `python -I -S` (no site-packages: neither casadi, manta nor fmpy importable), gives
the raw fmi2Status of every call (fmpy raises instead), and collects the FMU's log messages.
Usable as a module or as a script: `python -I -S fmi2_ctypes.py FMU.fmu SCRIPT.json` runs the
calls in the JSON list and prints a JSON result (see `main`).
"""
from __future__ import annotations

import ctypes
import json
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)

_LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int,
                           ctypes.c_char_p, ctypes.c_char_p, ctypes.c_void_p, ctypes.c_void_p)


class _Callbacks(ctypes.Structure):
    _fields_ = [("logger", _LOGGER), ("allocateMemory", ctypes.c_void_p),
                ("freeMemory", ctypes.c_void_p), ("stepFinished", ctypes.c_void_p),
                ("componentEnvironment", ctypes.c_void_p)]


def unzip(fmu_path: str, into: str | None = None) -> str:
    folder = into or tempfile.mkdtemp(prefix="manta_fmu_x_")
    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(folder)
    return folder


class Description:
    """The parts of modelDescription.xml a host needs: GUID, identifier, variables by name."""

    def __init__(self, folder: str) -> None:
        root = ET.parse(os.path.join(folder, "modelDescription.xml")).getroot()
        self.guid = root.get("guid")
        self.identifier = root.find("CoSimulation").get("modelIdentifier")
        exp = root.find("DefaultExperiment")
        self.step_size = exp.get("stepSize") if exp is not None else None
        self.vars = {}
        for sv in root.find("ModelVariables"):
            typ = sv[0].tag
            self.vars[sv.get("name")] = (int(sv.get("valueReference")), typ, sv.get("causality"))

    def vr(self, name: str) -> int:
        return self.vars[name][0]

    def names(self, causality: str) -> list[str]:
        return [n for n, (_, _, c) in self.vars.items() if c == causality]


class FMU:
    """One loaded shared library; instances are plain handles (ints)."""

    def __init__(self, folder: str) -> None:
        self.folder = folder
        self.md = Description(folder)
        so = os.path.join(folder, "binaries", "linux64", self.md.identifier + ".so")
        self.lib = ctypes.CDLL(so, mode=ctypes.RTLD_LOCAL)
        self.messages: list[tuple[int, str]] = []
        self._logger = _LOGGER(self._log)
        libc = ctypes.CDLL(None)
        self.callbacks = _Callbacks(self._logger, ctypes.cast(libc.calloc, ctypes.c_void_p),
                                    ctypes.cast(libc.free, ctypes.c_void_p), None, None)
        self._types()

    def _log(self, env, name, status, category, fmt, a1, a2) -> None:
        # The varargs are read only as far as the format says (a2 is garbage for "%s").
        fmt = fmt or b""
        if fmt == b"%s":
            text = ctypes.string_at(a1) if a1 else b""
        elif fmt == b"%s%s":
            text = (ctypes.string_at(a1) if a1 else b"") + (ctypes.string_at(a2) if a2 else b"")
        else:
            text = fmt
        self.messages.append((status, text.decode(errors="replace")))

    def _types(self) -> None:
        L, vp, sz = self.lib, ctypes.c_void_p, ctypes.c_size_t
        D, I, U = ctypes.c_double, ctypes.c_int, ctypes.c_uint
        L.fmi2Instantiate.restype = vp
        L.fmi2Instantiate.argtypes = [ctypes.c_char_p, I, ctypes.c_char_p, ctypes.c_char_p,
                                      ctypes.POINTER(_Callbacks), I, I]
        L.fmi2FreeInstance.argtypes = [vp]
        L.fmi2FreeInstance.restype = None
        L.fmi2SetupExperiment.argtypes = [vp, I, D, D, I, D]
        for f in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
                  "fmi2Reset"):
            getattr(L, f).argtypes = [vp]
        L.fmi2DoStep.argtypes = [vp, D, D, I]
        for t, ct in (("Real", D), ("Integer", I), ("Boolean", I)):
            getattr(L, f"fmi2Get{t}").argtypes = [vp, ctypes.POINTER(U), sz, ctypes.POINTER(ct)]
            getattr(L, f"fmi2Set{t}").argtypes = [vp, ctypes.POINTER(U), sz, ctypes.POINTER(ct)]
        L.fmi2GetFMUstate.argtypes = [vp, ctypes.POINTER(vp)]
        L.fmi2SetFMUstate.argtypes = [vp, vp]
        L.fmi2FreeFMUstate.argtypes = [vp, ctypes.POINTER(vp)]
        L.fmi2SerializedFMUstateSize.argtypes = [vp, vp, ctypes.POINTER(sz)]
        L.fmi2SerializeFMUstate.argtypes = [vp, vp, ctypes.c_char_p, sz]
        L.fmi2DeSerializeFMUstate.argtypes = [vp, ctypes.c_char_p, sz, ctypes.POINTER(vp)]
        L.fmi2GetRealStatus.argtypes = [vp, I, ctypes.POINTER(D)]
        L.fmi2GetVersion.restype = ctypes.c_char_p
        L.fmi2GetTypesPlatform.restype = ctypes.c_char_p

    # -- lifecycle --------------------------------------------------------------------------
    def instantiate(self, name: str = "inst", *, guid: str | None = None,
                    resources: str | None = None, logging: bool = False) -> int | None:
        loc = resources if resources is not None else \
            "file://" + os.path.join(self.folder, "resources")
        return self.lib.fmi2Instantiate(name.encode(), 1, (guid or self.md.guid).encode(),
                                        loc.encode(), ctypes.byref(self.callbacks), 0,
                                        1 if logging else 0)

    def start(self, c, values: dict | None = None, t0: float = 0.0) -> int:
        """setupExperiment, enterInit, set start values, exitInit; the first non-OK status."""
        for st in (self.lib.fmi2SetupExperiment(c, 0, 0.0, t0, 0, 0.0),
                   self.lib.fmi2EnterInitializationMode(c),
                   self.set(c, values or {}),
                   self.lib.fmi2ExitInitializationMode(c)):
            if st != OK:
                return st
        return OK

    def free(self, c) -> None:
        self.lib.fmi2FreeInstance(c)

    # -- values -----------------------------------------------------------------------------
    def set(self, c, values: dict) -> int:
        for name, v in values.items():
            vr, typ, _ = self.md.vars[name]
            st = self.set_vr(c, typ, vr, v)
            if st != OK:
                return st
        return OK

    def set_vr(self, c, typ: str, vr: int, v) -> int:
        ct = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}[typ]
        refs = (ctypes.c_uint * 1)(vr)
        vals = (ct * 1)(v)
        return getattr(self.lib, f"fmi2Set{typ}")(c, refs, 1, vals)

    def get_reals(self, c, vrs) -> tuple[int, list[float]]:
        n = len(vrs)
        refs = (ctypes.c_uint * n)(*vrs)
        vals = (ctypes.c_double * n)()
        st = self.lib.fmi2GetReal(c, refs, n, vals)
        return st, list(vals)

    def do_step(self, c, t: float, h: float) -> int:
        return self.lib.fmi2DoStep(c, t, h, 1)

    # -- state ------------------------------------------------------------------------------
    def serialize(self, c) -> bytes:
        state = ctypes.c_void_p()
        assert self.lib.fmi2GetFMUstate(c, ctypes.byref(state)) == OK
        size = ctypes.c_size_t()
        assert self.lib.fmi2SerializedFMUstateSize(c, state, ctypes.byref(size)) == OK
        buf = ctypes.create_string_buffer(size.value)
        assert self.lib.fmi2SerializeFMUstate(c, state, buf, size) == OK
        self.lib.fmi2FreeFMUstate(c, ctypes.byref(state))
        return buf.raw

    def deserialize(self, c, data: bytes) -> int:
        state = ctypes.c_void_p()
        st = self.lib.fmi2DeSerializeFMUstate(c, data, len(data), ctypes.byref(state))
        if st != OK:
            return st
        st = self.lib.fmi2SetFMUstate(c, state)
        self.lib.fmi2FreeFMUstate(c, ctypes.byref(state))
        return st


def run_outputs(fmu: FMU, *, steps: int, h: float, start: dict | None = None,
                c=None) -> list[list[float]]:
    """Instantiate (unless given), start, do `steps` steps of `h`; outputs after each step."""
    own = c is None
    if own:
        c = fmu.instantiate()
        assert c, fmu.messages
        assert fmu.start(c, start) == OK, fmu.messages
    outs = [fmu.md.vr(n) for n in fmu.md.names("output")]
    rows = []
    for k in range(steps):
        assert fmu.do_step(c, k * h, h) == OK, fmu.messages
        rows.append(fmu.get_reals(c, outs)[1])
    if own:
        fmu.free(c)
    return rows


def main(argv: list[str]) -> int:
    """`fmi2_ctypes.py FMU STEPS H [START_JSON]`: prints {"modules", "rows", "version"}."""
    fmu = FMU(unzip(argv[1]))
    start = json.loads(argv[4]) if len(argv) > 4 else None
    rows = run_outputs(fmu, steps=int(argv[2]), h=float(argv[3]), start=start)
    heavy = sorted(m for m in ("casadi", "manta", "fmpy", "numpy") if m in sys.modules)
    print(json.dumps({"modules": heavy, "rows": rows,
                      "version": fmu.lib.fmi2GetVersion().decode()}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
