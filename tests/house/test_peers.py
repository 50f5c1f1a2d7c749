"""The peer finder (tests/support/peers.py): every peer program a test runs is found through
its variable, then PATH; a test without it skips naming the variable and the build command; a
variable set to something unusable fails. No test looks a peer up on its own, and docs/sitl.md
lists every variable."""
from __future__ import annotations

import ast
import stat
from pathlib import Path

import peers
import pytest

from tests.house.test_layout import ROOT, SUPPORT, TESTS


def _program(path: Path, *, executable: bool = True) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("#!/bin/sh\nexit 0\n")
    path.chmod(path.stat().st_mode | stat.S_IXUSR if executable else 0o644)
    return path


@pytest.fixture
def bare(monkeypatch, tmp_path):
    """No peer anywhere: every variable unset and PATH an empty folder."""
    for p in peers.PEERS.values():
        if p.variable:
            monkeypatch.delenv(p.variable, raising=False)
    empty = tmp_path / "empty-path"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    return empty


def test_the_variable_comes_first_then_path(bare, monkeypatch, tmp_path):
    on_path = _program(bare / "OMSimulator")
    assert peers.find("omsimulator") == on_path
    mine = _program(tmp_path / "elsewhere" / "OMSimulator")
    monkeypatch.setenv("MANTA_OMSIMULATOR", str(mine))
    assert peers.find("omsimulator") == peers.require("omsimulator") == mine
    monkeypatch.setenv("MANTA_OMSIMULATOR", "")            # empty: as if unset
    assert peers.find("omsimulator") == on_path


def test_a_missing_peer_skips_naming_its_variable_and_build(bare):
    assert peers.find("arduplane") is None
    with pytest.raises(pytest.skip.Exception) as skip:
        peers.require("arduplane")
    message = str(skip.value)
    assert "MANTA_ARDUPLANE" in message and "arduplane on PATH" in message
    assert "./waf configure --board sitl && ./waf plane" in message


@pytest.mark.parametrize("shape", ["missing", "not executable", "a folder"])
def test_a_variable_set_to_nothing_usable_fails_not_skips(bare, monkeypatch, tmp_path, shape):
    _program(bare / "fmusim")                              # PATH has one: still an error
    target = {"missing": tmp_path / "nope" / "fmusim",
              "not executable": _program(tmp_path / "fmusim", executable=False),
              "a folder": tmp_path}[shape]
    monkeypatch.setenv("MANTA_FMUSIM", str(target))
    with pytest.raises(peers.PeerError, match=r"MANTA_FMUSIM='.*': (no such file|not "
                                              r"executable|not a file)\. Point MANTA_FMUSIM "
                                              r"at Reference-FMUs' fmusim \(get it: "):
        peers.find("fmusim")
    with pytest.raises(pytest.fail.Exception, match="MANTA_FMUSIM="):
        peers.require("fmusim")


def test_px4_is_a_build_folder_named_by_itself_or_by_its_program(bare, monkeypatch, tmp_path):
    build = tmp_path / "px4_sitl_default"
    px4 = _program(build / "bin" / "px4")
    (build / "etc").mkdir()
    for value in (build, px4):
        monkeypatch.setenv("MANTA_PX4_BUILD", str(value))
        assert peers.find("px4") == build
    (bare / "px4").symlink_to(px4)                          # px4 on PATH: its build folder
    monkeypatch.delenv("MANTA_PX4_BUILD")
    assert peers.find("px4") == build.resolve()
    monkeypatch.setenv("MANTA_PX4_BUILD", str(tmp_path))     # a folder without bin/px4
    with pytest.raises(peers.PeerError, match="no executable bin/px4 in"):
        peers.find("px4")


