"""Generating and compiling a tick's C runtime, in this process or in a detached one.

This module imports nothing of manta (only casadi and the standard library), so it also runs
as a script, `python -P c_build.py JOB.json`: the background build of `c_step.build(...,
wait=False)`, which `Sim(world)` starts on a cold cache while it steps on casadi's VM. The
child is its own session (a Ctrl-C of the user's script does not stop it), outlives the
Python that started it, and writes each library with an atomic rename, so a build that
finishes after its parent has exited still serves the next `Sim(world)`; a half-written
library is never seen.

What the runtime's C is, in order (`assemble`): the model table, casadi's helpers of the
tick's step (its C function too where the body is not plain code), the step's body as one
inlinable function (`tick_body`), manta's noise generator, the rate schedule and the runtime's
rules (csrc/). Where `tick_body` takes the body, casadi's own copy of it (the pointer-table
function `rt_tick_step` and its exported wrappers) is left out: the runtime never calls it,
and compiling the tick twice was a third of the compiler's time.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import casadi as ca

# The tick is one long block of dependent arithmetic: GCC's scheduling before register
# allocation (off by default on x86) overlaps its chains, 10-15 % faster measured; it reorders
# instructions, never what they compute. Its cost grows faster than the block: measured
# (gcc -O3, user CPU), the quadrotor's 2,200-line body 0.71 -> 0.90 s of compiling for 4.5 %
# faster ticks, the plane's 11,000 lines 5.3 -> 12.5 s for 5 %. Bodies over _SCHEDULE_MAX
# lines are compiled without it (the C runtime is there 7 s of CPU sooner; a run would need
# about 80 M plane ticks to win those back).
_SCHEDULE_MAX = 6000
_SCHEDULED = ("#if defined(__GNUC__) && !defined(__clang__)\n"
              "__attribute__((optimize(\"schedule-insns\", \"sched-pressure\")))\n#endif\n")
# casadi's C exports its helpers (casadi_sq, ...): in a shared library every call to them is
# then an interposable call through the PLT, never inlined (38 calls per quadrotor tick).
# Hidden, they inline. The math headers come first so libm's functions stay default.
_HIDDEN = ("#include <math.h>\n#include <stdint.h>\n#include <string.h>\n"
           "#pragma GCC visibility push(hidden)\n", "#pragma GCC visibility pop\n")

# casadi's generated C of a function without calls: one body of `aNN=...;` lines reading
# `arg[i]? arg[i][j] : 0` and writing `if (res[i]!=0) res[i][j]=...;`
_BODY = re.compile(r"static int casadi_f0\(.*?\) \{\n(.*?)\n  return 0;\n\}", re.S)
_ARG = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_RES = re.compile(r"if \(res\[(\d+)\]!=0\) res\[\1\]\[(\d+)\]=")
_PLAIN = re.compile(r"^  (casadi_real [a\d, ]+|(a\d+|R\d\[\d+\])=[^;{}]*);$")
_STORE = re.compile(r"^  (R\d\[\d+\])=(.*);$")


def generate_c(fn: ca.Function, name: str) -> str:
    """The C source of `fn` (and its dependencies) as one self-contained file."""
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False, "casadi_real": "double"})
        cg.add(fn)
        cg.generate(tmp + os.sep)
        return (Path(tmp) / f"{name}.c").read_text()


def renamed(fn: ca.Function, name: str) -> ca.Function:
    """`fn` under the C name `name`, with dense inputs and outputs of the same names and the same
    arithmetic: how Sim's C runtime and the FMU name the tick's functions in generated C."""
    if fn.is_a("SXFunction"):
        args = [ca.SX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(fn.n_in())]
    else:
        args = [ca.MX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(fn.n_in())]
    outs = [ca.densify(o) for o in fn.call(args)]
    return ca.Function(name, args, outs, [fn.name_in(i) for i in range(fn.n_in())],
                       [fn.name_out(i) for i in range(fn.n_out())])


def tick_body(src: str, name: str = "rt_tick_body") -> str | None:
    """casadi's C of a step without calls (`src`, from `generate_c`) as one static inline
    function `name(A0 .. A4, R0, R1)` of restrict pointers (t, x, u, w, p; x_next, y): the
    same lines in the same order, so the same arithmetic, but visible to the compiler as a
    whole (no pointer table, no null test per number). It returns the finite check of what it
    wrote: the sum of r - r over every result r, 0 exactly when all are finite (r - r is +0
    for a finite r, NaN for an infinite or NaN one), summed as each result is stored, from
    its register. None where the body is not such plain code (calls to other casadi functions,
    work vectors): the caller keeps casadi's call."""
    m = _BODY.search(src)
    if m is None or re.search(r"casadi_f[1-9]", src):
        return None
    lines = [_RES.sub(r"R\1[\2]=", _ARG.sub(r"A\1[\2]", ln)) for ln in m.group(1).splitlines()]
    if not all(_PLAIN.match(ln) for ln in lines) or re.search(r"\b(arg|res|iw|w|chk)\b",
                                                              "\n".join(lines)):
        return None
    lines = [_STORE.sub(r"  \1=\2; chk+=\1-\1;", ln) for ln in lines]
    ins = ", ".join(f"const double *restrict A{k}" for k in range(5))
    scheduled = _SCHEDULED if len(lines) <= _SCHEDULE_MAX else ""
    return (f"#define RT_TICK_BODY 1\n{scheduled}static inline double {name}({ins}, "
            f"double *restrict R0, double *restrict R1) {{\n  double chk = 0.0;\n"
            + "\n".join(lines) + "\n  return chk;\n}\n")


