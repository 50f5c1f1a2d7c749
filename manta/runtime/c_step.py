"""The runtime's step rules as generated C: one C call per Python step (`Sim.step`,
`Sim.advance`) and a C loop for `Sim.run`.

`build(tick, sigma=..., w_rate=...)` writes one C file per tick: a model table (sizes, dt, the
distinct rates, the runs of input and output components of one rate, the noise sigmas and the
rate each noise channel is read at), casadi's C of the tick's step (and, where it is
straight-line code, the same lines as one inlinable function, `tick_body`), manta's noise
generator (`csrc/manta_rng.h`), the rate schedule (`csrc/manta_schedule.h`) and the
model-independent rules (`csrc/manta_runtime.c`). It is compiled once and cached by its source
hash (casadi's part by the graph's hash, so a second process does not generate it again).
`CKernel` holds one copy's named buffers and the C state over them, and the `_manta_fastcall`
stepper (`fastcall`, csrc/manta_fastcall.c) that calls it without ctypes where it builds;
`manta.runtime.c_engine.CEngine` is the `StepEngine` whose `advance` and `run_ticks` are those
C calls. `StepEngine` itself (manta/stepping/rules.py) stays the reference: the tests check the
two bit for bit (tests/manta/runtime/test_c_engine*.py). The FMU's model table is written from
the same layout methods (`Layout.component_rates`, `rate_runs`, `component_sigmas`) and its C
names the tick's functions with the same `backend.renamed`.
"""
from __future__ import annotations

import ctypes
import functools
import os
import re
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import casadi as ca
import numpy as np

from .. import _deprecated as deprecated
from .backend import (cache_dir, compile_shared, compiler, generate_c, python_extension,
                      renamed)
from .kernel import NoiseFill

if TYPE_CHECKING:  # pragma: no cover
    from ..trace.layout import Layout
    from ..trace.tick import Tick

_CSRC = Path(__file__).resolve().parent / "csrc"
# no FMA contraction, so the arithmetic rounds like the reference's (-march=native measured no
# faster for one copy's tick; -O3's vectorisation pairs independent operations of the tick, each
# lane rounding as the scalar would: 4-6 % faster)
_FLAGS = ("-O3", "-ffp-contract=off", "-fno-math-errno")
# casadi's C exports its helpers (casadi_sq, ...): in a shared library every call to them is
# then an interposable call through the PLT, never inlined (38 calls per quadrotor tick).
# Hidden, they inline. The math headers come first so libm's functions stay default.
_HIDDEN = ("#include <math.h>\n#include <stdint.h>\n#include <string.h>\n"
           "#pragma GCC visibility push(hidden)\n", "#pragma GCC visibility pop\n")
# The tick is one long block of dependent arithmetic: GCC's scheduling before register
# allocation (off by default on x86) overlaps its chains, 10-15 % faster measured; it reorders
# instructions, never what they compute.
_SCHEDULED = ("#if defined(__GNUC__) && !defined(__clang__)\n"
              "__attribute__((optimize(\"schedule-insns\", \"sched-pressure\")))\n#endif\n")
_BUFFERS = ("x", "x_next", "u", "u_applied", "w", "p", "y", "held", "fresh")


_RT_FIELDS: list[tuple[str, type[ctypes._SimpleCData[Any]]]] = [
    *[(name, ctypes.c_void_p) for name in _BUFFERS],
    ("n", ctypes.c_int64), ("t0", ctypes.c_double), ("seed", ctypes.c_int64),
    ("noise_on", ctypes.c_int64), ("err_what", ctypes.c_int64), ("err_index", ctypes.c_int64)]


class RtState(ctypes.Structure):
    """The ctypes mirror of `manta_rt` (csrc/manta_runtime.c): pointers to the named buffers,
    the tick counter, t0, the seed, the noise switch and the last refusal."""

    _fields_ = _RT_FIELDS


#: what `err_what` names after a refused tick
ERR_WHAT = {1: "state", 2: "outputs", 3: "inputs"}


class CTick:
    """A loaded C runtime of one tick: `step(addr)`, `run(addr, k, X, Y, U, F)`,
    `eval(addr)`."""

    def __init__(self, lib: ctypes.CDLL) -> None:
        self.lib = lib
        lib.manta_rt_struct_size.restype = ctypes.c_int64
        if lib.manta_rt_struct_size() != ctypes.sizeof(RtState):
            raise OSError("manta_rt and its ctypes mirror disagree in size")
        self.step = lib.manta_rt_step
        self.step.argtypes, self.step.restype = [ctypes.c_void_p], ctypes.c_int
        self.run = lib.manta_rt_run
        self.run.argtypes = [ctypes.c_void_p, ctypes.c_int64, ctypes.c_void_p, ctypes.c_void_p,
                             ctypes.c_void_p, ctypes.c_void_p]
        self.run.restype = ctypes.c_int64
        self.eval = lib.manta_rt_eval
        self.eval.argtypes, self.eval.restype = [ctypes.c_void_p], None


