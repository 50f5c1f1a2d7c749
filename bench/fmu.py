"""Benchmark of the quadrotor FMU: ratios against baselines measured in the same run.

    python bench/fmu.py [--ticks 20000]

1. fmpy `setReal + doStep + getReal` per tick: manta's FMU against the same Sim wrapped as a
   pythonfmu slave (target: manta >= 10x faster) and against manta's own `Sim.step`.
2. `fmi2DoStep` in a C loop (a tiny C host compiled here, target <= 0.3 us per tick).
3. Export time, uncached and cached (target <= 5 s).
"""
from __future__ import annotations

import argparse
import ctypes
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# This file is itself named fmu.py: keep bench/ off the path so `import fmu` finds the package.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
sys.path[:0] = [str(ROOT), str(ROOT / "examples")]

import quadrotor  # noqa: E402

import fmu  # noqa: E402

DT = 0.004
REPEATS = 5


def _inputs() -> dict[str, float]:
    hv = quadrotor.hover_throttle()
    return {f"quad.m{i}.throttle": hv for i in range(1, 5)}


# -- export ---------------------------------------------------------------------------------
def bench_export(folder: Path) -> tuple[Path, float, float]:
    """(path, seconds with an empty compile cache, seconds with the library cached)."""
    import os
    path = folder / "quad.fmu"
    os.environ["MANTA_CACHE"] = str(folder / "cache")
    t0 = time.perf_counter()
    fmu.export(quadrotor.build(), path, dt=DT)
    cold = time.perf_counter() - t0
    t0 = time.perf_counter()
    fmu.export(quadrotor.build(), path, dt=DT)
    warm = time.perf_counter() - t0
    return path, cold, warm


# -- fmpy loops -----------------------------------------------------------------------------
class FmpyLoop:
    """One FMU instance driven through fmpy's FMI 2.0 function pointers with bound arrays."""

    def __init__(self, path: Path, inputs: list[str], outputs: list[str], name: str) -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        md = read_model_description(str(path))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=name)
        s = self.slave
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        self.in_vr = (ctypes.c_uint * len(inputs))(*[vr[n] for n in inputs])
        self.in_val = (ctypes.c_double * len(inputs))(*[_inputs()[n] for n in inputs]) \
            if all(n in _inputs() for n in inputs) else (ctypes.c_double * len(inputs))()
        self.out_vr = (ctypes.c_uint * len(outputs))(*[vr[n] for n in outputs])
        self.out_val = (ctypes.c_double * len(outputs))()
        self.n_in, self.n_out = len(inputs), len(outputs)
        self.ticks = 0

    def run(self, ticks: int, *, raw: bool = False) -> float:
        """Seconds per tick; `raw` calls the ctypes functions of fmpy's loaded library directly
        (no per-call status check and logging wrapper): the harness costs less, the FMU the same."""
        s, c = self.slave, self.slave.component
        lib = s.dll if raw else s
        set_real, do_step, get_real = lib.fmi2SetReal, lib.fmi2DoStep, lib.fmi2GetReal
        k0 = self.ticks
        t0 = time.perf_counter()
        for k in range(k0, k0 + ticks):
            set_real(c, self.in_vr, self.n_in, self.in_val)
            do_step(c, k * DT, DT, 1)
            get_real(c, self.out_vr, self.n_out, self.out_val)
        elapsed = time.perf_counter() - t0
        self.ticks = k0 + ticks
        return elapsed / ticks

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


_SLAVE = '''
"""manta's quadrotor Sim as a pythonfmu slave (the Python-embedding baseline)."""
import os
import sys

from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class MantaSimQuad(Fmi2Slave):
    description = "manta Sim of the example quadrotor, wrapped by pythonfmu"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        sys.path.insert(0, self.resources)
        import manta
        import quadrotor
        self.sim = manta.Sim(quadrotor.build(), {dt!r})
        self.u = dict(self.sim.inputs)
        self.y = self.sim.outputs
        for name in self.u:
            self.register_variable(Real(name.replace(".", "_"), causality=Fmi2Causality.input,
                                        getter=self._get_in(name), setter=self._set_in(name)))
        for slot in self.sim.tick.output.slots:
            for i in range(slot.size):
                self.register_variable(Real(f"{{slot.name.replace('.', '_')}}_{{i + 1}}",
                                            causality=Fmi2Causality.output,
                                            getter=self._get_out(slot.name, i)))

    def _get_in(self, name):
        return lambda: float(self.u[name])

    def _set_in(self, name):
        def setter(v):
            self.u[name] = v
        return setter

    def _get_out(self, name, i):
        return lambda: float(self.y[name].reshape(-1)[i])

    def do_step(self, current_time, step_size):
        self.y = self.sim.step(self.u)
        return True
'''


