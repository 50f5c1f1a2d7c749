"""Export a compiled tick (or a World) as a standalone FMI 2.0 or 3.0 FMU (Co-Simulation and
Model Exchange).

    report = fmu.export(world, "quad.fmu", dt=0.004)       # World.compile(dt, parameters="all")
    report = fmu.export_tick(tick, "quad.fmu")              # any Tick (duck-typed)
    report = fmu.export(world, "quad3.fmu", dt=0.004, fmi_version=3)   # FMI 3.0, scalars
    report = fmu.export(world, "quad3.fmu", dt=0.004, fmi_version=3, fmi3_arrays=True)

The archive holds modelDescription.xml, binaries/linux64/<id>.so (FMI 3.0:
binaries/x86_64-linux/<id>.so; casadi's C for the tick and the C wrapper in fmu/c, libm the only
shared dependency), the cross-compiled binaries where their compiler is installed (FMI 2.0:
binaries/win64/<id>.dll; FMI 3.0: x86_64-windows, aarch64-linux; `platforms` chooses,
`build.PLATFORMS` lists them per FMI version), and sources/ with every C file, the FMI headers
and buildDescription.xml, so `fmpy compile` rebuilds it elsewhere. The archive is
byte-deterministic: the same tick gives the same file, GUID included.
"""
from __future__ import annotations

import hashlib
import re
import time
import uuid
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from . import build, codegen, model_description, model_exchange
from .errors import ExportError, MissingCompilerError
from .structure import model_structure
from .fmi3_scalars import scalar_variables
from .variables import VariableTable, build_table, fmi3_variables

_C_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)
PLATFORM = "linux64"  # the host platform of FMI 2, always built by default
FMI_VERSIONS = (2, 3)


@dataclass(frozen=True)
class ExportReport:
    """What `export` wrote: shown by `manta fmu export`."""

    path: Path
    model_identifier: str
    guid: str
    dt: float
    counts: dict[str, int]
    capabilities: dict[str, str]
    size_bytes: int
    seconds: float
    sources: tuple[str, ...] = field(default=())
    slots: dict[str, tuple[str, ...]] = field(default_factory=dict)
    fmi_version: int = 2
    platforms: tuple[str, ...] = (PLATFORM,)
    not_built: dict[str, str] = field(default_factory=dict)  # platform -> what to install
    kinds: tuple[str, ...] = ("cs",)
    fmi3_arrays: bool = False  # FMI 3.0: vectors as arrays (True) or scalars name[i] (False)

    def summary(self) -> str:
        c = self.counts
        caps = ", ".join(k for k, v in self.capabilities.items() if v == "true")
        return "\n".join([
            f"exported {self.path} (FMI {self.fmi_version}.0 "
            f"{' and '.join(_KIND_NAMES[k] for k in self.kinds)}, "
            f"{self.size_bytes / 1024:.1f} KiB in {self.seconds:.2f} s)",
            f"  model identifier {self.model_identifier}, guid {self.guid}, dt = {self.dt:g} s",
            f"  variables: {c['input']} inputs, {c['output']} outputs, {c['param']} tunable "
            f"parameters, {c['start']} initial-state parameters, {c['state']} states (locals), "
            f"{c.get('sigma', 0)} noise sigmas (tunable), noise_seed, noise_enabled",
            *[f"  {label}: {', '.join(self.slots[key]) or '-'}" for key, label in
              (("input", "inputs"), ("output", "outputs"), ("param", "tunable parameters"),
               ("state", "states"))],
            *([f"  FMI 3.0 vectors: {_LAYOUTS[self.fmi3_arrays]}"] if self.fmi_version == 3
              else []),
            f"  capabilities: {caps}",
            f"  binaries: {', '.join(self.platforms)}",
            *[f"  {p} not built: {why}" for p, why in self.not_built.items()],
            f"  sources: {', '.join(self.sources)}",
        ])


