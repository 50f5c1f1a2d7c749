"""The backends of a tick, and evaluating casadi Functions fast on them.

`BACKENDS` is the one registry of backend names: each entry a `Backend` that declares what it
can run (one copy, N copies, any casadi Function) and whether it needs a C compiler; `resolve`
turns a name given by a user (Sim, BatchSim, the EKF, the CLIs' `--backend`) into the backend
to build, refusing an unknown one with the known names. `manta.runtime.factory.step_engine` builds
the executor of a tick from it.

`Evaluator(fn)` binds numpy arrays to the function's inputs and outputs once (casadi's
`Function.buffer()`), so a call is one C++ evaluation with no conversions. `compiled(fn)`
generates C from a function, builds it with the system C compiler, caches the shared library by
the hash of its source and loads it with `casadi.external`; with no compiler it warns and
returns the function itself (the VM), so nothing else degrades.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.machinery
import json
import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import threading
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, Iterator

import casadi as ca
import numpy as np

# generating C is the build's (c_build.py runs alone in a background build, so it holds them)
# (re-exported: fmu/, the batch kernel and the EKF's kernels name generate_c and renamed here)
from . import c_build
from .c_build import compile_to
from .c_build import generate_c as generate_c
from .c_build import renamed as renamed


class Evaluator:
    """A casadi Function with numpy arrays bound to its inputs (`.args`) and outputs (`.res`).

    Matrices are bound as C-order arrays of shape (ncol, nrow): casadi reads them column-major.
    `evaluate` is the bare buffer call (what `__call__` does, one Python frame less: a step
    kernel's hot path).
    """

    def __init__(self, fn: ca.Function) -> None:
        self.fn = fn
        self.args = [_alloc(fn.size_in(i)) for i in range(fn.n_in())]
        self.res = [_alloc(fn.size_out(i)) for i in range(fn.n_out())]
        self._buf, self.evaluate = fn.buffer()
        for i, a in enumerate(self.args):
            # numpy's stubs declare ndarray.__buffer__ only from Python 3.12 on (3.11 here)
            self._buf.set_arg(i, memoryview(a))   # type: ignore[arg-type]
        for i, r in enumerate(self.res):
            self._buf.set_res(i, memoryview(r))   # type: ignore[arg-type]

    def bind_arg(self, i: int, array: np.ndarray) -> None:
        """Make `array` (float64, C-contiguous, the argument's size) input i's buffer, so
        several evaluators can share one owner's arrays without copies."""
        if array.dtype != np.float64 or not array.flags.c_contiguous or \
                array.size != self.args[i].size:
            raise ValueError(f"Evaluator.bind_arg({i}): needs a C-contiguous float64 array of "
                             f"{self.args[i].size} numbers, got {array.dtype} {array.shape}")
        self.args[i] = array
        self._buf.set_arg(i, memoryview(array))   # type: ignore[arg-type]  # as in __init__

    def __call__(self) -> None:
        self.evaluate()


def _alloc(shape: tuple[int, int]) -> np.ndarray:
    rows, cols = shape
    return np.zeros(rows) if cols == 1 else np.zeros((cols, rows))


def cache_dir() -> Path:
    d = Path(os.environ.get("MANTA_CACHE", Path.home() / ".cache" / "manta"))
    d.mkdir(parents=True, exist_ok=True)
    return d


def compiler() -> str | None:
    """The host C compiler, by one rule for Sim's backends, the batch kernel and `fmu`: a set
    $CC is the user's choice and is used as given (a name on PATH or a path), never silently
    replaced by another compiler; without $CC, `cc` or `gcc` on PATH. None when there is none:
    `no_compiler_reason()` then says why."""
    cc = os.environ.get("CC")
    if cc:
        return shutil.which(cc)
    return shutil.which("cc") or shutil.which("gcc")


@functools.lru_cache(maxsize=8)
def compiler_identity(cc: str) -> str:
    """The compiler's path and its `--version` banner: what a cached library is keyed by."""
    try:
        banner = subprocess.run([cc, "--version"], capture_output=True, text=True,
                                timeout=30).stdout.split("\n", 1)[0]
    except (OSError, subprocess.SubprocessError):
        banner = ""
    return f"{cc}\n{banner}"


def no_compiler_reason() -> str:
    """Why `compiler()` found none, and the fix (for warnings and errors)."""
    cc = os.environ.get("CC")
    if cc:
        return (f"cannot run the C compiler CC={cc!r}: no such executable; point CC at one or "
                f"unset it to use cc/gcc from PATH")
    return "no C compiler found (no cc or gcc on PATH): install gcc or set CC"


def library_path(src: str, name: str, flags: tuple[str, ...], cc: str) -> Path:
    """Where `compile_shared` caches the library of `src` built by `cc` with `flags`: the
    compiler is part of the key, so after CC changes nothing the old one built is reused."""
    digest = hashlib.sha256("\0".join((src, " ".join(flags), compiler_identity(cc))).encode()
                            ).hexdigest()[:20]
    return cache_dir() / f"{name}_{digest}.so"


#: a build that has run this long (s) prints a line to stderr, and another when it is done
BUILD_NOTICE_S = 1.0


@contextlib.contextmanager
def building(what: str, *, cached: bool = True) -> Iterator[None]:
    """Around a build the user waits for: after BUILD_NOTICE_S a line `manta: building
    <what> ...` on stderr, and `manta: built <what> in N s` when it is done (nothing for a
    build that is quicker). `cached`: what is built is cached (the line says so)."""
    start = time.perf_counter()
    shown = threading.Event()
    why = " (the first time only: it is cached)" if cached else ""

    def notice() -> None:
        shown.set()
        print(f"manta: building {what}{why} ...", file=sys.stderr, flush=True)
    timer = threading.Timer(BUILD_NOTICE_S, notice)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
        if shown.is_set():
            print(f"manta: built {what} in {time.perf_counter() - start:.1f} s",
                  file=sys.stderr, flush=True)


def compile_failed(name: str, cmd: list[str], status: int, stderr: str, fallback: str) -> None:
    """The warning of a failed build: the command, its status and what it said."""
    said = stderr.strip()[:400] or "it printed nothing"
    warnings.warn(f"manta: compiling {name} failed: `{' '.join(cmd[:2])} ...` exited with "
                  f"status {status} ({said}); using {fallback}", RuntimeWarning, stacklevel=4)


def compile_shared(src: str, name: str, *,
                   flags: tuple[str, ...] = ("-O2", "-ffp-contract=off"),
                   fallback: str = "the casadi VM") -> Path | None:
    """Build `src` into a cached shared library; None (with a warning) if that fails."""
    cc = compiler()
    if cc is None:
        warnings.warn(f"manta: {no_compiler_reason()}; using {fallback}", RuntimeWarning,
                      stacklevel=3)
        return None
    so = library_path(src, name, flags, cc)
    if so.exists():
        return so
    with building(name):
        status, stderr = compile_to(src, so, [cc, *flags])
    if status != 0:
        compile_failed(name, [cc, *flags], status, stderr, fallback)
        return None
    return so


def spawn_build(job: dict[str, Any]) -> subprocess.Popen[bytes]:
    """`job` (`c_build.run_job`'s) run by a detached process: its own session (a Ctrl-C of the
    user's script does not stop it), alive after this Python exits, writing each library
    with an atomic rename. The job travels as a JSON file of the cache folder."""
    fd, path = tempfile.mkstemp(prefix="manta_job_", suffix=".json", dir=cache_dir())
    with os.fdopen(fd, "w") as f:
        json.dump(job, f)
    return subprocess.Popen([sys.executable, "-P", c_build.__file__, path],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


#: headers an extension's source may include by name; spliced in, so the cache key covers them
_SHARED_HEADERS = (Path(__file__).resolve().parent / "csrc" / "manta_py_inputs.h",)


def _spliced(src: str) -> str:
    """`src` with each `#include "<shared header>"` replaced by that header's text."""
    for header in _SHARED_HEADERS:
        src = src.replace(f'#include "{header.name}"', header.read_text())
    return src


def extension_job(module: str, source: Path) -> tuple[str | None, Path, tuple[str, ...]]:
    """What building the CPython extension `module` takes: (its source, None where Python's
    headers or a compiler are missing; the library `compile_shared` caches it as; the flags)."""
    include = Path(sysconfig.get_paths()["include"])
    flags = ("-O2", f"-I{include}", f"-I{np.get_include()}",
             f"-DMANTA_NUMPY_BUILT_WITH=\"{np.__version__}\"")
    cc = compiler()
    if cc is None or not (include / "Python.h").is_file():
        return None, cache_dir() / f"{module.lstrip('_')}_unbuildable.so", flags
    src = _spliced(source.read_text())
    return src, library_path(src, module.lstrip("_"), flags, cc), flags


@functools.lru_cache(maxsize=8)
def python_extension(module: str, source: Path, *, fallback: str) -> ModuleType | None:
    """The CPython extension `module` (its one C file `source`, `PyInit_<module>`), built once
    per Python and numpy version and cached like every build; None where Python's headers or
    a compiler are missing or the build fails (compile_shared's warning names `fallback`, what
    the caller does instead)."""
    src, _, flags = extension_job(module, source)
    if src is None:
        return None
    so = compile_shared(src, module.lstrip("_"), flags=flags, fallback=fallback)
    if so is None:
        return None
    loader = importlib.machinery.ExtensionFileLoader(module, str(so))
    spec = importlib.util.spec_from_file_location(module, str(so), loader=loader)
    if spec is None:
        return None
    ext = importlib.util.module_from_spec(spec)
    loader.exec_module(ext)
    return ext


def compiled(fn: ca.Function, *, key: str | None = None) -> ca.Function:
    """`fn` as generated, compiled C (cached by source hash), or `fn` itself without a compiler.

    With `key` (a hash of the graph, e.g. `Tick.graph_hash()`), a library already built for
    that key is loaded without generating the C again (seconds for a large tick)."""
    name = fn.name()
    cc = compiler()
    keyed = None
    if key and cc is not None:
        by = hashlib.sha256(compiler_identity(cc).encode()).hexdigest()[:8]
        keyed = cache_dir() / f"{name}_g{key}_{by}.so"
        if keyed.exists():
            return ca.external(name, str(keyed))
    so = compile_shared(generate_c(fn, name), name)
    if so is None:
        return fn
    if keyed is not None:
        tmp = keyed.with_suffix(f".{os.getpid()}.tmp")
        shutil.copyfile(so, tmp)
        os.replace(tmp, keyed)   # atomic, as in compile_shared
    return ca.external(name, str(so))


@dataclass(frozen=True)
class Backend:
    """One backend of the registry and what it declares it can run: `one_copy` (Sim, the EKF's
    kernels, Sim.run's rollout), `batch` (BatchSim's N copies), `functions` (any casadi
    Function, not only the tick's step), `compiles` (generates C: needs a C compiler, and
    without one or where the build fails runs as `fallback`, with a warning)."""

    name: str
    summary: str
    one_copy: bool
    batch: bool
    functions: bool
    compiles: bool
    fallback: str | None = None


#: every backend name, in the order the messages and `--backend` list them
BACKENDS: dict[str, Backend] = {b.name: b for b in (
    Backend("auto", "generated C where a compiler exists, else the VM", one_copy=True,
            batch=True, functions=True, compiles=False),
    Backend("vm", "casadi's virtual machine, no compiler needed", one_copy=True, batch=True,
            functions=True, compiles=False),
    Backend("c", "generated C, needs a C compiler", one_copy=True, batch=True, functions=True,
            compiles=True, fallback="vm"),
    Backend("simd", "one vectorised C loop over the copies, N copies only, needs a C compiler",
            one_copy=False, batch=True, functions=False, compiles=True, fallback="c"),
)}


def choices(*, batch: bool = False, functions: bool = False) -> tuple[str, ...]:
    """The backend names that run one copy (default), N copies (`batch`) or any casadi Function
    (`functions`), in registry order: what `--backend` offers and the messages list."""
    return tuple(b.name for b in BACKENDS.values()
                 if (b.batch if batch else b.one_copy) and (b.functions or not functions))


def default_backend() -> str:
    """What backend="auto" means for one copy: $MANTA_BACKEND if set ("vm" or "c"), else
    generated C where a C compiler exists, else the VM. (For N copies "auto" is "simd", which
    falls back to "c", then "vm": `resolve(..., batch=True)`.)"""
    env = os.environ.get("MANTA_BACKEND", "").strip()
    if env:
        if env not in ("vm", "c"):
            raise ValueError(f"MANTA_BACKEND={env!r}: choose 'vm' or 'c' (or unset it)")
        return env
    return "c" if compiler() is not None else "vm"


def resolve(backend: str, *, who: str = "Sim", batch: bool = False,
            functions: bool = False) -> str:
    """`backend` with "auto" resolved (one copy: `default_backend`; N copies: "simd"); an
    unknown name, or one that cannot run what `who` runs, is refused with the names that can."""
    entry = BACKENDS.get(backend) if isinstance(backend, str) else None
    known = choices(batch=batch, functions=functions)
    if entry is None or entry.name not in known:
        listed = [f"{n!r} ({BACKENDS[n].summary})" for n in known]
        raise ValueError(f"{who}: unknown backend {backend!r}; choose "
                         f"{', '.join(listed[:-1])} or {listed[-1]}")
    if entry.name != "auto":
        return entry.name
    return "simd" if batch and not functions else default_backend()


def select(fn: ca.Function, backend: str, *, key: str | None = None) -> ca.Function:
    """`fn` on `backend` ("vm", "c" or "auto"); C falls back to the VM (with a warning)
    without a compiler."""
    backend = resolve(backend, functions=True)
    if backend == "vm":
        return fn
    if compiler() is None:
        warnings.warn(f"manta: {no_compiler_reason()}; using the casadi VM", RuntimeWarning,
                      stacklevel=3)
        return fn
    return compiled(fn, key=key)


def checked_step(step: ca.Function) -> ca.Function:
    """The tick's step plus one scalar, `check`, that is finite iff the new state, the outputs
    and the applied inputs are (the runtime's finite check, one number to test per step)."""
    sx = [ca.SX.sym(step.name_in(i), step.size_in(i)) for i in range(step.n_in())]
    x_next, y = step(*sx)
    check = ca.sum1(x_next) + (ca.sum1(y) if y.numel() else 0) + \
        (ca.sum1(sx[2]) if sx[2].numel() else 0)
    return ca.Function("sim_step", sx, [x_next, y, check], {"cse": True})
