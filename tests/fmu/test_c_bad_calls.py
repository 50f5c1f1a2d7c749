"""Bad calls return the documented status and log why, without crashing the host.

All calls run in one subprocess (a crash there fails these tests instead of killing pytest)."""
from __future__ import annotations

import pytest

from fmu_helpers import json_result, run_python

_SCRIPT = r"""
import json, math, os, sys, fmi2_ctypes as F
h = F.FMU(F.unzip(sys.argv[1]))
L, out = h.lib, {}

def case(name, status, fn=None):
    out[name] = {"status": status, "log": [m for _, m in h.messages]}
    h.messages.clear()

case("wrong_guid", 0 if h.instantiate(guid="{00000000-0000-0000-0000-000000000000}") is None else 1)
case("empty_name", 0 if h.instantiate(name="") is None else 1)
c = h.instantiate()
case("step_before_init", h.do_step(c, 0.0, 0.01))
case("exit_before_enter", L.fmi2ExitInitializationMode(c))
assert h.start(c) == F.OK
case("not_a_multiple", h.do_step(c, 0.0, 0.015))
case("negative_step", h.do_step(c, 0.0, -0.01))
case("zero_step", h.do_step(c, 0.0, 0.0))
case("wrong_time", h.do_step(c, 0.5, 0.01))
force = h.md.vr("osc.force")
case("nan_input", h.set_vr(c, "Real", force, float("nan")))
case("inf_input", h.set_vr(c, "Real", force, float("inf")))
case("force_kept", 0 if h.get_reals(c, [force])[1][0] == 0.25 else 1)
case("unknown_real_vr", h.get_reals(c, [99999])[0])
case("unknown_int_vr", h.set_vr(c, "Integer", 99999, 1))
case("set_output", h.set_vr(c, "Real", h.md.vr("osc.energy"), 1.0))
case("set_state", h.set_vr(c, "Real", h.md.vr("osc.position"), 1.0))
case("fixed_after_init", h.set_vr(c, "Real", h.md.vr("osc.position_start"), 2.0))
case("seed_after_init", h.set_vr(c, "Integer", h.md.vr("noise_seed"), 2))
_vr1 = lambda name: (F.ctypes.c_uint * 1)(h.md.vr(name))
_d1 = lambda: (F.ctypes.c_double * 1)(1.0)
case("derivative_of_a_state", L.fmi2GetDirectionalDerivative(F.ctypes.c_void_p(c), _vr1("osc.position"), F.ctypes.c_size_t(1), _vr1("osc.force"), F.ctypes.c_size_t(1), _d1(), _d1()))
case("derivative_wrt_a_start_after_init", L.fmi2GetDirectionalDerivative(F.ctypes.c_void_p(c), _vr1("osc.energy"), F.ctypes.c_size_t(1), _vr1("osc.position_start"), F.ctypes.c_size_t(1), _d1(), _d1()))
case("still_usable", h.do_step(c, 0.0, 0.02))
case("tick_count_ok", h.do_step(c, 0.02, 0.01 * 3))
case("huge_stiffness", h.set_vr(c, "Real", h.md.vr("osc.stiffness"), 1e300))
bad = F.OK
for k in range(5, 60):
    bad = h.do_step(c, k * 0.01, 0.01)
    if bad != F.OK:
        break
case("nonfinite_step", bad)
case("step_in_error_state", h.do_step(c, 0.6, 0.01))
_snap = F.ctypes.c_void_p()
case("get_state_in_error", L.fmi2GetFMUstate(c, F.ctypes.byref(_snap)))
case("reset", L.fmi2Reset(c))
case("restart", h.start(c))
case("step_after_reset", h.do_step(c, 0.0, 0.01))
case("terminate", L.fmi2Terminate(c))
case("step_after_terminate", h.do_step(c, 0.01, 0.01))
h.free(c)
case("null_component", L.fmi2DoStep(None, 0.0, 0.01, 1))
for i, loc in enumerate(["file:///tmp/a%20b/resources", "file:/tmp/a b/resources",
                         "file://localhost/tmp/x%2Fy", "/tmp/plain", ""]):
    ci = h.instantiate(resources=loc, logging=True)
    case(f"resource_{i}", 0 if ci else 1)
    if ci:
        h.free(ci)
c = h.instantiate()
case("quaternion_zero", h.start(c, {"osc.attitude_start[1]": 0.0}))
h.free(c)
c = h.instantiate()
assert h.start(c) == F.OK
case("huge_step", h.do_step(c, 0.0, 1e20))
good = h.serialize(c)
import struct
t0_at = 8 + 64 + 8 + 16          # magic, guid, n_vals, four int32 scalars, then t0
case("corrupt_t0", h.deserialize(c, good[:t0_at] + struct.pack("d", math.nan) + good[t0_at + 8:]))
case("corrupt_value", h.deserialize(c, good[:-8] + struct.pack("d", math.inf)))
case("good_state", h.deserialize(c, good))
h.free(c)
c = h.instantiate()
assert h.start(c, t0=1e7) == F.OK
case("a_tick_ahead_at_1e7", h.do_step(c, 1e7 + 0.01, 0.01))
case("on_time_at_1e7", h.do_step(c, 1e7, 0.01))
h.free(c)
print(json.dumps(out))
"""

