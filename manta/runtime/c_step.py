"""The runtime's step rules as generated C: one C call per Python step (`Sim.step`,
`Sim.advance`) and a C loop for `Sim.run`.

`build(tick, sigma=..., w_rate=...)` writes one C file per tick (`c_build.assemble`): a model
table (sizes, dt, the distinct rates, the runs of input and output components of one rate, the
noise sigmas and the rate each noise channel is read at), casadi's C of the tick's step (where
it is straight-line code, only its helpers and the same lines as one inlinable function,
`tick_body`), manta's noise generator (`csrc/manta_rng.h`), the rate schedule
(`csrc/manta_schedule.h`) and the model-independent rules (`csrc/manta_runtime.c`). It is
compiled once and cached under a hash of what it is made from (`library`), so a cached runtime
is loaded without generating its C. `start_build` is the same build in a detached process
(`Sim(world)` on a cold cache steps on casadi's VM meanwhile, `manta.runtime.factory.first_engine`).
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
import hashlib
import os
import subprocess
import time
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import casadi as ca
import numpy as np

from .. import _deprecated as deprecated
from . import c_build, rng
from .backend import (building, cache_dir, compile_failed, compiler, compiler_identity,
                      extension_job, generate_c, python_extension, renamed, spawn_build)
from .c_build import tick_body
from .kernel import NoiseFill

if TYPE_CHECKING:  # pragma: no cover
    from ..trace.layout import Layout
    from ..trace.tick import Tick

_CSRC = Path(__file__).resolve().parent / "csrc"
# no FMA contraction, so the arithmetic rounds like the reference's (-march=native measured no
# faster for one copy's tick; -O3's vectorisation pairs independent operations of the tick, each
# lane rounding as the scalar would: 4-6 % faster)
_FLAGS = ("-O3", "-ffp-contract=off", "-fno-math-errno")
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


def model_table(tick: Tick, sigma: np.ndarray, w_rate: np.ndarray | None = None) -> str:
    """The RT_* constants of `tick` with the noise channels' per-tick `sigma` and the rates
    of the ticks that read each channel (`w_rate`, manta.stepping.noise.noise_rates; None or
    0: every tick), which csrc/manta_runtime.c reads; all but the work sizes of casadi's call
    (`c_build.work_sizes`, from the step itself)."""
    s = tick.sizes
    u_rate, y_rate = tick.inputs.component_rates(), tick.output.component_rates()
    w_rate = np.zeros(s["w"]) if w_rate is None else np.asarray(w_rate, dtype=float)
    rates = sorted({float(r) for r in (*u_rate, *y_rate, *w_rate) if r > 0})
    slot_ix = [-1 if sl.rate is None else rates.index(float(sl.rate))
               for sl in tick.output.slots]
    w_ix = [rates.index(float(r)) if r > 0 else -1 for r in w_rate]
    defs = {"RT_NX": s["x"], "RT_NU": s["u"], "RT_NW": s["w"], "RT_NP": s["p"], "RT_NY": s["y"],
            "RT_DT": _hex(tick.dt),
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


_RUNTIME_C = ("manta_rng.h", "manta_schedule.h", "manta_runtime.c")


def _csrc() -> list[str]:
    return [(_CSRC / name).read_text() for name in _RUNTIME_C]


def source(tick: Tick, *, sigma: np.ndarray, w_rate: np.ndarray | None = None) -> str:
    """The whole C runtime of `tick`, one compilation unit (`c_build.assemble`)."""
    fn = renamed(tick.step, "rt_tick_step")
    casadi_c = generate_c(fn, "rt_tick_step")
    return c_build.assemble(model_table(tick, sigma, w_rate) + c_build.work_sizes(fn), casadi_c,
                            tick_body(casadi_c), _csrc())


def library(tick: Tick, *, sigma: np.ndarray, w_rate: np.ndarray | None = None) -> Path | None:
    """Where the compiled C runtime of `tick` is cached (None without a compiler). The name is
    a hash of everything its C is made from, so a library is found without generating its
    C: the step's graph (`Tick.graph_hash`: every constant, parameter default and structure of
    the model), the model table (sizes, dt, rates, noise sigmas), the runtime's C files, the
    generator's code (this module, c_build.py, casadi's version, the `tick_body` in use), the
    flags and the compiler's identity. A changed model is a new name, never a stale build."""
    cc = compiler()
    if cc is None:
        return None
    body = tick_body.__code__
    h = hashlib.sha256()
    for part in (tick.graph_hash(), model_table(tick, sigma, w_rate), *_csrc(),
                 Path(__file__).read_text(), Path(c_build.__file__).read_text(), ca.__version__,
                 f"{tick_body.__module__}.{tick_body.__qualname__}", body.co_code.hex(),
                 " ".join(_FLAGS),
                 compiler_identity(cc)):
        h.update(part.encode())
        h.update(b"\0")
    return cache_dir() / f"manta_rt_{h.hexdigest()[:24]}.so"


