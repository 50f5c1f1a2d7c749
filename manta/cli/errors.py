"""What a user of the `manta` command fixes, said in one line.

A command raises `CommandError` (or lets `user_errors()` turn a bad model file, a missing file
or a world that cannot run into one); `manta.cli.main` prints it once, after the command's
prefix (`manta run: examples/x.py:4: ...`), and exits with its code. Anything else is a bug and
keeps its traceback.
"""
from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


class CommandError(Exception):
    """A usage error of a command: `main` prints `<command>: <message>` and exits with `code`
    (2 by default, as argparse does for a bad argument)."""

    def __init__(self, message: str, *, code: int = 2) -> None:
        super().__init__(message)
        self.code = code


def one_line(text: str) -> str:
    """A message of several lines (`World.finalize:\\n  a\\n  b`) as one (`World.finalize: a; b`)."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    out = lines[0] if lines else ""
    for ln in lines[1:]:
        out += (" " if out.endswith(":") else "; ") + ln
    return out


@contextmanager
def user_errors(*, code: int = 2) -> Iterator[None]:
    """Loading a MODEL.py and building its world: a bad file (`ModelFileError`), a missing one
    and a world or part refused with a ValueError (which names the part and the fix) become a
    `CommandError` of one line."""
    try:
        yield
    except (ValueError, FileNotFoundError) as e:   # ModelFileError is a ValueError
        raise CommandError(one_line(str(e)), code=code) from e