def work_sizes(fn: ca.Function) -> str:
    """The RT_SZ_* constants: the work vectors casadi's call of `fn` needs."""
    return "".join(f"#define RT_SZ_{k} {v}\n" for k, v in (
        ("ARG", fn.sz_arg()), ("RES", fn.sz_res()), ("IW", fn.sz_iw()), ("W", fn.sz_w())))


def helpers_only(casadi_c: str) -> str:
    """casadi's C without its function `casadi_f0` and everything after it (the exported
    `rt_tick_step` and its wrappers): the helpers (casadi_sq, ...) that the inlined body
    calls, and nothing the runtime does not call."""
    i = casadi_c.find("static int casadi_f0(")
    return casadi_c if i < 0 else casadi_c[:i]


def assemble(table: str, casadi_c: str, body: str | None, csrc: list[str]) -> str:
    """The whole C runtime, one compilation unit: `table` (the model table, RT_SZ_* included),
    casadi's C (only its helpers where `body` is the inlined step), `body` and the texts of
    the runtime's C files `csrc` (manta_rng.h, manta_schedule.h, manta_runtime.c)."""
    kept = casadi_c if body is None else helpers_only(casadi_c)
    return "\n".join([table, _HIDDEN[0] + kept + _HIDDEN[1], body or "", *csrc])


def compile_to(src: str, so: Path, cmd_head: list[str]) -> tuple[int, str]:
    """`src` compiled by `cmd_head` (the compiler and its flags) into `so`, atomically (a
    temporary file renamed over it); (exit status, stderr)."""
    so.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=so.parent) as tmp:
        c_file = Path(tmp) / (so.stem + ".c")
        c_file.write_text(src)
        out = Path(tmp) / so.name
        proc = subprocess.run([*cmd_head, "-shared", "-fPIC", "-o", str(out), str(c_file), "-lm"],
                              capture_output=True, text=True)
        if proc.returncode == 0:
            os.replace(out, so)   # atomic: concurrent builders never see a half-written library
        return proc.returncode, proc.stderr


def run_job(job: dict) -> int:
    """A background build (`c_step.build(..., wait=False)`): every library of `job["libraries"]`
    ({"src", "so", "cmd"}: a source to compile as it is) and then the tick's runtime
    (`job["tick"]`: the serialized step, the model table without RT_SZ_*, the csrc texts, the
    library and the compiler command). A failure leaves its library absent and is written to
    `job["log"]`; the parent then falls back as a failed foreground build does."""
    failures = []
    for lib in job.get("libraries", ()):
        so = Path(lib["so"])
        if not so.exists():
            rc, err = compile_to(lib["src"], so, lib["cmd"])
            if rc:
                failures.append(f"{so.name}: status {rc}: {err.strip()[:400]}")
    tick = job.get("tick")
    if tick is not None and not Path(tick["so"]).exists():
        fn = renamed(ca.Function.deserialize(tick["step"]), "rt_tick_step")
        casadi_c = generate_c(fn, "rt_tick_step")
        src = assemble(tick["table"] + work_sizes(fn), casadi_c, tick_body(casadi_c),
                       tick["csrc"])
        rc, err = compile_to(src, Path(tick["so"]), tick["cmd"])
        if rc:
            failures.append(f"{Path(tick['so']).name}: status {rc}: {err.strip()[:400]}")
    if failures and job.get("log"):
        Path(job["log"]).write_text("\n".join(failures) + "\n")
    return 1 if failures else 0


def main(argv: list[str]) -> int:
    path = Path(argv[1])
    try:
        job = json.loads(path.read_text())
    finally:
        path.unlink(missing_ok=True)
    try:
        return run_job(job)
    except Exception as e:   # noqa: BLE001  (whatever it was, the parent reads it in the log)
        if job.get("log"):
            Path(job["log"]).write_text(f"{type(e).__name__}: {e}\n")
        return 1
    finally:
        if job.get("lock"):
            Path(job["lock"]).unlink(missing_ok=True)   # the build is over: others may look


if __name__ == "__main__":
    sys.exit(main(sys.argv))
