"""Fake autopilot installs for the launcher's tests (tests/bridge/launch/): a PX4 build folder
(bin/px4, etc/) and an ArduPilot binary whose program is a small shell script running
tests/support/fake_px4.py or fake_ardupilot.py with a chosen MANTA_FAKE_MODE, and the checks
that no process is left behind."""
from __future__ import annotations

import json
import os
import shlex
import sys
import time
from pathlib import Path

SUPPORT = Path(__file__).resolve().parent
FAKE_PX4 = SUPPORT / "fake_px4.py"
FAKE_ARDUPILOT = SUPPORT / "fake_ardupilot.py"


def _script(path: Path, fake: Path, env: dict[str, str]) -> Path:
    assigns = " ".join(f"{k}={shlex.quote(v)}" for k, v in env.items())
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"#!/bin/sh\n{assigns} exec {shlex.quote(sys.executable)} "
                    f"{shlex.quote(str(fake))} \"$@\"\n")
    path.chmod(0o755)
    return path


def px4_build(folder: Path, mode: str = "fly", **env: str) -> Path:
    """A PX4 build folder whose bin/px4 is the fake (MANTA_FAKE_MODE=mode, MANTA_FAKE_<K>=v
    for each keyword K)."""
    (folder / "etc").mkdir(parents=True, exist_ok=True)
    _script(folder / "bin" / "px4", FAKE_PX4, _env(mode, env))
    return folder


def ardupilot(path: Path, mode: str = "fly", **env: str) -> Path:
    """An ArduPilot binary at `path` that is the fake."""
    return _script(path, FAKE_ARDUPILOT, _env(mode, env))


def _env(mode: str, env: dict[str, str]) -> dict[str, str]:
    return {"MANTA_FAKE_MODE": mode, **{f"MANTA_FAKE_{k.upper()}": str(v)
                                        for k, v in env.items()}}


def fake_record(folder: Path, timeout_s: float = 30.0) -> dict:
    """The fake.json a fake autopilot wrote in its work folder (waits for it)."""
    path = folder / "fake.json"
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError):
            if time.monotonic() > deadline:
                raise AssertionError(f"no {path}: the fake autopilot did not start") from None
            time.sleep(0.05)


def alive(pid: int) -> bool:
    """Whether `pid` runs (a zombie, dead but not yet reaped, counts as gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def wait_gone(pids, timeout_s: float = 15.0) -> list[int]:
    """The pids still running after up to `timeout_s`."""
    deadline = time.monotonic() + timeout_s
    while True:
        left = [p for p in pids if alive(p)]
        if not left or time.monotonic() > deadline:
            return left
        time.sleep(0.05)


def sentinels_of(pid: int) -> list[int]:
    """The launcher's sentinel processes started by `pid`."""
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            cmd = Path(f"/proc/{entry}/cmdline").read_bytes().split(b"\0")
            stat = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if any(c.endswith(b"bridge/launch/sentinel.py") for c in cmd) and int(stat[1]) == pid:
            out.append(int(entry))
    return out