@functools.lru_cache(maxsize=64)
def _load(so: str) -> CTick:
    return CTick(ctypes.CDLL(so))


def _loaded(so: Path) -> CTick | None:
    try:
        return _load(str(so))
    except OSError as e:   # a library that does not load, or whose state layout disagrees
        warnings.warn(f"manta: the C runtime did not load ({e}); using the casadi VM",
                      RuntimeWarning, stacklevel=3)
        return None


def build(tick: Tick, *, sigma: np.ndarray, w_rate: np.ndarray | None = None) -> CTick | None:
    """The compiled C runtime of `tick` (noise channels scaled by `sigma`, channel j drawn only
    for the ticks of rate `w_rate[j]` where that is > 0), built here and now where it is not
    cached (`backend.building` prints a line when that takes over a second), or None (with a
    warning) where there is no C compiler or the build fails."""
    so = library(tick, sigma=sigma, w_rate=w_rate)
    if so is None:
        return None
    if not so.exists():
        cc = str(compiler())
        with building(f"the C runtime of the tick ({_describe(tick)})"):
            rc, err = c_build.compile_to(source(tick, sigma=sigma, w_rate=w_rate), so,
                                         [cc, *_FLAGS])
        if rc:
            compile_failed("the C runtime", [cc, *_FLAGS], rc, err, "the casadi VM")
            return None
    return _loaded(so)


def _describe(tick: Tick) -> str:
    s = tick.sizes
    return f"{s['x']} states, {s['y']} outputs, gcc {' '.join(_FLAGS[:1])}"


#: a build lock older than this (s) is a crashed builder's: it is taken over
_STALE_LOCK_S = 900.0


