"""Robustness in figures: random FMI 2.0 call sequences against the FMU built with
-fsanitize=address,undefined, in a worker process (fmi2_fuzz_worker.py), so a memory error or
undefined behaviour is a failed example that Hypothesis shrinks, never a dead pytest.

A Hypothesis state machine drives every FMI 2.0 entry point with valid and invalid arguments
(NaN, infinite, negative, zero, huge and misaligned step sizes, unknown value references, read-
only variables, calls out of the calling sequence, FMU state get/set/free, (de)serialisation
of truncated, extended and corrupted bytes, NULL components) and predicts each status from a
model of the documented behaviour (fmu/README.md, "Behaviour"): every refused call must return
fmi2Error (fmi2Discard for status inquiries the FMU does not answer) and log why, every valid
call fmi2OK, and freeing the instance must return every block of memory it took.
"""
from __future__ import annotations

import base64
import dataclasses
import json
import math
import os
import struct
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis", reason="a test dependency: pip install -e '.[test]'")
from hypothesis import HealthCheck, settings, strategies as st  # noqa: E402
from hypothesis.stateful import (Bundle, RuleBasedStateMachine, consumes, invariant,  # noqa: E402
                                 precondition, rule)

from fmu_helpers import HERE  # noqa: E402

OK, DISCARD, ERROR = 0, 2, 3
INST, INIT, STEP, TERM, ERR = "instantiated", "initialization", "step complete", "terminated", \
    "error"
SAN_FLAGS = ["-g", "-O1", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
             "-fno-omit-frame-pointer", "-ffp-contract=off", "-std=c99", "-fPIC", "-shared",
             "-fvisibility=hidden"]
MODERATE = 10.0  # |value| up to this keeps the oscillator's ticks finite for any sequence here
EXAMPLES, STEPS_PER_EXAMPLE = int(os.environ.get("MANTA_FUZZ_EXAMPLES", 120)), 40
COUNTS = {"sequences": 0, "calls": 0, "refused": 0}


@dataclasses.dataclass
class Model:
    """What the documented behaviour says the instance is in."""

    phase: str = INST
    t0: float = 0.0
    n: int = 0
    clean: bool = True      # no value set that could make a tick or the outputs non-finite
    certain: bool = True    # False after restoring bytes whose corruption went undetected
    attitude: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0)

    def now(self, dt: float) -> float:
        return self.t0 + self.n * dt


