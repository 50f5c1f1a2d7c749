"""The FMU in OpenModelica's OMSimulator, against the reference runner, Sim and fmpy.

- its command line (`OMSimulator x.fmu --mode=cs --stopTime=... --resultFile=...`), the way a
  new user tries an FMU: a scalar tick and the oscillator; the exported quadrotor as FMI 3.0
  with its default scalar layout (every output read, the values fmpy reads) and with
  `fmi3_arrays=True` (OMSimulator reads each variable as one value, `nValues = 1`: the FMU
  refuses the array reads with a logged message and the run writes only time and the inputs);
- its Python package (`OMSimulator.Capi`, `oms_driver.py` in a process of its own): the
  quadrotor with set throttles, co-simulation (OMSimulator's master) and model exchange (its
  CVode), FMI 2.0 and FMI 3.0 (scalars), against Sim and fmpy.

OMSimulator is found through MANTA_OMSIMULATOR, then PATH (tests/support/peers.py: the skip
names both and the build command)."""
from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from fmu_fake_tick import FakeTick
from fmu_helpers import QUAD_DT
from fmu_reference import Reference
from peers import require
from manta.trace.layout import Layout, Slot

pytestmark = pytest.mark.slow  # a real peer: skips without it


@pytest.fixture(scope="module", autouse=True)
def _omsimulator():
    """Every test here needs OMSimulator: skip before any FMU is exported for it."""
    require("omsimulator")


def scalar_tick(dt: float = 0.01) -> FakeTick:
    """A damped oscillator with scalar slots only: a rated input and output, white noise."""
    state = Layout([Slot("sc.position", 1, "R1", default=np.array([1.0]), unit="m"),
                    Slot("sc.velocity", 1, "R1", default=np.array([0.0]), unit="m/s")],
                   what="state")
    inputs = Layout([Slot("sc.force", 1, "R1", default=np.array([0.25]), unit="N", rate=20.0)],
                    what="inputs")
    noise = Layout([Slot("sc.noise", 1, "R1", sigma=np.array([0.05]), role="white")],
                   what="noise")
    params = Layout([Slot("sc.stiffness", 1, "R1", default=np.array([4.0]), unit="N/m")],
                    what="params")
    output = Layout([Slot("sc.reading", 1, "R1", unit="m", rate=25.0),
                     Slot("sc.energy", 1, "R1", unit="J")], what="outputs")
    t, x, u, w, p = (ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("u"), ca.SX.sym("w"),
                     ca.SX.sym("p"))

    def y(x_):
        return ca.vertcat(x_[0] + w[0], 0.5 * x_[1] ** 2 + 0.5 * p[0] * x_[0] ** 2)
    v_next = x[1] + dt * (-p[0] * x[0] - 0.3 * x[1] + u[0])
    x_next = ca.vertcat(x[0] + dt * v_next, v_next)
    names = ["t", "x", "u", "w", "p"]
    step = ca.Function("step", [t, x, u, w, p], [x_next, y(x_next)], names, ["x_next", "y"])
    outs = ca.Function("outputs", [t, x, u, w, p], [y(x)], names, ["y"])
    return FakeTick(dt, step, outs, state, inputs, noise, params, output)


def _run(exe: str, fmu: Path, folder: Path, *, stop: float, dt: float
         ) -> tuple[dict[str, np.ndarray], str]:
    result = folder / (fmu.stem + ".csv")
    proc = subprocess.run([exe, str(fmu), "--mode=cs", f"--stopTime={stop}", f"--stepSize={dt}",
                           f"--resultFile={result}"], capture_output=True, text=True,
                          timeout=120, cwd=folder)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    with open(result, newline="") as fh:
        rows = list(csv.reader(fh))
    head = [h.strip().strip('"') for h in rows[0]]  # quoted since OMSimulator 2025-10
    data = np.array([[float(v) for v in r] for r in rows[1:]])
    # OMSimulator writes a row before and after each communication point: keep the last
    last = np.r_[np.diff(data[:, 0]) > 0, True]
    data = data[last]
    return {_fmi_name(name): data[:, i] for i, name in enumerate(head)}, proc.stdout + proc.stderr


