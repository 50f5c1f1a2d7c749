"""Every old name still served, in one table per package, each with the version that removes it.

Three kinds of shim, one mechanism:

- a **moved module** (`MODULES`): `import manta.sim` gives `manta.stepping.sim` itself (one module
  object, so isinstance and monkeypatching see the same thing);
- a **module of moved names** (an old module path whose names now live in several places, such as
  `bridge.assemble`): the old path imports as a small module whose attributes resolve, on first
  read, to the new objects;
- a **moved name** inside a module that still exists (`NAMES`, served by that module's
  `__getattr__ = deprecated.module_getattr(__name__)`), and a **moved attribute** of a class
  (`renamed_attribute`).

Each use warns once per call site with a DeprecationWarning that names the new path and the version
that removes the old one. `manta` never imports `fmu` or `bridge`: those packages keep their own
tables (`bridge/_deprecated.py`) and hand them to `register` when they are imported, so the
finder, the warning and the removal version are written once, here.
"""
from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from dataclasses import dataclass
from types import ModuleType
from typing import Any, Callable, Mapping

__all__ = ["Moved", "MODULES", "NAMES", "register", "install", "module_getattr",
           "renamed_attribute", "warn_moved"]


@dataclass(frozen=True)
class Moved:
    """Where an old name lives now: `new` is a module path (`manta.stepping.sim`) or an object
    path (`manta.stepping.rules:copy_seeds`); `since` moved it, `removed_in` removes the old
    name."""

    new: str
    since: str
    removed_in: str

    def resolve(self) -> Any:
        module, _, attr = self.new.partition(":")
        obj: Any = importlib.import_module(module)
        for part in filter(None, attr.split(".")):
            obj = getattr(obj, part)
        return obj


def warn_moved(old: str, moved: Moved, *, stacklevel: int = 3) -> None:
    """The one DeprecationWarning text: old name, new name, when it moved, when it goes."""
    new = moved.new.replace(":", ".")
    warnings.warn(f"{old} moved to {new} in manta {moved.since} and will be removed in "
                  f"{moved.removed_in}: import it from there", DeprecationWarning,
                  stacklevel=stacklevel)


#: old module -> where it lives now (the same module object)
MODULES: dict[str, Moved] = {
    "manta.sim": Moved("manta.stepping.sim", "0.2.0", "0.4.0"),
    "manta.batch": Moved("manta.stepping.batch", "0.2.0", "0.4.0"),
    "manta.rates": Moved("manta.stepping.rates", "0.2.0", "0.4.0"),
    "manta.noise": Moved("manta.stepping.noise", "0.2.0", "0.4.0"),
    "manta.trajectory": Moved("manta.stepping.trajectory", "0.2.0", "0.4.0"),
    "manta.tick": Moved("manta.trace.tick", "0.2.0", "0.4.0"),
    "manta.layout": Moved("manta.trace.layout", "0.2.0", "0.4.0"),
    "manta.backend": Moved("manta.runtime.backend", "0.2.0", "0.4.0"),
    "manta.batch_kernel": Moved("manta.runtime.batch_kernel", "0.2.0", "0.4.0"),
    "manta.rng": Moved("manta.runtime.rng", "0.2.0", "0.4.0"),
    # the command line and the campaign (issue 29 item 5)
    "manta.cli_model": Moved("manta.model_file", "0.3.0", "0.4.0"),
    "manta.campaign_cli": Moved("manta.cli.campaign", "0.3.0", "0.4.0"),
    "manta.run_plot": Moved("manta.view.plot", "0.3.0", "0.4.0"),
}

