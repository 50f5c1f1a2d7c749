"""The FMI 3.0 twin of fmi2_fuzz_worker.py: the same JSON-lines protocol and command names
where the standards agree (free, exit, terminate, reset, do_step, debug, FMU state, clock,
null), FMI 3.0 forms where they differ (enter with its start time, Float64 arrays with
nValues, the FMI 3.0 refusals). FMI 3.0 has no memory callbacks, so `free` cannot count blocks
(it answers null); the C harness under LeakSanitizer covers leaks."""
from __future__ import annotations

import base64
import ctypes
import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

vp, sz, D, I32, U32, B = (ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double, ctypes.c_int32,
                          ctypes.c_uint32, ctypes.c_bool)
_LOG = ctypes.CFUNCTYPE(None, vp, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
REFUSALS = ("fmi3EnterEventMode", "fmi3EnterStepMode", "fmi3EnterConfigurationMode",
            "fmi3ExitConfigurationMode", "fmi3EnterContinuousTimeMode")
_TYPES = {"Float64": D, "Int32": I32, "Boolean": B, "Float32": ctypes.c_float,
          "Int8": ctypes.c_int8, "UInt64": ctypes.c_uint64}


class Worker:
    def __init__(self, folder: str, lib: str) -> None:
        root = ET.parse(Path(folder) / "modelDescription.xml").getroot()
        self.token = root.get("instantiationToken")
        self.L = L = ctypes.CDLL(lib, mode=ctypes.RTLD_LOCAL)
        self.time_vr = next(int(v.get("valueReference")) for v in root.find("ModelVariables")
                            if v.get("causality") == "independent")
        self.messages: list[list] = []
        self._log = _LOG(lambda env, st, cat, msg: self.messages.append(
            [st, (msg or b"").decode(errors="replace")]))
        L.fmi3InstantiateCoSimulation.restype = vp
        L.fmi3InstantiateCoSimulation.argtypes = [ctypes.c_char_p, ctypes.c_char_p,
                                                  ctypes.c_char_p, B, B, B, B,
                                                  ctypes.POINTER(U32), sz, vp, _LOG, vp]
        for f in ("fmi3InstantiateModelExchange",):
            getattr(L, f).restype = vp
            getattr(L, f).argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, B, B,
                                      vp, _LOG]
        L.fmi3FreeInstance.argtypes = [vp]
        L.fmi3FreeInstance.restype = None
        L.fmi3EnterInitializationMode.argtypes = [vp, B, D, D, B, D]
        for f in ("fmi3ExitInitializationMode", "fmi3Terminate", "fmi3Reset") + REFUSALS:
            getattr(L, f).argtypes = [vp]
        L.fmi3DoStep.argtypes = [vp, D, D, B, ctypes.POINTER(B), ctypes.POINTER(B),
                                 ctypes.POINTER(B), ctypes.POINTER(D)]
        L.fmi3SetDebugLogging.argtypes = [vp, B, sz, vp]
        for typ, ct in _TYPES.items():
            for f in (f"fmi3Get{typ}", f"fmi3Set{typ}"):
                getattr(L, f).argtypes = [vp, ctypes.POINTER(U32), sz, ctypes.POINTER(ct), sz]
        L.fmi3GetFMUState.argtypes = [vp, ctypes.POINTER(vp)]
        L.fmi3SetFMUState.argtypes = [vp, vp]
        L.fmi3FreeFMUState.argtypes = [vp, ctypes.POINTER(vp)]
        L.fmi3SerializedFMUStateSize.argtypes = [vp, vp, ctypes.POINTER(sz)]
        L.fmi3SerializeFMUState.argtypes = [vp, vp, ctypes.c_char_p, sz]
        L.fmi3DeserializeFMUState.argtypes = [vp, ctypes.c_char_p, sz, ctypes.POINTER(vp)]
        self.c = None
        self.states: dict[int, ctypes.c_void_p] = {}
        self.next_id = 0

    def instantiate(self, name: str, token: str, kind: str):
        args = (name.encode(), token.encode(), None, False, False)
        if kind == "me":
            c = self.L.fmi3InstantiateModelExchange(*args, None, self._log)
        else:
            required = (U32 * 1)(0)
            c = self.L.fmi3InstantiateCoSimulation(*args, kind == "event", False, required,
                                                   1 if kind == "intermediate" else 0, None,
                                                   self._log, None)
        if c:
            self.c = c
        return None, bool(c)

    def free(self):
        for sid in list(self.states):
            self.free_state(sid)
        self.L.fmi3FreeInstance(self.c)
        self.c = None
        return None, None

    def enter(self, t0: float):
        return self.L.fmi3EnterInitializationMode(self.c, False, 0.0, t0, False, 0.0), None

    def exit(self):
        return self.L.fmi3ExitInitializationMode(self.c), None

    def terminate(self):
        return self.L.fmi3Terminate(self.c), None

    def reset(self):
        return self.L.fmi3Reset(self.c), None

    def do_step(self, t: float, h: float):
        flags, last = [B() for _ in range(3)], D()
        st = self.L.fmi3DoStep(self.c, t, h, True, *map(ctypes.byref, flags), ctypes.byref(last))
        return st, [last.value, [f.value for f in flags]]

    def debug(self, on: bool):
        return self.L.fmi3SetDebugLogging(self.c, on, 0, None), None

    def set(self, typ: str, vrs: list[int], values: list, n_values: int):
        ct = _TYPES[typ]
        buf = (ct * max(len(values), 1))(*values)
        refs = (U32 * max(len(vrs), 1))(*vrs)
        return getattr(self.L, f"fmi3Set{typ}")(self.c, refs, len(vrs), buf, n_values), None

    def get(self, typ: str, vrs: list[int], n_values: int):
        ct = _TYPES[typ]
        buf = (ct * max(n_values, 1))()  # exactly what was announced: ASan sees an overrun
        refs = (U32 * max(len(vrs), 1))(*vrs)
        st = getattr(self.L, f"fmi3Get{typ}")(self.c, refs, len(vrs), buf, n_values)
        return st, [float(v) for v in buf[:n_values]]

    def clock(self):
        st, values = self.get("Float64", [self.time_vr], 1)
        return st, values[0]

    def refuse(self, fn: str):
        return getattr(self.L, fn)(self.c), None

    def null(self, fn: str):
        f = getattr(self.L, fn)
        args = {"fmi3DoStep": (0.0, 0.01, True, None, None, None, None),
                "fmi3EnterInitializationMode": (False, 0.0, 0.0, False, 0.0),
                "fmi3GetFloat64": (None, 0, None, 0), "fmi3SetFloat64": (None, 0, None, 0),
                "fmi3GetFMUState": (None,), "fmi3SetDebugLogging": (True, 0, None)}.get(fn, ())
        st = f(None, *args)
        return (None if fn == "fmi3FreeInstance" else st), None

    # -- FMU state: as in FMI 2.0 under the FMI 3.0 names ------------------------------------
    def get_state(self, reuse: int | None):
        state = self.states.get(reuse) if reuse is not None else vp()
        st = self.L.fmi3GetFMUState(self.c, ctypes.byref(state))
        if reuse is not None or not state.value:
            return st, reuse
        self.next_id += 1
        self.states[self.next_id] = state
        return st, self.next_id

    def set_state(self, sid: int):
        return self.L.fmi3SetFMUState(self.c, self.states[sid]), None

    def free_state(self, sid: int):
        state = self.states.pop(sid)
        return self.L.fmi3FreeFMUState(self.c, ctypes.byref(state)), None

    def serialize(self, sid: int):
        size = sz()
        st = self.L.fmi3SerializedFMUStateSize(self.c, self.states[sid], ctypes.byref(size))
        buf = ctypes.create_string_buffer(size.value)
        st = st or self.L.fmi3SerializeFMUState(self.c, self.states[sid], buf, size)
        short = self.L.fmi3SerializeFMUState(self.c, self.states[sid], buf, size.value - 1)
        return st, [base64.b64encode(buf.raw).decode(), short]

    def deserialize(self, blob: str):
        data = base64.b64decode(blob)
        state = vp()
        buf = (ctypes.c_char * max(len(data), 1)).from_buffer_copy(data or b"\0")
        st = self.L.fmi3DeserializeFMUState(self.c, buf, len(data), ctypes.byref(state))
        if st != 0 or not state.value:
            return st, None
        self.next_id += 1
        self.states[self.next_id] = state
        return st, self.next_id


def main(argv: list[str]) -> int:
    worker = Worker(argv[1], argv[2])
    for line in sys.stdin:
        call = json.loads(line)
        status, value = getattr(worker, call[0])(*call[1:])
        print(json.dumps({"status": status, "value": value, "log": worker.messages}),
              flush=True)
        worker.messages = []
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