def _fmi_name(column: str) -> str:
    """A CSV column as the FMI variable's name: OMSimulator names a signal by its full path,
    `<model>.root.<fmu>.<variable>` (`quad3s.root.quad3s.quad.imu.gyro[1]`), or bare."""
    if ".root." not in column:
        return column
    return column.split(".root.", 1)[1].split(".", 1)[-1]


def _reference(tick, steps: int) -> np.ndarray:
    ref = Reference(tick, seed=0)
    return np.array([ref.y.copy()] + [ref.step() for _ in range(steps)])


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_omsimulator_runs_the_scalar_fmu_like_the_reference(fmi_version, tmp_path):
    import fmu
    exe = str(require("omsimulator"))
    tick = scalar_tick()
    path = tmp_path / f"sc{fmi_version}.fmu"
    fmu.export_tick(tick, path, fmi_version=fmi_version)
    got, log = _run(exe, path, tmp_path, stop=1.0, dt=tick.dt)
    assert f"Loading FMI version {fmi_version}" in log or fmi_version == 2
    want = _reference(tick, 100)
    t = got["time"]
    assert len(t) == 101 and np.allclose(t, np.arange(101) * tick.dt, atol=1e-9)
    for j, name in enumerate(tick.output.component_names()):
        # OMSimulator's CSV has 12 significant digits
        np.testing.assert_allclose(got[name], want[:, j], rtol=1e-10, atol=1e-11)
    assert "error" not in log.lower().replace("0 errors", "")


def test_omsimulator_runs_the_fmi2_oscillator(osc_fmu, osc_tick, tmp_path):
    exe = str(require("omsimulator"))
    got, _ = _run(exe, Path(osc_fmu), tmp_path, stop=1.0, dt=osc_tick.dt)
    want = _reference(osc_tick, 100)
    for j, name in enumerate(osc_tick.output.component_names()):
        np.testing.assert_allclose(got[name], want[:, j], rtol=1e-10, atol=1e-11)


