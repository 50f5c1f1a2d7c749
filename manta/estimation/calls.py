"""One EKF kernel per C call: the `_manta_ekf` extension and its Python twin.

A filter step used to spend as long in Python around its kernels as in them (casadi's call,
numpy copies and checks). `kernel_call` gives each kernel one `call(t, zs)`: it checks the
measurements, loads them and the time, evaluates the committing kernel (kernels.py) and returns
copies of the innovations, all in C (csrc/manta_ekf_call.c) where the extension builds. The
contract, the same for both:

    call(t, zs) -> None      some z is not a C-contiguous float64 (m,) array (nothing touched;
                             convert it and call again)
                -> False     some z is not finite, or the result is not (nothing changed)
                -> groups    one (residual (m,), S (m, m), nis float) per update, copies; () for
                             predict

A predict's call also offers `set_inputs(d)`: True after writing a dict of finite float scalar
inputs into the user's inputs in C, else False with nothing written (the runtime's Python rule
`StepEngine.set_inputs` then does it, with its errors); the Python twin always says False.

`PyKernelCall` is that contract in Python over an `Evaluator`: the VM, or a compiled kernel where
the extension does not build (no Python headers).
"""
from __future__ import annotations

import ctypes
import functools
import math
from pathlib import Path
from typing import Any, Literal, Protocol, Union

import casadi as ca
import numpy as np

from ..runtime.backend import Evaluator, python_extension
from .kernels import Commit

_SOURCE = Path(__file__).resolve().parent / "csrc" / "manta_ekf_call.c"
_F64 = np.dtype(np.float64)
#: (residual, S, nis) result indices of one update
Group = tuple[int, int, int]
Result = tuple[tuple[np.ndarray, np.ndarray, float], ...]
#: what `call` returns (see the module docstring)
Outcome = Union[Result, Literal[False], None]


class KernelCall(Protocol):
    def call(self, t: float, zs: tuple[Any, ...]) -> Outcome: ...

    def set_inputs(self, d: Any) -> bool: ...


@functools.lru_cache(maxsize=1)
def extension() -> Any:
    """The `_manta_ekf` extension, or None (no compiler or Python headers: `PyKernelCall`)."""
    return python_extension("_manta_ekf", _SOURCE, fallback="casadi's call of the EKF kernels")


class PyKernelCall:
    """`call(t, zs)` (the module's contract) over `ev`; `commits`: the kernel writes its
    result itself (compiled), else this copies `commit.writes` (the VM)."""

    def __init__(self, ev: Evaluator, *, commits: bool, commit: Commit,
                 z_args: tuple[int, ...], groups: tuple[Group, ...]) -> None:
        self.ev, self.commits, self.commit = ev, commits, commit
        self.z_args, self.groups = z_args, groups

    def call(self, t: float, zs: tuple[Any, ...]) -> Outcome:
        ev = self.ev
        for i, z in zip(self.z_args, zs):
            if not (type(z) is np.ndarray and z.dtype == _F64 and z.ndim == 1
                    and z.size == ev.args[i].size and z.flags.c_contiguous):
                return None
        if not all(math.isfinite(v) for z in zs for v in z.tolist()):
            return False
        for i, z in zip(self.z_args, zs):
            ev.args[i][:] = z
        ev.args[0][0] = t
        ev()
        if not math.isfinite(ev.res[self.commit.check][0]):
            return False
        if not self.commits:
            for out, arg in self.commit.writes:
                ev.args[arg][...] = ev.res[out]
        return tuple((ev.res[r].copy(), ev.res[s].reshape(ev.res[r].size, -1).copy(),
                      float(ev.res[q][0])) for r, s, q in self.groups)

    def set_inputs(self, d: Any) -> bool:
        """Never written here: the runtime's rule does it."""
        return False


def kernel_call(ev: Evaluator, fn: ca.Function, library: Path | None, *, commit: Commit,
                z_args: tuple[int, ...] = (), groups: tuple[Group, ...] = (),
                inputs: np.ndarray | None = None,
                scalar_inputs: dict[str, int] | None = None) -> KernelCall:
    """The call of kernel `fn` over `ev`'s bound buffers (bind them first: the C call keeps
    their addresses): the extension's where `library` (the compiled kernel) and the extension
    exist, else the Python twin. `inputs` (the user's inputs) and `scalar_inputs` (their
    one-component slots' offsets) give it `set_inputs`."""
    ext = extension() if library is not None else None
    if ext is None:
        return PyKernelCall(ev, commits=library is not None, commit=commit, z_args=z_args,
                            groups=groups)
    lib = _load(str(library))
    name = fn.name()
    sizes = [ctypes.c_longlong() for _ in range(4)]   # sz_arg, sz_res, sz_iw, sz_w
    work = getattr(lib, f"{name}_work")
    if work(*[ctypes.byref(v) for v in sizes]) != 0:
        raise RuntimeError(f"{name}: its work-size query failed")
    sz_arg, sz_res, sz_iw, sz_w = (v.value for v in sizes)
    args = tuple(ev.args) + (None,) * (sz_arg - len(ev.args))
    res = tuple(ev.res) + (None,) * (sz_res - len(ev.res))
    addr = ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
    return ext.KernelCall(addr, sz_iw, sz_w, args, res, commit.check, z_args,
                          tuple(i for g in groups for i in g), inputs, scalar_inputs or {})


@functools.lru_cache(maxsize=None)
def _load(so: str) -> ctypes.CDLL:
    """A kernel library, loaded once and kept (the C calls hold its function's address)."""
    return ctypes.CDLL(so)
