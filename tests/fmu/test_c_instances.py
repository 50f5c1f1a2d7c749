"""Many instances: from several threads, thousands of instantiate/free cycles, and a host
process where neither casadi nor manta (nor numpy, nor fmpy) is importable."""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from fmu_helpers import HERE, json_result, run_python
from fmu_reference import Reference

STEPS = 60


def _run_instance(h, i: int):
    c = h.instantiate(f"inst{i}")
    assert c
    start = {"noise_seed": i, "osc.force": 0.01 * i, "osc.stiffness": 3.0 + 0.1 * i}
    assert h.start(c, start) == 0
    outs = [h.md.vr(n) for n in h.md.names("output")]
    rows = []
    for k in range(STEPS):
        assert h.do_step(c, k * 0.01, 0.01) == 0
        rows.append(h.get_reals(c, outs)[1])
    h.free(c)
    return rows


def test_50_instances_from_4_threads_match_stepped_alone(osc_fmu, ctypes_host):
    h = ctypes_host.FMU(ctypes_host.unzip(str(osc_fmu)))
    alone = [_run_instance(h, i) for i in range(50)]
    with ThreadPoolExecutor(max_workers=4) as ex:
        threaded = list(ex.map(lambda i: _run_instance(h, i), range(50)))
    assert threaded == alone
    assert alone[0] != alone[1]


def test_one_instance_matches_reference(osc_fmu, osc_tick, ctypes_host):
    h = ctypes_host.FMU(ctypes_host.unzip(str(osc_fmu)))
    got = np.array(_run_instance(h, 3))
    ref = Reference(osc_tick, seed=3, inputs={"osc.force": 0.03},
                    params={"osc.stiffness": 3.3})
    want = np.array([ref.step() for _ in range(STEPS)])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


_CYCLES = r"""
import ctypes, json, sys, fmi2_ctypes as F
h = F.FMU(F.unzip(sys.argv[1]))
def rss_kib():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4
def cycle(i):
    c = h.instantiate("cycle")
    assert c, h.messages
    assert h.start(c) == F.OK
    assert h.do_step(c, 0.0, 0.03) == F.OK
    s = ctypes.c_void_p()
    assert h.lib.fmi2GetFMUstate(c, ctypes.byref(s)) == F.OK
    blob = h.serialize(c)
    assert h.deserialize(c, blob) == F.OK
    h.lib.fmi2FreeFMUstate(c, ctypes.byref(s))
    h.free(c)
for i in range(300):
    cycle(i)
before = rss_kib()
for i in range(2000):
    cycle(i)
print(json.dumps({"before": before, "after": rss_kib()}))
"""


@pytest.mark.slow
def test_2000_instantiate_free_cycles_keep_memory_flat(osc_fmu):
    r = json_result(run_python(_CYCLES, str(osc_fmu)))
    assert r["after"] - r["before"] < 512, r  # KiB; leaking one instance (+ state) per cycle would add > 1 MiB


def test_loads_without_casadi_or_manta_importable(osc_fmu, osc_tick):
    """`python -I -S`: no site-packages, only the stdlib ctypes host."""
    probe = run_python("import importlib.util as u, json; print(json.dumps("
                       "[m for m in ('casadi', 'manta', 'numpy', 'fmpy') if u.find_spec(m)]))",
                       isolated=True)
    assert json_result(probe) == [], "the isolated interpreter still sees site-packages"
    driver = Path(HERE) / "fmi2_ctypes.py"
    code = (f"import sys; sys.path.insert(0, {str(HERE)!r}); import runpy; "
            f"sys.argv = [{str(driver)!r}] + sys.argv[1:]; "
            f"runpy.run_path({str(driver)!r}, run_name='__main__')")
    r = json_result(run_python(code, str(osc_fmu), "40", "0.01", '{"noise_seed": 2}',
                               isolated=True))
    assert r["modules"] == [] and r["version"] == "2.0"
    ref = Reference(osc_tick, seed=2)
    want = np.array([ref.step() for _ in range(40)])
    np.testing.assert_allclose(np.array(r["rows"]), want, rtol=0, atol=1e-12)


def test_a_master_that_sums_its_step_sizes_is_accepted(osc_fmu, ctypes_host):
    """20000 steps with t += h (rounding drift) are all accepted; the FMU's clock is n * dt."""
    import ctypes
    h = ctypes_host.FMU(ctypes_host.unzip(str(osc_fmu)))
    c = h.instantiate()
    assert h.start(c, {"noise_enabled": False}) == 0
    t = 0.0
    for _ in range(20000):
        assert h.do_step(c, t, 0.01) == 0, h.messages
        t += 0.01
    last = ctypes.c_double()
    assert h.lib.fmi2GetRealStatus(c, 2, ctypes.byref(last)) == 0  # fmi2LastSuccessfulTime
    assert last.value == 20000 * 0.01 and t != last.value
    h.free(c)


def test_start_time_shifts_the_clock(osc_fmu, osc_tick, ctypes_host):
    """setupExperiment(startTime=t0): tick n runs from t0 + n dt (the fake tick reads t)."""
    h = ctypes_host.FMU(ctypes_host.unzip(str(osc_fmu)))
    c = h.instantiate()
    assert h.start(c, {"noise_seed": 1}, t0=1.25) == 0
    outs = [h.md.vr(n) for n in h.md.names("output")]
    got = []
    for k in range(30):
        assert h.do_step(c, 1.25 + k * 0.01, 0.01) == 0, h.messages
        got.append(h.get_reals(c, outs)[1])
    h.free(c)
    ref = Reference(osc_tick, seed=1, t0=1.25)
    want = [ref.step() for _ in range(30)]
    np.testing.assert_allclose(np.array(got), np.array(want), rtol=0, atol=1e-12)
    at_zero = Reference(osc_tick, seed=1)
    assert np.abs(np.array(want) - np.array([at_zero.step() for _ in range(30)])).max() > 1e-6
