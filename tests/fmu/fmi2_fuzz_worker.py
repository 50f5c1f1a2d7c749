"""The process that makes the FMI 2.0 calls of test_c_fuzz.py, on an FMU library built with
-fsanitize=address,undefined: a sanitizer report kills this process, not pytest.

`python fmi2_fuzz_worker.py UNZIPPED_FMU SANITIZED_LIB` (with libasan preloaded) reads one JSON
call per line, `[function, args...]`, and answers one JSON line per call:
{"status": int | null, "log": [[status, message], ...], "value": ...}. The host's
allocateMemory/freeMemory count live blocks (`["live"]`), which makes leaks visible without
LeakSanitizer (the Python interpreter itself is not leak-clean).
"""
from __future__ import annotations

import base64
import ctypes
import json
import sys

import fmi2_ctypes as F

_ALLOC = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)
_FREE = ctypes.CFUNCTYPE(None, ctypes.c_void_p)


class Host(F.FMU):
    """fmi2_ctypes' host on a given library, with counting memory callbacks."""

    def __init__(self, folder: str, lib: str) -> None:
        self.folder = folder
        self.md = F.Description(folder)
        self.lib = ctypes.CDLL(lib, mode=ctypes.RTLD_LOCAL)
        self.messages = []
        self._logger = F._LOGGER(self._log)
        libc = ctypes.CDLL(None)
        libc.calloc.restype = ctypes.c_void_p
        libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
        libc.free.argtypes = [ctypes.c_void_p]
        self.live: set[int] = set()

        def alloc(n, size):
            p = libc.calloc(n, size)
            self.live.add(p)
            return p

        def free(p):
            self.live.discard(p)
            libc.free(p)
        self._alloc, self._free = _ALLOC(alloc), _FREE(free)  # kept alive with the host
        self.callbacks = F._Callbacks(self._logger, ctypes.cast(self._alloc, ctypes.c_void_p),
                                      ctypes.cast(self._free, ctypes.c_void_p), None, None)
        self._types()
        L = self.lib
        L.fmi2SetDebugLogging.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_size_t,
                                          ctypes.c_void_p]
        for f in ("fmi2GetString", "fmi2SetString"):
            getattr(L, f).argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint),
                                      ctypes.c_size_t, ctypes.POINTER(ctypes.c_char_p)]
        for f in ("fmi2GetStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus",
                  "fmi2GetStringStatus"):
            getattr(L, f).argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p]
        L.fmi2GetDirectionalDerivative.argtypes = [ctypes.c_void_p] + [ctypes.c_void_p] * 6
        L.fmi2SetRealInputDerivatives.argtypes = [ctypes.c_void_p] + [ctypes.c_void_p] * 4
        L.fmi2GetRealOutputDerivatives.argtypes = [ctypes.c_void_p] + [ctypes.c_void_p] * 4
        L.fmi2CancelStep.argtypes = [ctypes.c_void_p]
        L.fmi2GetRealStatus.argtypes = [ctypes.c_void_p, ctypes.c_int,
                                        ctypes.POINTER(ctypes.c_double)]
        self.c = None
        self.states: dict[int, ctypes.c_void_p] = {}
        self.next_id = 0


