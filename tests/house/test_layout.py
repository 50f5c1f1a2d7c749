"""The tests mirror the package: tests/<package path>/test_<module>[_<aspect>].py, where
<package path> is a package of the repository (manta/parts/sensor, bridge/px4, fmu, ...) and
<module> one of its modules, subpackages or source folders (fmu/c). Cross-cutting suites live
in the few folders of CROSS_CUTTING; helpers live in tests/support/ (on sys.path, no tests).
Every test folder is a package (an __init__.py), so equal basenames in different folders
(tests/bridge/px4/test_codec.py, tests/bridge/ardupilot/test_codec.py) cannot collide."""
from __future__ import annotations

from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]
ROOT = TESTS.parent
SUPPORT = TESTS / "support"

#: Aspects that say when a test was written, not what it tests: fold such tests into the file of
#: the module they test.
HISTORY_ASPECTS = ("review", "reviews", "regression", "regressions", "misc", "more", "extra")

#: Folders of tests/ whose suites test no single module, and why.
CROSS_CUTTING = {
    "examples": "the examples under examples/ end to end (they use every stage)",
    "house": "the repository's own rules: the import graph, this layout",
}


def _test_files() -> list[Path]:
    return sorted(p for p in TESTS.rglob("test_*.py") if "__pycache__" not in p.parts)


def _module_names(package: Path) -> set[str]:
    """What a test file in the mirror of `package` may be named after: its modules (a leading
    underscore dropped: parts/_declarations.py -> test_declarations.py), subpackages and
    folders of sources (fmu/c)."""
    names = set()
    for child in package.iterdir():
        if child.name.startswith(".") or child.name == "__pycache__":
            continue
        if child.suffix == ".py" and child.stem != "__init__":
            names.add(child.stem.lstrip("_"))
        elif child.is_dir() and (any(child.glob("*.py")) or any(child.glob("*.c"))):
            names.add(child.name)
    return names


def layout_problems(files: list[Path]) -> list[str]:
    """Every test file that breaks the layout rule, with what it should be."""
    problems = []
    for path in files:
        rel = path.relative_to(TESTS)
        folder = rel.parent
        if folder == Path("."):
            problems.append(f"{rel}: a test directly in tests/; put it under tests/<package path>/")
            continue
        if folder.parts[0] in CROSS_CUTTING:
            continue
        if folder.parts[0] == "support":
            problems.append(f"{rel}: tests/support/ holds helpers only; move the test beside "
                            f"the module it tests")
            continue
        package = ROOT / folder
        if not (package / "__init__.py").is_file():
            problems.append(f"{rel}: {folder.as_posix()}/ is not a package of the repository; "
                            f"put the test under tests/<package path>/ or list its folder in "
                            f"CROSS_CUTTING with a reason")
            continue
        name = path.stem[len("test_"):]
        if any(word in HISTORY_ASPECTS for word in name.split("_")):
            problems.append(f"{rel}: {name!r} names when the tests were written; fold them into "
                            f"the test file of the module they test")
            continue
        modules = _module_names(package)
        if not any(name == m or name.startswith(m + "_") for m in modules):
            problems.append(f"{rel}: no module {name.split('_')[0]!r} in {folder.as_posix()}/; "
                            f"name it test_<module>[_<aspect>].py after one of "
                            f"{sorted(modules)}")
    return problems


def package_problems(files: list[Path]) -> list[str]:
    """Test folders (and their parents up to tests/) that are not packages."""
    folders = {TESTS}
    for path in files:
        folders.update(p for p in path.parents if p != TESTS.parent and TESTS in (p, *p.parents))
    return [f"{f.relative_to(ROOT).as_posix()}/ has no __init__.py (every test folder is a "
            f"package: equal basenames elsewhere would collide)"
            for f in sorted(folders) if not (f / "__init__.py").is_file()]


def test_pytest_collects_only_the_files_the_rule_reads():
    import tomllib
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    assert config["python_files"] == ["test_*.py"]


def test_every_test_file_mirrors_a_module_of_the_package():
    files = _test_files()
    assert len(files) > 50          # the rule is checked over the real tree, not an empty one
    problems = layout_problems(files)
    assert not problems, "\n".join(problems)


def test_every_test_folder_is_a_package_and_support_is_not():
    problems = package_problems(_test_files())
    assert not problems, "\n".join(problems)
    assert not (SUPPORT / "__init__.py").exists(), "tests/support/ is a folder on sys.path"


def test_the_rule_rejects_what_it_should():
    def fake(rel: str) -> Path:
        return TESTS / rel
    bad = layout_problems([fake("test_loose.py"), fake("manta/stepping/test_nothing.py"),
                           fake("scale/test_scale_batch.py"), fake("support/test_helper.py"),
                           fake("manta/stepping/test_sim_review.py"),
                           fake("manta/test_world_regressions.py")])
    assert len(bad) == 6, bad
    good = layout_problems([fake("manta/stepping/test_sim.py"), fake("fmu/test_c_fuzz.py"),
                            fake("manta/parts/test_declarations.py"),
                            fake("bridge/px4/test_codec_timing.py"), fake("examples/test_x.py")])
    assert good == []