_KIND_NAMES = {"cs": "co-simulation", "me": "model exchange"}
_LAYOUTS = {False: "scalars name[1], ... (the FMI 2.0 names and references; --fmi3-arrays "
                   "writes arrays)",
            True: "arrays with <Dimension> (--fmi3-arrays; tools that read no arrays, such as "
                  "OMSimulator, need the default scalars)"}


def default_identifier(path: Path) -> str:
    """A C identifier from the file name: `my-quad.fmu` -> `my_quad`."""
    ident = re.sub(r"[^A-Za-z0-9_]", "_", path.stem) or "manta_model"
    return ident if not ident[0].isdigit() else "m_" + ident


def _check_identifier(ident: str) -> None:
    if not _C_IDENT.match(ident):
        raise ExportError(f"model_identifier {ident!r} is not a C identifier (it names the shared "
                          f"library and its symbols); use letters, digits and '_', e.g. "
                          f"{re.sub(r'[^A-Za-z0-9_]', '_', ident) or 'quad'!r}")


def _check_platform() -> None:
    import platform
    import sys
    if not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")):
        from .errors import CompileError
        raise CompileError(f"the FMU exporter runs on x86_64 Linux (it cross-compiles the other "
                           f"platforms from there), this is {sys.platform}/{platform.machine()};"
                           f" export on x86_64 Linux (the FMU's sources/ then rebuild elsewhere "
                           f"with `fmpy compile`)")


def _guid(*parts: str) -> str:
    h = hashlib.sha256("\0".join(parts).encode()).digest()
    return "{" + str(uuid.UUID(bytes=h[:16], version=5)) + "}"


def _version() -> str:
    try:
        from importlib.metadata import version
        return version("manta-sim")   # the distribution (the import name is manta)
    except Exception:  # pragma: no cover - not installed
        return "0"


def check_fmi_version(fmi_version) -> int:
    """The FMI major version to export (2 or 3), or an ExportError naming the choices."""
    if isinstance(fmi_version, bool) or fmi_version not in FMI_VERSIONS:
        raise ExportError(f"fmi_version = {fmi_version!r}: this exporter writes FMI 2.0 or 3.0 "
                          f"co-simulation FMUs; pass fmi_version=2 (the default) or 3")
    return int(fmi_version)


def export_tick(tick, path, *, model_identifier: str | None = None,
                model_name: str | None = None, description: str = "",
                seed: int = 0, noise: bool = True, use_cache: bool = True,
                fmi_version: int = 2, platforms: Sequence[str] | None = None,
                kinds: Sequence[str] | str | None = None,
                fmi3_arrays: bool = False) -> ExportReport:
    """Write the FMU of `tick` to `path`; `seed`/`noise` are the defaults of noise_seed and
    noise_enabled (Sim's defaults: seed 0, noise on); `fmi_version` 2 (default) or 3;
    `kinds` the interfaces, "cs" and/or "me" (None: both, co-simulation only for a tick
    without `dynamics`; fmu/model_exchange.py); FMI 3.0 vectors are scalars `name[i]` with
    the FMI 2.0 references, or with `fmi3_arrays=True` arrays with `<Dimension>`
    (fmu/fmi3_scalars.py says which tools read which).
    `platforms` names the `binaries/` folders to build (e.g. ["linux64", "win64"]); None builds
    the host's and every other platform whose cross compiler is installed (`report.not_built`
    says what to install)."""
    t_start = time.perf_counter()
    path = Path(path)
    fmi_version = check_fmi_version(fmi_version)
    ident = model_identifier or default_identifier(path)
    _check_identifier(ident)
    if not (isinstance(seed, int) and -2**31 <= seed < 2**31):
        raise ExportError(f"seed = {seed!r}: noise_seed is an FMI Integer (32-bit); "
                          f"pass an int in [-2**31, 2**31)")
    if not float(tick.dt) > 0:
        raise ExportError(f"tick.dt = {tick.dt!r}: the FMU's fixed step must be positive")
    if fmi3_arrays and fmi_version != 3:
        raise ExportError(f"fmi3_arrays=True asks for FMI 3.0 arrays, but fmi_version = "
                          f"{fmi_version}: FMI 2.0 has scalars only; pass fmi_version=3 "
                          f"(--fmi 3) or drop fmi3_arrays (--fmi3-arrays)")
    _check_platform()
    select_platforms(platforms, fmi_version=fmi_version)  # a wrong name fails before codegen
    table = build_table(tick, seed=seed, noise=noise)
    me = model_exchange.me_parts(tick, table, kinds,
                                scalar=fmi_version == 3 and not fmi3_arrays)
    tick_files = {**codegen.render_tick(tick), **me.files}
    files, xml, guid = _render(tick, table, tick_files, ident=ident,
                               name=model_name or ident, description=description,
                               seed=seed, noise=noise, fmi_version=fmi_version, me=me,
                               fmi3_arrays=fmi3_arrays)
    binaries = build_binaries(files, ident, platforms=platforms, fmi_version=fmi_version,
                              use_cache=use_cache)
    c_files = codegen.c_sources(files)
    bd = model_description.render_build_description(model_identifier=ident, sources=c_files)
    _write_archive(path, xml, binaries.entries, files, bd)
    return ExportReport(path=path, model_identifier=ident, guid=guid, dt=float(tick.dt),
                        counts=dict(table.sizes), capabilities=_capabilities(fmi_version),
                        kinds=me.kinds,
                        size_bytes=path.stat().st_size,
                        seconds=time.perf_counter() - t_start, sources=tuple(c_files),
                        slots=_slot_names(tick), fmi_version=fmi_version,
                        platforms=binaries.built, not_built=binaries.not_built,
                        fmi3_arrays=fmi3_arrays)


