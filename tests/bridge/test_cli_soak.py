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
@pytest.mark.parametrize("autopilot, instance, sessions, ticks", [("px4", 41, 4, 1500),
                                                                   ("ardupilot", 43, 3, 1200)])
def test_sessions_in_a_loop_leave_no_fd_thread_or_memory_behind(autopilot, instance, sessions,
                                                                ticks):
    # PX4: 4 sessions of 6 simulated s (instance 41, TCP 4601); ArduPilot: 3 of 3 s (43, UDP
    # 9432), whose session ends only when the next peer starts framing
    minutes = ticks * {"px4": 0.004, "ardupilot": 0.0025}[autopilot] / 60.0
    run = subprocess.run([sys.executable, str(SOAK), "--autopilot", autopilot, "--minutes",
                          repr(sessions * minutes), "--session-minutes", repr(minutes),
                          "--instance", str(instance),
                          "--sample", "0.5", "--json"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-3000:]
    print(run.stdout)
    figures = json.loads(run.stdout.strip().splitlines()[-1])
    done = figures["sessions"]
    assert len(done) == sessions and figures["ticks_per_session"] == ticks
    assert all(s["clock_exact"] for s in done)
    assert all(1.0 < s["climb_m"] < 2.3 for s in done)   # it flew each one (up to 2 m)
    assert len({s["fds"] for s in done}) == 1, done
    assert len({s["threads"] for s in done}) == 1, done
    rss = [s["rss_mb"] for s in done]
    assert rss[-1] - rss[1] < 2.0, rss     # MB, after the first session (warm-up)