#: (module, old name) -> where the object lives now. A module listed here as a key's module that
#: no longer exists as a file imports as a module of moved names; one that exists serves the
#: names through `module_getattr`.
NAMES: dict[tuple[str, str], Moved] = {
    ("manta.stepping.batch", "_copy_seeds"): Moved("manta.stepping.rules:copy_seeds", "0.2.0",
                                                   "0.4.0"),
    # runtime (issue 29): every executor in manta.runtime, the step rules named StepEngine
    ("manta.stepping.rules", "Runtime"): Moved("manta.stepping.rules:StepEngine", "0.3.0",
                                               "0.4.0"),
    ("manta.stepping.rules", "RuntimeView"): Moved("manta.stepping.rules:EngineView", "0.3.0",
                                                   "0.4.0"),
    ("manta.stepping.compiled", "CRuntime"): Moved("manta.runtime.c_engine:CEngine", "0.3.0",
                                                   "0.4.0"),
    ("manta.stepping.compiled", "CBatchRuntime"): Moved("manta.runtime.c_engine:CBatchEngine",
                                                        "0.3.0", "0.4.0"),
    ("manta.stepping.sim", "StepKernel"): Moved("manta.runtime.kernel:StepKernel", "0.3.0",
                                                "0.4.0"),
    ("manta.stepping.batch", "_MapKernel"): Moved("manta.runtime.kernel:MapKernel", "0.3.0",
                                                  "0.4.0"),
    ("manta.runtime.c_step", "component_rates"): Moved("manta.trace.layout:component_rates",
                                                       "0.3.0", "0.4.0"),
}


def register(*, modules: Mapping[str, Moved] = {}, names: Mapping[tuple[str, str], Moved] = {}
             ) -> None:
    """Add another package's table (`bridge` registers its own on import)."""
    MODULES.update(modules)
    NAMES.update(names)


def module_getattr(module: str) -> Callable[[str], Any]:
    """A module-level `__getattr__` serving that module's moved names from `NAMES`."""
    def __getattr__(name: str) -> Any:
        moved = NAMES.get((module, name))
        if moved is None:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        warn_moved(f"{module}.{name}", moved)
        return moved.resolve()
    return __getattr__


class renamed_attribute:
    """A class attribute that reads (and writes) `new` under its old name, with the warning:
    `_kernel = renamed_attribute("kernel", since="0.2.0", removed_in="0.4.0")` in BatchSim's
    body."""

    def __init__(self, new: str, *, since: str, removed_in: str) -> None:
        self.new, self.since, self.removed_in = new, since, removed_in
        self.old = new

    def __set_name__(self, owner: type, name: str) -> None:
        self.owner, self.old = owner.__qualname__, name
        self.moved = Moved(f"{owner.__module__}:{owner.__qualname__}.{self.new}", self.since,
                           self.removed_in)

    def __get__(self, obj: Any, objtype: type | None = None) -> Any:
        if obj is None:
            return self
        warn_moved(f"{self.owner}.{self.old}", self.moved)
        return getattr(obj, self.new)

    def __set__(self, obj: Any, value: Any) -> None:
        warn_moved(f"{self.owner}.{self.old}", self.moved)
        setattr(obj, self.new, value)


class _Alias(importlib.abc.Loader):
    def __init__(self, old: str, moved: Moved | None) -> None:
        self.old, self.moved = old, moved

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        if self.moved is not None:
            warn_moved(spec.name, self.moved, stacklevel=4)
            return importlib.import_module(self.moved.new)
        module = ModuleType(spec.name, f"Moved names of {spec.name}: see manta._deprecated.")
        module.__getattr__ = module_getattr(spec.name)  # type: ignore[method-assign]
        module.__all__ = [n for m, n in NAMES if m == spec.name]  # type: ignore[attr-defined]
        return module

    def exec_module(self, module: ModuleType) -> None:
        """The module is the new one, already executed (or a module of moved names)."""


class MovedModules(importlib.abc.MetaPathFinder):
    """Finds the old names of MODULES and the old modules of NAMES (and nothing else)."""

    def find_spec(self, fullname: str, path: object = None,
                  target: object = None) -> importlib.machinery.ModuleSpec | None:
        moved = MODULES.get(fullname)
        if moved is None and not any(m == fullname for m, _ in NAMES):
            return None
        return importlib.machinery.ModuleSpec(fullname, _Alias(fullname, moved))


def install() -> None:
    """Put the finder on sys.meta_path once (after the path finders: a real module wins)."""
    if not any(isinstance(f, MovedModules) for f in sys.meta_path):
        sys.meta_path.append(MovedModules())