def _capabilities(fmi_version: int) -> dict[str, str]:
    caps = (model_description.Capabilities() if fmi_version == 2
            else model_description.Capabilities3())
    return dict(caps.attributes())


def _slot_names(tick) -> dict[str, tuple[str, ...]]:
    layouts = {"input": tick.inputs, "output": tick.output, "param": tick.params,
               "state": tick.state}
    return {k: tuple(f"{s.name}[{s.size}]" if s.size > 1 else s.name for s in lay.slots)
            for k, lay in layouts.items()}


def _render(tick, table: VariableTable, tick_files, *, ident, name, description, seed, noise,
            fmi_version: int = 2, me=None, fmi3_arrays: bool = False):
    """(sources, modelDescription.xml, guid); the GUID hashes everything it describes."""
    structure = model_structure(tick)
    text = description or f"manta tick {ident}, dt = {float(tick.dt):g} s"

    def render_all(guid: str):
        model_c = codegen.render_model(tick, table, model_identifier=ident, guid=guid,
                                       noise_enabled=noise, seed=seed) + me.table_c
        if fmi_version == 3:
            return _render_fmi3(tick, table, structure, model_c, tick_files, ident=ident,
                                name=name, guid=guid, description=text, me=me,
                                fmi3_arrays=fmi3_arrays)
        files = codegen.all_sources(tick_files, model_c)
        xml = model_description.render(
            table, model_name=name, model_identifier=ident, guid=guid, description=text,
            dt=float(tick.dt), sources=codegen.c_sources(files), version=_version(),
            structure=structure, me=me)
        return files, xml
    files, xml = render_all("{GUID}")
    guid = _guid(xml, *[files[k] for k in sorted(files)])
    files, xml = render_all(guid)
    return files, xml, guid


def _render_fmi3(tick, table: VariableTable, structure, model_c: str, tick_files, *, ident,
                 name, guid, description, me=None, fmi3_arrays: bool = False):
    """FMI 3.0: the model table plus its array table, the FMI 3.0 wrapper, the arrays' XML."""
    variables = fmi3_variables(tick, table) if fmi3_arrays else scalar_variables(table)
    model_c += codegen.render_fmi3_table(table, variables)
    files = codegen.all_sources(tick_files, model_c, fmi_version=3)
    xml = model_description.render3(variables, table, model_name=name, model_identifier=ident,
                                    guid=guid, description=description, dt=float(tick.dt),
                                    version=_version(), structure=structure, me=me)
    return files, xml


