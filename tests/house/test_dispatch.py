"""No string dispatch on what has an object, and no reach into another module's privates
(docs/interfaces.md: a slot's kind is a Manifold, asked, never compared as a string; a slot's
role is a `SlotRole`). Over the sources of manta, fmu and bridge (ast, not text):

- a manifold kind compared as a string: an expression named `kind` (`s.kind`, `kind`,
  `str(s.kind)`) compared with a string literal that is a manifold's kind ("R1", "R3", "SO3",
  "Rn"): ask the manifold (`s.manifold.is_rotation`, `isinstance(m, R3Manifold)`) instead;
- a role compared as a string: an expression named `role` compared with a string literal that
  is a `SlotRole` value ("rigid.position", "random_walk", ...): use `SlotRole.<MEMBER>`;
- a private name imported from another module (`from .codegen import _renamed`; a private
  module itself, `from . import _deprecated`, is a module's own business);
- a private attribute read off another object (`meas._name`) where the module itself defines
  no attribute, function or class of that name (so `other._x` inside the class that sets
  `self._x` is fine), other than `self`/`cls`/`super()`, Enum's `_name_`-style names and the
  namedtuple API (`_make`, `_replace`, `_asdict`, `_fields`).

What is left, on purpose, is in ALLOWED with its reason; an entry that no longer matches
anything fails too, so the list only shrinks (PENDING holds what other work removes)."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

from manta.ir import manifold as manifold_module
from manta.trace.layout import SlotRole

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("manta", "fmu", "bridge")

#: every manifold kind string (the registry's classes, not a copy of their names)
KINDS = frozenset(c.kind for c in vars(manifold_module).values()
                  if isinstance(c, type) and issubclass(c, manifold_module.Manifold) and c.kind)
#: every role a slot has (SlotRole's values, the empty NONE left out)
ROLES = frozenset(r.value for r in SlotRole if r.value)
NAMEDTUPLE_API = frozenset({"_make", "_replace", "_asdict", "_fields", "_field_defaults"})

#: "<file>: <what the rule reports>" -> why it stays
ALLOWED: dict[str, str] = {
    "manta/parts/base.py: imports _Declaration from ._declarations":
        "parts/_declarations.py is the parts package's private module of declarations; its "
        "base class is the package's own, not another package's",
    "manta/runtime/batch_kernel.py: reads ctypes._SimpleCData":
        "ctypes' scalar types have no public common base to type a buffer against",
    "manta/runtime/c_step.py: reads ctypes._SimpleCData":
        "ctypes' scalar types have no public common base to type a buffer against",
}
#: reaches that work on other branches removes (issue 29 item 6: A's and D's parts); allowed
#: until then, and not required to match (the branches land in any order): delete each entry
#: once its change is on main
PENDING: dict[str, str] = {}


def _is_private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__") and not name.endswith("_")


def _named(node: ast.AST, name: str) -> bool:
    """`node` is `name`, `<x>.name` or `str(<one of those>)`."""
    if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "str" and node.args:
        return _named(node.args[0], name)
    return (isinstance(node, ast.Name) and node.id == name) or (
        isinstance(node, ast.Attribute) and node.attr == name)


def _strings(node: ast.AST) -> list[str]:
    """The string literals `node` is, or holds (a tuple, list or set of literals)."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return [node.value]
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return [s for e in node.elts for s in _strings(e)]
    return []


def string_dispatches(tree: ast.AST) -> list[tuple[int, str]]:
    """(line, what) for every manifold kind or role compared as a string."""
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Compare):
            continue
        operands = [node.left, *node.comparators]
        literals = [s for o in operands for s in _strings(o)]
        if any(_named(o, "kind") for o in operands) and KINDS & set(literals):
            found.append((node.lineno, f"compares a manifold kind with "
                                       f"{sorted(KINDS & set(literals))}"))
        if any(_named(o, "role") for o in operands) and ROLES & set(literals):
            found.append((node.lineno, f"compares a role with {sorted(ROLES & set(literals))}"))
    return found


