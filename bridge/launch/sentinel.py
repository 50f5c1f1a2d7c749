"""The sentinel: a small process that stops the autopilots' process groups when manta dies,
however it dies (kill -9 included), so that no autopilot outlives the command that started it.

    python -I bridge/launch/sentinel.py      (stdin: the read end of a pipe manta holds open)

(standard library only: it starts in a few milliseconds and holds little memory)

manta writes `+PGID` when it has started a process group and `-PGID` when it has stopped and
reaped it itself. When the pipe reaches EOF (manta closed it, exited, or was killed: the kernel
closes its end), every group still listed gets SIGTERM, then SIGKILL after the grace period
(`MANTA_SENTINEL_GRACE_S`, default 3 s). The sentinel runs in its own session, so a Ctrl-C in
manta's terminal does not reach it (manta stops the groups itself in order), and it ignores
SIGINT, SIGHUP and SIGTERM so that only the pipe ends it.
"""
from __future__ import annotations

import os
import signal
import sys
import time


def _alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:         # someone else's group now: not ours to signal
        return False


def _kill(pgids: set[int], grace_s: float) -> None:
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for pgid in sorted(pgids):
            try:
                os.killpg(pgid, sig)
            except (ProcessLookupError, PermissionError):
                pass
        deadline = time.monotonic() + grace_s
        while sig == signal.SIGTERM and time.monotonic() < deadline:
            if not any(_alive(p) for p in pgids):
                return
            time.sleep(0.05)


def watch(stream, grace_s: float) -> set[int]:
    """Read +PGID / -PGID lines until EOF; the groups still listed."""
    groups: set[int] = set()
    for line in stream:
        line = line.strip()
        if len(line) > 1 and line[0] in "+-" and line[1:].isdigit():
            (groups.add if line[0] == "+" else groups.discard)(int(line[1:]))
    return groups


def main() -> int:
    for sig in (signal.SIGINT, signal.SIGHUP, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    grace = float(os.environ.get("MANTA_SENTINEL_GRACE_S", "3"))
    groups = watch(sys.stdin, grace)
    if groups:
        _kill(groups, grace)
    return 0


if __name__ == "__main__":
    sys.exit(main())
