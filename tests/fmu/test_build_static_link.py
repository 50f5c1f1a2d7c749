"""Two different manta FMUs in one process: loaded side by side by fmpy (even RTLD_GLOBAL), and
linked statically into one C program with prefixed entry points (FMI2_FUNCTION_PREFIX)."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

import fmu
from fmu_cross import DRIVER, build_driver, driver_args, fmi_include, run_driver, unpack
from fmu_helpers import QUAD_DT, json_result, run_python

BALL_DT = 0.002
STEPS = 300
QUAD_INPUTS = {f"quad.m{i}.throttle": 0.62 for i in range(1, 5)}
_CFLAGS = ["-O2", "-std=c99", "-ffp-contract=off", "-Wall", "-Wno-unused-function"]


@pytest.fixture(scope="module")
def ball_module():
    import bouncing_ball
    return bouncing_ball


@pytest.fixture(scope="module")
def ball_fmu(ball_module, tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("ball") / "ball.fmu"
    # co-simulation is what these tests link and step (kinds: no model exchange to compile)
    fmu.export(ball_module.build(), path, dt=BALL_DT, platforms=["linux64"], kinds=("cs",))
    return path


def _sim_rows(world, dt, inputs, steps):
    """The Sim on the FMU's graph (every parameter promoted), same default seed."""
    import manta
    sim = manta.Sim(world, dt, parameters="all")
    sim.reset(inputs)
    rows = []
    for _ in range(steps):
        y = sim.step()
        rows.append(np.concatenate([np.atleast_1d(y[s.name]) for s in sim.tick.output.slots]))
    return np.array(rows)


_SIDE_BY_SIDE = r"""
import ctypes, json, os, sys, fmpy
from fmpy.fmi2 import FMU2Slave
paths, inputs, steps = sys.argv[1:3], json.loads(sys.argv[3]), int(sys.argv[4])
slaves, outs = [], []
for path in paths:
    md = fmpy.read_model_description(path)
    folder = fmpy.extract(path)
    ident = md.coSimulation.modelIdentifier
    # RTLD_GLOBAL: had any internal symbol leaked, the second library would bind to the first's
    ctypes.CDLL(os.path.join(folder, "binaries", "linux64", ident + ".so"), mode=ctypes.RTLD_GLOBAL)
    s = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=ident, instanceName=ident)
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    for name, value in inputs.items():
        if name in vr:
            s.setReal([vr[name]], [value])
    s.exitInitializationMode()
    slaves.append((s, float(md.defaultExperiment.stepSize)))
    outs.append([v.valueReference for v in md.modelVariables if v.causality == "output"])
rows = [[], []]
for k in range(steps):          # interleaved: quad, ball, quad, ball, ...
    for i, (s, h) in enumerate(slaves):
        s.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        rows[i].append(s.getReal(outs[i]))
for s, _ in slaves:
    s.terminate()
    s.freeInstance()
print(json.dumps(rows))
"""


def test_two_fmus_side_by_side_in_one_fmpy_process(quad_fmu, ball_fmu, quad_module,
                                                  ball_module):
    import json
    got = json_result(run_python(_SIDE_BY_SIDE, str(quad_fmu), str(ball_fmu),
                                 json.dumps(QUAD_INPUTS), str(STEPS)))
    want_quad = _sim_rows(quad_module.build(), QUAD_DT, QUAD_INPUTS, STEPS)
    want_ball = _sim_rows(ball_module.build(), BALL_DT, {}, STEPS)
    np.testing.assert_array_equal(np.array(got[0]), want_quad)
    np.testing.assert_array_equal(np.array(got[1]), want_ball)
    assert np.ptp(want_ball[:, 0]) > 0 and np.ptp(want_quad[:, 2]) > 0  # both really move


def _prefixed_objects(path: Path, ident: str, into: Path, cc: str, *, fmi: int = 2
                      ) -> list[Path]:
    """Each of the FMU's sources compiled with -DFMI2_FUNCTION_PREFIX=<ident>_ (FMI 3.0:
    FMI3_FUNCTION_PREFIX; the standard static-link build); asserts that every external symbol
    they define carries the prefix."""
    src = unpack(path, into) / "sources"
    from fmpy import read_model_description
    md = read_model_description(str(path))
    objects = []
    for name in md.buildConfigurations[0].sourceFileSets[0].sourceFiles:
        obj = into / (Path(name).stem + ".o")
        proc = subprocess.run([cc, *_CFLAGS, f"-DFMI{fmi}_FUNCTION_PREFIX={ident}_", f"-I{src}",
                               "-c", str(src / name), "-o", str(obj)],
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr[-3000:]
        objects.append(obj)
    nm = subprocess.run(["nm", "-g", "--defined-only", *map(str, objects)], capture_output=True,
                        text=True, check=True).stdout
    defined = [line.split()[-1] for line in nm.splitlines() if len(line.split()) == 3]
    assert f"{ident}_fmi{fmi}DoStep" in defined and f"{ident}_manta_model_info" in defined
    unprefixed = [s for s in defined if not s.startswith(f"{ident}_")]
    assert not unprefixed, f"external symbols without the {ident}_ prefix: {unprefixed}"
    twice = sorted({s for s in defined if defined.count(s) > 1})
    assert not twice, f"external symbols defined by two of the FMU's files: {twice}"
    return objects


def test_two_fmus_link_statically_into_one_program(quad_fmu, ball_fmu, tmp_path):
    from fmu.build import compiler
    cc = compiler()
    objects = (_prefixed_objects(quad_fmu, "quad", tmp_path / "quad", cc)
               + _prefixed_objects(ball_fmu, "ball", tmp_path / "ball", cc))
    exe = tmp_path / "pair"
    master = DRIVER.parent / "fmi2_static_pair.c"
    proc = subprocess.run([cc, *_CFLAGS, "-DFMU_A=quad_", "-DFMU_B=ball_", f"-I{fmi_include()}",
                           f"-I{DRIVER.parent}", str(master), *map(str, objects), "-o", str(exe),
                           "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    quad_args = driver_args(quad_fmu, steps=STEPS, h=QUAD_DT, noise=True, inputs=QUAD_INPUTS)
    ball_args = driver_args(ball_fmu, steps=STEPS, h=BALL_DT, noise=True, inputs={})
    def per_fmu(args):  # the pair takes GUID STEP OUTS SETS: the driver's less N_STEPS
        return args[:2] + args[3:]
    run = subprocess.run([str(exe), str(STEPS), *per_fmu(quad_args), "--", *per_fmu(ball_args)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-3000:]
    lines = run.stdout.splitlines()
    assert lines[-1] == "fmi 2.0 2.0"
    pair = {tag: [ln[2:] for ln in lines if ln.startswith(tag + " ")] for tag in "ab"}
    # each FMU's own shared library, through the dynamic driver, gives the same digits
    driver = build_driver(cc, tmp_path / "driver")
    for tag, path, ident, args in (("a", quad_fmu, "quad", quad_args),
                                   ("b", ball_fmu, "ball", ball_args)):
        lib = unpack(path, tmp_path / f"{ident}_so") / "binaries" / "linux64" / f"{ident}.so"
        assert pair[tag] == run_driver([str(driver), str(lib), *args]), ident


def test_fmi3_static_build_prefixes_every_symbol(quad_fmu3, tmp_path):
    from fmu.build import compiler
    objects = _prefixed_objects(quad_fmu3, "quad", tmp_path / "quad3", compiler(), fmi=3)
    assert len(objects) >= 5
