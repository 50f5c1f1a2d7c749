"""What an exact derivative of the quadrotor FMU costs, in ticks (ratios within one run).

    python bench/fmu_derivatives.py [--calls 20000]

A small C host (compiled here) loads the FMU's library and times, per call:
  - fmi2DoStep of one tick (the baseline: one step),
  - fmi2GetDirectionalDerivative of every output along one known (casadi's forward mode),
  - the full initial Jacobian d outputs / d (inputs, parameters, initial states), one
    directional derivative per known,
and, on the FMI 3.0 FMU, fmi3GetAdjointDerivative of one output w.r.t. every known (reverse
mode). Target: a directional or adjoint derivative costs at most a few steps.
"""
from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# bench/ holds a fmu.py: keep bench/ off the path so `import fmu` finds the package.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
sys.path[:0] = [str(ROOT), str(ROOT / "examples")]

import quadrotor  # noqa: E402

import fmu  # noqa: E402

DT = 0.004

_DRIVER = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fmi2Functions.h"
static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c,
                   fmi2String m, ...) { (void)e; (void)n; (void)s; (void)c; (void)m; }
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t);
                          return t.tv_sec + 1e-9 * t.tv_nsec; }
#define SYM(name) name##TYPE *name = (name##TYPE *)dlsym(lib, #name)
/* argv: so guid dt calls ny y0 nk k... : outputs are vrs y0..y0+ny-1, then the knowns */
int main(int argc, char **argv) {
    void *lib = dlopen(argv[1], RTLD_NOW);
    double dt = atof(argv[3]), t0, best_step = 1e9, best_dd = 1e9, best_jac = 1e9;
    long calls = atol(argv[4]), i, r;
    int ny = atoi(argv[5]), y0 = atoi(argv[6]), nk = atoi(argv[7]), k;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference *yv = calloc(ny, sizeof *yv), *known = calloc(nk, sizeof *known), kv;
    double *dy = calloc(ny, sizeof *dy), one = 1.0, sink = 0.0;
    SYM(fmi2Instantiate); SYM(fmi2SetupExperiment); SYM(fmi2EnterInitializationMode);
    SYM(fmi2ExitInitializationMode); SYM(fmi2DoStep); SYM(fmi2GetDirectionalDerivative);
    fmi2Component s = fmi2Instantiate("s", fmi2CoSimulation, argv[2], "", &cb, 0, 0);
    fmi2Component d = fmi2Instantiate("d", fmi2CoSimulation, argv[2], "", &cb, 0, 0);
    if (!lib || !s || !d) return 2;
    for (k = 0; k < ny; ++k) yv[k] = (fmi2ValueReference)(y0 + k);
    for (k = 0; k < nk; ++k) known[k] = (fmi2ValueReference)atoi(argv[8 + k]);
    fmi2SetupExperiment(s, 0, 0.0, 0.0, 0, 0.0); fmi2EnterInitializationMode(s);
    fmi2ExitInitializationMode(s);
    fmi2SetupExperiment(d, 0, 0.0, 0.0, 0, 0.0); fmi2EnterInitializationMode(d);
    for (r = 0; r < 5; ++r) {
        double t = (double)r * calls * dt;
        t0 = now();
        for (i = 0; i < calls; ++i) if (fmi2DoStep(s, t + i * dt, dt, 1) != fmi2OK) return 3;
        if ((now() - t0) / calls < best_step) best_step = (now() - t0) / calls;
        t0 = now();
        for (i = 0; i < calls; ++i) {
            kv = known[i % nk];
            if (fmi2GetDirectionalDerivative(d, yv, ny, &kv, 1, &one, dy) != fmi2OK) return 4;
            sink += dy[0];
        }
        if ((now() - t0) / calls < best_dd) best_dd = (now() - t0) / calls;
        t0 = now();
        for (i = 0; i < calls / nk + 1; ++i) {
            for (k = 0; k < nk; ++k) {
                kv = known[k];
                fmi2GetDirectionalDerivative(d, yv, ny, &kv, 1, &one, dy);
                sink += dy[0];
            }
        }
        if ((now() - t0) / (calls / nk + 1) < best_jac) best_jac = (now() - t0) / (calls / nk + 1);
    }
    printf("%.9g %.9g %.9g %g\n", best_step, best_dd, best_jac, sink * 0.0);
    return 0;
}
"""

_DRIVER3 = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fmi3Functions.h"
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t);
                          return t.tv_sec + 1e-9 * t.tv_nsec; }
#define SYM(name) name##TYPE *name = (name##TYPE *)dlsym(lib, #name)
/* argv: so token calls y nk_values n_knowns k...: adjoint of the first component of array y */
int main(int argc, char **argv) {
    void *lib = dlopen(argv[1], RTLD_NOW);
    long calls = atol(argv[3]), i, r;
    fmi3ValueReference y = (fmi3ValueReference)atoi(argv[4]);
    size_t n_values = (size_t)atol(argv[5]), n_known = (size_t)atol(argv[6]), k, ny = 3;
    fmi3ValueReference *kv = calloc(n_known, sizeof *kv);
    double *sens = calloc(n_values, sizeof *sens), seed[3] = {1.0, 0.0, 0.0}, best = 1e9, t0;
    SYM(fmi3InstantiateCoSimulation); SYM(fmi3EnterInitializationMode);
    SYM(fmi3GetAdjointDerivative);
    fmi3Instance d;
    if (!lib) return 2;
    d = fmi3InstantiateCoSimulation("d", argv[2], "", 0, 0, 0, 0, NULL, 0, NULL, NULL, NULL);
    if (!d) return 2;
    for (k = 0; k < n_known; ++k) kv[k] = (fmi3ValueReference)atoi(argv[7 + k]);
    fmi3EnterInitializationMode(d, 0, 0.0, 0.0, 0, 0.0);
    for (r = 0; r < 5; ++r) {
        t0 = now();
        for (i = 0; i < calls; ++i)
            if (fmi3GetAdjointDerivative(d, &y, 1, kv, n_known, seed, ny, sens, n_values) != 0)
                return 4;
        if ((now() - t0) / calls < best) best = (now() - t0) / calls;
    }
    printf("%.9g\n", best);
    return 0;
}
"""