class Worker:
    """One FMU instance (or none) and its FMU states; each method is one command."""

    def __init__(self, host: Host) -> None:
        self.h = host
        self.L = host.lib

    # -- lifecycle ---------------------------------------------------------------------------
    def instantiate(self, name: str, guid: str, kind: int):
        c = self.L.fmi2Instantiate(name.encode(), kind, guid.encode(), b"file:///tmp/r",
                                   ctypes.byref(self.h.callbacks), 0, 0)
        if c:
            self.h.c = c
        return None, bool(c)

    def free(self):
        for sid in list(self.h.states):
            self.free_state(sid)
        self.L.fmi2FreeInstance(self.h.c)
        self.h.c = None
        return None, len(self.h.live)

    def setup(self, t0: float):
        return self.L.fmi2SetupExperiment(self.h.c, 0, 0.0, t0, 0, 0.0), None

    def enter(self):
        return self.L.fmi2EnterInitializationMode(self.h.c), None

    def exit(self):
        return self.L.fmi2ExitInitializationMode(self.h.c), None

    def terminate(self):
        return self.L.fmi2Terminate(self.h.c), None

    def reset(self):
        return self.L.fmi2Reset(self.h.c), None

    def do_step(self, t: float, h: float):
        return self.L.fmi2DoStep(self.h.c, t, h, 1), None

    def debug(self, on: bool):
        return self.L.fmi2SetDebugLogging(self.h.c, int(on), 0, None), None

    # -- values ------------------------------------------------------------------------------
    def set(self, typ: str, vr: int, v):
        return self.h.set_vr(self.h.c, typ, vr, v), None

    def get(self, typ: str, vr: int):
        ct = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}[typ]
        refs, vals = (ctypes.c_uint * 1)(vr), (ct * 1)()
        return getattr(self.L, f"fmi2Get{typ}")(self.h.c, refs, 1, vals), vals[0]

    def string(self, setter: bool, vr: int):
        refs, vals = (ctypes.c_uint * 1)(vr), (ctypes.c_char_p * 1)(b"x")
        f = self.L.fmi2SetString if setter else self.L.fmi2GetString
        return f(self.h.c, refs, 1, vals), None

    # -- FMU state ---------------------------------------------------------------------------
    def get_state(self, reuse: int | None):
        state = self.h.states.get(reuse) if reuse is not None else ctypes.c_void_p()
        st = self.L.fmi2GetFMUstate(self.h.c, ctypes.byref(state))
        if reuse is not None or not state.value:
            return st, reuse
        self.h.next_id += 1
        self.h.states[self.h.next_id] = state
        return st, self.h.next_id

    def set_state(self, sid: int):
        return self.L.fmi2SetFMUstate(self.h.c, self.h.states[sid]), None

    def free_state(self, sid: int):
        state = self.h.states.pop(sid)
        return self.L.fmi2FreeFMUstate(self.h.c, ctypes.byref(state)), None

    def serialize(self, sid: int):
        size = ctypes.c_size_t()
        st = self.L.fmi2SerializedFMUstateSize(self.h.c, self.h.states[sid], ctypes.byref(size))
        if st != F.OK:
            return st, None
        buf = ctypes.create_string_buffer(size.value)
        st = self.L.fmi2SerializeFMUstate(self.h.c, self.h.states[sid], buf, size)
        short = self.L.fmi2SerializeFMUstate(self.h.c, self.h.states[sid], buf, size.value - 1)
        return st, [base64.b64encode(buf.raw).decode(), short]

    def deserialize(self, blob: str):
        data = base64.b64decode(blob)
        state = ctypes.c_void_p()
        # a buffer of exactly len(data) bytes: ASan sees any read beyond what was passed
        buf = (ctypes.c_char * max(len(data), 1)).from_buffer_copy(data or b"\0")
        st = self.L.fmi2DeSerializeFMUstate(self.h.c, buf, len(data), ctypes.byref(state))
        if st != F.OK or not state.value:
            return st, None
        self.h.next_id += 1
        self.h.states[self.h.next_id] = state
        return st, self.h.next_id

    # -- inquiries and the functions this FMU does not provide ---------------------------------
    def inquire(self, which: str, kind: int):
        if which == "Real":
            v = ctypes.c_double()
            st = self.L.fmi2GetRealStatus(self.h.c, kind, ctypes.byref(v))
            return st, v.value
        v = ctypes.c_int64()
        return getattr(self.L, f"fmi2Get{which}Status")(self.h.c, kind, ctypes.byref(v)), None

    def unprovided(self, which: str):
        L, c = self.L, self.h.c
        vr, val, order = (ctypes.c_uint * 1)(0), (ctypes.c_double * 1)(1.0), (ctypes.c_int * 1)(1)
        calls = {
            "cancel": lambda: L.fmi2CancelStep(c),
            "directional": lambda: L.fmi2GetDirectionalDerivative(c, vr, 1, vr, 1, val, val),
            "input_derivatives": lambda: L.fmi2SetRealInputDerivatives(c, vr, 1, order, val),
            "output_derivatives": lambda: L.fmi2GetRealOutputDerivatives(c, vr, 1, order, val),
        }
        return calls[which](), None

    def null(self, fn: str):
        """`fn` with a NULL component (every other argument harmless)."""
        f = getattr(self.L, fn)
        args = {"fmi2DoStep": (0.0, 0.01, 1), "fmi2SetupExperiment": (0, 0.0, 0.0, 0, 0.0),
                "fmi2GetReal": (None, 0, None), "fmi2SetReal": (None, 0, None),
                "fmi2GetFMUstate": (None,), "fmi2GetRealStatus": (2, None),
                "fmi2GetStatus": (0, None), "fmi2SerializedFMUstateSize": (None, None),
                "fmi2SetDebugLogging": (1, 0, None)}.get(fn, ())
        st = f(None, *args)
        return (None if fn == "fmi2FreeInstance" else st), None

    def clock(self):
        """The FMU's time (fmi2LastSuccessfulTime)."""
        return self.inquire("Real", 2)

    def live(self):
        return None, len(self.h.live)


def main(argv: list[str]) -> int:
    host = Host(argv[1], argv[2])
    worker = Worker(host)
    for line in sys.stdin:
        call = json.loads(line)
        status, value = getattr(worker, call[0])(*call[1:])
        print(json.dumps({"status": status, "value": value, "log": host.messages}), flush=True)
        host.messages = []
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
