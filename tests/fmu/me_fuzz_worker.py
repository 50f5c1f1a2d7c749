"""The process that makes the model-exchange calls of test_c_fuzz_me.py (FMI 2.0 or 3.0) on an
FMU library built with -fsanitize=address,undefined: a sanitizer report kills this process,
not pytest. The JSON-lines protocol of fmi2_fuzz_worker.py: `[command, args...]` in,
{"status", "value", "log"} out.

`python me_fuzz_worker.py UNZIPPED_FMU SANITIZED_LIB VERSION`. FMI 2.0 counts the blocks the
instance took through its memory callbacks (`free` answers how many are still live); FMI 3.0
has none.
"""
from __future__ import annotations

import base64
import ctypes
import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

vp, sz, D, U32, I, B = (ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double, ctypes.c_uint32,
                        ctypes.c_int, ctypes.c_bool)
PD = ctypes.POINTER(D)
_LOG3 = ctypes.CFUNCTYPE(None, vp, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)


class _EventInfo2(ctypes.Structure):
    _fields_ = [("newDiscreteStatesNeeded", I), ("terminateSimulation", I),
                ("nominalsOfContinuousStatesChanged", I),
                ("valuesOfContinuousStatesChanged", I), ("nextEventTimeDefined", I),
                ("nextEventTime", D)]


def _doubles(values):
    return (D * max(len(values), 1))(*values)