def test_omsimulator_array_reads_are_refused_with_a_message(osc_fmu3, tmp_path):
    exe = str(require("omsimulator"))
    proc = subprocess.run([exe, str(osc_fmu3), "--mode=cs", "--stopTime=0.05",
                           "--stepSize=0.01", f"--resultFile={tmp_path / 'x.csv'}"],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    log = proc.stdout + proc.stderr
    assert "Loading FMI version 3" in log
    assert "nValues = 1, but the 1 value references hold 4 values" in log
    assert "Segmentation" not in log and proc.returncode in (0, 1)


# --- the exported quadrotor ----------------------------------------------------------------

STEPS = 100  # 0.4 s at QUAD_DT: 4 GPS publications, a time event at every tick with noise on


def _throttles(quad_module) -> dict[str, float]:
    hv = quad_module.hover_throttle()
    thr = {f"quad.m{i}.throttle": hv * 1.02 for i in range(1, 5)}
    thr["quad.m1.throttle"] = hv * 1.04  # a climb with a yaw and roll moment
    return thr


def _output_names(fmu_path: Path) -> list[str]:
    from fmpy import read_model_description
    return [v.name for v in read_model_description(str(fmu_path)).modelVariables
            if v.causality == "output"]


def _lua(job: dict) -> str:
    """oms_driver.py's run as a Lua script for OMSimulator's command line (`OMSimulator
    run.lua`: its own scripting, in every static build up to 2026-08), printing one `ROW`
    line of %.17g values after initialize and after each stepUntil."""
    def q(text) -> str:
        return json.dumps(str(text))  # a Lua string literal for these names and paths
    fmu, calls = "m.root.quad", []
    calls += [f"oms_setTempDirectory({q(job['temp'])})", 'oms_newModel("m")',
              f'oms_addSystem("m.root", {"oms_system_wc" if job["kind"] == "cs" else "oms_system_sc"})',
              f"oms_addSubModel({q(fmu)}, {q(job['fmu'])})",
              f"oms_setStopTime(\"m\", {job['steps'] * job['dt']!r})"]
    if job["kind"] == "cs":
        calls.append(f"oms_setFixedStepSize(\"m.root\", {job['dt']!r})")
    else:
        calls += ['oms_setSolver("m.root", oms_solver_sc_cvode)',
                  f"oms_setTolerance(\"m.root\", {job['tolerance']!r})",
                  f"oms_setVariableStepSize(\"m.root\", 1e-6, 1e-12, {job['dt']!r})"]
    calls.append('oms_instantiate("m")')
    calls += [f"oms_setReal({q(fmu + '.' + k)}, {float(v)!r})" for k, v in job["reals"].items()]
    calls += [f"oms_setInteger({q(fmu + '.' + k)}, {int(v)})" for k, v in job["integers"].items()]
    calls += [f"oms_setBoolean({q(fmu + '.' + k)}, {str(bool(v)).lower()})"
              for k, v in job["booleans"].items()]
    calls.append('oms_initialize("m")')
    names = ", ".join(q(fmu + "." + n) for n in job["outputs"])
    lines = ["local function ok(what, status)",
             "  if status ~= 0 then error(what .. ': status ' .. tostring(status)) end",
             "end"]
    lines += [f"ok({q(c)}, {c})" for c in calls]
    lines += [f"local names = {{{names}}}",
              "local function row()",
              "  local out = {}",
              "  for i, n in ipairs(names) do",
              "    local v, status = oms_getReal(n)",
              "    ok('getReal ' .. n, status)",
              "    out[i] = string.format('%.17g', v)",
              "  end",
              "  print('ROW ' .. table.concat(out, ' '))",
              "end",
              "row()",
              f"for n = 1, {job['steps']} do",
              f"  ok('stepUntil', oms_stepUntil('m', n * {job['dt']!r}))",
              "  row()",
              "end",
              "ok('terminate', oms_terminate('m'))",
              "oms_delete('m')",
              "print('DONE')"]
    return "\n".join(lines) + "\n"


def _oms_lib(exe: Path) -> Path | None:
    """The folder of OMSimulator's Python package and libOMSimulator beside its bin/, if any."""
    lib = Path(exe).resolve().parent.parent / "lib"
    return lib if (lib / "OMSimulator" / "capi.py").is_file() else None


def _oms(quad_module, path: Path, kind: str, tmp_path: Path, *, seed: int | None,
         tolerance: float = 1e-10, via: str = "lua") -> tuple[np.ndarray, list[str], str]:
    """OMSimulator's outputs at t = 0, dt, ..., STEPS dt and their names: through its command
    line running a Lua script (`via="lua"`) or its Python package (`via="python"`,
    oms_driver.py), the same calls: start values between instantiate and initialize, then
    `getReal` of every output after initialize and after each `stepUntil(n dt)`."""
    exe = require("omsimulator")
    names = _output_names(path)
    job = {"fmu": str(path), "temp": str(tmp_path / "oms-temp"), "kind": kind, "dt": QUAD_DT,
           "steps": STEPS, "tolerance": tolerance, "reals": _throttles(quad_module),
           "integers": {} if seed is None else {"noise_seed": seed},
           "booleans": {"noise_enabled": seed is not None}, "outputs": names}
    (tmp_path / "oms-temp").mkdir(exist_ok=True)
    if via == "lua":
        (tmp_path / "run.lua").write_text(_lua(job))
        proc = subprocess.run([str(exe), str(tmp_path / "run.lua")], capture_output=True,
                              text=True, timeout=300, cwd=tmp_path)
        log = proc.stdout + proc.stderr
        if "Lua is only supported" in log or "Not able to process file" in log:
            pytest.skip(f"{exe} runs no Lua scripts (OMSimulator dropped Lua in 2026-08): the "
                        f"test runs it through its Python package instead where installed")
        assert proc.returncode == 0 and "DONE" in proc.stdout, log[-3000:]
        rows = [[float(v) for v in ln.split()[1:]] for ln in proc.stdout.splitlines()
                if ln.startswith("ROW ")]
        return np.array(rows), names, log
    lib = _oms_lib(exe)
    if lib is None:
        pytest.skip(f"{exe} has no Python package beside it (lib/OMSimulator): build and "
                    f"install OMSimulator from its sources (tests/support/peers.py)")
    (tmp_path / "job.json").write_text(json.dumps(job))
    env = dict(os.environ, PYTHONPATH=str(lib),
               LD_LIBRARY_PATH=os.pathsep.join([str(lib), os.environ.get("LD_LIBRARY_PATH", "")]))
    proc = subprocess.run([sys.executable, str(Path(__file__).with_name("oms_driver.py")),
                           str(tmp_path / "job.json")], capture_output=True, text=True,
                          timeout=300, env=env, cwd=tmp_path)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-3000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["status"] is None, (result["status"], log[-3000:])
    return np.array(result["rows"]), names, log


def _sim(quad_module, names: list[str], *, seed: int | None) -> np.ndarray:
    """Sim's outputs at t = 0, dt, ..., STEPS dt under the same throttles."""
    import manta
    sim = manta.Sim(quad_module.build(), QUAD_DT, noise=seed is not None, seed=seed,
                    parameters="all")

    def row(y) -> dict[str, float]:
        return {c: float(v) for s in sim.tick.output.slots
                for c, v in zip(s.component_names(), np.atleast_1d(y[s.name]))}
    sim.reset(_throttles(quad_module))
    first = row(sim.outputs)  # the initial outputs, from the start values and the inputs
    rows = [first] + [row(sim.step()) for _ in range(STEPS)]
    assert sorted(first) == sorted(names)
    return np.array([[r[n] for n in names] for r in rows])


def _rated(quad_module) -> set[str]:
    """The output components published at a rate (held between their events)."""
    import manta
    sim = manta.Sim(quad_module.build(), QUAD_DT, noise=False)
    return {c for s in sim.tick.output.slots if s.rate for c in s.component_names()}


def _fmpy(path: Path, quad_module, names: list[str], *, seed: int | None) -> np.ndarray:
    import fmpy
    start = dict(_throttles(quad_module), noise_enabled=seed is not None)
    if seed is not None:
        start["noise_seed"] = seed
    r = fmpy.simulate_fmu(str(path), stop_time=STEPS * QUAD_DT, output_interval=QUAD_DT,
                          output=names, start_values=start)
    return np.array([[row[n] for n in names] for row in r])


# Found with OMSimulator 287953c4 (2026-01-28): it reads an FMI 3.0 `<Output valueReference=...
# dependencies="...">` as FMI 2.0's `<Unknown index dependencies>`, each dependency a 1-based
# index into the variables (src/OMSimulatorLib/Values.cpp, the FMI 3 ModelStructure reader;
# ComponentFMU3CS.cpp / ComponentFMU3ME.cpp initializeDependencyGraph_outputs refuse an index
# < 1 or past the end). FMI 3.0 (2.4.8) makes them value references, and the quadrotor's outputs
# depend on the throttles, value references 0-3: OMSimulator refuses the FMU at load ("bad
# dependency on variable with index 0", "erroneous dependencies detected in
# modelDescription.xml"). fmpy and fmusim read the same FMU. The scalar tick above has no such
# dependency and runs. Strict: the day OMSimulator reads them as FMI 3.0 says, these pass.
OMS_FMI3_DEPENDENCIES = pytest.mark.xfail(
    strict=True, reason="OMSimulator 287953c4 reads FMI 3.0 ModelStructure dependencies as FMI "
    "2.0 1-based indices, not value references, and refuses the quadrotor's (value reference 0)")


@pytest.fixture(scope="module", params=["quad_fmu",
                                        pytest.param("quad3_scalars", marks=OMS_FMI3_DEPENDENCIES)],
                ids=["fmi2", "fmi3"])
def quad_oms(request):
    """The session's FMI 2.0 quadrotor and its FMI 3.0 one in the default scalar layout."""
    return request.getfixturevalue(request.param)


@pytest.mark.parametrize("via", ["lua", "python"])
def test_omsimulator_cosimulates_the_quadrotor_as_sim_and_fmpy(quad_oms, quad_module, via,
                                                               tmp_path):
    """OMSimulator's master steps the FMU by dt: Sim's tick, noise on, to the last bit."""
    got, names, _ = _oms(quad_module, quad_oms, "cs", tmp_path, seed=7, via=via)
    want = _sim(quad_module, names, seed=7)
    assert got.shape == want.shape == (STEPS + 1, 12)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-13)
    np.testing.assert_array_equal(got[1:], _fmpy(quad_oms, quad_module, names, seed=7)[1:])
    assert np.ptp(got[:, names.index("quad.gps.position[3]")]) > 0.01  # it climbed