OK, ERROR = 0, 3


@pytest.fixture(scope="module")
def results(osc_fmu, tmp_path_factory):
    return json_result(run_python(_SCRIPT, str(osc_fmu)))


def _check(results, name, status, *fragments):
    r = results[name]
    assert r["status"] == status, r
    for f in fragments:
        assert any(f in m for m in r["log"]), (f, r["log"])


def test_wrong_guid_is_refused(results):
    _check(results, "wrong_guid", 0, "wrong GUID")
    _check(results, "empty_name", 0, "non-empty")


def test_calling_sequence_is_enforced(results):
    _check(results, "step_before_init", ERROR, "fmi2DoStep is not allowed in the instantiated")
    _check(results, "exit_before_enter", ERROR, "not allowed")
    _check(results, "step_after_terminate", ERROR, "terminated")
    _check(results, "null_component", ERROR)


def test_step_sizes(results):
    _check(results, "not_a_multiple", ERROR, "not a whole number of ticks", "0.02")
    _check(results, "negative_step", ERROR, "positive multiple")
    _check(results, "zero_step", ERROR, "positive multiple")
    _check(results, "wrong_time", ERROR, "currentCommunicationPoint")
    _check(results, "still_usable", OK)
    _check(results, "tick_count_ok", OK)


def test_non_finite_inputs_are_rejected(results):
    _check(results, "nan_input", ERROR, "osc.force = nan refused")
    _check(results, "inf_input", ERROR, "osc.force = inf refused")
    _check(results, "force_kept", 0)


def test_unknown_references_and_read_only_variables(results):
    _check(results, "unknown_real_vr", ERROR, "unknown value reference 99999")
    _check(results, "unknown_int_vr", ERROR, "unknown value reference 99999")
    _check(results, "set_output", ERROR, "osc.energy is an output")
    _check(results, "set_state", ERROR, "osc.position is a state")
    _check(results, "fixed_after_init", ERROR, "osc.position_start is a fixed parameter")
    _check(results, "seed_after_init", ERROR, "noise_seed is a fixed parameter")
    _check(results, "derivative_of_a_state", ERROR, "unknown osc.position is not an output")
    _check(results, "derivative_wrt_a_start_after_init", ERROR,
           "known osc.position_start is an initial state, a known only in initialization mode")


def test_non_finite_step_result_is_an_error(results):
    _check(results, "huge_stiffness", OK)
    _check(results, "nonfinite_step", ERROR, "non-finite")
    _check(results, "step_in_error_state", ERROR, "error state")
    for name in ("reset", "restart", "step_after_reset", "terminate"):
        _check(results, name, OK)


def test_resource_locations_in_their_usual_forms(results):
    _check(results, "resource_0", 0, "resources at '/tmp/a b/resources'")
    _check(results, "resource_1", 0, "resources at '/tmp/a b/resources'")
    _check(results, "resource_2", 0, "resources at '/tmp/x/y'")
    _check(results, "resource_3", 0, "resources at '/tmp/plain'")
    _check(results, "resource_4", 0)


def test_zero_quaternion_start_is_refused(results):
    _check(results, "quaternion_zero", ERROR, "non-zero finite norm")


def test_review_regressions(results):
    _check(results, "get_state_in_error", ERROR, "error")
    _check(results, "huge_step", ERROR, "step in smaller pieces")
    _check(results, "corrupt_t0", ERROR, "the state is corrupt")
    _check(results, "corrupt_value", ERROR, "the state is corrupt")
    _check(results, "good_state", OK)
    _check(results, "a_tick_ahead_at_1e7", ERROR, "currentCommunicationPoint")
    _check(results, "on_time_at_1e7", OK)
