"""Collecting a test peer process (the PX4 and ArduPilot peers print one JSON line at the end)."""
from __future__ import annotations

import json
import subprocess

import pytest


def collect(proc: subprocess.Popen, timeout: float) -> dict:
    """The peer's last stdout line as JSON; a peer that fails or says nothing fails the test."""
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    if proc.returncode != 0 or not out.strip():
        pytest.fail(f"peer process failed (rc {proc.returncode}):\n{err[-3000:]}")
    return json.loads(out.strip().splitlines()[-1])


def stop(proc: subprocess.Popen, *, timeout_s: float = 10.0) -> None:
    """Stop a child process: SIGTERM, up to `timeout_s` to exit, then SIGKILL (and reap it)."""
    proc.terminate()
    try:
        proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def start_sitl(*args: str, waiting: str = r"waiting for \w+ on (?:UDP )?127\.0\.0\.1:(\d+)"
               ) -> tuple[subprocess.Popen, int, list[str]]:
    """`manta sitl *args` in a subprocess, read until it says where it waits: (process, port,
    the lines it printed so far); a command that exits first fails the test with its output."""
    import re
    import sys
    proc = subprocess.Popen([sys.executable, "-m", "manta.cli", "sitl", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in proc.stdout:
        lines.append(line)
        found = re.search(waiting, line)
        if found:
            return proc, int(found.group(1)), lines
    proc.wait(10)
    pytest.fail(f"manta sitl did not start: {''.join(lines)}{proc.stderr.read()}")
