"""Peer processes for the fleet tests (PX4's side: tests/support/px4_peer.py; ArduPilot's:
tests/support/ap_peer.py), and a script of actions run at world ticks on the bridge's
own thread (kill -9 a peer at tick k, start a new one at tick j), so a test is deterministic in
sim time whatever the machine's load."""
from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import Callable

SUPPORT = Path(__file__).resolve().parent
PX4_PEER = SUPPORT / "px4_peer.py"
AP_PEER = SUPPORT / "ap_peer.py"


def spawn(peer: Path, *args: str, output: bool = True) -> subprocess.Popen:
    """A peer process; `output=False` sends its output nowhere (a peer that will be killed)."""
    pipe = subprocess.PIPE if output else subprocess.DEVNULL
    return subprocess.Popen([sys.executable, str(peer), *args], stdout=pipe, stderr=pipe,
                            text=True, stdin=subprocess.DEVNULL)


def kill9(proc: subprocess.Popen) -> None:
    """SIGKILL, as a crash would: no close(), the kernel tears the sockets down."""
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(10)


class Script:
    """An observer: `at(n, action)` runs action() once when the world reaches tick n (or the
    first tick after it), `when(predicate, action)` once when predicate(n) first holds; it
    records every tick's sim time, and the values of the signals `trace` names at every tick
    (`trace[name][n]`)."""

    def __init__(self, trace: tuple[str, ...] = ()) -> None:
        self.actions: list[tuple[Callable[[int], bool], Callable[[], None]]] = []
        self.times: list[int] = []
        self.trace: dict[str, dict[int, list[float]]] = {name: {} for name in trace}
        self.sessions = 0

    def at(self, n: int, action: Callable[[], None]) -> None:
        self.when(lambda k: k >= n, action)

    def when(self, predicate: Callable[[int], bool], action: Callable[[], None]) -> None:
        self.actions.append((predicate, action))

    def on_session_start(self, links, dt_us) -> None:
        self.sessions += 1

    def on_tick(self, n, time_us, values, links) -> None:
        self.times.append(time_us)
        for name, kept in self.trace.items():
            kept[n] = list(values[name])
        for item in list(self.actions):
            if item[0](n):
                self.actions.remove(item)
                item[1]()

    def on_session_end(self, summary) -> None: ...


def strictly_increasing(times: list[int]) -> bool:
    return all(b > a for a, b in zip(times, times[1:]))


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def threads() -> int:
    return threading.active_count()


def rss_kib() -> int:
    """This process's resident set now (KiB), from /proc (ru_maxrss is a high-water mark)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


class Cycler:
    """An observer killing (SIGKILL) the peer of link `index` once it has joined and sent
    `answers` commands (`link.stats[key]`), and starting the next one, `cycles` times; then
    `finish()`. It samples this process's open fds, threads, resident memory and live sockets
    just before the kill of cycle `warm` and of the last cycle (the same phase of a cycle)."""

    def __init__(self, lockstep, index: int, start, *, cycles: int, key: str, answers: int = 20,
                 warm: int = 5, finish=None) -> None:
        self.ls, self.index, self.start, self.cycles = lockstep, index, start, cycles
        self.key, self.answers, self.warm, self.finish = key, answers, warm, finish
        self.done = 0
        self.proc = start()
        self.samples: dict[str, tuple] = {}

    def on_session_start(self, links, dt_us) -> None: ...

    def on_session_end(self, summary) -> None: ...

    def on_tick(self, n, time_us, values, links) -> None:
        link = self.ls.links[self.index]
        if self.proc is None or not link.joined or link.stats[self.key] < self.answers:
            return
        if self.done in (self.warm, self.cycles - 1):
            self.samples["warm" if self.done == self.warm else "last"] = (
                open_fds(), threads(), rss_kib(), live_sockets())
        kill9(self.proc)
        self.done += 1
        self.proc = self.start() if self.done < self.cycles else None
        if self.proc is None and self.finish is not None:
            self.finish()


def live_sockets() -> int:
    import gc
    import socket
    gc.collect()
    return sum(isinstance(o, socket.socket) and o.fileno() >= 0 for o in gc.get_objects())


def serve_cycles(ls, cycler: Cycler, survivor: subprocess.Popen, *observers):
    """Serve one world session of `ls` while `cycler` kills and restarts its peer; the links
    are closed and every peer process still alive is killed, whatever happens. Returns the
    session's summary."""
    from bridge.core.scheduler import close
    ls.observers += [cycler, *observers]
    try:
        (summary,) = ls.serve(1, connect_timeout_s=90)
    finally:
        close(ls)
        for p in (survivor, cycler.proc):
            if p is not None and p.poll() is None:
                kill9(p)
    return summary


def serve_and_collect(ls, procs: list[subprocess.Popen], again: list[subprocess.Popen], *,
                      survivors: tuple[int, ...] = (0, 2), timeout_s: float = 120):
    """Serve one world session of `ls` with peers `procs` (and `again`, a peer started during
    the session to rejoin); the links are closed and every peer's report collected, whatever
    happens. Returns (summary, the survivors' reports, the rejoined peer's report or None)."""
    from bridge.core.scheduler import close
    from peer_process import collect
    try:
        (summary,) = ls.serve(1, connect_timeout_s=90)
    finally:
        close(ls)
        reports = [collect(procs[k], timeout_s) for k in survivors]
        rejoined = collect(again[0], timeout_s) if again else None
    return summary, reports, rejoined
