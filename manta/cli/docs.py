"""`manta docs [PAGE]`: the documentation pages, in an installed manta as in a checkout.

A wheel carries the repository's docs/*.md as package data (`manta/_docs/`, mapped in setup.py),
and fmu's page is fmu/README.md (package data of fmu); a checkout (`pip install -e .`) reads them
where they are, docs/ beside the package (entry point `manta.commands: docs`). Messages name a
page as `manta docs sitl`, an address that exists wherever manta is installed (the repository
paths docs/... do not after a pip install).
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Any

from .errors import CommandError

_HERE = Path(__file__).resolve().parents[1]     # the manta package
#: Where the pages are: a wheel's package data first, then a checkout's docs/ folder.
PLACES = (_HERE / "_docs", _HERE.parent / "docs")
#: A page that is one snippet line (`--8<-- "fmu/README.md"`, as the site includes it) is the file
#: it names, relative to the folder that holds the packages (the checkout, or site-packages).
_SNIPPET = re.compile(r'\A--8<--\s+"([^"]+)"\s*\Z')


class DocsError(CommandError, LookupError):
    """A page that is not there (the message names the pages that are)."""


def pages() -> dict[str, Path]:
    """Page name -> its Markdown file, from the first of PLACES that has any pages."""
    for place in PLACES:
        found = sorted(place.glob("*.md"))
        if found:
            return {p.stem: _resolve(p) for p in found}
    raise DocsError(f"no pages in {' or '.join(str(p) for p in PLACES)}; this "
                    f"manta was installed without its docs: reinstall it "
                    f"(pip install --force-reinstall manta-sim)")


def _resolve(page: Path) -> Path:
    m = _SNIPPET.match(page.read_text(encoding="utf-8"))
    return _HERE.parent / m.group(1) if m else page


def page(name: str) -> Path:
    """The file of page `name` (`sitl`; `sitl.md` and `docs/sitl.md` name it too)."""
    stem = Path(name).stem if name.endswith(".md") else name
    known = pages()
    if stem not in known:
        raise DocsError(f"no page {name!r}; the pages are {', '.join(known)}")
    if not known[stem].is_file():
        raise DocsError(f"page {stem!r} points to {known[stem]}, which is missing; "
                        f"reinstall manta (pip install --force-reinstall manta-sim)")
    return known[stem]


def title(path: Path) -> str:
    """A page's first heading, without its `#`s (the file name where it has none)."""
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            return line.lstrip("#").strip()
    return path.name


def _docs(args: argparse.Namespace) -> int:
    if args.page is None:
        for name, path in pages().items():
            print(f"{name:14s} {path if args.path else title(path)}")
        print("\nmanta docs PAGE prints one (--path: where its file is)")
        return 0
    path = page(args.page)
    if args.path:
        print(path)
    else:
        sys.stdout.write(path.read_text(encoding="utf-8"))
    return 0


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add `docs` to the `manta` command's subparsers (the `manta.commands` entry point)."""
    p = subparsers.add_parser("docs", help="print a documentation page (`manta docs` lists them)",
                              description="The documentation pages installed with manta: "
                                          "`manta docs` lists them, `manta docs sitl` prints one.")
    p.add_argument("page", nargs="?", default=None, help="a page's name (models, sitl, ...)")
    p.add_argument("--path", action="store_true", help="print the page's file, not its text")
    p.set_defaults(func=_docs)
    return p
