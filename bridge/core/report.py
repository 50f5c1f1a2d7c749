"""How the bridge speaks to a person: one `Reporter` callable, `report(kind, message)`.

Kinds: "info", "warning", "watchdog", "session". The default writes to the `bridge` logger;
the CLI prints; tests collect.
"""
from __future__ import annotations

import logging
import time
from typing import Callable

Reporter = Callable[[str, str], None]
_log = logging.getLogger("bridge")


def default_reporter(kind: str, message: str) -> None:
    level = logging.WARNING if kind in ("warning", "watchdog") else logging.INFO
    _log.log(level, "%s: %s", kind, message)


class Collect:
    """A reporter that keeps every (kind, message), for tests and summaries."""

    def __init__(self, also: Reporter | None = None) -> None:
        self.events: list[tuple[str, str]] = []
        self.times: list[float] = []        # time.monotonic() of each event
        self.also = also

    def __call__(self, kind: str, message: str) -> None:
        self.events.append((kind, message))
        self.times.append(time.monotonic())
        if self.also:
            self.also(kind, message)

    def of(self, kind: str) -> list[str]:
        return [m for k, m in self.events if k == kind]
