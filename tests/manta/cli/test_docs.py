"""`manta docs`: the pages a checkout reads in docs/ and a wheel carries as package data."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from manta.cli import docs, main

ROOT = Path(__file__).resolve().parents[3]


def test_a_checkout_lists_every_page_of_docs_and_fmu_readme():
    found = docs.pages()
    assert set(found) == {p.stem for p in (ROOT / "docs").glob("*.md")}
    assert found["sitl"] == ROOT / "docs" / "sitl.md"
    assert found["fmu"] == ROOT / "fmu" / "README.md"     # docs/fmu.md only includes it


@pytest.mark.parametrize("name", ["sitl", "sitl.md", "docs/sitl.md"])
def test_a_page_prints_its_text_or_its_path(name, capsys):
    assert main(["docs", name]) == 0
    assert capsys.readouterr().out == (ROOT / "docs" / "sitl.md").read_text()
    assert main(["docs", name, "--path"]) == 0
    assert capsys.readouterr().out == f"{ROOT / 'docs' / 'sitl.md'}\n"


def test_the_list_gives_each_page_its_title(capsys):
    assert main(["docs"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "models         Model files (`MODEL.py`): one contract for `manta run`, " \
           "`manta campaign` and Python" in lines
    assert any(line.startswith("fmu            fmu: a manta tick as an FMI") for line in lines)


def test_an_unknown_page_is_one_line_naming_the_pages(capsys):
    assert main(["docs", "sitll"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("manta docs: no page 'sitll'; the pages are ") and " sitl" in err
    assert err.count("\n") == 1


def test_no_pages_at_all_says_to_reinstall(monkeypatch, tmp_path):
    monkeypatch.setattr(docs, "PLACES", (tmp_path / "a", tmp_path / "b"))
    with pytest.raises(docs.DocsError, match="installed without its docs: reinstall it"):
        docs.pages()


@pytest.mark.slow
def test_a_wheel_carries_the_pages_and_manta_docs_reads_them(tmp_path):
    """What a `pip install manta-sim` gets: docs/*.md as manta/_docs, fmu/README.md beside fmu.
    Built from a copy of the sources (a build/ folder left in the checkout would leak into it)."""
    src = tmp_path / "src"
    for name in ("manta", "fmu", "bridge", "docs"):
        shutil.copytree(ROOT / name, src / name,
                        ignore=shutil.ignore_patterns("__pycache__", "*.so", "_docs"))
    for name in ("setup.py", "pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                            "-q", "-w", str(tmp_path), str(src)],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    wheel, = tmp_path.glob("manta_sim-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {f"manta/_docs/{p.name}" for p in (ROOT / "docs").glob("*.md")} <= names
    assert "fmu/README.md" in names
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    # Run from elsewhere, the unpacked wheel first on the path: no checkout in sight.
    code = ("import manta.cli.docs as d, sys; p = d.page('fmu'); q = d.page('sitl');"
            "print(p); print(q); sys.stdout.write(q.read_text()[:30])")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, env={**os.environ, "PYTHONPATH": str(site)})
    assert out.returncode == 0, out.stderr
    fmu_page, sitl_page, head = out.stdout.split("\n", 2)
    assert fmu_page == str(site / "fmu" / "README.md")
    assert sitl_page == str(site / "manta" / "_docs" / "sitl.md")
    assert head == (ROOT / "docs" / "sitl.md").read_text()[:30]