class PendingBuild:
    """The C runtime of a tick being built by a detached process (`start_build`): `done()`
    without waiting, `result(timeout)` the loaded runtime (None, with a warning, where the
    build failed). The process goes on when its parent exits, and what it builds is cached
    for the next `Sim(world)`. One build per library: its lock file (`<library>.lock`, made
    exclusively, removed by the builder when it ends) makes every other Sim of the same tick,
    in this process or another, wait for that build (`proc` None) instead of starting its own."""

    def __init__(self, so: Path, proc: subprocess.Popen[bytes] | None = None) -> None:
        self.so, self.proc = so, proc
        self.lock, self.log = so.with_suffix(".lock"), so.with_suffix(".log")

    def done(self) -> bool:
        if self.so.exists():
            return True
        if self.proc is not None:
            return self.proc.poll() is not None
        try:   # another process's build: over when its lock is gone (or stale: it crashed)
            return time.time() - self.lock.stat().st_mtime >= _STALE_LOCK_S
        except FileNotFoundError:
            return True

    def result(self, timeout: float | None = None) -> CTick | None:
        """The built runtime, waiting up to `timeout` s (None: until it is built); raises
        subprocess.TimeoutExpired after `timeout`."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self.done():
            if deadline is not None and time.monotonic() >= deadline:
                raise subprocess.TimeoutExpired("the C runtime's background build", timeout or 0)
            time.sleep(0.02)
        if self.so.exists():
            return _loaded(self.so)
        said = self.log.read_text().strip() if self.log.exists() else "it wrote no log"
        warnings.warn(f"manta: the background build of the C runtime failed ({said[:600]}); "
                      f"staying on the casadi VM", RuntimeWarning, stacklevel=3)
        return None


def _take_lock(lock: Path) -> bool:
    """Make `lock` exclusively (True), or find another builder's (False); a stale one (its
    builder crashed) is taken over."""
    for _ in range(2):
        try:
            os.close(os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            return True
        except FileExistsError:
            try:
                if time.time() - lock.stat().st_mtime < _STALE_LOCK_S:
                    return False
                lock.unlink()
            except FileNotFoundError:
                pass
    return False


def start_build(tick: Tick, *, sigma: np.ndarray, w_rate: np.ndarray | None = None
                ) -> CTick | PendingBuild | None:
    """The C runtime of `tick` if it is cached (loaded at once), else a `PendingBuild`: a
    detached process (`c_build.py`) that generates its C, compiles it with the
    `_manta_fastcall` extension and the noise generator's library (those not built yet) and
    caches them (or the build already under way for the same library). None without a C
    compiler. Only the cache key and the serialisation of the step are computed here."""
    so = library(tick, sigma=sigma, w_rate=w_rate)
    if so is None:
        return None
    if so.exists():
        return _loaded(so)
    pending = PendingBuild(so)
    if not _take_lock(pending.lock):
        return pending
    pending.log.unlink(missing_ok=True)
    cc = str(compiler())
    libraries = [job for job in [rng.fill_job()] if job and not Path(job["so"]).exists()]
    src, ext, flags = extension_job("_manta_fastcall", _CSRC / "manta_fastcall.c")
    if src is not None and not ext.exists():
        libraries.append({"src": src, "so": str(ext), "cmd": [cc, *flags]})
    pending.proc = spawn_build({
        "libraries": libraries, "log": str(pending.log), "lock": str(pending.lock),
        "tick": {"step": tick.serialized_step(), "table": model_table(tick, sigma, w_rate),
                 "csrc": _csrc(), "so": str(so), "cmd": [cc, *_FLAGS]}})
    if libraries and Path(libraries[0]["so"]).name.startswith("manta_rng_"):
        rng.building(pending.proc)   # the VM's noise: numpy's, the same bits, until it is built
    return pending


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

    def __init__(self, ctick: CTick, tick: Tick, *, fast: bool = True,
                 buffers: dict[str, np.ndarray] | None = None) -> None:
        s = tick.sizes
        self.ctick = ctick
        self.t, self.check = np.zeros(1), np.zeros(1)
        # `buffers`: arrays to step in place of new ones (x, user, u, w, p, held: an engine's
        # whose views a user may hold, `factory.swap_in`), each float64, C-contiguous, its size
        own = {k: np.zeros(s[size]) for k, size in (("x", "x"), ("user", "u"), ("u", "u"),
                                                    ("w", "w"), ("p", "p"), ("held", "y"))}
        for k, a in (buffers or {}).items():
            if a.dtype != np.float64 or not a.flags.c_contiguous or a.shape != own[k].shape:
                raise ValueError(f"CKernel: buffer {k!r} must be C-contiguous float64 of shape "
                                 f"{own[k].shape}, got {a.dtype} {a.shape}")
            own[k] = a
        self.x, self.x_next = own["x"], np.zeros(s["x"])
        self.user, self.u = own["user"], own["u"]
        self.w, self.p = own["w"], own["p"]
        self.y, self.held = np.zeros(s["y"]), own["held"]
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