# OMSimulator's CVode at rtol 1e-10 against Sim's RK4 (dt = 4 ms) over 0.4 s, noise off (the
# time events are the GPS publications only). Measured with OMSimulator 287953c4 (FMI 2.0):
# 1.9e-9 m at worst (the GPS), 1.5e-11 on the IMU; fmusim's CVode is 2.9e-9 from Sim here
ME_ATOL = 1e-8


def test_omsimulator_integrates_the_quadrotor_in_model_exchange(quad_oms, quad_module,
                                                                 tmp_path):
    got, names, _ = _oms(quad_module, quad_oms, "me", tmp_path, seed=None)
    want = _sim(quad_module, names, seed=None)
    assert got.shape == want.shape
    # a rated output (the GPS) changes at its time event: OMSimulator's value at that very
    # time may be the one before the event (its left limit) or after; between events both hold
    rated = [j for j, n in enumerate(names) if n in _rated(quad_module)]
    assert rated
    for j in rated:
        at_event = np.r_[False, want[1:, j] != want[:-1, j]]
        left = np.r_[want[:1, j], want[:-1, j]]
        use_left = at_event & (np.abs(got[:, j] - left) < np.abs(got[:, j] - want[:, j]))
        want[use_left, j] = left[use_left]
    worst = np.abs(got - want).max(axis=0)
    print("OMSimulator ME, worst |OMSimulator - Sim| per output:",
          dict(zip(names, worst.round(12))))
    assert np.all(worst <= ME_ATOL + 1e-9 * np.abs(want).max(axis=0)), dict(zip(names, worst))
    assert np.ptp(got[:, names.index("quad.imu.gyro[3]")]) > 1e-3  # it turns


