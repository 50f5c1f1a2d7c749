"""Robustness of model exchange in figures: random FMI 2.0 and FMI 3.0 model-exchange call
sequences against the FMU built with -fsanitize=address,undefined, in a worker process
(me_fuzz_worker.py), as test_c_fuzz.py does for co-simulation.

The machine drives every model-exchange entry point (instantiation as model exchange, event
mode, discrete-state updates, continuous-time mode, set time, continuous states, derivatives,
nominals, event indicators, completed integrator steps, directional derivatives, values, FMU
state and its bytes, doStep on a model-exchange instance, NULL instances) with valid and invalid
arguments, predicts each status from fmu/README.md ("Model exchange", "Behaviour"), and checks
what the documented behaviour fixes: refused calls return Error with a logged message, the next
event time lies on the tick grid ahead of the time, FMU states replay, FreeInstance returns
every block (FMI 2.0).
"""
from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis", reason="a test dependency: pip install -e '.[test]'")
from hypothesis import strategies as st  # noqa: E402
from hypothesis.stateful import (Bundle, RuleBasedStateMachine, consumes, invariant,  # noqa: E402
                                 precondition, rule)

from test_c_fuzz import COUNTS, WorkerProcess, _run, _sanitized_library  # noqa: E402

OK, ERROR = 0, 3
INST, INIT, EVENT, CT, TERM, ERR = "instantiated", "initialization", "event", "continuous", \
    "terminated", "error"
DT = 0.01
STEPS = int(os.environ.get("MANTA_FUZZ_EXAMPLES", 60))


def _world():
    """A small craft with everything model exchange handles: a throttle input, IMU noise and
    random-walk biases (discrete states), a 10 Hz position sensor (a time event)."""
    from manta import Craft, GravityField, World
    from manta.parts import IMU, Mass, PositionSensor, Thruster
    world = World()
    world.add(GravityField(g=(0.0, 0.0, -9.81)))
    c = world.add(Craft("ball", position=(0.0, 0.0, 10.0)))
    c.add(Mass("body", mass=0.5, moi=(0.002, 0.002, 0.002)))
    c.add(Thruster("m1", force_quadratic=(0.0, 0.0, 8.0)))
    c.add(IMU("imu", gyro_noise_sigma=0.003, accel_noise_sigma=0.03, gyro_bias_sigma=1e-4,
              accel_bias_sigma=1e-3))
    c.add(PositionSensor("gps", rate=10.0, position_noise_sigma=0.3))
    return world


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def me_fmu(request, tmp_path_factory):
    import fmu
    path = tmp_path_factory.mktemp("me_fuzz") / f"ball{request.param}.fmu"
    fmu.export(_world(), path, dt=DT, fmi_version=request.param, platforms=None)
    return request.param, path


@dataclasses.dataclass
class Model:
    phase: str = INST
    t0: float = 0.0
    time: float = 0.0
    next: float | None = None       # the next event time the FMU announced
    clean: bool = True


def _description(folder: Path, version: int):
    from fmpy import read_model_description
    md = read_model_description(str(folder / "modelDescription.xml"))
    names = {v.name: v for v in md.modelVariables}
    token = md.guid
    nx = md.numberOfContinuousStates
    ders = [d.variable.valueReference for d in md.derivatives]
    states = [d.variable.derivative.valueReference for d in md.derivatives]
    inputs = [v.valueReference for v in md.modelVariables if v.causality == "input"]
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    params = [v.valueReference for v in md.modelVariables if v.variability == "tunable"]

    def size(vr: int) -> int:
        v = next(v for v in md.modelVariables if v.valueReference == vr
                 and v.type in ("Real", "Float64"))
        return int(v.dimensions[0].start) if v.dimensions else 1
    return md, names, token, nx, ders, states, inputs, outputs, params, size


