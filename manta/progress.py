"""Progress bars for long user-facing runs (tqdm; silent for short runs and non-terminals)."""
from __future__ import annotations

import contextlib
import sys
from typing import Iterator, Protocol

_MIN_STEPS = 20_000  # below this a run is short enough to need no bar


class Bar(Protocol):
    """What a run does with its bar: count `n` more steps done."""

    def update(self, n: int = 1) -> None: ...


class _Null:
    def update(self, n: int = 1) -> None:
        pass


@contextlib.contextmanager
def progress_bar(total: int, desc: str, *, enabled: bool | None = None, unit: str = "tick"
                 ) -> Iterator[Bar]:
    """A tqdm bar when `enabled` (None: when the run is long and stderr is a terminal)."""
    if enabled is None:
        enabled = total >= _MIN_STEPS and sys.stderr.isatty()
    if not enabled:
        yield _Null()
        return
    from tqdm import tqdm
    with tqdm(total=total, desc=desc, unit=unit, mininterval=0.5) as bar:
        yield bar
