"""The real mixed fleet (issue 25 item 6), with the real binaries (skipped without them:
tests/support/peers.py names the variables and the builds): `MANTA_SWARM_N=2 manta sitl
examples/swarm.py --map fleet.toml --px4 BUILD --ardupilot arducopter` starts a real PX4 for
quad0 and a real ArduCopter for quad1 (at its own defaults, SIM_RATE_HZ 1200) in one world,
gets both ready, and both take off, hover and land at once, each in its own lockstep: PX4 every
4 ms, ArduCopter framed at 1000 Hz, which it follows (its frame_rate judged in every frame after
the first stepped one, never refused; the bridge says once that its SIM_RATE_HZ lies above
1000). Then SIGINT stops manta and both autopilots. PX4 and ArduPilot instance 12."""
from __future__ import annotations

import csv
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import launch_fakes as fakes
import pytest
from peers import require

from tests.bridge.launch.test_command import read_until

ROOT = Path(__file__).resolve().parents[3]
SWARM = ROOT / "examples" / "swarm.py"
K = 12
FLEET = '[crafts.quad0]\nautopilot = "px4"\n[crafts.quad1]\nautopilot = "ardupilot"\n'
ALT = 3.0
HOLD_S = 10.0


def copter_defaults(binary: Path) -> list[str]:
    """ArduCopter's own copter.parm beside its build (build/sitl/bin/arducopter), if there."""
    parm = binary.resolve().parents[3] / "Tools" / "autotest" / "default_params" / "copter.parm"
    return ["--defaults", str(parm)] if parm.is_file() else []


def fly(url: str, kind: str, out: dict) -> None:
    """A ground station: take off to ALT, hold HOLD_S s of the autopilot's time, land; what it
    saw in `out` (max relative altitude, landed, the texts)."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil
    M = mavutil.mavlink
    mav = mavutil.mavlink_connection(url, source_system=255, source_component=190)
    state = {"boot": 0.0, "alt": 0.0, "armed": False}
    out.update(max_alt=0.0, landed=False, texts=[])

    def pump(until, wall_s: float, what: str, every=None) -> None:
        end, again = time.monotonic() + wall_s, 0.0
        while not until():
            if time.monotonic() > end:
                raise AssertionError(f"{kind}: {what} not in {wall_s} s: {out['texts'][-6:]}")
            if every is not None and time.monotonic() > again:
                every()
                again = time.monotonic() + 2.0
            mav.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            m = mav.recv_match(blocking=True, timeout=0.05)
            while m is not None:
                t = m.get_type()
                if getattr(m, "time_boot_ms", None) is not None:
                    state["boot"] = max(state["boot"], m.time_boot_ms / 1000.0)
                if t == "HEARTBEAT" and m.get_srcComponent() == 1 and m.type != M.MAV_TYPE_GCS:
                    state["armed"] = bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
                elif t == "GLOBAL_POSITION_INT":
                    state["alt"] = m.relative_alt / 1000.0
                    out["max_alt"] = max(out["max_alt"], state["alt"])
                elif t == "STATUSTEXT":
                    out["texts"].append(m.text)
                m = mav.recv_match(blocking=False)

    def command(cmd, *p) -> None:
        p = list(p) + [0.0] * (7 - len(p))
        mav.mav.command_long_send(1 if kind == "ardupilot" else 1 + K, 1, cmd, 0, *p)

    try:
        if kind == "ardupilot":
            mav.mav.request_data_stream_send(1, 0, M.MAV_DATA_STREAM_ALL, 10, 1)
            pump(lambda: state["boot"] > 15.0, 300, "its clock")
            command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4)   # GUIDED
            pump(lambda: state["armed"], 180, "arming",
                 lambda: command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1))
            pump(lambda: state["alt"] > 1.0, 120, "the takeoff",
                 lambda: command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, ALT))
        else:
            pump(lambda: state["boot"] > 15.0, 300, "its clock")
            command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 3)
            pump(lambda: state["armed"], 180, "arming",
                 lambda: command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1))
            command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
            pump(lambda: state["alt"] > 1.0, 120, "the takeoff")
        t0 = state["boot"]
        pump(lambda: state["boot"] > t0 + HOLD_S, 300, "the hold")
        if kind == "ardupilot":
            command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 9)   # LAND
        else:
            command(M.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
        pump(lambda: not state["armed"], 300, "the landing and disarm")
        out["landed"] = True
    except AssertionError as e:
        out["error"] = str(e)
    finally:
        mav.close()


@pytest.mark.slow
def test_the_real_px4_and_the_real_arducopter_fly_in_one_world(tmp_path):
    build, binary = require("px4"), require("arducopter")
    (tmp_path / "fleet.toml").write_text(FLEET)
    proc = subprocess.Popen(
        [sys.executable, "-m", "manta.cli", "sitl", str(SWARM), "--map",
         str(tmp_path / "fleet.toml"), "--px4", str(build), "--ardupilot", str(binary),
         *copter_defaults(binary), "--instance", str(K), "--speed", "max",
         "--ready-timeout", "900",      # (ArduCopter's EKF: ~40 s of its time, slow when loaded)
         "--quiet", "--no-plot", "--log", str(tmp_path / "out")],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT,
        env={**os.environ, "MANTA_SWARM_N": "2"})
    pids: list[int] = []
    try:
        text = read_until(proc, r"every autopilot is ready|manta sitl:", timeout_s=1000)
        assert "every autopilot is ready" in text, text
        pids = [int(p) for p in re.findall(r"\[launch\] started .*: pid (\d+)", text)]
        assert len(pids) == 2
        drained: list[str] = []
        threading.Thread(target=lambda: drained.extend(proc.stdout), daemon=True).start()
        seen = {"px4": {}, "ardupilot": {}}
        # PX4 on its API link (14580 + K answers whoever speaks to it; the launcher holds the
        # ground-station port for its heartbeat and readiness), ArduCopter on SERIAL1
        flights = [threading.Thread(target=fly, args=(f"udpout:127.0.0.1:{14580 + K}", "px4",
                                                      seen["px4"])),
                   threading.Thread(target=fly, args=(f"tcp:127.0.0.1:{5762 + 10 * K}",
                                                      "ardupilot", seen["ardupilot"]))]
        for f in flights:
            f.start()
        for f in flights:
            f.join(900)
        proc.send_signal(signal.SIGINT)
        proc.wait(60)
    finally:
        proc.kill()
        proc.wait()
    out = text + "".join(drained)
    for kind in ("px4", "ardupilot"):
        assert "error" not in seen[kind] and seen[kind]["landed"], (kind, seen[kind], out[-3000:])
        assert seen[kind]["max_alt"] > ALT - 1.0, (kind, seen[kind])
    assert "sends frames at" not in out and "left craft 'quad1'" not in out.split("[launch] "
                                                                                 "stopped")[0]
    assert re.search(r"ArduPilot's SIM_RATE_HZ is above the bridge's 1000 Hz", out), out[-3000:]
    assert fakes.wait_gone(pids, 20) == [], "an autopilot outlived manta"
    with open(tmp_path / "out" / "flight_1.csv") as f:
        rows = list(csv.DictReader(f))
    for craft in ("quad0", "quad1"):
        top = max(float(r[f"{craft}.up"]) for r in rows)
        assert top > ALT - 1.0, (craft, top)        # manta's truth: both flew