def test_a_px4_on_path_outside_a_build_folder_is_an_error(bare, tmp_path):
    _program(bare / "px4")
    with pytest.raises(peers.PeerError, match=r"px4 on PATH \(.*\) is not in a PX4 SITL build "
                                              r"folder .*Set MANTA_PX4_BUILD"):
        peers.find("px4")
    (bare / "px4").unlink()
    (bare / "px4").symlink_to(_program(tmp_path / "half" / "bin" / "px4"))
    with pytest.raises(peers.PeerError, match="half has no etc folder"):
        peers.find("px4")


def test_the_cross_compilers_are_found_on_path_only_like_the_exporter(bare):
    """fmu/build.py finds a cross compiler on PATH only, so no variable could point a test
    at one the exporter would not use."""
    assert peers.PEERS["x86_64-w64-mingw32-gcc"].variable is None
    assert peers.find("aarch64-linux-gnu-gcc") is None
    gcc = _program(bare / "aarch64-linux-gnu-gcc")
    assert peers.find("aarch64-linux-gnu-gcc") == gcc


def test_an_unknown_peer_names_the_known_ones():
    with pytest.raises(KeyError, match="no peer 'qemu'.*qemu-aarch64"):
        peers.find("qemu")


def test_every_peer_has_a_variable_of_its_own_a_path_name_and_a_build_command():
    variables = [p.variable for p in peers.PEERS.values() if p.variable]
    assert len(variables) == len(set(variables))
    assert all(v.startswith("MANTA_") for v in variables)
    for p in peers.PEERS.values():
        assert p.path_names and p.build and p.what, p
    # the list of peers, each present
    assert {"px4", "arducopter", "arduplane", "omsimulator", "fmucheck", "fmusim", "wine",
            "qemu-aarch64"} <= set(peers.PEERS)


def test_docs_sitl_lists_every_peer_its_variable_and_path_names():
    rows = [line for line in (ROOT / "docs" / "sitl.md").read_text().splitlines()
            if line.startswith("| ")]
    for p in peers.PEERS.values():
        row = next((r for r in rows if f"`{p.name}`" in r.split("|")[1]), None)
        assert row is not None, f"docs/sitl.md's peers table has no row for {p.name}"
        cells = row.split("|")
        assert (f"`{p.variable}`" if p.variable else "none") in cells[2], (p.name, row)
        for name in p.path_names:
            assert f"`{name}`" in cells[3], (p.name, name, row)


#: where a test may name a peer's program for a lookup: the finder itself
_FINDER = SUPPORT / "peers.py"


def _lookups(path: Path, root: Path = ROOT) -> list[str]:
    """`shutil.which("<peer program>")` and `os.environ[.get]("<peer variable>")` in `path`."""
    names = {n for p in peers.PEERS.values() for n in p.path_names}
    variables = {p.variable for p in peers.PEERS.values() if p.variable}
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant):
            arg, func = node.args[0].value, node.func
            callee = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if (callee == "which" and arg in names) or (callee in ("get", "getenv")
                                                        and arg in variables):
                found.append(f"{path.relative_to(root)}:{node.lineno}: {callee}({arg!r})")
        elif (isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant)
              and node.slice.value in variables):
            found.append(f"{path.relative_to(root)}:{node.lineno}: [{node.slice.value!r}]")
    return found


def test_no_test_looks_a_peer_up_on_its_own():
    files = [p for folder in (TESTS, ROOT / "bench", ROOT / "examples")
             for p in folder.rglob("*.py") if "__pycache__" not in p.parts and p != _FINDER]
    assert len(files) > 100
    found = [hit for f in files for hit in _lookups(f)]
    assert not found, ("look peers up with tests/support/peers.py (`require(name)`), not on "
                       "your own:\n" + "\n".join(found))


def test_the_lookup_rule_sees_a_lookup(tmp_path):
    sneaky = tmp_path / "sneaky.py"
    sneaky.write_text('import os, shutil\nshutil.which("OMSimulator")\n'
                      'os.environ.get("MANTA_PX4_BUILD")\nos.environ["MANTA_WINE"]\n'
                      'shutil.which("gcc")\n')
    assert len(_lookups(sneaky, tmp_path)) == 3