def _hex(v: float) -> str:
    return float(v).hex()


def _c_doubles(name: str, values: Any) -> str:
    vals = [_hex(v) for v in np.asarray(values, dtype=float).reshape(-1)] or ["0.0"]
    return f"static const double {name}[{len(vals)}] = {{{', '.join(vals)}}};\n"


def _indexed_runs(layout: Layout, rates: list[float]) -> list[tuple[int, int, int]]:
    """`layout.rate_runs()` with each rate as its index in `rates` (-1: every tick)."""
    return [(first, count, rates.index(r) if r > 0 else -1)
            for first, count, r in layout.rate_runs()]


def _c_runs(name: str, runs: list[tuple[int, int, int]]) -> str:
    rows = ", ".join(f"{{{a}, {b}, {c}}}" for a, b, c in runs) or "{0, 0, -1}"
    return (f"#define RT_N_{name[3:]} {len(runs)}\n"
            f"static const int {name}[{max(len(runs), 1)}][3] = {{{rows}}};\n")


def model_table(tick: Tick, fn: ca.Function, sigma: np.ndarray,
                w_rate: np.ndarray | None = None) -> str:
    """The RT_* constants of `tick` with the noise channels' per-tick `sigma` and the rates
    of the ticks that read each channel (`w_rate`, manta.stepping.noise.noise_rates; None or
    0: every tick), which csrc/manta_runtime.c reads."""
    s = tick.sizes
    u_rate, y_rate = tick.inputs.component_rates(), tick.output.component_rates()
    w_rate = np.zeros(s["w"]) if w_rate is None else np.asarray(w_rate, dtype=float)
    rates = sorted({float(r) for r in (*u_rate, *y_rate, *w_rate) if r > 0})
    slot_ix = [-1 if sl.rate is None else rates.index(float(sl.rate))
               for sl in tick.output.slots]
    w_ix = [rates.index(float(r)) if r > 0 else -1 for r in w_rate]
    defs = {"RT_NX": s["x"], "RT_NU": s["u"], "RT_NW": s["w"], "RT_NP": s["p"], "RT_NY": s["y"],
            "RT_DT": _hex(tick.dt), "RT_SZ_ARG": fn.sz_arg(), "RT_SZ_RES": fn.sz_res(),
            "RT_SZ_IW": fn.sz_iw(), "RT_SZ_W": fn.sz_w(),
            "RT_N_RATED_INPUTS": int(np.any(u_rate > 0)),
            "RT_N_RATED_OUTPUTS": int(np.any(y_rate > 0)),
            "RT_N_OUT_SLOTS": len(slot_ix), "RT_N_RATES": len(rates),
            "RT_N_RATED_NOISE": int(any(i >= 0 for i in w_ix))}
    slot_rows = ", ".join(map(str, slot_ix)) or "-1"
    w_rows = ", ".join(map(str, w_ix)) or "-1"
    return ("/* manta C runtime: the model table (generated) */\n"
            + "".join(f"#define {k} {v}\n" for k, v in defs.items())
            + _c_doubles("RT_RATES", rates) + _c_doubles("RT_SIGMA", sigma)
            + _c_runs("RT_U_RUNS", _indexed_runs(tick.inputs, rates))
            + _c_runs("RT_Y_RUNS", _indexed_runs(tick.output, rates))
            + f"static const int RT_Y_SLOT_RATE_INDEX[{max(len(slot_ix), 1)}] = {{{slot_rows}}};\n"
            + f"static const int RT_W_RATE_INDEX[{max(len(w_ix), 1)}] = {{{w_rows}}};\n")


# casadi's generated C of a function without calls: one body of `aNN=...;` lines reading
# `arg[i]? arg[i][j] : 0` and writing `if (res[i]!=0) res[i][j]=...;`
_BODY = re.compile(r"static int casadi_f0\(.*?\) \{\n(.*?)\n  return 0;\n\}", re.S)
_ARG = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_RES = re.compile(r"if \(res\[(\d+)\]!=0\) res\[\1\]\[(\d+)\]=")
_PLAIN = re.compile(r"^  (casadi_real [a\d, ]+|(a\d+|R\d\[\d+\])=[^;{}]*);$")


_STORE = re.compile(r"^  (R\d\[\d+\])=(.*);$")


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
    return (f"#define RT_TICK_BODY 1\n{_SCHEDULED}static inline double {name}({ins}, "
            f"double *restrict R0, double *restrict R1) {{\n  double chk = 0.0;\n"
            + "\n".join(lines) + "\n  return chk;\n}\n")