def _defined(tree: ast.AST) -> set[str]:
    """Every name the module itself defines: functions, classes, assigned names, attributes it
    stores (`self._x = ...`), annotated fields and parameters."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, (ast.Store, ast.Del)):
            names.add(node.attr)
        elif isinstance(node, ast.arg):
            names.add(node.arg)
        elif isinstance(node, ast.alias):
            names.add((node.asname or node.name).split(".")[0])
    return names


def _is_module(path: Path, node: ast.ImportFrom, name: str) -> bool:
    """`from <node's module> import name` names a module (a file or a package folder)."""
    folder = path.parent
    for _ in range(max(node.level - 1, 0)):
        folder = folder.parent
    if node.level == 0:
        folder = ROOT
    for part in (node.module or "").split(".") if node.module else ():
        folder = folder / part
    return (folder / f"{name}.py").is_file() or (folder / name / "__init__.py").is_file()


def private_reaches(path: Path, tree: ast.AST) -> list[tuple[int, str]]:
    """(line, what) for every private name imported from another module and every private
    attribute read off another module's object."""
    found = []
    own = _defined(tree)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            for alias in node.names:
                if _is_private(alias.name) and not _is_module(path, node, alias.name):
                    found.append((node.lineno, f"imports {alias.name} from "
                                               f"{'.' * node.level}{node.module or ''}"))
        elif (isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Load)
              and _is_private(node.attr) and node.attr not in NAMEDTUPLE_API
              and node.attr not in own):
            base = node.value
            if isinstance(base, ast.Name) and base.id in ("self", "cls"):
                continue
            if isinstance(base, ast.Call) and getattr(base.func, "id", None) in ("super", "type"):
                continue
            found.append((node.lineno, f"reads {ast.unparse(base)}.{node.attr}"))
    return found


def _sources() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")
                  if "__pycache__" not in p.parts)


def _problems() -> tuple[list[str], set[str]]:
    """(the reports not allowed, with their lines; the ALLOWED entries that matched)."""
    problems, used = [], set()
    for path in _sources():
        tree = ast.parse(path.read_text(), str(path))
        rel = path.relative_to(ROOT).as_posix()
        for line, what in string_dispatches(tree) + private_reaches(path, tree):
            key = f"{rel}: {what}"
            if key in ALLOWED:
                used.add(key)
            elif key not in PENDING:
                problems.append(f"{rel}:{line}: {what}")
    return problems, used


def test_kinds_and_roles_come_from_their_registries():
    assert {"R1", "R3", "SO3", "Rn"} <= KINDS
    assert {"rigid.position", "random_walk", "white"} <= ROLES and "" not in ROLES


def test_no_string_dispatch_and_no_private_reach():
    assert len(_sources()) > 100
    problems, _ = _problems()
    assert not problems, ("ask the object (docs/interfaces.md), or give the name a public "
                          "home:\n" + "\n".join(problems))


def test_every_allowed_reach_is_still_there():
    _, used = _problems()
    stale = sorted(set(ALLOWED) - used)
    assert not stale, ("these ALLOWED entries of tests/house/test_dispatch.py match nothing "
                       "now; delete them:\n" + "\n".join(stale))


@pytest.mark.parametrize("code, expected", [
    ('if s.kind == "SO3": pass', 1), ('x = kind in ("R1", "R3")', 1),
    ('y = str(slot.kind) != "R3"', 1), ('z = s.role != "rigid.position"', 1),
    ('w = role in ("white", "input")', 1), ('ok = link.role == "gcs"', 0),
    ('ok = s.kind.is_rotation', 0), ('ok = d.kind == "normal"', 0),
    ('ok = a.dtype.kind == "i"', 0), ('ok = manifold == "R3"', 0),
    ('ok = s.role is SlotRole.WHITE', 0),
])
def test_the_dispatch_rule_sees_what_it_should(code, expected):
    assert len(string_dispatches(ast.parse(code))) == expected


@pytest.mark.parametrize("code, expected", [
    ("from .codegen import _renamed", 1), ("v = meas._name", 1), ("v = a.b._c", 1),
    ("from .. import _deprecated", 0), ("from ..parts import _declarations", 0),
    ("v = self._x; w = cls._y; u = super()._z", 0), ("p = P._make(t); q = p._replace(a=1)", 0),
    ("m._name_ = 'x'", 0), ("class A:\n    def __init__(s): s._x = 1\n"
                             "    def __eq__(s, o): return o._x == s._x", 0),
    ("def _helper(): pass\nv = Thing._helper", 0),
])
def test_the_reach_rule_sees_what_it_should(code, expected):
    path = ROOT / "manta" / "stepping" / "sim.py"       # a real module: . and .. resolve
    assert len(private_reaches(path, ast.parse(code))) == expected