def _build(folder: Path, name: str, source: str, headers: dict) -> Path:
    from fmu.build import compiler, write_tree
    write_tree(folder, {name + ".c": source}, headers)
    subprocess.run([compiler(), "-O2", "-I.", name + ".c", "-o", name, "-ldl"], cwd=folder,
                   check=True)
    return folder / name


def _unpack(path: Path, folder: Path, platform: str):
    from fmpy import read_model_description
    md = read_model_description(str(path))
    shutil.unpack_archive(str(path), str(folder), "zip")
    return md, folder / "binaries" / platform / (md.coSimulation.modelIdentifier + ".so")


def bench_fmi2(folder: Path, calls: int) -> dict[str, float]:
    from fmu.build import fmi_headers
    path = folder / "quad.fmu"
    fmu.export(quadrotor.build(), path, dt=DT)
    md, so = _unpack(path, folder / "fmi2", "linux64")
    vrs = {v.causality: [] for v in md.modelVariables}
    for v in md.modelVariables:
        if v.type == "Real":
            vrs[v.causality].append(v.valueReference)
    knowns = sorted(vrs["input"] + vrs["parameter"])
    exe = _build(folder / "c2", "driver", _DRIVER, fmi_headers())
    out = subprocess.run([str(exe), str(so), md.guid, repr(DT), str(calls),
                          str(len(vrs["output"])), str(min(vrs["output"])), str(len(knowns)),
                          *[str(k) for k in knowns]], capture_output=True, text=True, check=True)
    step, dd, jac, _ = (float(x) for x in out.stdout.split())
    return {"step": step, "directional": dd, "jacobian": jac, "n_known": len(knowns),
            "n_out": len(vrs["output"])}


def bench_fmi3(folder: Path, calls: int) -> float:
    from fmu.build import fmi_headers
    from fmu.codegen import fmi3_headers
    path = folder / "quad3.fmu"
    fmu.export(quadrotor.build(), path, dt=DT, fmi_version=3)
    md, so = _unpack(path, folder / "fmi3", "x86_64-linux")
    knowns = [v for v in md.modelVariables if v.type == "Float64"
              and v.causality in ("input", "parameter")]
    n_values = sum(int(v.dimensions[0].start) if v.dimensions else 1 for v in knowns)
    accel = next(v for v in md.modelVariables if v.name == "quad.imu.accel")
    headers = dict(fmi_headers(), **{k: v.encode() for k, v in fmi3_headers().items()})
    exe = _build(folder / "c3", "driver3", _DRIVER3, headers)
    out = subprocess.run([str(exe), str(so), md.guid, str(calls), str(accel.valueReference),
                          str(n_values), str(len(knowns)),
                          *[str(v.valueReference) for v in knowns]],
                         capture_output=True, text=True, check=True)
    return float(out.stdout.split()[0])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=20000)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="manta_bench_dd_") as tmp:
        r = bench_fmi2(Path(tmp), args.calls)
        adj = bench_fmi3(Path(tmp), args.calls)
    us, step = 1e6, r["step"]
    print("exact derivatives of the quadrotor FMU (C host, best of 5), per call:")
    print(f"  fmi2DoStep, one tick (baseline)                 {step * us:8.3f} us")
    print(f"  fmi2GetDirectionalDerivative, {r['n_out']} outputs x 1 known "
          f"{r['directional'] * us:8.3f} us   ratio {r['directional'] / step:5.2f} steps "
          f"(target <= a few)")
    print(f"  fmi3GetAdjointDerivative, 1 output x all knowns   {adj * us:8.3f} us   "
          f"ratio {adj / step:5.2f} steps")
    print(f"  full initial Jacobian ({r['n_out']} x {r['n_known']}), {r['n_known']} directional "
          f"{r['jacobian'] * us:8.3f} us   ratio {r['jacobian'] / step:5.1f} steps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
