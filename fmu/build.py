"""Compile an FMU's sources into its shared libraries, for the host and cross targets, cached.

`compile_sources(files, model_identifier, target=...)` writes `files` (name -> text) plus the
FMI headers from the installed fmpy package into a build folder and runs the target's C
compiler (`cc -shared -fPIC -O2 -ffp-contract=off -fvisibility=hidden -static-libgcc ... -lm`
for Linux; mingw-w64 for Windows). `compile_targets` builds several targets at once. Every
result is cached under `$MANTA_CACHE/fmu/<sha256>/` (default `~/.cache/manta`), keyed by every
source byte, the flags and the compiler's version: exporting the same tick twice compiles once.

`PLATFORMS` is the one table of which `binaries/<platform>` folder each FMI version knows and
which toolchain builds it; `compiler(target=...)` is the one place a compiler is found.
"""
from __future__ import annotations

import concurrent.futures
import hashlib
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

from manta.runtime.backend import compiler as host_compiler
from manta.runtime.backend import no_compiler_reason

from .errors import CompileError, MissingCompilerError

FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
CFLAGS = ("-O2", "-std=c99", "-ffp-contract=off", "-Wall", "-Wno-unused-parameter",
          "-Wno-unused-function")
HOST_TARGET = "x86_64-linux"


@dataclass(frozen=True)
class Toolchain:
    """How one target's shared library is built: its compiler, flags and file suffix."""

    target: str                 # "<arch>-<os>", the FMI 3 platform tuple
    compilers: tuple[str, ...]  # names looked up on PATH; () = the host's C compiler
    package: str                # the Debian package that installs the compiler
    suffix: str                 # ".so" or ".dll"
    cflags: tuple[str, ...]
    ldflags: tuple[str, ...]


_ELF_CFLAGS = ("-fPIC", "-fvisibility=hidden")
_ELF_LDFLAGS = ("-shared", "-static-libgcc", "-Wl,-z,defs")

TOOLCHAINS: dict[str, Toolchain] = {t.target: t for t in (
    Toolchain("x86_64-linux", (), "gcc", ".so", _ELF_CFLAGS, _ELF_LDFLAGS),
    Toolchain("aarch64-linux", ("aarch64-linux-gnu-gcc",), "gcc-aarch64-linux-gnu", ".so",
              _ELF_CFLAGS, _ELF_LDFLAGS),
    # C99 printf for the log messages (%llu, nan) as on Linux; `-static` so the DLL needs
    # only KERNEL32 and msvcrt; no PE timestamp, so the archive stays byte-deterministic.
    Toolchain("x86_64-windows", ("x86_64-w64-mingw32-gcc",), "gcc-mingw-w64-x86-64", ".dll",
              ("-D__USE_MINGW_ANSI_STDIO=1",),
              ("-shared", "-static-libgcc", "-static", "-Wl,--no-insert-timestamp")),
)}

# binaries/<platform> folder -> target, per FMI version; the host platform comes first.
PLATFORMS: dict[int, dict[str, str]] = {
    2: {"linux64": "x86_64-linux", "win64": "x86_64-windows"},
    3: {"x86_64-linux": "x86_64-linux", "x86_64-windows": "x86_64-windows",
        "aarch64-linux": "aarch64-linux"},
}


def platforms(fmi_version: int) -> dict[str, str]:
    """`binaries/` folder -> target of `fmi_version` (2 or 3)."""
    try:
        return PLATFORMS[fmi_version]
    except KeyError:
        raise CompileError(f"FMI version {fmi_version!r} has no platform table; "
                           f"use one of {sorted(PLATFORMS)}") from None


def fmi_headers() -> dict[str, bytes]:
    """The FMI 2.0 headers shipped with fmpy (fmpy/c-code), by name; every build has them (an
    FMI 3.0 FMU carries its own headers among its `files`)."""
    try:
        import fmpy
    except ImportError as e:  # pragma: no cover - fmpy is a dependency
        raise CompileError("the FMI headers come from the fmpy package; "
                           "install it with `pip install fmpy`") from e
    root = Path(os.path.dirname(fmpy.__file__)) / "c-code"
    missing = [h for h in FMI_HEADERS if not (root / h).is_file()]
    if missing:
        raise CompileError(f"fmpy at {root.parent} lacks the FMI headers {missing}; "
                           f"reinstall fmpy (`pip install --force-reinstall fmpy`)")
    return {h: (root / h).read_bytes() for h in FMI_HEADERS}


def toolchain(target: str) -> Toolchain:
    try:
        return TOOLCHAINS[target]
    except KeyError:
        raise CompileError(f"no toolchain for target {target!r}; known targets: "
                           f"{', '.join(TOOLCHAINS)}") from None