@OMS_FMI3_DEPENDENCIES
def test_omsimulator_command_line_reads_every_fmi3_output_as_fmpy(quad3_scalars, quad_module,
                                                                  tmp_path):
    """Issue 26 item 3: the default FMI 3.0 layout (scalars) through the plain command line,
    start values untouched (throttles 0: a fall with noise), equals fmpy's run."""
    import fmpy
    exe = require("omsimulator")
    got, log = _run(str(exe), quad3_scalars, tmp_path, stop=STEPS * QUAD_DT, dt=QUAD_DT)
    names = _output_names(quad3_scalars)
    missing = [n for n in names if n not in got]
    assert not missing, (missing, sorted(got))
    r = fmpy.simulate_fmu(str(quad3_scalars), stop_time=STEPS * QUAD_DT,
                          output_interval=QUAD_DT, output=names)
    assert len(got["time"]) == len(r) == STEPS + 1
    for n in names:
        # the CSV's 12 significant digits; equal rows, so the same noise draws and ticks
        np.testing.assert_allclose(got[n], r[n], rtol=1e-10, atol=1e-12, err_msg=n)
    assert np.ptp(got["quad.imu.accel[1]"]) > 0  # noise: the values are not trivially equal


@OMS_FMI3_DEPENDENCIES
def test_omsimulator_command_line_reads_no_fmi3_arrays(quad_fmu3, tmp_path):
    """Why the scalars are the default: with `fmi3_arrays=True` OMSimulator reads each array
    as one value, the FMU refuses every such read with a message, and no output is written."""
    exe = require("omsimulator")
    proc = subprocess.run([str(exe), str(quad_fmu3), "--mode=cs", f"--stopTime={10 * QUAD_DT}",
                           f"--stepSize={QUAD_DT}", f"--resultFile={tmp_path / 'a.csv'}"],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    log = proc.stdout + proc.stderr
    assert "Segmentation" not in log and proc.returncode in (0, 1), log[-3000:]
    assert re.search(r"nValues = 1, but the 1 value references hold \d+ values", log), \
        log[-3000:]
    if (tmp_path / "a.csv").is_file():
        with open(tmp_path / "a.csv", newline="") as fh:
            head = [h.strip().strip('"') for h in next(csv.reader(fh))]
        assert not any("imu" in h or "gps" in h for h in head), head
