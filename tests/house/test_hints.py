"""Hints and messages a user of a pip-installed manta can act on.

- The distribution is `manta-sim` ("manta" on PyPI is Joyent's Manta SDK): an install hint names
  `manta-sim[...]`, or a checkout's `pip install -e '.[...]'`, never `manta[...]`.
- A message (a string in the packages that is not a docstring) names a page as `manta docs PAGE`,
  not as a repository path (docs/X.md, examples/X.py, fmu/README.md), which a pip install lacks;
  and every `manta docs PAGE` it names is a page that `manta docs` has.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

from manta.cli.docs import pages

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("manta", "fmu", "bridge")
#: Everything a user or a developer reads an install hint in.
HINT_SOURCES = PACKAGES + ("docs", "examples", "tests", "bench", "README.md", "CONTRIBUTING.md",
                           "Makefile", ".ci", "fmu/README.md")
#: `pip install` and its flags, then a requirement naming the project by the wrong name.
WRONG = re.compile(r"pip install(?:\s+-\S+)*\s+['\"]?manta(?![-\w])")
#: Code that reads its own metadata by the distribution's old name.
OLD_METADATA = re.compile(r"""(?:version|distribution|metadata|files|requires)\(\s*['"]manta['"]""")
REPO_PATH = re.compile(r"\b(?:docs/[\w-]+\.md|examples/[\w-]+\.\w+|fmu/README\.md)")
DOCS_PAGE = re.compile(r"manta docs ([a-z][\w-]*)")


def _files(names) -> list[Path]:
    out = []
    for name in names:
        p = ROOT / name
        out += sorted(q for q in p.rglob("*") if q.is_file() and q.suffix in
                      (".py", ".md", ".toml", "")) if p.is_dir() else [p]
    return [p for p in out if "__pycache__" not in p.parts and p != Path(__file__)]


def wrong_hints(text: str) -> list[str]:
    """The lines of `text` with an install hint that names the project `manta`."""
    return [line.strip() for line in text.splitlines() if WRONG.search(line)]


def test_every_install_hint_names_the_distribution_manta_sim():
    found = [f"{p.relative_to(ROOT)}: {line}" for p in _files(HINT_SOURCES)
             for line in wrong_hints(p.read_text(errors="replace"))]
    assert not found, ("install hints name 'manta' (on PyPI another project); write "
                       "pip install 'manta-sim[view]' or, for a checkout, "
                       "pip install -e '.[view]':\n" + "\n".join(found))


def test_the_hint_check_catches_the_old_name():
    text = ("MSG = \"needs Rerun: pip install 'manta[view]'\"\n"
            "OK = \"pip install 'manta-sim[view]' or pip install -e '.[view]'\"\n"
            "ALSO_BAD = 'pip install -q manta'\n"
            "FINE = 'pip install mantaray; pip install manta_sim'\n")
    assert [w.split(" = ")[0] for w in wrong_hints(text)] == ["MSG", "ALSO_BAD"]


def test_metadata_is_read_by_the_distribution_name():
    from importlib.metadata import version

    import manta
    assert version("manta-sim") == manta.__version__
    found = [f"{p.relative_to(ROOT)}: {line.strip()}" for p in _files(PACKAGES + ("tests",))
             if p.suffix == ".py" for line in p.read_text().splitlines()
             if OLD_METADATA.search(line)]
    assert not found, "the distribution is manta-sim:\n" + "\n".join(found)
    assert OLD_METADATA.search('return version("manta")')
    assert not OLD_METADATA.search('return version("manta-sim")')


def _docstrings(tree: ast.AST) -> set[int]:
    return {id(n.body[0].value) for n in ast.walk(tree)
            if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
            and n.body and isinstance(n.body[0], ast.Expr)
            and isinstance(n.body[0].value, ast.Constant)}


def message_strings(path: Path) -> list[tuple[int, str]]:
    """The string constants of a module that are not docstrings (f-strings' pieces included)."""
    tree = ast.parse(path.read_text(), str(path))
    docs = _docstrings(tree)
    return [(n.lineno, n.value) for n in ast.walk(tree) if isinstance(n, ast.Constant)
            and isinstance(n.value, str) and id(n) not in docs]


def test_messages_name_pages_a_pip_install_has():
    known = set(pages())
    problems = []
    for path in _files(PACKAGES):
        if path.suffix != ".py":
            continue
        for line, text in message_strings(path):
            where = f"{path.relative_to(ROOT)}:{line}"
            problems += [f"{where}: {m} (a pip install has no such file: write `manta docs "
                         f"PAGE`)" for m in REPO_PATH.findall(text)]
            problems += [f"{where}: `manta docs {m}` is no page (the pages: "
                         f"{', '.join(sorted(known))})" for m in DOCS_PAGE.findall(text)
                         if m not in known]
    assert not problems, "\n".join(problems)


def test_the_message_check_reads_strings_not_docstrings(tmp_path):
    mod = tmp_path / "mod.py"
    mod.write_text('"""See docs/sitl.md."""\n'
                   'def f():\n    """docs/models.md"""\n'
                   '    raise ValueError(f"no ground: see examples/px4_quadrotor.py ({1})")\n')
    texts = [t for _, t in message_strings(mod)]
    assert [REPO_PATH.findall(t) for t in texts if REPO_PATH.search(t)] == [
        ["examples/px4_quadrotor.py"]]
