"""The house's import graph: manta, fmu and bridge import each other without cycles (imports in
function bodies included; `if TYPE_CHECKING:` blocks excluded), and manta never imports fmu or
bridge. A cycle means two modules that cannot be read, tested or moved one without the other."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("manta", "fmu", "bridge")


def _module_name(path: Path) -> tuple[str, bool]:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    is_package = parts[-1] == "__init__"
    return ".".join(parts[:-1] if is_package else parts), is_package


def _modules() -> dict[str, Path]:
    return {_module_name(p)[0]: p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")}


def _imports(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    typing_only: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            typing_only.update(id(n) for b in node.body for n in ast.walk(b))
    return [n for n in ast.walk(tree)
            if isinstance(n, (ast.Import, ast.ImportFrom)) and id(n) not in typing_only]


def _targets(module: str, is_package: bool, node: ast.Import | ast.ImportFrom,
             known: dict[str, Path]) -> set[str]:
    """The project modules an import statement names. `from pkg import sub` names pkg.sub (pkg's
    own body is one of its ancestors, added by `import_graph`)."""
    if isinstance(node, ast.Import):
        return {a.name for a in node.names if a.name in known}
    base = module if is_package else module.rpartition(".")[0]
    for _ in range(max(node.level - 1, 0)):
        base = base.rpartition(".")[0]
    prefix = (base + ("." + node.module if node.module else "")) if node.level else node.module
    subs = {f"{prefix}.{a.name}" for a in node.names}
    found = {s for s in subs if s in known}
    if subs - found and prefix in known:
        found.add(prefix)
    return found


def _ancestors(module: str) -> list[str]:
    parts = module.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def import_graph() -> dict[str, set[str]]:
    """Module -> the project modules importing it runs. Importing a.b.c also runs the packages
    a.b and a (their __init__), except those that are the importer's own ancestors: they are
    already running when it is imported."""
    known = _modules()
    graph = {}
    for name, path in known.items():
        is_package = path.name == "__init__.py"
        own = set(_ancestors(name))
        deps: set[str] = set()
        for node in _imports(ast.parse(path.read_text(encoding="utf-8"))):
            for target in _targets(name, is_package, node, known):
                deps.add(target)
                deps.update(a for a in _ancestors(target) if a in known and a not in own)
        graph[name] = deps - {name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[v] = min(low[v], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    found.append(sorted(comp))
    return found


def test_the_import_graph_has_no_cycles():
    graph = import_graph()
    assert len(graph) > 100  # the walk found the packages
    found = cycles(graph)
    assert not found, "import cycles (break each by moving the shared piece into a module both " \
                      "import):\n" + "\n".join(
                          " <-> ".join(c) + "\n    " + "; ".join(
                              f"{m} -> {sorted(graph[m] & set(c))}" for m in c) for c in found)


def test_manta_never_imports_fmu_or_bridge():
    graph = import_graph()
    wrong = {m: sorted(d for d in deps if d.split(".")[0] in ("fmu", "bridge"))
             for m, deps in graph.items() if m.split(".")[0] == "manta"}
    assert not {m: d for m, d in wrong.items() if d}


def test_a_cycle_through_a_package_init_is_found(tmp_path, monkeypatch):
    """a/__init__ imports a.x; b.y imports a.z: importing b.y runs a's __init__, so an import
    of b.y from a.x closes a cycle even though no module names a's __init__ directly."""
    for rel, text in {"a/__init__.py": "from . import x\n", "a/x.py": "from b import y\n",
                      "a/z.py": "", "b/__init__.py": "", "b/y.py": "from a import z\n"}.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    monkeypatch.setitem(globals(), "ROOT", tmp_path)
    monkeypatch.setitem(globals(), "PACKAGES", ("a", "b"))
    graph = import_graph()
    assert graph["b.y"] == {"a.z", "a"}
    assert cycles(graph) == [["a", "a.x", "b.y"]]


def test_the_cycle_finder_finds_a_planted_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


@pytest.mark.parametrize("folder", ["trace", "runtime", "stepping"])
def test_the_pipeline_stages_have_folders(folder):
    assert (ROOT / "manta" / folder / "__init__.py").is_file()
