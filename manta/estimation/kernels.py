"""The EKF's kernels as compiled C that also commits its own result.

A predict or update kernel reads the filter's mean x and covariance P (bound input buffers)
and computes the new ones. Copying them back from numpy costs as much as a small kernel, so
the compiled kernel does it: the generated C function is wrapped by one of the same name and
signature that evaluates it and, when the result passes its finite check, writes the new mean
and covariance over the input buffers. A refused result (a non-finite check) leaves the inputs
untouched, exactly as the Python copy it replaces did. Without a compiler (the VM) the caller
copies as before.

The kernels are built for this CPU (`-march=native`, cached per CPU like the batch kernel) and
without FMA contraction, so they round exactly as the portable build and the VM: the vector
instructions only make the same operations a quarter faster.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from ..runtime.backend import BACKENDS, compile_shared, generate_c, resolve
from ..runtime.batch_kernel import cpu_signature

# -O2 and the host's vector instructions: ~25 % faster kernels than -O1 for about 1 s more of
# gcc on the quadrotor's predict; no FMA contraction, so the result is the same to the bit
_FLAGS = ("-O2", "-march=native", "-ffp-contract=off", "-fno-math-errno")

_SIGNATURE = ("(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, "
              "int mem){")


@dataclass(frozen=True)
class Commit:
    """What the kernel writes back: output `res` over input `arg` for each pair in `writes`,
    when output `check`'s first entry is finite."""

    writes: tuple[tuple[int, int], ...]
    check: int


def compile_kernel(fn: ca.Function, backend: str, commit: Commit) -> tuple[ca.Function, bool]:
    """(function, committed): generated C that commits its result (committed True), or the
    VM function itself (committed False: the caller copies the outputs)."""
    so = kernel_library(fn, backend, commit)
    return (fn, False) if so is None else (ca.external(fn.name(), str(so)), True)


def kernel_library(fn: ca.Function, backend: str, commit: Commit) -> Path | None:
    """The shared library of `fn`'s committing kernel (its entry point is `fn.name()`), or None
    for the VM: `backend` "vm", or "c" without a compiler (compile_shared warns). The name is
    one of the registry's that compile any function (`manta.runtime.backend.resolve`)."""
    if not BACKENDS[resolve(backend, who="EKF", functions=True)].compiles:
        return None
    src = f"/* built for this CPU: {cpu_signature()} */\n" + committing_source(fn, commit)
    return compile_shared(src, fn.name(), flags=_FLAGS)


def committing_source(fn: ca.Function, commit: Commit) -> str:
    """casadi's C for `fn`, its entry point renamed `<name>_evaluate` and wrapped by `<name>`,
    which evaluates and then commits (see the module docstring)."""
    name = fn.name()
    src = generate_c(fn, name)
    head = f"CASADI_SYMBOL_EXPORT int {name}{_SIGNATURE}"
    if src.count(head) != 1:
        raise RuntimeError(f"casadi {ca.__version__} generated an entry point for {name} that "
                           f"manta does not recognise; expected one line {head!r}")
    src = src.replace(head, f"static int {name}_evaluate{_SIGNATURE}")
    for out, arg in commit.writes:
        if fn.nnz_out(out) != fn.nnz_in(arg) or not fn.sparsity_out(out).is_dense():
            raise ValueError(f"{name}: output {out} ({fn.sparsity_out(out).dim()}) cannot be "
                             f"written over input {arg} ({fn.sparsity_in(arg).dim()})")
    copies = "\n".join(
        f"    if (arg[{arg}] && res[{out}]) memcpy((casadi_real*)arg[{arg}], res[{out}], "
        f"sizeof(casadi_real) * {fn.nnz_out(out)});" for out, arg in commit.writes)
    return src + f"""
/* manta: evaluate, then commit the result over the mean and covariance inputs when the check
   output is finite (manta/estimation/kernels.py). */
#include <math.h>
#include <string.h>
CASADI_SYMBOL_EXPORT int {name}{_SIGNATURE}
    int flag = {name}_evaluate(arg, res, iw, w, mem);
    if (flag || !res[{commit.check}] || !isfinite(res[{commit.check}][0])) return flag;
{copies}
    return 0;
}}
"""
