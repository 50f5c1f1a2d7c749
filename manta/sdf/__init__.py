"""SDFormat vehicles as manta Worlds: `manta.load_sdf(path) -> World`.

    world = manta.load_sdf("iris.sdf.jinja")            # or a model folder, or model://iris
    from manta.sdf import import_sdf
    model = import_sdf("x500")                          # the World and what came with it:
    model.actuator_map(); model.report.not_modelled     # the PX4 actuator map, the report
    from manta.sdf.inspect import describe
    print(describe(model))                              # what `manta inspect x500` prints

Modules: `xml` (files, templates, URIs, file:line), `poses` (poses and rotations), `tree` (links,
joints, frames, nested models and includes), `rigid` (the roll-up), `plugins` (each plugin's
parameters), `build` (parts, actuator map), `report` (what was not modelled), `inspect`.
docs/models.md has the table SDF element / plugin parameter -> manta part and parameter.
"""
from __future__ import annotations

import hashlib
import os
import weakref
from pathlib import Path
from typing import TYPE_CHECKING

from .errors import Problem, SdfError, SdfNotModelled, SdfSyntaxError, SdfUriError

if TYPE_CHECKING:
    from ..world import World
    from .build import SdfModel
    from .tree import ModelTree

__all__ = ["load_sdf", "import_sdf", "model_of", "is_sdf_path", "SdfError", "SdfSyntaxError", "SdfUriError",
           "SdfNotModelled", "Problem"]

#: World -> the SdfModel it was built with (so `inspect.describe(world)` finds the report)
_MODELS: "weakref.WeakKeyDictionary[World, SdfModel]" = weakref.WeakKeyDictionary()

#: resolved path -> (the files' digests and search paths it was read with, the tree)
_CACHE: dict[str, tuple[tuple[tuple[str, str], ...], "ModelTree"]] = {}


def is_sdf_path(path: str | Path) -> bool:
    """Whether `path` names an SDF model: `.sdf`, `.sdf.jinja`, a folder with `model.config`,
    or a `model://` URI."""
    s = str(path)
    if s.startswith("model://"):
        return True
    p = Path(s)
    return s.endswith((".sdf", ".sdf.jinja")) or (p.is_dir() and (p / "model.config").is_file())


def _locate(path: str | Path) -> Path:
    s = str(path)
    if s.startswith("model://"):
        from .xml import Node, resolve_uri
        return resolve_uri(s, base=Path.cwd(), node=Node("uri", {}, "<argument>", 0))
    return Path(s)


def _digests(files: list[Path]) -> tuple[tuple[str, str], ...]:
    env = "|".join(os.environ.get(v, "") for v in ("GZ_SIM_RESOURCE_PATH",
                                                    "IGN_GAZEBO_RESOURCE_PATH",
                                                    "GAZEBO_MODEL_PATH", "SDF_PATH"))
    out = [("env", env)]
    for f in files:
        try:
            out.append((str(f), hashlib.sha256(f.read_bytes()).hexdigest()))
        except OSError:
            out.append((str(f), ""))
    return tuple(out)


def read_tree_cached(path: str | Path) -> "ModelTree":
    """The ModelTree of `path`, reused while none of the files it read has changed."""
    from .tree import read_tree
    p = _locate(path)
    key = str(p.resolve())
    hit = _CACHE.get(key)
    if hit is not None and _digests([Path(f) for f, _ in hit[0][1:]]) == hit[0]:
        return hit[1]
    tree = read_tree(p)
    _CACHE[key] = (_digests(tree.files), tree)
    return tree


def import_sdf(path: str | Path, *, strict: bool = False, dt: float = 0.004,
               noise: bool = True) -> "SdfModel":
    """The SdfModel of an SDF vehicle: its World, craft, rolled-up body, actuator map and
    report. `dt` (s) is the tick the classic IMU plugin's noise densities are converted at
    (sigma = density / sqrt(dt), as the plugin does at Gazebo's step): pass the dt you step
    at. `strict`: anything that changes the flight and is not modelled is an SdfNotModelled.
    Every problem is raised at once, as an SdfError naming file:line and element."""
    from .build import build
    from .errors import Collector
    from .report import Report
    if not dt > 0:
        raise ValueError(f"manta.load_sdf: dt must be > 0 s, got {dt!r}")
    tree = read_tree_cached(path)
    problems = Collector()
    report = Report()
    model = build(tree, dt=dt, report=report, problems=problems, noise=noise)
    problems.check(source=str(path))
    if strict:
        report.enforce(source=str(path))
    _MODELS[model.world] = model
    return model


def model_of(world: "World") -> "SdfModel | None":
    """The SdfModel a World from `load_sdf` was built with (None for any other World)."""
    return _MODELS.get(world)


def load_sdf(path: str | Path, *, strict: bool = False, dt: float = 0.004,
             noise: bool = True) -> "World":
    """The World of an SDFormat vehicle (a `.sdf`, a `.sdf.jinja` template, a model folder or
    `model://name`): gravity, air, Earth's field, a ground plane under its colliders, and one
    craft named after the model. See `import_sdf` for the actuator map, the report of what was
    not modelled, and `strict`, `dt` and `noise`."""
    return import_sdf(path, strict=strict, dt=dt, noise=noise).world
