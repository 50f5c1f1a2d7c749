"""The launcher with the real autopilots (skipped without them: tests/support/peers.py names the
variable and the build): `manta sitl examples/px4_quadrotor.py --px4 BUILD` gets a real PX4
ready (its heartbeat and "Ready for takeoff"), and a kill -9 of manta takes PX4 with it;
`--ardupilot arducopter` gets ArduCopter ready (GPS fix, EKF with a position) and Ctrl-C stops
it. PX4 instance 10, ArduPilot instance 11 (this engineer's range)."""
from __future__ import annotations

import os
import re
import signal

import launch_fakes as fakes
import pytest
from peers import require

from tests.bridge.launch.test_command import read_until, sitl


def started_pid(text: str, name: str) -> int:
    found = re.search(rf"\[launch\] started {re.escape(name)}: pid (\d+)", text)
    assert found, text
    return int(found.group(1))


@pytest.mark.slow
def test_a_real_px4_gets_ready_and_goes_when_manta_is_killed(tmp_path):
    build = require("px4")
    proc = sitl("--px4", str(build), "--instance", "10", cwd=tmp_path)
    try:
        text = read_until(proc, r"every autopilot is ready|manta sitl:", timeout_s=400)
        assert "every autopilot is ready" in text, text
        px4 = started_pid(text, "PX4 instance 10 (none_iris)")
        assert fakes.alive(px4)
        assert re.search(r"PX4 instance 10 \(none_iris\) ready after [\d.]+ s", text)
        log = (tmp_path / "out" / "autopilots" / "px4_10" / "autopilot.log").read_text()
        assert "Ready for takeoff" in log
        sentinels = fakes.sentinels_of(proc.pid)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    assert fakes.wait_gone([px4, *sentinels], 20) == [], "PX4 outlived manta's kill -9"


@pytest.mark.slow
def test_a_real_arducopter_gets_ready_and_goes_on_ctrl_c(tmp_path):
    binary = require("arducopter")
    proc = sitl("--ardupilot", str(binary), "--instance", "11", cwd=tmp_path)
    try:
        text = read_until(proc, r"every autopilot is ready|manta sitl:", timeout_s=400)
        assert "every autopilot is ready" in text, text
        ap = started_pid(text, f"ArduPilot instance 11 ({binary.name})")
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert "[launch] stopped ArduPilot instance 11" in out
    assert fakes.wait_gone([ap], 20) == []
    assert (tmp_path / "out" / "autopilots" / "ardupilot_11" / "eeprom.bin").exists()


@pytest.mark.slow
def test_a_real_px4_with_an_unknown_airframe_ends_the_command_with_its_log(tmp_path):
    build = require("px4")
    proc = sitl("--px4", str(build), "--instance", "12", "--airframe", "no_such_airframe",
                cwd=tmp_path)
    out, _ = proc.communicate(timeout=300)
    assert proc.returncode == 2, out
    assert re.search(r"PX4 instance 12 \(no_such_airframe\) exited .*\(exit status \d+;", out)
    assert "Unknown model no_such_airframe" in out