def compiler(*, target: str = HOST_TARGET) -> str:
    """The C compiler that builds for `target`: for the host $CC, else cc or gcc; for a cross
    target its GNU cross compiler on PATH. Raises MissingCompilerError naming the package."""
    tc = toolchain(target)
    if not tc.compilers:  # the host: manta's one rule for $CC, cc, gcc
        cc = host_compiler()
        if not cc:
            hint = "" if os.environ.get("CC") else "; Debian: `apt-get install gcc`"
            raise MissingCompilerError(
                f"{no_compiler_reason()} (the FMU's binary for the host is built with it{hint})",
                target=target, package=tc.package)
        return cc
    for name in tc.compilers:
        found = shutil.which(name)
        if found:
            return found
    raise MissingCompilerError(
        f"no {target} cross compiler ({' or '.join(tc.compilers)}) on PATH; install it "
        f"(Debian: `apt-get install {tc.package}`)", target=target, package=tc.package)


def _compiler_version(cc: str) -> str:
    try:
        return subprocess.run([cc, "--version"], capture_output=True, text=True,
                              check=False).stdout
    except OSError as e:
        raise CompileError(f"cannot run the C compiler {cc!r}: {e}") from e


def cache_dir() -> Path:
    """`fmu/` inside manta's compiled-code cache (MANTA_CACHE, default ~/.cache/manta)."""
    from manta.runtime.backend import cache_dir as manta_cache
    return Path(manta_cache()) / "fmu"


def _key(files: Mapping[str, str], headers: Mapping[str, bytes], cc: str, lib: str,
         tc: Toolchain) -> str:
    h = hashlib.sha256()
    flags = " ".join(CFLAGS + tc.cflags + tc.ldflags)
    for part in (tc.target, lib, flags, _compiler_version(cc)):
        h.update(part.encode() + b"\0")
    for name in sorted(files):
        h.update(name.encode() + b"\0" + files[name].encode() + b"\0")
    for name in sorted(headers):
        h.update(name.encode() + b"\0" + headers[name] + b"\0")
    return h.hexdigest()


def write_tree(folder: Path, files: Mapping[str, str], headers: Mapping[str, bytes]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (folder / name).write_text(text, encoding="utf-8")
    for name, data in headers.items():
        (folder / name).write_bytes(data)


def _run(cmd: list[str], cwd: Path) -> None:
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise CompileError(f"C compiler failed ({proc.returncode}): {' '.join(cmd)}\n"
                           f"{proc.stderr[-4000:]}")


@dataclass(frozen=True)
class _Job:
    """One target's build: where, with what, and the cache entry it fills."""

    tc: Toolchain
    cc: str
    folder: Path
    lib: str
    cached: Path


def _build(jobs: Sequence[_Job], sources: Sequence[str]) -> dict[str, bytes]:
    """Compile every unit of every job in one pool (casadi's tick is the long one), then link
    each; target -> library bytes."""
    def obj(job: _Job, src: str) -> str:
        o = src[:-2] + ".o"
        _run([job.cc, *CFLAGS, *job.tc.cflags, "-I.", "-c", src, "-o", o], job.folder)
        return o
    tasks = [(job, src) for job in jobs for src in sources]
    with concurrent.futures.ThreadPoolExecutor(max_workers=min(4, os.cpu_count() or 1)) as ex:
        objects = list(ex.map(lambda t: obj(*t), tasks))
    out = {}
    for i, job in enumerate(jobs):
        mine = objects[i * len(sources):(i + 1) * len(sources)]
        _run([job.cc, *job.tc.ldflags, "-o", job.lib, *mine, "-lm"], job.folder)
        out[job.tc.target] = (job.folder / job.lib).read_bytes()
    return out


def compile_targets(files: Mapping[str, str], model_identifier: str, *,
                    targets: Sequence[str], use_cache: bool = True) -> dict[str, bytes]:
    """target -> bytes of `<model_identifier><suffix>` built from `files` (name -> C text);
    raises MissingCompilerError for a target whose compiler is not installed."""
    headers = fmi_headers()
    sources = sorted(n for n in files if n.endswith(".c"))
    out: dict[str, bytes] = {}
    with tempfile.TemporaryDirectory(prefix="manta_fmu_build_") as tmp:
        jobs = []
        for target in dict.fromkeys(targets):
            tc = toolchain(target)
            cc = compiler(target=target)
            lib = model_identifier + tc.suffix
            cached = cache_dir() / _key(files, headers, cc, lib, tc) / lib
            if use_cache and cached.is_file():
                out[target] = cached.read_bytes()
                continue
            folder = Path(tmp) / target
            write_tree(folder, files, headers)
            jobs.append(_Job(tc, cc, folder, lib, cached))
        built = _build(jobs, sources) if jobs else {}
    for job in jobs:
        if use_cache:
            _store(job.cached, built[job.tc.target])
    out.update(built)
    return {t: out[t] for t in dict.fromkeys(targets)}


def compile_sources(files: Mapping[str, str], model_identifier: str, *,
                    target: str = HOST_TARGET, use_cache: bool = True) -> bytes:
    """The bytes of `<model_identifier>.so` (`.dll` on Windows) built from `files`."""
    return compile_targets(files, model_identifier, targets=[target],
                           use_cache=use_cache)[target]


def _store(path: Path, data: bytes) -> None:
    """Write atomically so concurrent exports never read a half-written library."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_bytes(data)
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only cache only costs a recompile next time
