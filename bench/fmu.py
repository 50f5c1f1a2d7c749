"""Benchmark of the quadrotor FMU: ratios against baselines measured in the same run.

    python bench/fmu.py [--ticks 20000]

1. fmpy `setReal + doStep + getReal` per tick: manta's FMU against fmpy's own floor (the same
   calls into a null FMU, measured in the same run; issue 26 item 5: manta's step adds at most
   0.5 us above it), the same Sim wrapped as a pythonfmu slave and manta's own `Sim.step`.
2. `fmi2DoStep` in a C loop (a tiny C host compiled here, target <= 0.3 us per tick with
   noise), with its pieces timed by a program linked with the FMU's sources: the tick alone
   (the floor), the noise block alone, and the rest (schedule, checks, copies); and model
   exchange's `fmi2SetTime + fmi2GetDerivatives` (target <= 0.15 us).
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

    def __init__(self, path: Path | str, inputs: list[str], outputs: list[str], name: str, *,
                 noise: bool = True) -> None:
        """`path`: an .fmu or the folder it is unzipped in; `noise=False` sets manta's
        noise_enabled parameter off (the null-step floor draws nothing)."""
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        md = read_model_description(str(path))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        folder = str(path) if Path(path).is_dir() else extract(str(path))
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=name)
        s = self.slave
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        if not noise:
            s.setBoolean([vr["noise_enabled"]], [False])
        s.exitInitializationMode()
        self.in_vr = (ctypes.c_uint * len(inputs))(*[vr[n] for n in inputs])
        self.in_val = (ctypes.c_double * len(inputs))(*[quadrotor.hover_throttle()] * len(inputs))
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
        t0 = time.thread_time()
        for k in range(k0, k0 + ticks):
            set_real(c, self.in_vr, self.n_in, self.in_val)
            do_step(c, k * DT, DT, 1)
            get_real(c, self.out_vr, self.n_out, self.out_val)
        elapsed = time.thread_time() - t0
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


class {cls}(Fmi2Slave):
    description = "manta Sim of the example quadrotor ({backend} backend), wrapped by pythonfmu"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        sys.path.insert(0, self.resources)
        import manta
        import quadrotor
        self.sim = manta.Sim(quadrotor.build(), {dt!r}, backend={backend!r})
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


def build_pythonfmu(folder: Path, *, backend: str = "auto") -> Path | None:
    """The quadrotor's Sim on `backend` as a pythonfmu slave (None without pythonfmu). "auto"
    is today's default Sim (generated C); "vm" is the slave as issue 13 first measured it
    (manta's default was casadi's VM then)."""
    try:
        from pythonfmu import FmuBuilder
    except ImportError:
        return None
    cls = "MantaSimQuad" if backend == "auto" else f"MantaSimQuad_{backend}"
    script = folder / f"{cls}.py"
    script.write_text(_SLAVE.format(dt=DT, cls=cls, backend=backend))
    return Path(FmuBuilder.build_FMU(script, dest=folder,
                                     project_files=[ROOT / "examples" / "quadrotor.py"]))


_NULL_STEP = r"""
/* The floor FMU's tick: does nothing (manta_core.c is compiled with manta_step renamed to it). */
#include "manta_tick.h"
int manta_null_step(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w,
                    int mem) {
    (void)arg; (void)res; (void)iw; (void)w; (void)mem;
    return 0;
}
"""


def build_null_fmu(path: Path, folder: Path) -> Path:
    """The FMU of `path` unzipped with its binary rebuilt around a tick that does nothing: the
    same variables, value references and wrapper, so fmpy's calls on it are fmpy's own floor
    (plus manta's few-ns value checks)."""
    from fmpy import read_model_description
    from fmu.build import CFLAGS, HOST_TARGET, TOOLCHAINS, compiler
    md = read_model_description(str(path))
    out = folder / "null_fmu"
    shutil.unpack_archive(str(path), str(out), "zip")
    src = out / "sources"
    (src / "manta_null_step.c").write_text(_NULL_STEP)
    tc, cc = TOOLCHAINS[HOST_TARGET], compiler()
    objects = []
    for unit in sorted(p.name for p in src.glob("*.c")):
        rename = ["-Dmanta_step=manta_null_step"] if unit == "manta_core.c" else []
        subprocess.run([cc, *CFLAGS, *tc.cflags, *rename, "-I.", "-c", unit, "-o",
                        unit[:-2] + ".o"], cwd=src, check=True, capture_output=True)
        objects.append(unit[:-2] + ".o")
    so = out / "binaries" / "linux64" / (md.coSimulation.modelIdentifier + ".so")
    subprocess.run([cc, *tc.ldflags, "-o", str(so), *objects, "-lm"], cwd=src, check=True,
                   capture_output=True)
    return out


def simulate_per_step(path: Path | str, inputs: list[str], outputs: list[str], steps: int, *,
                      start_values: dict | None = None) -> float:
    """CPU seconds per step of fmpy's documented whole-run call, `simulate_fmu` with an input
    array and the outputs recorded every step: the difference of a long and a short run, so
    loading and instantiation (pythonfmu starts Python and builds a Sim) cancel out."""
    import numpy as np
    from fmpy import simulate_fmu
    signals = np.zeros(2, dtype=[("time", float)] + [(name, float) for name in inputs])
    signals["time"] = [0.0, 1e9]
    for name in inputs:
        signals[name] = quadrotor.hover_throttle()

    def run(k: int) -> float:
        t0 = time.thread_time()
        simulate_fmu(str(path), validate=False, start_time=0.0, stop_time=k * DT, step_size=DT,
                     output_interval=DT, input=signals, output=outputs,
                     start_values=start_values or {})
        return time.thread_time() - t0
    short, long_ = steps // 10, steps
    return (min(run(long_) for _ in range(2)) - min(run(short) for _ in range(2))) / (
        long_ - short)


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
        t0 = time.thread_time()
        for _ in range(k):
            sim.step(u)
        return (time.thread_time() - t0) / k
    return best_of(run, ticks)


# -- C loop ----------------------------------------------------------------------------------
# Times are CPU time of the timing thread (CLOCK_THREAD_CPUTIME_ID), best of 10 chunks: the
# machine is shared, and wall time would count the other processes' slices.
_PROGRAM = r"""
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "manta_fmu.h"
#include "manta_rng.h"

static double cpu_now(void) {
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c,
                   fmi2String m, ...) { (void)e; (void)n; (void)s; (void)c; fprintf(stderr, "%s\n", m); }

typedef struct {   /* one FMU's entry points: the shipped binary's (dlopen) or the linked ones */
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2DoStepTYPE *do_step;
} api;

/* model exchange, through the shipped binary: an instance in continuous-time mode */
static fmi2SetTimeTYPE *me_set_time;
static fmi2GetDerivativesTYPE *me_derivatives;

static fmi2Component start_me(void *h) {
    static fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference vr = manta_model_info.vr_noise_enabled;
    fmi2Boolean off = fmi2False;
    fmi2EventInfo info;
    fmi2Component c = ((fmi2InstantiateTYPE *)dlsym(h, "fmi2Instantiate"))(
        "bench_me", fmi2ModelExchange, manta_model_info.guid, "", &cb, fmi2False, fmi2False);
    me_set_time = (fmi2SetTimeTYPE *)dlsym(h, "fmi2SetTime");
    me_derivatives = (fmi2GetDerivativesTYPE *)dlsym(h, "fmi2GetDerivatives");
    if (!c || !me_set_time || !me_derivatives ||
        ((fmi2SetupExperimentTYPE *)dlsym(h, "fmi2SetupExperiment"))(c, fmi2False, 0.0, 0.0,
                                                                      fmi2False, 0.0) ||
        ((fmi2EnterInitializationModeTYPE *)dlsym(h, "fmi2EnterInitializationMode"))(c) ||
        ((fmi2SetBooleanTYPE *)dlsym(h, "fmi2SetBoolean"))(c, &vr, 1, &off) ||
        ((fmi2ExitInitializationModeTYPE *)dlsym(h, "fmi2ExitInitializationMode"))(c) ||
        ((fmi2NewDiscreteStatesTYPE *)dlsym(h, "fmi2NewDiscreteStates"))(c, &info) ||
        ((fmi2EnterContinuousTimeModeTYPE *)dlsym(h, "fmi2EnterContinuousTimeMode"))(c))
        exit(4);
    return c;
}

static fmi2Component start(const api *f, fmi2Boolean noise) {
    static fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference vr = manta_model_info.vr_noise_enabled;
    fmi2Component c = f->instantiate("bench", fmi2CoSimulation, manta_model_info.guid, "", &cb,
                                     fmi2False, fmi2False);
    if (!c || f->setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) || f->enter(c) ||
        f->set_boolean(c, &vr, 1, &noise) || f->exit_(c)) exit(2);
    return c;
}

#define N_KINDS 7
static const char *KINDS[N_KINDS] = {"on", "off", "linked_on", "linked_off", "tick", "noise",
                                     "me_derivatives"};

int main(int argc, char **argv) {
    void *h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    long n = atol(argv[2]), chunk = n / 40, rep, k, i[N_KINDS] = {0};
    const manta_model *md = &manta_model_info;
    double best[N_KINDS], t0, ns;
    api so, linked = {fmi2Instantiate, fmi2SetupExperiment, fmi2EnterInitializationMode,
                      fmi2ExitInitializationMode, fmi2SetBoolean, fmi2DoStep};
    fmi2Component c[4], me;
    double dx[64];
    manta_instance *m;
    int kind;
    if (!h) { fprintf(stderr, "%s\n", dlerror()); return 1; }
    so.instantiate = (fmi2InstantiateTYPE *)dlsym(h, "fmi2Instantiate");
    so.setup = (fmi2SetupExperimentTYPE *)dlsym(h, "fmi2SetupExperiment");
    so.enter = (fmi2EnterInitializationModeTYPE *)dlsym(h, "fmi2EnterInitializationMode");
    so.exit_ = (fmi2ExitInitializationModeTYPE *)dlsym(h, "fmi2ExitInitializationMode");
    so.set_boolean = (fmi2SetBooleanTYPE *)dlsym(h, "fmi2SetBoolean");
    so.do_step = (fmi2DoStepTYPE *)dlsym(h, "fmi2DoStep");
    c[0] = start(&so, fmi2True);
    c[1] = start(&so, fmi2False);
    c[2] = start(&linked, fmi2True);
    c[3] = start(&linked, fmi2False);
    for (kind = 0; kind < 4; ++kind) {   /* one step each: binds the tick's arg/res */
        if ((kind < 2 ? so : linked).do_step(c[kind], 0.0, md->dt, fmi2True) != fmi2OK) return 3;
        i[kind] = 1;
    }
    m = (manta_instance *)c[2];
    me = manta_me_info.nxc <= 64 ? start_me(h) : NULL;
    for (kind = 0; kind < N_KINDS; ++kind) best[kind] = 1e300;
    /* the kinds interleaved, chunk by chunk, so each sees the same load; best chunk wins */
    for (rep = 0; rep < 40; ++rep) {
        for (kind = 0; kind < N_KINDS; ++kind) {
            t0 = cpu_now();
            if (kind < 4) {
                fmi2DoStepTYPE *step = (kind < 2 ? so : linked).do_step;
                for (k = 0; k < chunk; ++k, ++i[kind])
                    if (step(c[kind], (double)i[kind] * md->dt, md->dt, fmi2True) != fmi2OK)
                        return 3;
            } else if (kind == 6) {
                /* a solver's right-hand side: set the time (the state stays), re-evaluate */
                if (me == NULL) break;
                for (k = 0; k < chunk; ++k, ++i[kind]) {
                    if (me_set_time(me, 1e-7 * (double)(i[kind] % 1000)) != fmi2OK ||
                        me_derivatives(me, dx, (size_t)manta_me_info.nxc) != fmi2OK)
                        return 5;
                }
            } else if (kind == 4) {   /* the tick as doStep calls it */
#ifdef MANTA_STEP_DIRECT
                for (k = 0; k < chunk; ++k)
                    manta_step_direct(m->t_buf, m->x, m->u_latched, m->noise, m->p, m->x_next,
                                      m->y_fresh);
#else
                for (k = 0; k < chunk; ++k) manta_step(m->arg, m->res, m->iw, m->work, 0);
#endif
            } else {   /* the noise as doStep draws it: rated channels where due */
                for (k = 0; k < chunk; ++k, ++i[kind]) manta_fill_noise_due(m, (uint64_t)i[kind]);
            }
            ns = (cpu_now() - t0) * 1e9 / (double)chunk;
            if (ns < best[kind]) best[kind] = ns;
        }
    }
    for (kind = 0; kind < N_KINDS; ++kind) printf("%s %.3f\n", KINDS[kind], best[kind]);
    {   /* the normals doStep draws per tick, on average (rated channels where due) */
        double drawn = 0.0;
        int r;
        for (r = 0; r < md->n_w_runs; ++r)
            drawn += md->w_runs[r].size * (md->w_runs[r].rate > 0.0 ? md->w_runs[r].rate * md->dt
                                                                    : 1.0);
        printf("nw %d\ndrawn %.6f\n", md->nw, drawn);
    }
    return 0;
}
"""


def bench_c_loop(path: Path, folder: Path, ticks: int) -> dict[str, float] | None:
    """ns per fmi2DoStep of one tick from a C host, noise on and off: the shipped binary
    (dlopen) and the same sources linked into the timing program, which also times the
    pieces of one step (the tick alone, the noise block alone). CPU time of the thread, the
    kinds interleaved in 40 chunks, the best chunk of each. Keys: "on", "off" (also True,
    False), "linked_on", "linked_off", "tick", "noise" (ns) and "nw"; None without a C compiler."""
    from fmpy import read_model_description
    from fmu.build import CFLAGS, HOST_TARGET, TOOLCHAINS, compiler
    try:
        cc = compiler()
    except fmu.CompileError:
        return None
    md = read_model_description(str(path))
    work = folder / "cdriver"
    shutil.unpack_archive(str(path), str(work), "zip")
    so = work / "binaries" / "linux64" / (md.coSimulation.modelIdentifier + ".so")
    src = work / "sources"
    (src / "bench_loop.c").write_text(_PROGRAM)
    units = sorted(p.name for p in src.glob("*.c"))
    subprocess.run([cc, *CFLAGS, *TOOLCHAINS[HOST_TARGET].cflags, "-I.", *units, "-o", "loop",
                    "-lm", "-ldl"], cwd=src, check=True, capture_output=True)
    out = subprocess.run([str(src / "loop"), str(so), str(ticks)], capture_output=True,
                         text=True, check=True).stdout.split("\n")
    result: dict = {k: float(v) for k, v in (line.split() for line in out if line.strip())}
    result[True], result[False] = result["on"], result["off"]   # bench/peers.py reads these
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
        loops = {"manta": FmpyLoop(path, inputs, outputs, "manta"),
                 "null": FmpyLoop(build_null_fmu(path, folder), inputs, outputs, "null",
                                  noise=False)}
        chunks = {"manta": n // REPEATS, "null": n // REPEATS}
        py_fmu = build_pythonfmu(folder)
        if py_fmu is not None:
            py_in = [i.replace(".", "_") for i in inputs]
            py_out = [f"{s.name.replace('.', '_')}_{i + 1}"
                      for s in manta.Sim(quadrotor.build(), DT).tick.output.slots
                      for i in range(s.size)]
            loops["pythonfmu"] = FmpyLoop(py_fmu, py_in, py_out, "pythonfmu")
            chunks["pythonfmu"] = max(n // 5, 1000) // REPEATS
            loops["pythonfmu_vm"] = FmpyLoop(build_pythonfmu(folder, backend="vm"), py_in,
                                             py_out, "pythonfmu_vm")
            chunks["pythonfmu_vm"] = max(n // 10, 500) // REPEATS
        for lp in loops.values():
            lp.run(200)
        # all three interleaved chunk by chunk, so the ratios see the same load; best chunk wins
        t = {(k, raw): float("inf") for k in loops for raw in (False, True)}
        for _ in range(REPEATS):
            for k, lp in loops.items():
                for raw in (False, True):
                    t[k, raw] = min(t[k, raw], lp.run(chunks[k], raw=raw))
        for lp in loops.values():
            lp.close()
        t_fmu, t_fmu_raw = t["manta", False], t["manta", True]
        t_null, t_null_raw = t["null", False], t["null", True]
        t_py, t_py_raw = (t["pythonfmu", False], t["pythonfmu", True]) if py_fmu else (None,
                                                                                     None)
        # fmpy's whole-run API, the documented alternative to instance-level calls
        n_sim = max(n // 10, 1000)
        s_fmu = simulate_per_step(path, inputs, outputs, n_sim)
        s_null = simulate_per_step(folder / "null_fmu", inputs, outputs, n_sim,
                                   start_values={"noise_enabled": False})
        s_py = simulate_per_step(py_fmu, py_in, py_out, n_sim) if py_fmu else None
        t_sim = bench_sim(n)
        t_sim_c = bench_sim(n, "c")
        t_c = bench_c_loop(path, folder, max(n * 10, 100000))
    us = 1e6
    print("manta FMU benchmark (quadrotor, dt = 0.004 s), best of 5 chunks, CPU time per tick:")
    print(f"  fmpy setReal+doStep+getReal, manta FMU   {t_fmu * us:8.2f} us   "
          f"(raw ctypes calls: {t_fmu_raw * us:.2f} us)")
    print(f"  fmpy's floor: the same calls, null step  {t_null * us:8.2f} us   "
          f"(raw ctypes calls: {t_null_raw * us:.2f} us); manta's step above it "
          f"{(t_fmu - t_null) * us:.2f} us (target <= 0.5 us: "
          f"{'met' if t_fmu - t_null <= 0.5e-6 else 'missed'}; raw "
          f"{(t_fmu_raw - t_null_raw) * us:.2f} us)")
    if t_py is not None:
        print(f"  fmpy setReal+doStep+getReal, pythonfmu   {t_py * us:8.2f} us   "
              f"ratio {t_py / t_fmu:6.1f}x  (target >= 10x; fmpy's floor caps it at "
              f"{t_py / t_null:.1f}x)")
        print(f"    the same with raw ctypes calls         {t_py_raw * us:8.2f} us   "
              f"ratio {t_py_raw / t_fmu_raw:6.1f}x  (cap {t_py_raw / t_null_raw:.1f}x)")
        t_vm = t["pythonfmu_vm", False]
        print(f"  pythonfmu over the VM Sim (the slave as  {t_vm * us:8.2f} us   "
              f"ratio {t_vm / t_fmu:6.1f}x  (target >= 10x: "
              f"{'met' if t_vm / t_fmu >= 10 else 'missed'})")
        print("    issue 13 measured it: the VM was the default Sim then)")
    else:
        print("  pythonfmu baseline                       skipped: pythonfmu not installed")
    print(f"  fmpy simulate_fmu (input array, every step recorded), per step: manta "
          f"{s_fmu * us:.2f} us, null step {s_null * us:.2f} us"
          + (f", pythonfmu {s_py * us:.2f} us: ratio {s_py / s_fmu:.1f}x (cap "
             f"{s_py / s_null:.1f}x)" if s_py is not None else ""))
    print(f"  manta Sim.step (VM)                      {t_sim * us:8.2f} us   "
          f"ratio {t_sim / t_fmu:6.1f}x")
    print(f"  manta Sim.step (compiled C backend)      {t_sim_c * us:8.2f} us   "
          f"ratio {t_sim_c / t_fmu:6.1f}x")
    if t_c is not None:
        on, off, tick, noise = (t_c[k] / 1000 for k in ("on", "off", "tick", "noise"))
        rest = t_c["linked_on"] / 1000 - tick - noise
        nw, drawn = int(t_c["nw"]), t_c["drawn"]
        print(f"  fmi2DoStep in a C loop, noise on         {on:8.3f} us   (target <= 0.3 us: "
              f"{'met' if on <= 0.3 else 'missed'}; CPU time)")
        print(f"  fmi2DoStep in a C loop, noise off        {off:8.3f} us")
        print(f"    its pieces (linked with the sources):  doStep {t_c['linked_on'] / 1000:.3f} us"
              f" = tick {tick:.3f} + noise {noise:.3f} ({drawn:.2f} of {nw} normals a tick: "
              f"the rated ones where due; {t_c['noise'] / max(drawn, 1e-9):.1f} ns each) + "
              f"the rest {rest:.3f} us")
        print(f"    floor: the tick alone, {tick:.3f} us; doStep / tick = {on / tick:.2f}")
        if "me_derivatives" in t_c:
            me = t_c['me_derivatives'] / 1000
            print(f"  ME: fmi2SetTime + fmi2GetDerivatives     {me:8.3f} us"
                  f"   (target <= 0.15 us: {'met' if me <= 0.15 else 'missed'}; one evaluation "
                  f"of tick.dynamics, a quarter of the RK4 tick's four)")
    else:
        print("  C loop                                   skipped: no C compiler")
    print(f"  export: {cold:.2f} s uncached, {warm:.2f} s cached (target <= 5 s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
