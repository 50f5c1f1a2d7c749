"""The modules that moved into the pipeline's folders in 0.2.0, still importable by their old
names: `import manta.sim` gives `manta.stepping.sim` itself (one module object, so isinstance and
monkeypatching see the same thing), with a DeprecationWarning naming the new path.

`manta.runtime` and `manta.trace` are packages now (the backends; the tracer), so their old
module contents move without an alias: see docs/interfaces.md, "Moved in 0.2.0"."""
from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from types import ModuleType

#: old module -> where it lives now
MOVED = {
    "manta.sim": "manta.stepping.sim",
    "manta.batch": "manta.stepping.batch",
    "manta.rates": "manta.stepping.rates",
    "manta.noise": "manta.stepping.noise",
    "manta.trajectory": "manta.stepping.trajectory",
    "manta.tick": "manta.trace.tick",
    "manta.layout": "manta.trace.layout",
    "manta.backend": "manta.runtime.backend",
    "manta.batch_kernel": "manta.runtime.batch_kernel",
    "manta.rng": "manta.runtime.rng",
}


class _Alias(importlib.abc.Loader):
    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        warnings.warn(f"{spec.name} moved to {self.new} in manta 0.2.0: import it from there",
                      DeprecationWarning, stacklevel=2)
        return importlib.import_module(self.new)

    def exec_module(self, module: ModuleType) -> None:
        """The module is the new one, already executed."""


class MovedModules(importlib.abc.MetaPathFinder):
    """Finds the old names of MOVED (and nothing else)."""

    def find_spec(self, fullname: str, path: object = None,
                  target: object = None) -> importlib.machinery.ModuleSpec | None:
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _Alias(new))


def install() -> None:
    """Put the finder on sys.meta_path once (after the path finders: a real module wins)."""
    if not any(isinstance(f, MovedModules) for f in sys.meta_path):
        sys.meta_path.append(MovedModules())
