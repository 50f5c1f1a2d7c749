"""`manta inspect MODEL.sdf`: the parts tree, masses, inertia, actuator map and what was not
modelled, as text (`describe`)."""
from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from .build import SdfModel


def describe(model: Any, *, strict: bool = False) -> str:
    """The text `manta inspect` prints for an SDF model: an SdfModel, the World `load_sdf`
    returned, or a path to import."""
    from ..world import World
    if isinstance(model, World):
        from . import model_of
        found = model_of(model)
        if found is None:
            raise TypeError("describe: this World was not built by manta.load_sdf; pass the "
                            "SDF model's path or its manta.sdf.import_sdf(...) result")
        model = found
    if not isinstance(model, SdfModel):
        from . import import_sdf
        model = import_sdf(model, strict=strict)
    out: list[str] = []
    tree, body, craft = model.tree, model.body, model.craft
    out.append(f"{tree.name}: SDFormat {tree.version}, {tree.source}")
    out.append(f"  {len(tree.links)} links, {len(tree.joints)} joints, {len(tree.plugins)} "
               f"plugins; files read: {len(tree.files)}")
    out.append(f"craft {craft.name!r}: {sum(1 for _ in craft.parts())} parts")
    out.append(f"  rigid body: mass {body.mass:.6g} kg, centre of mass "
               f"{_vec(body.com)} m (body frame: the root link's)")
    out.append("  inertia about the centre of mass (kg m^2):")
    for row in body.inertia:
        out.append("    " + "  ".join(f"{v:12.6g}" for v in row))
    out.append("parts:")
    out += _tree(craft.root, depth=1)
    out.append("actuator map (autopilot output -> input = offset + scale * u, u in [min, max]):")
    if model.actuators:
        for a in sorted(model.actuators, key=lambda a: a.index):
            out.append(f"  {a.index:3d} -> {a.input}  scale {a.scale:.6g} offset {a.offset:.6g}"
                       f"  u in [{a.min:g}, {a.max:g}]   ({a.source})")
    else:
        out.append("  (none)")
    for topic, inp in model.servo_inputs.items():
        out.append(f"  gz topic {topic!r} -> {inp} (the airframe picks its output)")
    rep = model.report
    physics = [e for e in rep.not_modelled if not e.visual]
    visual = [e for e in rep.not_modelled if e.visual]
    out.append(f"not modelled ({len(physics)}; `strict=True` / --strict refuses these):")
    out += [f"  {e}" for e in physics] or ["  (nothing)"]
    if visual:
        out.append(f"visual only ({len(visual)}):")
        grouped: dict[str, list[str]] = defaultdict(list)
        for e in visual:
            grouped[e.element].append(e.where)
        for tag, wheres in grouped.items():
            out.append(f"  <{tag}> x{len(wheres)}: {', '.join(wheres[:3])}"
                       + (", ..." if len(wheres) > 3 else ""))
    out.append(f"modelled differently ({len(rep.approximated)}):")
    out += [f"  {e}" for e in rep.approximated] or ["  (nothing)"]
    return "\n".join(out)


def _vec(v: Any) -> str:
    return "(" + ", ".join(f"{float(x):.6g}" for x in np.asarray(v)) + ")"


def _tree(part: Any, *, depth: int) -> list[str]:
    from ..parts import CompositePart, Mass
    lines = []
    for child in (part.children if isinstance(part, CompositePart) else ()):
        extra = ""
        if isinstance(child, Mass):
            extra = f" {float(child.mass):.6g} kg moi {_vec(child.moi)}"
        lines.append("  " * depth + f"{child.name} ({type(child).__name__}) at "
                     f"{_vec(child.transform)}{extra}")
        lines += _tree(child, depth=depth + 1)
    return lines


def register(sub: Any) -> None:
    """Add `manta inspect MODEL.sdf [--strict] [--actuators FILE]` to the `manta` command's
    subparsers (the `manta.commands` entry point `inspect = "manta.sdf.inspect:register"`)."""
    p = sub.add_parser("inspect", help="an SDF vehicle as manta reads it: parts tree, masses, "
                       "inertia, actuator map, what was not modelled")
    p.add_argument("model", help="a .sdf, a .sdf.jinja, a model folder or model://name")
    p.add_argument("--strict", action="store_true", help="refuse a model that uses anything "
                   "manta does not model (visuals aside)")
    p.add_argument("--actuators", default=None, help="also write the actuator map as a "
                   "`manta sitl --map` TOML file")
    p.set_defaults(func=run)


def run(args: Any) -> int:
    """`manta inspect`: print `describe`; an unreadable model is a CommandError (one line per
    problem, each naming its file:line), which `manta` prints after `manta inspect:`."""
    from ..cli.errors import user_errors
    from . import import_sdf
    with user_errors():                  # an SdfError is a ValueError
        model = import_sdf(args.model, strict=args.strict)
    print(describe(model))
    if args.actuators:
        Path(args.actuators).write_text(model.actuator_toml(), encoding="utf-8")
        print(f"actuator map written to {args.actuators}")
    return 0