def build_pythonfmu(folder: Path) -> Path | None:
    try:
        from pythonfmu import FmuBuilder
    except ImportError:
        return None
    script = folder / "MantaSimQuad.py"
    script.write_text(_SLAVE.format(dt=DT))
    return Path(FmuBuilder.build_FMU(script, dest=folder,
                                     project_files=[ROOT / "examples" / "quadrotor.py"]))


def best_of(run, ticks: int, repeats: int = REPEATS) -> float:
    """The fastest of `repeats` chunks, seconds per tick (robust to other load on the host)."""
    chunk = max(ticks // repeats, 1)
    return min(run(chunk) for _ in range(repeats))


def bench_sim(ticks: int, backend: str = "vm") -> float:
    import manta
    sim = manta.Sim(quadrotor.build(), DT, backend=backend)
    u = _inputs()
    sim.step(u)

    def run(k: int) -> float:
        t0 = time.perf_counter()
        for _ in range(k):
            sim.step(u)
        return (time.perf_counter() - t0) / k
    return best_of(run, ticks)


# -- C loop ---------------------------------------------------------------------------------
_DRIVER = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c,
                   fmi2String m, ...) { (void)e; (void)n; (void)s; (void)c; fprintf(stderr, "%s\n", m); }

int main(int argc, char **argv) {
    void *h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!h) { fprintf(stderr, "%s\n", dlerror()); return 1; }
    fmi2InstantiateTYPE *inst = (fmi2InstantiateTYPE *)dlsym(h, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)dlsym(h, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter =
        (fmi2EnterInitializationModeTYPE *)dlsym(h, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_ =
        (fmi2ExitInitializationModeTYPE *)dlsym(h, "fmi2ExitInitializationMode");
    fmi2DoStepTYPE *step = (fmi2DoStepTYPE *)dlsym(h, "fmi2DoStep");
    fmi2FreeInstanceTYPE *freei = (fmi2FreeInstanceTYPE *)dlsym(h, "fmi2FreeInstance");
    fmi2SetBooleanTYPE *setb = (fmi2SetBooleanTYPE *)dlsym(h, "fmi2SetBoolean");
    fmi2ValueReference noise_vr = (fmi2ValueReference)atol(argv[5]);
    fmi2Boolean noise_on = (fmi2Boolean)atoi(argv[6]);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    long n = atol(argv[4]), k;
    double dt = atof(argv[3]);
    struct timespec a, b;
    fmi2Component c = inst("bench", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2False);
    if (!c || setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) || enter(c) ||
        setb(c, &noise_vr, 1, &noise_on) || exit_(c)) return 2;
    double best = 1e300, ns;
    long done = 0, rep;
    for (rep = 0; rep < 5; ++rep) { /* best of 5 chunks: robust to other load on the host */
        clock_gettime(CLOCK_MONOTONIC, &a);
        for (k = 0; k < n / 5; ++k, ++done) {
            if (step(c, (double)done * dt, dt, fmi2True) != fmi2OK) return 3;
        }
        clock_gettime(CLOCK_MONOTONIC, &b);
        ns = ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / (double)(n / 5);
        if (ns < best) best = ns;
    }
    printf("%.6f\n", best);
    freei(c);
    return 0;
}
"""


def bench_c_loop(path: Path, folder: Path, ticks: int) -> dict[bool, float] | None:
    """ns per fmi2DoStep of one tick from a C host, noise on and off (None without cc)."""
    from fmpy import read_model_description
    from fmu.build import compiler, fmi_headers, write_tree
    try:
        cc = compiler()
    except fmu.CompileError:
        return None
    md = read_model_description(str(path))
    work = folder / "cdriver"
    write_tree(work, {"driver.c": _DRIVER}, fmi_headers())
    subprocess.run([cc, "-O2", "-I.", "driver.c", "-o", "driver", "-ldl"], cwd=work, check=True)
    shutil.unpack_archive(str(path), str(work / "fmu"), "zip")
    so = work / "fmu" / "binaries" / "linux64" / (md.coSimulation.modelIdentifier + ".so")
    noise_vr = next(v.valueReference for v in md.modelVariables if v.name == "noise_enabled")
    result = {}
    for noise in (True, False):
        out = subprocess.run([str(work / "driver"), str(so), md.guid, repr(DT), str(ticks),
                              str(noise_vr), str(int(noise))],
                             capture_output=True, text=True, check=True)
        result[noise] = float(out.stdout.strip())
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=20000)
    args = ap.parse_args(argv)
    n = args.ticks
    with tempfile.TemporaryDirectory(prefix="manta_bench_fmu_") as tmp:
        folder = Path(tmp)
        path, cold, warm = bench_export(folder)
        inputs = list(_inputs())
        import manta
        outputs = [c for s in manta.Sim(quadrotor.build(), DT).tick.output.slots
                   for c in s.component_names()]
        loop = FmpyLoop(path, inputs, outputs, "manta")
        loop.run(min(n, 1000))
        t_fmu = best_of(loop.run, n)
        t_fmu_raw = best_of(lambda k: loop.run(k, raw=True), n)
        loop.close()
        t_sim = bench_sim(n)
        t_sim_c = bench_sim(n, "c")
        py_fmu = build_pythonfmu(folder)
        t_py = t_py_raw = None
        if py_fmu is not None:
            py_in = [i.replace(".", "_") for i in inputs]
            py_out = [f"{s.name.replace('.', '_')}_{i + 1}"
                      for s in manta.Sim(quadrotor.build(), DT).tick.output.slots
                      for i in range(s.size)]
            ploop = FmpyLoop(py_fmu, py_in, py_out, "pythonfmu")
            ploop.run(200)
            t_py = best_of(ploop.run, max(n // 5, 1000))
            t_py_raw = best_of(lambda k: ploop.run(k, raw=True), max(n // 5, 1000))
            ploop.close()
        t_c = bench_c_loop(path, folder, max(n * 10, 100000))
    us = 1e6
    print("manta FMU benchmark (quadrotor, dt = 0.004 s), best of 5 chunks, times per tick:")
    print(f"  fmpy setReal+doStep+getReal, manta FMU   {t_fmu * us:8.2f} us   "
          f"(raw ctypes calls: {t_fmu_raw * us:.2f} us)")
    if t_py is not None:
        print(f"  fmpy setReal+doStep+getReal, pythonfmu   {t_py * us:8.2f} us   "
              f"ratio {t_py / t_fmu:6.1f}x  (target >= 10x)")
        print(f"    the same with raw ctypes calls         {t_py_raw * us:8.2f} us   "
              f"ratio {t_py_raw / t_fmu_raw:6.1f}x")
    else:
        print("  pythonfmu baseline                       skipped: pythonfmu not installed")
    print(f"  manta Sim.step (VM)                      {t_sim * us:8.2f} us   "
          f"ratio {t_sim / t_fmu:6.1f}x")
    print(f"  manta Sim.step (compiled C backend)      {t_sim_c * us:8.2f} us   "
          f"ratio {t_sim_c / t_fmu:6.1f}x")
    if t_c is not None:
        print(f"  fmi2DoStep in a C loop, noise on         {t_c[True] / 1000:8.3f} us   "
              f"(target <= 0.3 us)")
        print(f"  fmi2DoStep in a C loop, noise off        {t_c[False] / 1000:8.3f} us   "
              f"(the tick alone; noise on adds 18 Box-Muller draws)")
    else:
        print("  C loop                                   skipped: no C compiler")
    print(f"  export: {cold:.2f} s uncached, {warm:.2f} s cached (target <= 5 s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
