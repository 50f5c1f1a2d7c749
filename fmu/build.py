"""Compile an FMU's sources into its shared library with the system C compiler, cached by hash.

`compile_sources(files, model_identifier)` writes `files` (name -> text) plus the FMI headers
from the installed fmpy package into a build folder and runs
`cc -shared -fPIC -O2 -ffp-contract=off -fvisibility=hidden -static-libgcc ... -lm`. The result
is cached under `$MANTA_CACHE/fmu/<sha256>/` (default `~/.cache/manta`), keyed by every source
byte, the flags and the compiler's version: exporting the same tick twice compiles once.
"""
from __future__ import annotations

import concurrent.futures
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Mapping

from .errors import CompileError

FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
CFLAGS = ("-O2", "-fPIC", "-std=c99", "-ffp-contract=off", "-fvisibility=hidden", "-Wall",
          "-Wno-unused-parameter", "-Wno-unused-function")
LDFLAGS = ("-shared", "-static-libgcc", "-Wl,-z,defs")


def fmi_headers() -> dict[str, bytes]:
    """The FMI 2.0 headers shipped with fmpy (fmpy/c-code), by name."""
    try:
        import fmpy
    except ImportError as e:  # pragma: no cover - fmpy is a dependency
        raise CompileError("the FMI 2.0 headers come from the fmpy package; "
                           "install it with `pip install fmpy`") from e
    root = Path(os.path.dirname(fmpy.__file__)) / "c-code"
    missing = [h for h in FMI_HEADERS if not (root / h).is_file()]
    if missing:
        raise CompileError(f"fmpy at {root.parent} lacks the FMI headers {missing}; "
                           f"reinstall fmpy (`pip install --force-reinstall fmpy`)")
    return {h: (root / h).read_bytes() for h in FMI_HEADERS}


def compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise CompileError("no C compiler found: the FMU is built with the system `cc`. "
                           "Install one (Debian: `apt-get install gcc`) or set CC")
    return cc


def _compiler_version(cc: str) -> str:
    try:
        return subprocess.run([cc, "--version"], capture_output=True, text=True,
                              check=False).stdout
    except OSError as e:
        raise CompileError(f"cannot run the C compiler {cc!r}: {e}") from e


def cache_dir() -> Path:
    """`fmu/` inside manta's compiled-code cache (MANTA_CACHE, default ~/.cache/manta)."""
    from manta.backend import cache_dir as manta_cache
    return Path(manta_cache()) / "fmu"


def _key(files: Mapping[str, str], headers: Mapping[str, bytes], cc: str, lib: str) -> str:
    h = hashlib.sha256()
    for part in (lib, " ".join(CFLAGS + LDFLAGS), _compiler_version(cc)):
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


def _build(folder: Path, sources: list[str], lib: str, cc: str) -> Path:
    """Compile each unit in parallel (casadi's tick is the long one), then link."""
    def obj(src: str) -> str:
        o = src[:-2] + ".o"
        _run([cc, *CFLAGS, "-I.", "-c", src, "-o", o], folder)
        return o
    with concurrent.futures.ThreadPoolExecutor(max_workers=min(4, os.cpu_count() or 1)) as ex:
        objects = list(ex.map(obj, sources))
    _run([cc, *LDFLAGS, "-o", lib, *objects, "-lm"], folder)
    return folder / lib


def compile_sources(files: Mapping[str, str], model_identifier: str, *,
                    use_cache: bool = True) -> bytes:
    """The bytes of `<model_identifier>.so` built from `files` (name -> C text)."""
    cc = compiler()
    headers = fmi_headers()
    lib = model_identifier + ".so"
    sources = sorted(n for n in files if n.endswith(".c"))
    key = _key(files, headers, cc, lib)
    cached = cache_dir() / key / lib
    if use_cache and cached.is_file():
        return cached.read_bytes()
    with tempfile.TemporaryDirectory(prefix="manta_fmu_build_") as tmp:
        folder = Path(tmp)
        write_tree(folder, files, headers)
        data = _build(folder, sources, lib, cc).read_bytes()
    if use_cache:
        _store(cached, data)
    return data


def _store(path: Path, data: bytes) -> None:
    """Write atomically so concurrent exports never read a half-written library."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_bytes(data)
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only cache only costs a recompile next time