def _tick_c(tick: Tick, fn: ca.Function) -> str:
    """casadi's C of the renamed step, cached by the graph's hash (generating it takes
    seconds for a large tick)."""
    path = cache_dir() / f"rt_tick_{tick.graph_hash()}.c"
    if path.exists():
        return path.read_text()
    src = generate_c(fn, "rt_tick_step")
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(src)
    tmp.replace(path)
    return src


def source(tick: Tick, *, sigma: np.ndarray, w_rate: np.ndarray | None = None) -> str:
    """The whole C runtime of `tick`, one compilation unit."""
    fn = renamed(tick.step, "rt_tick_step")
    casadi_c = _tick_c(tick, fn)
    return "\n".join([model_table(tick, fn, sigma, w_rate), _HIDDEN[0] + casadi_c + _HIDDEN[1],
                      tick_body(casadi_c) or "",
                      (_CSRC / "manta_rng.h").read_text(),
                      (_CSRC / "manta_schedule.h").read_text(),
                      (_CSRC / "manta_runtime.c").read_text()])


@functools.lru_cache(maxsize=64)
def _load(so: str) -> CTick:
    return CTick(ctypes.CDLL(so))


def build(tick: Tick, *, sigma: np.ndarray, w_rate: np.ndarray | None = None) -> CTick | None:
    """The compiled C runtime of `tick` (noise channels scaled by `sigma`, channel j drawn only
    for the ticks of rate `w_rate[j]` where that is > 0), or None (with compile_shared's
    warning) where there is no C compiler or the build fails."""
    if compiler() is None:
        return None
    so = compile_shared(source(tick, sigma=sigma, w_rate=w_rate), "manta_rt", flags=_FLAGS)
    if so is None:
        return None
    try:
        return _load(str(so))
    except OSError as e:   # a library that does not load, or whose state layout disagrees
        warnings.warn(f"manta: the C runtime did not load ({e}); using the casadi VM",
                      RuntimeWarning, stacklevel=2)
        return None


@functools.lru_cache(maxsize=1)
def fastcall() -> Any:
    """The `_manta_fastcall` extension (csrc/manta_fastcall.c: a step, the outputs dict and
    scalar inputs in tens of nanoseconds instead of a ctypes call's tenths of a microsecond),
    built once per Python and numpy; None where Python's headers or a compiler are missing or
    the build fails (the runtime then calls its C through ctypes)."""
    return python_extension("_manta_fastcall", _CSRC / "manta_fastcall.c", fallback="ctypes")


class CKernel(NoiseFill):
    """One copy's buffers for the C runtime, as the `manta.runtime.kernel.Kernel` protocol
    names them (t, x, u = the applied inputs, w, p; x_next, y, check), plus the user's inputs
    `user`, the published outputs `held` and the per-slot fresh mask, all bound into one
    `RtState`; with `fast`, the `_manta_fastcall` stepper over them where it builds."""

    def __init__(self, ctick: CTick, tick: Tick, *, fast: bool = True) -> None:
        s = tick.sizes
        self.ctick = ctick
        self.t, self.check = np.zeros(1), np.zeros(1)
        self.x, self.x_next = np.zeros(s["x"]), np.zeros(s["x"])
        self.user, self.u = np.zeros(s["u"]), np.zeros(s["u"])
        self.w, self.p = np.zeros(s["w"]), np.zeros(s["p"])
        self.y, self.held = np.zeros(s["y"]), np.zeros(s["y"])
        self.fresh = np.ones(len(tick.output.slots), dtype=np.uint8)
        arrays = (self.x, self.x_next, self.user, self.u, self.w, self.p, self.y, self.held,
                  self.fresh)
        self.state = RtState(*[a.ctypes.data for a in arrays])
        self.addr = ctypes.addressof(self.state)
        ext = fastcall() if fast else None
        #: the `_manta_fastcall.Stepper` over this state (None: call the C through ctypes)
        self.stepper = None if ext is None else ext.Stepper(
            ctypes.cast(ctick.step, ctypes.c_void_p).value, self.addr, self.held,
            tuple(sl.name for sl in tick.output.slots),
            tuple(sl.offset for sl in tick.output.slots),
            tuple(sl.size for sl in tick.output.slots), self.user,
            {sl.name: sl.offset for sl in tick.inputs.slots if sl.size == 1},
            ctypes.cast(ctick.run, ctypes.c_void_p).value, (s["x"], s["y"], s["u"]))
        self.evaluate: Callable[[], None] = self.__call__

    def __call__(self) -> None:
        """The bare tick on the buffers (no schedule, no noise, no commit)."""
        self.ctick.eval(self.addr)
        self.check[0] = self.x_next.sum() + self.y.sum() + self.u.sum()

    def commit(self, ok: Any) -> None:
        self.x[:] = self.x_next


__getattr__ = deprecated.module_getattr(__name__)  # component_rates: manta._deprecated.NAMES