class WorkerProcess:
    """The sanitized worker; restarted after a crash so the next example starts clean."""

    def __init__(self, folder: Path, lib: Path, preload: str, *, script: str) -> None:
        self.args, self.preload, self.proc, self.script = (folder, lib), preload, None, script

    def call(self, *cmd):
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        COUNTS["calls"] += 1
        try:
            self.proc.stdin.write(json.dumps(cmd) + "\n")
            self.proc.stdin.flush()
            line = self.proc.stdout.readline()
        except BrokenPipeError:
            line = ""
        if not line:
            rc = self.proc.wait(timeout=30)
            self.err.seek(0)
            report = self.err.read()[-6000:]
            self.proc = None
            raise AssertionError(f"the FMU crashed the host on {cmd} (exit {rc}):\n{report}")
        return json.loads(line)

    def _start(self) -> None:
        self.err = tempfile.TemporaryFile(mode="w+")
        env = dict(os.environ, LD_PRELOAD=self.preload, PYTHONPATH=str(HERE),
                   ASAN_OPTIONS="detect_leaks=0:abort_on_error=0:halt_on_error=1",
                   UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
        self.proc = subprocess.Popen(
            [sys.executable, str(HERE / self.script), *map(str, self.args)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.err, text=True, env=env)

    def close(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.stdin.close()
            self.proc.wait(timeout=30)


def _sanitized_library(fmu_path: Path, folder: Path) -> tuple[Path, str]:
    from fmu.build import compiler
    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(folder)
    cc = compiler()
    src = folder / "sources"
    lib = folder / "sanitized.so"
    probe = subprocess.run([cc, *SAN_FLAGS, "-x", "c", "-", "-o", str(folder / "probe.so")],
                           input="int probe(void){return 0;}", capture_output=True, text=True)
    if probe.returncode != 0:   # the compiler has no sanitizers: the only reason to skip
        pytest.skip(f"{cc} cannot build with -fsanitize=address,undefined "
                    f"(apt-get install gcc): {probe.stderr[-300:]}")
    proc = subprocess.run([cc, *SAN_FLAGS, f"-I{src}", *map(str, sorted(src.glob("*.c"))),
                           "-o", str(lib), "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0, f"the FMU's own sources do not build under the sanitizers:\n" \
                                 f"{proc.stderr[-1500:]}"
    preload = subprocess.run([cc, "-print-file-name=libasan.so"], capture_output=True,
                             text=True).stdout.strip()
    if not os.path.isabs(preload):
        pytest.skip(f"{cc} has no shared libasan to preload into the worker")
    return lib, preload


def _variables(folder: Path):
    """The description, Real vr -> input/output/param/start/state, the attitude start vrs."""
    import xml.etree.ElementTree as ET

    import fmi2_ctypes
    md = fmi2_ctypes.Description(str(folder))
    kinds = {}
    for sv in ET.parse(folder / "modelDescription.xml").getroot().find("ModelVariables"):
        if sv[0].tag != "Real":
            continue
        causality, variability = sv.get("causality"), sv.get("variability")
        kinds[int(sv.get("valueReference"))] = (
            ("start" if variability == "fixed" else "param") if causality == "parameter"
            else {"input": "input", "output": "output", "local": "state"}[causality])
    attitude = [md.vr(f"osc.attitude_start[{i}]") for i in range(1, 5)]
    return md, kinds, attitude


def _machine(worker: WorkerProcess, md, kinds: dict[int, str], attitude: list[int]):
    dt = float(md.step_size)
    n_real = len(kinds)
    seed_vr, noise_vr = md.vr("noise_seed"), md.vr("noise_enabled")
    real_vrs = sorted(kinds)
    any_vr = st.one_of(st.sampled_from(real_vrs), st.integers(n_real, 2**32 - 1))
    value = st.one_of(st.floats(-MODERATE, MODERATE), st.sampled_from(
        [math.nan, math.inf, -math.inf, 1e300, -1e300, 0.0, 5e-324]))

    class FMI2Calls(RuleBasedStateMachine):
        states = Bundle("states")
        blobs = Bundle("blobs")

        def __init__(self) -> None:
            super().__init__()
            COUNTS["sequences"] += 1
            self.m: Model | None = None
            self.snapshots: dict[int, Model] = {}

        # -- helpers ---------------------------------------------------------------------
        def call(self, *cmd, want=None, refused_ok=True):
            """One call; `want` is the predicted status (a set: either is fine), None: OK or
            Error. A refusal must be logged (an fmi2Discard inquiry need not)."""
            r = worker.call(*cmd)
            st_ = r["status"]
            allowed = {OK, ERROR} if want is None or not self.certain else (
                want if isinstance(want, set) else {want})
            assert st_ in allowed, (cmd, st_, allowed, r["log"], self.m)
            if st_ == ERROR:
                COUNTS["refused"] += 1
                assert any(s == ERROR for s, _ in r["log"]), (cmd, "refused without a message")
            return r

        @property
        def certain(self) -> bool:
            return self.m is None or self.m.certain

        def live(self, *phases) -> bool:
            return self.m is not None and self.m.phase in phases

        def numeric(self, ok_phase: str | None = None):
            """The predicted status of a call whose success depends on the values set."""
            q = self.m.attitude
            if math.sqrt(sum(x * x for x in q)) < 1e-9:
                return ERROR
            return OK if self.m.clean else {OK, ERROR}

        # -- lifecycle ---------------------------------------------------------------------
        @precondition(lambda self: self.m is None)
        @rule(kind=st.sampled_from(["valid", "valid", "valid", "guid", "name", "me"]))
        def instantiate(self, kind):
            name = "" if kind == "name" else "fuzz"
            guid = "{00000000-0000-0000-0000-000000000000}" if kind == "guid" else md.guid
            self.instantiated(worker.call("instantiate", name, guid, 0 if kind == "me" else 1),
                              kind, valid=kind == "valid")

        def instantiated(self, r, kind: str, *, valid: bool) -> None:
            """An instance for a valid call; else NULL and a logged reason."""
            assert r["value"] == valid, (kind, r)
            if valid:
                self.m = Model()
            else:
                COUNTS["refused"] += 1
                assert any(s == ERROR for s, _ in r["log"]), (kind, r["log"])

        @precondition(lambda self: self.m is not None)
        @rule()
        def free_instance(self):
            self.free()
            self.m, self.snapshots = None, {}

        def free(self):
            """Free the instance (and its FMU states); FMI 2.0 counts the blocks it returned."""
            r = worker.call("free")
            assert r["value"] in (0, None), f"{r['value']} blocks not returned by FreeInstance"

        @precondition(lambda self: self.m is not None)
        @rule(t0=st.one_of(st.floats(-1e3, 1e3), st.sampled_from([math.nan, math.inf])))
        def setup_experiment(self, t0):
            ok = self.m.phase == INST and math.isfinite(t0)
            self.call("setup", t0, want=OK if ok else ERROR)
            if ok:
                self.m.t0 = t0

        @precondition(lambda self: self.m is not None)
        @rule(move=st.sampled_from([("enter", INST, INIT), ("terminate", STEP, TERM)]))
        def enter_initialization_or_terminate(self, move):
            """fmi2EnterInitializationMode and fmi2Terminate: one phase to the next."""
            fn, before, after = move
            ok = self.m.phase == before
            self.call(fn, want=OK if ok else ERROR)
            if ok:
                self.m.phase = after

        @precondition(lambda self: self.m is not None)
        @rule()
        def exit_initialization(self):
            if self.m.phase != INIT:
                self.call("exit", want=ERROR)
                return
            r = self.call("exit", want=self.numeric())
            self.m.phase = STEP if r["status"] == OK else ERR
            self.m.n = 0

        @precondition(lambda self: self.m is not None)
        @rule()
        def reset(self):
            self.call("reset", want=OK)
            self.m = Model()

        @precondition(lambda self: self.m is not None)
        @rule(on=st.booleans())
        def set_debug_logging(self, on):
            self.call("debug", on, want=OK)

        # -- stepping ----------------------------------------------------------------------
        @precondition(lambda self: self.m is not None)
        @rule(k=st.integers(1, 20),
              h_kind=st.sampled_from(["ok", "ok", "ok", "ok", "half", "zero", "negative",
                                      "nan", "inf", "huge", "tiny"]),
              t_kind=st.sampled_from(["now", "now", "now", "now", "ahead", "behind", "nan"]))
        def do_step(self, k, h_kind, t_kind):
            h = {"ok": k * dt, "half": (k + 0.5) * dt, "zero": 0.0, "negative": -k * dt,
                 "nan": math.nan, "inf": math.inf, "huge": 1e20, "tiny": 1e-300}[h_kind]
            now = self.m.now(dt)
            t = {"now": now, "ahead": now + dt, "behind": now - 0.5 * dt,
                 "nan": math.nan}[t_kind]
            if self.m.phase == STEP and h_kind == "tiny" and t_kind == "now":
                # A step below the clock tolerance (OMSimulator ends runs with h ~ 1e-17 s):
                # refused, or accepted as running no tick (the clock invariant checks which).
                self.call("do_step", t, h, want={OK, ERROR})
                return
            if self.m.phase != STEP or h_kind != "ok" or t_kind != "now":
                self.call("do_step", t, h, want=ERROR)
                return
            r = self.call("do_step", t, h, want=OK if self.m.clean else {OK, ERROR})
            if r["status"] == OK:
                self.m.n += k
            else:
                self.m.phase = ERR

        # -- values ------------------------------------------------------------------------
        @precondition(lambda self: self.m is not None)
        @rule(vr=any_vr, v=value)
        def set_real(self, vr, v):
            kind, phase = kinds.get(vr), self.m.phase
            ok = (phase in (INST, INIT, STEP) and kind in ("input", "param", "start")
                  and not (kind == "start" and phase == STEP) and math.isfinite(v))
            self.call("set", "Real", vr, v, want=OK if ok else ERROR)
            if ok:
                if abs(v) > MODERATE:
                    self.m.clean = False
                if vr in attitude:
                    q = list(self.m.attitude)
                    q[attitude.index(vr)] = v
                    self.m.attitude = tuple(q)

        @precondition(lambda self: self.m is not None)
        @rule(vr=any_vr)
        def get_real(self, vr):
            kind, phase = kinds.get(vr), self.m.phase
            if phase == ERR or kind is None:
                self.call("get", "Real", vr, want=ERROR)
            elif kind in ("output", "state") and phase in (INST, INIT):
                self.call("get", "Real", vr, want=self.numeric())
            else:
                self.call("get", "Real", vr, want=OK)

        @precondition(lambda self: self.m is not None)
        @rule(typ=st.sampled_from(["Integer", "Boolean"]), good=st.booleans(),
              v=st.integers(-2**31, 2**31 - 1))
        def set_fixed(self, typ, good, v):
            vr = (seed_vr if typ == "Integer" else noise_vr) if good else n_real + 7
            ok = good and self.m.phase in (INST, INIT)
            self.call("set", typ, vr, v, want=OK if ok else ERROR)

        @precondition(lambda self: self.m is not None)
        @rule(typ=st.sampled_from(["Integer", "Boolean"]), good=st.booleans())
        def get_fixed(self, typ, good):
            vr = (seed_vr if typ == "Integer" else noise_vr) if good else 3
            ok = good and self.m.phase != ERR
            self.call("get", typ, vr, want=OK if ok else ERROR)

        @precondition(lambda self: self.m is not None)
        @rule(setter=st.booleans(), vr=st.integers(0, 2**32 - 1))
        def strings(self, setter, vr):
            self.call("string", setter, vr, want=ERROR)  # this FMU has no String variable

        # -- FMU state ---------------------------------------------------------------------
        @precondition(lambda self: self.m is not None)
        @rule(target=states)
        def get_fmu_state(self):
            r = self.call("get_state", None, want=ERROR if self.m.phase == ERR else OK)
            if r["status"] != OK:
                return hypothesis.stateful.multiple()
            self.snapshots[r["value"]] = dataclasses.replace(self.m)
            return r["value"]

        @precondition(lambda self: self.m is not None and self.m.phase != ERR)
        @rule(sid=states)
        def get_fmu_state_again(self, sid):
            if sid in self.snapshots:  # into the same buffer
                self.call("get_state", sid, want=OK)
                self.snapshots[sid] = dataclasses.replace(self.m)

        @precondition(lambda self: self.m is not None)
        @rule(sid=states)
        def set_fmu_state(self, sid):
            if sid in self.snapshots:
                self.call("set_state", sid, want=OK)
                self.m = dataclasses.replace(self.snapshots[sid])

        @precondition(lambda self: self.m is not None)
        @rule(sid=consumes(states))
        def free_fmu_state(self, sid):
            if self.snapshots.pop(sid, None) is not None:
                self.call("free_state", sid, want=OK)

        @precondition(lambda self: self.m is not None)
        @rule(target=blobs, sid=states)
        def serialize(self, sid):
            if sid not in self.snapshots:
                return hypothesis.stateful.multiple()
            r = self.call("serialize", sid, want=OK)
            blob, short = r["value"]
            assert short == ERROR and any("too small" in m for _, m in r["log"]), r["log"]
            return (base64.b64decode(blob), dataclasses.replace(self.snapshots[sid]))

        @precondition(lambda self: self.m is not None)
        @rule(blob=blobs, how=st.sampled_from(["exact", "exact", "truncate", "extend", "magic",
                                                "guid", "n_vals", "nan", "flip"]),
              where=st.integers(0, 2**16), mask=st.integers(1, 255))
        def deserialize(self, blob, how, where, mask):
            data, snap = blob
            n_vals = struct.unpack_from("<Q", data, 72)[0]
            values_at = len(data) - 8 * n_vals
            b = bytearray(data)
            if how == "truncate":
                b = b[:where % len(data)]
            elif how == "extend":
                b += bytes(1 + where % 16)
            elif how == "magic":
                b[where % 8] ^= mask
            elif how == "guid":
                b[8 + where % len(md.guid)] ^= mask
            elif how == "n_vals":
                b[72 + where % 8] ^= mask
            elif how == "nan":
                struct.pack_into("<d", b, values_at + 8 * (where % n_vals), math.nan)
            elif how == "flip":
                b[where % len(b)] ^= mask
            want = OK if how == "exact" else {OK, ERROR} if how == "flip" else ERROR
            r = self.call("deserialize", base64.b64encode(bytes(b)).decode(), want=want)
            if r["status"] == OK:
                self.snapshots[r["value"]] = dataclasses.replace(
                    snap, certain=snap.certain and how == "exact")
                self.call("free_state", r["value"], want=OK)
                self.snapshots.pop(r["value"])

        @precondition(lambda self: self.m is not None)
        @rule(blob=blobs)
        def restore_serialized(self, blob):
            data, snap = blob
            r = self.call("deserialize", base64.b64encode(data).decode(), want=OK)
            self.call("set_state", r["value"], want=OK)
            self.m = dataclasses.replace(snap)
            self.call("free_state", r["value"], want=OK)

        # -- inquiries, unprovided functions, NULL -----------------------------------------
        @precondition(lambda self: self.m is not None)
        @rule(which=st.sampled_from(["Real", "Integer", "Boolean", "String", ""]),
              kind=st.integers(0, 3))
        def inquire(self, which, kind):
            r = worker.call("inquire", which, kind)
            if which == "Real" and kind == 2:  # fmi2LastSuccessfulTime
                assert r["status"] == OK
                if self.certain:
                    assert r["value"] == self.m.now(dt), (r, self.m)
            elif which == "Boolean" and kind == 3:  # fmi2Terminated: never asked to stop
                assert r["status"] == OK
            else:
                assert r["status"] == DISCARD, (which, kind, r)

        @precondition(lambda self: self.m is not None)
        @rule(which=st.sampled_from(["cancel", "directional", "input_derivatives",
                                     "output_derivatives"]))
        def unprovided(self, which):
            self.call("unprovided", which, want=None if which == "directional" else ERROR)

        @rule(fn=st.sampled_from(["fmi2DoStep", "fmi2SetupExperiment", "fmi2GetReal",
                                  "fmi2SetReal", "fmi2GetFMUstate", "fmi2CancelStep",
                                  "fmi2EnterInitializationMode", "fmi2Reset",
                                  "fmi2GetRealStatus", "fmi2SerializedFMUstateSize",
                                  "fmi2SetDebugLogging", "fmi2FreeInstance", "fmi2GetStatus"]))
        def null_component(self, fn):
            r = worker.call("null", fn)
            assert r["status"] in ((None,) if fn == "fmi2FreeInstance" else
                                   (ERROR, DISCARD) if fn == "fmi2GetStatus" else (ERROR,)), r

        @invariant()
        def clock_is_right(self):
            if self.m is not None and self.certain and self.m.phase == STEP:
                r = worker.call("clock")
                assert r["value"] == self.m.now(dt), (r, self.m)

        def teardown(self):
            if self.m is not None:
                self.free()

    return FMI2Calls


class Description3:
    """What the FMI 3.0 machine needs of modelDescription.xml: Float64 arrays by first
    reference (kind, size), the Int32/Boolean references, `time`, the token, the step."""

    def __init__(self, folder: Path) -> None:
        import xml.etree.ElementTree as ET
        root = ET.parse(folder / "modelDescription.xml").getroot()
        self.guid = root.get("instantiationToken")
        self.step_size = root.find("DefaultExperiment").get("stepSize")
        self.arrays: dict[int, tuple[str, int]] = {}
        self.refs: dict[str, int] = {}
        for v in root.find("ModelVariables"):
            vr, causality = int(v.get("valueReference")), v.get("causality")
            self.refs[v.get("name")] = vr
            if v.tag != "Float64" or causality == "independent":
                continue
            size = math.prod(int(d.get("start")) for d in v.findall("Dimension"))
            kind = (("start" if v.get("variability") == "fixed" else "param")
                    if causality == "parameter" else
                    {"input": "input", "output": "output", "local": "state"}[causality])
            self.arrays[vr] = (kind, size)
        self.time_vr = self.refs["time"]

    def vr(self, name: str) -> int:
        return self.refs[name]


def _machine3(worker: WorkerProcess, md: Description3):
    """The FMI 3.0 machine: the FMI 2.0 rules where the standards agree, FMI 3.0 forms where
    they differ (instantiation, enter with the start time, arrays and nValues, refusals)."""
    attitude_vr = md.vr("osc.attitude_start")
    base = _machine(worker, md, {vr: k for vr, (k, _) in md.arrays.items()}, [attitude_vr])
    first_refs = sorted(md.arrays)
    # references: array starts, the time, a reference inside an array, unknown ones
    inner = [vr + 1 for vr, (_, n) in md.arrays.items() if n > 1]
    any_ref = st.one_of(st.sampled_from(first_refs + [md.time_vr]), st.sampled_from(inner),
                        st.integers(md.time_vr + 1, 2**32 - 1))
    value = st.one_of(st.floats(-MODERATE, MODERATE), st.sampled_from(
        [math.nan, math.inf, 1e300, 0.0, 5e-324]))

    class FMI3Calls(base):
        setup_experiment = None          # FMI 3.0 sets the start time on entering init
        enter_initialization_or_terminate = None
        inquire = None                   # no status inquiries in FMI 3.0 (time is a variable)

        @precondition(lambda self: self.m is None)
        @rule(kind=st.sampled_from(["cs", "cs", "cs", "token", "name", "me", "event",
                                    "intermediate"]))
        def instantiate(self, kind):
            token = "{00000000-0000-0000-0000-000000000000}" if kind == "token" else md.guid
            r = worker.call("instantiate", "" if kind == "name" else "fuzz", token,
                            "cs" if kind in ("token", "name") else kind)
            self.instantiated(r, kind, valid=kind == "cs")

        @precondition(lambda self: self.m is not None)
        @rule(t0=st.one_of(st.floats(-1e3, 1e3), st.sampled_from([math.nan, math.inf])))
        def enter_initialization(self, t0):
            ok = self.m.phase == INST and math.isfinite(t0)
            self.call("enter", t0, want=OK if ok else ERROR)
            if ok:
                self.m.phase, self.m.t0 = INIT, t0

        @precondition(lambda self: self.m is not None)
        @rule()
        def terminate(self):
            ok = self.m.phase == STEP
            self.call("terminate", want=OK if ok else ERROR)
            if ok:
                self.m.phase = TERM

        @precondition(lambda self: self.m is not None)
        @rule(vr=any_ref, values=st.lists(value, min_size=0, max_size=5), extra=st.booleans())
        def set_real(self, vr, values, extra):
            kind, size = md.arrays.get(vr, (None, 1))
            n_values = len(values) + (1 if extra else 0)  # nValues may disagree with the buffer
            values = values + [0.0] * (1 if extra else 0)
            phase = self.m.phase
            ok = (phase in (INST, INIT, STEP) and kind in ("input", "param", "start")
                  and not (kind == "start" and phase == STEP) and n_values == size
                  and all(math.isfinite(v) for v in values))
            self.call("set", "Float64", [vr], values, n_values, want=OK if ok else ERROR)
            if ok:
                if any(abs(v) > MODERATE for v in values):
                    self.m.clean = False
                if vr == attitude_vr:
                    self.m.attitude = tuple(values)

        @precondition(lambda self: self.m is not None)
        @rule(vr=any_ref, wrong=st.booleans())
        def get_real(self, vr, wrong):
            kind, size = md.arrays.get(vr, ("time" if vr == md.time_vr else None, 1))
            n_values = size + 1 if wrong else size
            phase = self.m.phase
            if phase == ERR or kind is None or wrong:
                want = ERROR
            elif kind in ("output", "state") and phase in (INST, INIT):
                want = self.numeric()
            else:
                want = OK
            self.call("get", "Float64", [vr], n_values, want=want)

        @precondition(lambda self: self.m is not None)
        @rule(typ=st.sampled_from(["Int32", "Boolean"]), good=st.booleans(),
              wrong=st.booleans(), v=st.integers(-2**31, 2**31 - 1))
        def set_fixed(self, typ, good, wrong, v):
            vr = md.vr("noise_seed" if typ == "Int32" else "noise_enabled") if good else 3
            ok = good and not wrong and self.m.phase in (INST, INIT)
            value = [v] if typ == "Int32" else [bool(v & 1)]
            self.call("set", typ, [vr], value, 2 if wrong else 1, want=OK if ok else ERROR)

        @precondition(lambda self: self.m is not None)
        @rule(typ=st.sampled_from(["Int32", "Boolean"]), good=st.booleans(),
              wrong=st.booleans())
        def get_fixed(self, typ, good, wrong):
            vr = md.vr("noise_seed" if typ == "Int32" else "noise_enabled") if good else 3
            ok = good and not wrong and self.m.phase != ERR
            self.call("get", typ, [vr], 2 if wrong else 1, want=OK if ok else ERROR)

        @precondition(lambda self: self.m is not None)
        @rule(typ=st.sampled_from(["Float32", "Int8", "UInt64"]), vr=st.integers(0, 2**32 - 1),
              setter=st.booleans())
        def strings(self, typ, vr, setter):
            """Types this FMU has no variable of: any reference is unknown."""
            if setter:
                self.call("set", typ, [vr], [0], 1, want=ERROR)
            else:
                self.call("get", typ, [vr], 1, want=ERROR)

        @precondition(lambda self: self.m is not None)
        @rule(fn=st.sampled_from(["fmi3EnterEventMode", "fmi3EnterStepMode",
                                  "fmi3EnterConfigurationMode", "fmi3ExitConfigurationMode",
                                  "fmi3EnterContinuousTimeMode"]))
        def unprovided(self, fn):
            self.call("refuse", fn, want=ERROR)

        @rule(fn=st.sampled_from(["fmi3DoStep", "fmi3EnterInitializationMode", "fmi3GetFloat64",
                                  "fmi3SetFloat64", "fmi3GetFMUState", "fmi3Terminate",
                                  "fmi3Reset", "fmi3SetDebugLogging", "fmi3FreeInstance",
                                  "fmi3EnterEventMode"]))
        def null_component(self, fn):
            r = worker.call("null", fn)
            assert r["status"] == (None if fn == "fmi3FreeInstance" else ERROR), (fn, r)

    return FMI3Calls


def _run(machine, worker: WorkerProcess, label: str) -> None:
    before = dict(COUNTS)
    try:
        hypothesis.stateful.run_state_machine_as_test(machine, settings=settings(
            max_examples=EXAMPLES, stateful_step_count=STEPS_PER_EXAMPLE, deadline=None,
            derandomize=True, database=None, suppress_health_check=list(HealthCheck)))
    finally:
        worker.close()
    ran = {k: COUNTS[k] - before[k] for k in COUNTS}
    print(f"\n{label} under ASan+UBSan: {ran['sequences']} sequences, {ran['calls']} calls, "
          f"{ran['refused']} refused with a logged message, 0 crashes")
    assert ran["sequences"] >= EXAMPLES and ran["refused"] > 0


@pytest.mark.slow
def test_random_fmi2_call_sequences_under_sanitizers(osc_fmu, tmp_path):
    folder = tmp_path / "osc"
    lib, preload = _sanitized_library(osc_fmu, folder)
    md, kinds, attitude = _variables(folder)
    worker = WorkerProcess(folder, lib, preload, script="fmi2_fuzz_worker.py")
    _run(_machine(worker, md, kinds, attitude), worker, "FMI 2.0")


@pytest.fixture(scope="module")
def osc3_fmu(osc_tick, tmp_path_factory) -> Path:
    import fmu
    path = tmp_path_factory.mktemp("osc3") / "osc.fmu"
    fmu.export_tick(osc_tick, path, fmi_version=3, fmi3_arrays=True, platforms=["x86_64-linux"])
    return path


@pytest.mark.slow
def test_random_fmi3_call_sequences_under_sanitizers(osc3_fmu, tmp_path):
    folder = tmp_path / "osc3"
    lib, preload = _sanitized_library(osc3_fmu, folder)
    worker = WorkerProcess(folder, lib, preload, script="fmi3_fuzz_worker.py")
    _run(_machine3(worker, Description3(folder)), worker, "FMI 3.0")