def _machine(worker: WorkerProcess, version: int, folder: Path):
    md, names, token, nx, ders, states, inputs, outputs, params, size = \
        _description(folder, version)
    n_der = sum(size(d) for d in ders)
    assert n_der == nx

    class MECalls(RuleBasedStateMachine):
        snaps = Bundle("snaps")

        def __init__(self) -> None:
            super().__init__()
            COUNTS["sequences"] += 1
            self.m: Model | None = None
            self.saved: dict[int, Model] = {}

        def call(self, *cmd, want=None):
            r = worker.call(*cmd)
            allowed = {OK, ERROR} if want is None else want if isinstance(want, set) else {want}
            assert r["status"] in allowed, (cmd, r, self.m)
            if r["status"] == ERROR:
                COUNTS["refused"] += 1
                assert any(s == ERROR for s, _ in r["log"]), (cmd, "refused without a message")
            return r

        def live(self) -> bool:
            return self.m is not None and self.m.phase in (EVENT, CT)

        def numeric(self):
            return OK if self.m.clean else {OK, ERROR}

        # -- lifecycle ---------------------------------------------------------------------
        @precondition(lambda self: self.m is None)
        @rule(kind=st.sampled_from(["me", "me", "me", "cs", "token", "name"]))
        def instantiate(self, kind):
            r = worker.call("instantiate", "" if kind == "name" else "fuzz",
                            "{0}" if kind == "token" else token, "cs" if kind == "cs" else "me")
            valid = kind in ("me", "cs")
            assert r["value"] == valid, (kind, r)
            if not valid:
                COUNTS["refused"] += 1
                assert any(s == ERROR for s, _ in r["log"]), r
                return
            self.m = Model()
            if kind == "cs":  # a co-simulation instance refuses every model-exchange call
                self.call("enter", 0.0, want=OK)
                self.call("simple", "ExitInitializationMode", want=OK)
                for cmd in (("update",), ("simple", "EnterEventMode"), ("set_time", 0.1),
                            ("arrays", "GetDerivatives", nx), ("completed",),
                            ("set_states", [0.0] * nx)):
                    self.call(*cmd, want=ERROR)
                self.free()
                self.m = None

        @precondition(lambda self: self.m is not None)
        @rule()
        def free_instance(self):
            self.free()
            self.m, self.saved = None, {}

        def free(self):
            r = worker.call("free")
            assert r["value"] in (0, None), f"{r['value']} blocks not returned by FreeInstance"

        @precondition(lambda self: self.m is not None)
        @rule(t0=st.one_of(st.floats(-100, 100), st.sampled_from([math.nan, math.inf])))
        def enter_initialization(self, t0):
            ok = self.m.phase == INST and math.isfinite(t0)
            self.call("enter", t0, want=OK if ok else ERROR)
            if ok:
                self.m.phase, self.m.t0, self.m.time = INIT, t0, t0

        @precondition(lambda self: self.m is not None)
        @rule()
        def exit_initialization(self):
            if self.m.phase != INIT:
                self.call("simple", "ExitInitializationMode", want=ERROR)
                return
            r = self.call("simple", "ExitInitializationMode", want=self.numeric())
            self.m.phase = EVENT if r["status"] == OK else ERR
            self.m.next = None

        @precondition(lambda self: self.m is not None)
        @rule(fn=st.sampled_from(["EnterEventMode", "EnterContinuousTimeMode", "Terminate",
                                  "Reset"]))
        def mode(self, fn):
            ph = self.m.phase
            if fn == "Reset":
                self.call("simple", fn, want=OK)
                self.m = Model()
                return
            ok = {"EnterEventMode": ph in (EVENT, CT), "EnterContinuousTimeMode": ph == EVENT,
                  "Terminate": ph in (EVENT, CT)}[fn]
            self.call("simple", fn, want=OK if ok else ERROR)
            if ok:
                self.m.phase = {"EnterEventMode": EVENT, "EnterContinuousTimeMode": CT,
                                "Terminate": TERM}[fn]

        @precondition(lambda self: self.m is not None)
        @rule()
        def update_discrete_states(self):
            if self.m.phase != EVENT:
                self.call("update", want=ERROR)
                return
            r = self.call("update", want=self.numeric())
            if r["status"] != OK:
                self.m.phase = ERR
                return
            needed, _changed, defined, t_next = r["value"]
            assert defined, r
            ticks = (t_next - self.m.t0) / DT
            assert abs(ticks - round(ticks)) < 1e-6, ("next event off the tick grid", r)
            assert t_next > self.m.time - 1e-9 or needed, (r, self.m)
            self.m.next = t_next

        @precondition(lambda self: self.m is not None)
        @rule(how=st.sampled_from(["ahead", "ahead", "to_event", "nan", "behind"]),
              frac=st.floats(0.0, 3.0))
        def set_time(self, how, frac):
            base = self.m.time
            t = {"ahead": base + frac * DT, "to_event": self.m.next if self.m.next else base,
                 "nan": math.nan, "behind": base - 50 * DT}[how]
            ok = self.live() and how in ("ahead", "to_event")
            if self.live() and how == "behind":
                # refused only before the last event; after a quiet stretch it may be allowed
                r = self.call("set_time", t, want={OK, ERROR})
                if r["status"] == OK:
                    self.m.time = t
                return
            self.call("set_time", t, want=OK if ok else ERROR)
            if ok:
                self.m.time = t

        @precondition(lambda self: self.m is not None)
        @rule(fn=st.sampled_from(["GetContinuousStates", "GetDerivatives",
                                  "GetNominalsOfContinuousStates"]),
              wrong=st.booleans())
        def get_arrays(self, fn, wrong):
            n = nx + (1 if wrong else 0)
            ph = self.m.phase
            allowed = (ph in (EVENT, CT, INIT, TERM) if fn != "GetNominalsOfContinuousStates"
                       else ph != ERR)
            if ph == ERR:
                self.call("arrays", fn, n, want={OK, ERROR})
            elif wrong or not allowed:
                self.call("arrays", fn, n, want=ERROR)
            else:
                r = self.call("arrays", fn, n, want=self.numeric() if ph == INIT else OK)
                if r["status"] == OK and self.m.clean:
                    assert all(math.isfinite(v) for v in r["value"]), (fn, r)

        @precondition(lambda self: self.m is not None)
        @rule(n=st.sampled_from([0, 1]))
        def event_indicators(self, n):
            self.call("arrays", "GetEventIndicators", n, want=OK if n == 0 else ERROR)

        @precondition(lambda self: self.m is not None)
        @rule(how=st.sampled_from(["nudge", "nudge", "nan", "huge", "wrong_n"]),
              d=st.floats(-0.1, 0.1))
        def set_continuous_states(self, how, d):
            live = self.live()
            if live:
                x = worker.call("arrays", "GetContinuousStates", nx)["value"]
            else:
                x = [0.0] * nx
            x = [v + d for v in x]
            if how == "nan":
                x[0] = math.nan
            if how == "huge":
                x[0] = 1e300
            if how == "wrong_n":
                x = x[:-1]
            ok = live and how in ("nudge", "huge")
            self.call("set_states", x, want=OK if ok else ERROR)
            if ok and how == "huge":
                self.m.clean = False

        @precondition(lambda self: self.m is not None)
        @rule()
        def completed_integrator_step(self):
            r = self.call("completed", want=OK if self.m.phase == CT else ERROR)
            if r["status"] == OK:
                assert r["value"][1] is False  # never asks to terminate

        @precondition(lambda self: self.m is not None)
        @rule(which=st.sampled_from(["input", "param", "output", "state", "der"]),
              v=st.one_of(st.floats(-5, 5), st.sampled_from([math.nan, math.inf])))
        def set_real(self, which, v):
            vr = {"input": inputs[0], "param": params[0], "output": outputs[0],
                  "state": states[0], "der": ders[0]}[which]
            n = size(vr)
            ok = (which in ("input", "param") and math.isfinite(v)
                  and self.m.phase in (INST, INIT, EVENT, CT))
            self.call("set", [vr], [v] * n, want=OK if ok else ERROR)

        @precondition(lambda self: self.m is not None)
        @rule(which=st.sampled_from(["output", "state", "der", "input", "unknown"]))
        def get_real(self, which):
            vr = {"output": outputs[0], "state": states[0], "der": ders[0], "input": inputs[0],
                  "unknown": 10 ** 6}[which]
            n = 1 if which == "unknown" else size(vr)
            ph = self.m.phase
            if which == "unknown":
                want = ERROR
            elif ph == ERR:
                want = {OK, ERROR}
            elif which in ("output", "state", "der") and ph in (INST, INIT):
                want = self.numeric()
            else:
                want = OK
            self.call("get", [vr], n, want=want)

        @precondition(lambda self: self.m is not None)
        @rule(unknown=st.sampled_from(["der", "output", "input"]),
              known=st.sampled_from(["state", "input", "param", "output", "unknown"]),
              adjoint=st.booleans())
        def directional(self, unknown, known, adjoint):
            u = {"der": ders[0], "output": outputs[0], "input": inputs[0]}[unknown]
            k = {"state": states[0], "input": inputs[0], "param": params[0],
                 "output": outputs[0], "unknown": 10 ** 6}[known]
            n_u, n_k = size(u), 1 if known == "unknown" else size(k)
            adjoint = adjoint and version == 3
            ok = (self.m.phase in (EVENT, CT, INIT) and unknown != "input"
                  and known in ("state", "input", "param") and not adjoint)
            seed = [1.0] * (n_u if adjoint else n_k)
            want = (self.numeric() if self.m.phase == INIT else OK) if ok else ERROR
            r = self.call("directional", [u], [k], seed, n_k if adjoint else n_u, adjoint,
                          want=want)
            if r["status"] == OK and self.m.clean:
                assert all(math.isfinite(v) for v in r["value"]), r

        @precondition(lambda self: self.m is not None)
        @rule()
        def do_step(self):
            self.call("do_step", self.m.time, DT, want=ERROR)

        @precondition(lambda self: self.m is not None)
        @rule(what=st.sampled_from(["ContinuousStates", "EventIndicators"]))
        def counts(self, what):
            if version != 3:
                return
            r = self.call("count", what, want=OK)
            if r["status"] == OK:
                assert r["value"] == (nx if what == "ContinuousStates" else 0)

        # -- FMU state ---------------------------------------------------------------------
        @precondition(lambda self: self.m is not None and self.m.phase != ERR)
        @rule(target=snaps)
        def get_fmu_state(self):
            r = self.call("get_state", None, want=OK)
            self.saved[r["value"]] = dataclasses.replace(self.m)
            return r["value"]

        @precondition(lambda self: self.m is not None)
        @rule(sid=snaps)
        def set_fmu_state(self, sid):
            if sid in self.saved:
                self.call("set_state", sid, want=OK)
                self.m = dataclasses.replace(self.saved[sid])

        @precondition(lambda self: self.m is not None)
        @rule(sid=snaps)
        def serialize_roundtrip(self, sid):
            if sid in self.saved:
                r = self.call("roundtrip", sid, want=OK)
                self.saved[r["value"][0]] = dataclasses.replace(self.saved[sid])

        @precondition(lambda self: self.m is not None)
        @rule(sid=consumes(snaps))
        def free_fmu_state(self, sid):
            if self.saved.pop(sid, None) is not None:
                self.call("free_state", sid, want=OK)

        @rule(fn=st.sampled_from(["SetTime", "GetDerivatives", "SetContinuousStates",
                                  "GetContinuousStates", "GetNominalsOfContinuousStates",
                                  "GetEventIndicators", "NewDiscreteStates",
                                  "CompletedIntegratorStep", "EnterEventMode",
                                  "EnterContinuousTimeMode"]))
        def null_instance(self, fn):
            r = worker.call("null", fn)
            assert r["status"] == ERROR, (fn, r)

        @invariant()
        def time_is_right(self):
            if version == 3 and self.live() and self.m.clean:
                r = worker.call("get", [names["time"].valueReference], 1)
                assert r["status"] == OK and r["value"][0] == self.m.time, (r, self.m)

        def teardown(self):
            if self.m is not None:
                self.free()

    return MECalls


@pytest.mark.slow
def test_random_model_exchange_call_sequences_under_sanitizers(me_fmu, tmp_path):
    version, path = me_fmu
    folder = tmp_path / "me"
    lib, preload = _sanitized_library(path, folder)
    worker = WorkerProcess(folder, lib, preload, script="me_fuzz_worker.py")
    worker.args = (folder, lib, version)
    import test_c_fuzz
    examples = test_c_fuzz.EXAMPLES
    test_c_fuzz.EXAMPLES = STEPS
    try:
        _run(_machine(worker, version, folder), worker, f"FMI {version}.0 model exchange")
    finally:
        test_c_fuzz.EXAMPLES = examples
