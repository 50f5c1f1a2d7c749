"""Process groups that die with manta: each autopilot runs in its own session (its own process
group, out of reach of the terminal's Ctrl-C, which manta handles), and one sentinel process
(bridge/launch/sentinel.py) per `Groups` holds the read end of a pipe whose write end only manta
holds (`python -I bridge/launch/sentinel.py`). manta stops the groups itself on a normal exit; when manta dies any other way (kill -9),
the kernel closes the pipe and the sentinel kills the groups.

PR_SET_PDEATHSIG alone would not do: it fires when the parent *thread* exits (a launcher
started from a short-lived thread would kill its autopilots early) and it reaches only the
direct child, not the processes PX4 forks for its shell commands.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import IO, Mapping, Sequence

SENTINEL = Path(__file__).with_name("sentinel.py")


class Groups:
    """Start processes each in its own process group, all watched by one sentinel."""

    def __init__(self, *, grace_s: float = 3.0) -> None:
        env = dict(os.environ, MANTA_SENTINEL_GRACE_S=str(grace_s))
        # the file itself, isolated (-I): the standard library only, not the `bridge` package
        # and what it imports (a second or more of CPU on a loaded machine)
        self._sentinel = subprocess.Popen(
            [sys.executable, "-I", str(SENTINEL)], stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
            env=env, text=True)
        self._pipe: IO[str] | None = self._sentinel.stdin
        self.live: dict[int, subprocess.Popen] = {}

    @property
    def sentinel_pid(self) -> int:
        return self._sentinel.pid

    def _tell(self, line: str) -> None:
        if self._pipe is not None:
            self._pipe.write(line + "\n")
            self._pipe.flush()

    def start(self, argv: Sequence[str], *, cwd: Path, env: Mapping[str, str],
              log: IO[bytes]) -> subprocess.Popen:
        """Start `argv` in a new session (pgid = its pid), output into `log`; the sentinel
        learns its group at once. Raises OSError when it cannot be executed."""
        proc = subprocess.Popen(list(argv), cwd=cwd, env=dict(env), stdout=log,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        self._tell(f"+{proc.pid}")
        self.live[proc.pid] = proc
        return proc

    def stop(self, proc: subprocess.Popen, *, timeout_s: float) -> int:
        """SIGTERM the process's group, SIGKILL it after `timeout_s`; its exit status."""
        pgid = proc.pid
        if proc.poll() is None:
            _signal(pgid, signal.SIGTERM)
            try:
                proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                _signal(pgid, signal.SIGKILL)
                proc.wait()
        # what the leader forked may outlive it (PX4's shell commands): the group goes too
        deadline = time.monotonic() + timeout_s
        while _group_alive(pgid) and time.monotonic() < deadline + 2.0:
            _signal(pgid, signal.SIGTERM if time.monotonic() < deadline else signal.SIGKILL)
            time.sleep(0.05)        # (a process stuck in the kernel may outlast SIGKILL a while)
        self._tell(f"-{pgid}")
        self.live.pop(pgid, None)
        return proc.returncode

    def close(self, *, timeout_s: float = 5.0) -> None:
        """Stop every group still live, then end the sentinel (EOF on its pipe)."""
        for proc in list(self.live.values()):
            self.stop(proc, timeout_s=timeout_s)
        if self._pipe is not None:
            try:
                self._pipe.close()
            except OSError:
                pass
            self._pipe = None
            try:
                self._sentinel.wait(timeout_s + 5.0)
            except subprocess.TimeoutExpired:
                self._sentinel.kill()
                self._sentinel.wait()


def _signal(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    return True
