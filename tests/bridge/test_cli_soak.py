"""A short soak of `manta sitl --speed max` (bench/soak.py, which runs 2 simulated hours):
sessions in a loop against PX4's or ArduCopter's side of the link in its own process, each
from the initial state; the manta process's file descriptors and threads are the same at the end of every
session, its RSS does not grow from session to session, and every HIL_SENSOR is stamped exactly
(PX4) or servo frame answered (ArduPilot) exactly one tick after the last, to the microsecond.
The real autopilots' soaks are bench/soak.py's to run once they are built (not yet)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

SOAK = Path(__file__).resolve().parents[2] / "bench" / "soak.py"


@pytest.mark.slow
@pytest.mark.parametrize("autopilot, instance, ticks", [("px4", 41, 1500),
                                                         ("ardupilot", 43, 2400)])
def test_sessions_in_a_loop_leave_no_fd_thread_or_memory_behind(autopilot, instance, ticks):
    # 4 sessions of 6 simulated s each; instances 41 (PX4, TCP 4601), 43 (ArduPilot, UDP 9432)
    run = subprocess.run([sys.executable, str(SOAK), "--autopilot", autopilot, "--minutes",
                          "0.4", "--session-minutes", "0.1", "--instance", str(instance),
                          "--sample", "0.5", "--json"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-3000:]
    print(run.stdout)
    figures = json.loads(run.stdout.strip().splitlines()[-1])
    sessions = figures["sessions"]
    assert len(sessions) == 4 and figures["ticks_per_session"] == ticks
    assert all(s["clock_exact"] for s in sessions)
    assert all(abs(s["climb_m"] - 2.0) < 0.2 for s in sessions)   # it really flew each one
    assert len({s["fds"] for s in sessions}) == 1, sessions
    assert len({s["threads"] for s in sessions}) == 1, sessions
    rss = [s["rss_mb"] for s in sessions]
    assert rss[-1] - rss[1] < 2.0, rss     # MB, after the first session (warm-up)
