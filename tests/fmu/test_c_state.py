"""FMU state: get/set from the middle, and serialised in one process, restored in another."""
from __future__ import annotations

from fmu_helpers import json_result, run_python


def test_get_set_state_replays_from_the_middle(osc_fmu, ctypes_host):
    import ctypes
    h = ctypes_host.FMU(ctypes_host.unzip(str(osc_fmu)))
    c = h.instantiate()
    assert h.start(c, {"noise_seed": 11}) == ctypes_host.OK
    dt = 0.01
    first = ctypes_host.run_outputs(h, steps=40, h=dt, c=c)
    state = ctypes.c_void_p()
    assert h.lib.fmi2GetFMUstate(c, ctypes.byref(state)) == ctypes_host.OK
    outs = [h.md.vr(n) for n in h.md.names("output")]

    def run(k0):
        rows = []
        for k in range(k0, k0 + 40):
            assert h.do_step(c, k * dt, dt) == ctypes_host.OK
            rows.append(h.get_reals(c, outs)[1])
        return rows
    a = run(40)
    assert h.lib.fmi2SetFMUstate(c, state) == ctypes_host.OK
    b = run(40)
    assert a == b
    assert first[-1] != a[-1]
    h.lib.fmi2FreeFMUstate(c, ctypes.byref(state))
    h.free(c)


_WRITER = r"""
import json, sys, fmi2_ctypes as F
h = F.FMU(F.unzip(sys.argv[1]))
c = h.instantiate()
assert h.start(c, {"noise_seed": 5, "osc.force": 0.7}) == F.OK
F.run_outputs(h, steps=37, h=0.01, c=c)
open(sys.argv[2], "wb").write(h.serialize(c))
outs = [h.md.vr(n) for n in h.md.names("output")] + [h.md.vr(n) for n in h.md.names("local")]
rows = []
for k in range(37, 100):
    assert h.do_step(c, k * 0.01, 0.01) == F.OK
    rows.append(h.get_reals(c, outs)[1])
print(json.dumps([[x.hex() for x in r] for r in rows]))
"""

_READER = r"""
import json, sys, fmi2_ctypes as F
h = F.FMU(F.unzip(sys.argv[1]))
c = h.instantiate()
assert h.start(c) == F.OK
assert h.deserialize(c, open(sys.argv[2], "rb").read()) == F.OK, h.messages
outs = [h.md.vr(n) for n in h.md.names("output")] + [h.md.vr(n) for n in h.md.names("local")]
rows = []
for k in range(37, 100):
    assert h.do_step(c, k * 0.01, 0.01) == F.OK, h.messages
    rows.append(h.get_reals(c, outs)[1])
print(json.dumps([[x.hex() for x in r] for r in rows]))
"""


def test_serialized_state_continues_bit_for_bit_in_a_fresh_process(osc_fmu, tmp_path):
    blob = tmp_path / "state.bin"
    uninterrupted = json_result(run_python(_WRITER, str(osc_fmu), str(blob)))
    restored = json_result(run_python(_READER, str(osc_fmu), str(blob)))
    assert restored == uninterrupted


def test_state_from_another_fmu_is_refused(osc_fmu, ctypes_host, tmp_path):
    h = ctypes_host.FMU(ctypes_host.unzip(str(osc_fmu)))
    c = h.instantiate()
    assert h.start(c) == ctypes_host.OK
    data = bytearray(h.serialize(c))
    data[10] ^= 0xFF  # inside the GUID
    assert h.deserialize(c, bytes(data)) == ctypes_host.ERROR
    assert any("not made by this FMU" in m for _, m in h.messages)
    assert h.deserialize(c, bytes(data[:-8])) == ctypes_host.ERROR
    h.free(c)