@dataclass(frozen=True)
class Binaries:
    """The compiled libraries of one FMU: archive path -> bytes, and what was left out."""

    entries: dict[str, bytes]
    built: tuple[str, ...]
    not_built: dict[str, str]


def select_platforms(requested: Sequence[str] | None, *, fmi_version: int = 2
                     ) -> tuple[dict[str, str], bool]:
    """(platform -> target to build, whether each must build). None: every platform of the
    FMI version, of which only the host one must build (a missing cross compiler is skipped)."""
    table = build.platforms(fmi_version)
    if requested is None:
        return dict(table), False
    names = list(dict.fromkeys(requested))
    unknown = [p for p in names if p not in table]
    if unknown or not names:
        raise ExportError(f"platforms = {list(requested)!r}: FMI {fmi_version} FMUs are built "
                          f"for {', '.join(table)}; name one or more of those, e.g. "
                          f"{','.join(table)}")
    return {p: table[p] for p in names}, True


def build_binaries(files, ident: str, *, platforms: Sequence[str] | None = None,
                   fmi_version: int = 2, use_cache: bool = True) -> Binaries:
    """Compile `files` for the selected platforms into `binaries/<platform>/<ident><suffix>`."""
    chosen, required = select_platforms(platforms, fmi_version=fmi_version)
    host = next(iter(build.platforms(fmi_version)))
    buildable, not_built = {}, {}
    for plat, target in chosen.items():
        try:
            build.compiler(target=target)
            buildable[plat] = target
        except MissingCompilerError as e:
            if required or plat == host:
                raise MissingCompilerError(f"platform {plat}: {e}", target=e.target,
                                           package=e.package) from e
            not_built[plat] = f"apt-get install {e.package} (Debian) to add it"
    libs = build.compile_targets(files, ident, targets=list(buildable.values()),
                                 use_cache=use_cache)
    entries = {f"binaries/{plat}/{ident}{build.toolchain(t).suffix}": libs[t]
               for plat, t in buildable.items()}
    return Binaries(entries=entries, built=tuple(buildable), not_built=not_built)


def _write_archive(path: Path, xml: str, binaries: dict[str, bytes], files,
                   build_description: str) -> None:
    entries: list[tuple[str, bytes]] = [("modelDescription.xml", xml.encode())]
    entries.extend(sorted(binaries.items()))
    for name, text in sorted(files.items()):
        entries.append((f"sources/{name}", text.encode()))
    for name, data in sorted(build.fmi_headers().items()):
        entries.append((f"sources/{name}", data))
    entries.append(("sources/buildDescription.xml", build_description.encode()))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in entries:
            info = zipfile.ZipInfo(name, date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, data)
    tmp.replace(path)


def export(world, path, *, dt: float, model_identifier: str | None = None,
           model_name: str | None = None, description: str = "", integrator: str = "rk4",
           seed: int = 0, noise: bool = True, use_cache: bool = True,
           fmi_version: int = 2, platforms: Sequence[str] | None = None,
           kinds: Sequence[str] | str | None = None, fmi3_arrays: bool = False) -> ExportReport:
    """Compile `world` at `dt` with every promotable Parameter promoted, and export the FMU
    (FMI 2.0 by default, FMI 3.0 with `fmi_version=3`; co-simulation and model exchange in
    one archive by default, `kinds=("cs",)` or `("me",)` for one; FMI 3.0 vectors as scalars
    `name[i]`, or as arrays with `fmi3_arrays=True`)."""
    check_fmi_version(fmi_version)
    tick = world.compile(dt, integrator=integrator, parameters="all")
    return export_tick(tick, path, model_identifier=model_identifier,
                       model_name=model_name,
                       description=description, seed=seed, noise=noise, use_cache=use_cache,
                       fmi_version=fmi_version, platforms=platforms, kinds=kinds,
                       fmi3_arrays=fmi3_arrays)