class Worker:
    def __init__(self, folder: str, lib: str, version: str) -> None:
        self.v = int(version)
        root = ET.parse(Path(folder) / "modelDescription.xml").getroot()
        self.token = root.get("guid") or root.get("instantiationToken")
        self.messages: list[list] = []
        self.c = None
        self.states: dict[int, ctypes.c_void_p] = {}
        self.next_id = 0
        self.p = "fmi2" if self.v == 2 else "fmi3"
        if self.v == 2:
            import fmi2_fuzz_worker
            self.host = fmi2_fuzz_worker.Host(folder, lib)
            self.L = self.host.lib
            self.host.messages = self.messages
        else:
            self.host = None
            self.L = ctypes.CDLL(lib, mode=ctypes.RTLD_LOCAL)
            self._log = _LOG3(lambda env, st, cat, msg: self.messages.append(
                [st, (msg or b"").decode(errors="replace")]))
        self._types()

    def _types(self) -> None:
        L, p = self.L, self.p
        if self.v == 3:
            L.fmi3InstantiateModelExchange.restype = vp
            L.fmi3InstantiateModelExchange.argtypes = [ctypes.c_char_p] * 3 + [B, B, vp, _LOG3]
            L.fmi3InstantiateCoSimulation.restype = vp
            L.fmi3InstantiateCoSimulation.argtypes = [ctypes.c_char_p] * 3 + [B] * 4 + [
                vp, sz, vp, _LOG3, vp]
            L.fmi3FreeInstance.argtypes = [vp]
            L.fmi3FreeInstance.restype = None
            L.fmi3EnterInitializationMode.argtypes = [vp, B, D, D, B, D]
            L.fmi3UpdateDiscreteStates.argtypes = [vp] + [ctypes.POINTER(B)] * 5 + [PD]
            L.fmi3CompletedIntegratorStep.argtypes = [vp, B, ctypes.POINTER(B),
                                                      ctypes.POINTER(B)]
            L.fmi3GetContinuousStateDerivatives.argtypes = [vp, PD, sz]
            L.fmi3GetDirectionalDerivative.argtypes = [vp, ctypes.POINTER(U32), sz,
                                                       ctypes.POINTER(U32), sz, PD, sz, PD, sz]
            L.fmi3GetAdjointDerivative.argtypes = L.fmi3GetDirectionalDerivative.argtypes
            L.fmi3GetNumberOfContinuousStates.argtypes = [vp, ctypes.POINTER(sz)]
            L.fmi3GetNumberOfEventIndicators.argtypes = [vp, ctypes.POINTER(sz)]
            L.fmi3DoStep.argtypes = [vp, D, D, B, vp, vp, vp, vp]
        else:
            L.fmi2NewDiscreteStates.argtypes = [vp, ctypes.POINTER(_EventInfo2)]
            L.fmi2CompletedIntegratorStep.argtypes = [vp, I, ctypes.POINTER(I),
                                                      ctypes.POINTER(I)]
            L.fmi2GetDerivatives.argtypes = [vp, PD, sz]
            L.fmi2GetDirectionalDerivative.argtypes = [vp, ctypes.POINTER(U32), sz,
                                                       ctypes.POINTER(U32), sz, PD, PD]
        for f in ("ExitInitializationMode", "Terminate", "Reset", "EnterEventMode",
                  "EnterContinuousTimeMode"):
            getattr(L, p + f).argtypes = [vp]
        getattr(L, p + "SetTime").argtypes = [vp, D]
        for f in ("SetContinuousStates", "GetContinuousStates", "GetEventIndicators",
                  "GetNominalsOfContinuousStates"):
            getattr(L, p + f).argtypes = [vp, PD, sz]
        real = "Real" if self.v == 2 else "Float64"
        for f in ("Get", "Set"):
            fn = getattr(L, f"{p}{f}{real}")
            fn.argtypes = [vp, ctypes.POINTER(U32), sz, PD] + ([sz] if self.v == 3 else [])
        state = "FMUstate" if self.v == 2 else "FMUState"
        getattr(L, f"{p}Get{state}").argtypes = [vp, ctypes.POINTER(vp)]
        getattr(L, f"{p}Set{state}").argtypes = [vp, vp]
        getattr(L, f"{p}Free{state}").argtypes = [vp, ctypes.POINTER(vp)]
        getattr(L, f"{p}Serialized{state}Size").argtypes = [vp, vp, ctypes.POINTER(sz)]
        getattr(L, f"{p}Serialize{state}").argtypes = [vp, vp, ctypes.c_char_p, sz]
        getattr(L, f"{p}DeSerialize{state}" if self.v == 2 else
                f"{p}Deserialize{state}").argtypes = [vp, ctypes.c_char_p, sz,
                                                      ctypes.POINTER(vp)]

    def f(self, name: str):
        return getattr(self.L, self.p + name)

    # -- lifecycle ---------------------------------------------------------------------------
    def instantiate(self, name: str, token: str, kind: str):
        if self.v == 2:
            c = self.L.fmi2Instantiate(name.encode(), 0 if kind == "me" else 1, token.encode(),
                                       b"file:///tmp/r", ctypes.byref(self.host.callbacks),
                                       0, 0)
        elif kind == "me":
            c = self.L.fmi3InstantiateModelExchange(name.encode(), token.encode(), None, False,
                                                    False, None, self._log)
        else:
            c = self.L.fmi3InstantiateCoSimulation(name.encode(), token.encode(), None, False,
                                                   False, False, False, None, 0, None,
                                                   self._log, None)
        if c:
            self.c = c
        return None, bool(c)

    def free(self):
        for sid in list(self.states):
            self.free_state(sid)
        self.f("FreeInstance")(self.c)
        self.c = None
        return None, len(self.host.live) if self.host else None

    def enter(self, t0: float):
        if self.v == 2:
            st = self.L.fmi2SetupExperiment(self.c, 0, 0.0, t0, 0, 0.0)
            return (st if st != 0 else self.L.fmi2EnterInitializationMode(self.c)), None
        return self.L.fmi3EnterInitializationMode(self.c, False, 0.0, t0, False, 0.0), None

    def simple(self, fn: str):
        """ExitInitializationMode, Terminate, Reset, EnterEventMode, EnterContinuousTimeMode."""
        return self.f(fn)(self.c), None

    def update(self):
        if self.v == 2:
            info = _EventInfo2()
            st = self.L.fmi2NewDiscreteStates(self.c, ctypes.byref(info))
            return st, [bool(info.newDiscreteStatesNeeded),
                        bool(info.valuesOfContinuousStatesChanged),
                        bool(info.nextEventTimeDefined), info.nextEventTime]
        flags, t = [B() for _ in range(5)], D()
        st = self.L.fmi3UpdateDiscreteStates(self.c, *map(ctypes.byref, flags), ctypes.byref(t))
        return st, [flags[0].value, flags[3].value, flags[4].value, t.value]

    def completed(self):
        if self.v == 2:
            a, b = I(), I()
            st = self.L.fmi2CompletedIntegratorStep(self.c, 1, ctypes.byref(a), ctypes.byref(b))
        else:
            a, b = B(), B()
            st = self.L.fmi3CompletedIntegratorStep(self.c, True, ctypes.byref(a),
                                                    ctypes.byref(b))
        return st, [bool(a.value), bool(b.value)]

    def set_time(self, t: float):
        return self.f("SetTime")(self.c, t), None

    def arrays(self, fn: str, n: int):
        """GetContinuousStates, GetDerivatives, GetNominalsOfContinuousStates,
        GetEventIndicators: exactly n doubles (ASan sees an overrun)."""
        name = "GetContinuousStateDerivatives" if fn == "GetDerivatives" and self.v == 3 else fn
        buf = (D * max(n, 1))()
        st = self.f(name)(self.c, buf, n)
        return st, list(buf[:n])

    def set_states(self, values: list[float]):
        return self.f("SetContinuousStates")(self.c, _doubles(values), len(values)), None

    def count(self, what: str):
        n = sz()
        st = self.f(f"GetNumberOf{what}")(self.c, ctypes.byref(n))
        return st, n.value

    def get(self, vrs: list[int], n_values: int):
        buf = (D * max(n_values, 1))()
        refs = (U32 * max(len(vrs), 1))(*vrs)
        if self.v == 2:
            st = self.L.fmi2GetReal(self.c, refs, len(vrs), buf)
        else:
            st = self.L.fmi3GetFloat64(self.c, refs, len(vrs), buf, n_values)
        return st, list(buf[:n_values])

    def set(self, vrs: list[int], values: list[float]):
        refs = (U32 * max(len(vrs), 1))(*vrs)
        if self.v == 2:
            return self.L.fmi2SetReal(self.c, refs, len(vrs), _doubles(values)), None
        return self.L.fmi3SetFloat64(self.c, refs, len(vrs), _doubles(values), len(values)), None

    def directional(self, unknowns: list[int], knowns: list[int], seed: list[float],
                    n_sens: int, adjoint: bool = False):
        u = (U32 * max(len(unknowns), 1))(*unknowns)
        k = (U32 * max(len(knowns), 1))(*knowns)
        out = (D * max(n_sens, 1))()
        if self.v == 2:
            st = self.L.fmi2GetDirectionalDerivative(self.c, u, len(unknowns), k, len(knowns),
                                                     _doubles(seed), out)
        else:
            fn = self.L.fmi3GetAdjointDerivative if adjoint else \
                self.L.fmi3GetDirectionalDerivative
            st = fn(self.c, u, len(unknowns), k, len(knowns), _doubles(seed), len(seed), out,
                    n_sens)
        return st, list(out[:n_sens])

    def do_step(self, t: float, h: float):
        if self.v == 2:
            return self.L.fmi2DoStep(self.c, t, h, 1), None
        return self.L.fmi3DoStep(self.c, t, h, True, None, None, None, None), None

    # -- FMU state ---------------------------------------------------------------------------
    def _state(self, what: str):
        return self.f(what.replace("S", "s") if self.v == 2 else what)

    def get_state(self, reuse: int | None):
        state = self.states.get(reuse) if reuse is not None else vp()
        st = self.f("GetFMUstate" if self.v == 2 else "GetFMUState")(self.c, ctypes.byref(state))
        if reuse is not None or not state.value:
            return st, reuse
        self.next_id += 1
        self.states[self.next_id] = state
        return st, self.next_id

    def set_state(self, sid: int):
        return self.f("SetFMUstate" if self.v == 2 else "SetFMUState")(
            self.c, self.states[sid]), None

    def free_state(self, sid: int):
        state = self.states.pop(sid)
        return self.f("FreeFMUstate" if self.v == 2 else "FreeFMUState")(
            self.c, ctypes.byref(state)), None

    def roundtrip(self, sid: int):
        """Serialise a state and deserialise it into a new one."""
        s = "FMUstate" if self.v == 2 else "FMUState"
        n = sz()
        st = self.f(f"Serialized{s}Size")(self.c, self.states[sid], ctypes.byref(n))
        if st != 0:
            return st, None
        buf = ctypes.create_string_buffer(n.value)
        st = self.f(f"Serialize{s}")(self.c, self.states[sid], buf, n)
        if st != 0:
            return st, None
        state = vp()
        st = self.f(f"DeSerialize{s}" if self.v == 2 else f"Deserialize{s}")(
            self.c, buf, n, ctypes.byref(state))
        if st != 0 or not state.value:
            return st, None
        self.next_id += 1
        self.states[self.next_id] = state
        return st, [self.next_id, base64.b64encode(buf.raw[:16]).decode()]

    def null(self, fn: str):
        args = {"SetTime": (0.0,), "GetDerivatives": (None, 0), "SetContinuousStates": (None, 0),
                "GetContinuousStates": (None, 0), "GetNominalsOfContinuousStates": (None, 0),
                "GetEventIndicators": (None, 0), "NewDiscreteStates": (None,),
                "CompletedIntegratorStep": (1, None, None)}.get(fn, ())
        if self.v == 3:
            fn = {"GetDerivatives": "GetContinuousStateDerivatives"}.get(fn, fn)
            if fn == "NewDiscreteStates":
                return self.L.fmi3UpdateDiscreteStates(None, *([None] * 6)), None
            if fn == "CompletedIntegratorStep":
                return self.L.fmi3CompletedIntegratorStep(None, True, None, None), None
        return self.f(fn)(None, *args), None


def main(argv: list[str]) -> int:
    worker = Worker(argv[1], argv[2], argv[3])
    for line in sys.stdin:
        call = json.loads(line)
        status, value = getattr(worker, call[0])(*call[1:])
        print(json.dumps({"status": status, "value": value, "log": worker.messages}),
              flush=True)
        worker.messages.clear()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
