"""`manta sitl ... --autopilot ardupilot` end to end: the command in one process, the ArduPilot
peer in another; the .py and the FMU forms."""
from __future__ import annotations

import re
import subprocess
import sys

import pytest

from ardupilot_testkit import EXAMPLE, PEER, RATE, TICK_US, collect, fmu_model, fmu_path, \
    load_example


def start_sitl(*args: str) -> tuple[subprocess.Popen, int, list[str]]:
    proc = subprocess.Popen([sys.executable, "-m", "manta.cli", "sitl", *args, "--autopilot",
                             "ardupilot"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    lines = []
    for line in proc.stdout:
        lines.append(line)
        m = re.search(r"waiting for ArduPilot on UDP 127\.0\.0\.1:(\d+)", line)
        if m:
            return proc, int(m.group(1)), lines
    proc.wait(10)
    pytest.fail(f"manta sitl did not start: {''.join(lines)}{proc.stderr.read()}")


def fly(port: int, *extra: str) -> dict:
    proc = subprocess.Popen([sys.executable, str(PEER), "--port", str(port), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return collect(proc, 120)


def test_sitl_flies_the_example_with_ardupilot_and_writes_log_and_plot(tmp_path):
    mod = load_example()
    hover = repr(1000 + 1000 * mod.hover_throttle())
    # 399 answered frames + one last unanswered: --max-time 1 s is 400 frames at 400 Hz
    proc, port, lines = start_sitl(str(EXAMPLE), "--port", "0", "--dt-us", str(TICK_US),
                                   "--speed", "max", "--sessions", "1", "--max-time", "1.0",
                                   "--log", str(tmp_path), "--quiet")
    r = fly(port, "--frames", "399", "--final-frame", "--control", "pid", "--hover-pwm", hover)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    text = "".join(lines)
    assert "pwm[0] (SERVO1) 1000-2000 us -> quad.m1.throttle" in text
    assert f"set ArduPilot's SIM_RATE_HZ to {RATE}" in text
    assert r["replies"] == 399 and r["problems"] == [] and r["dts"] == [TICK_US / 1e6]
    csv = tmp_path / "flight_1.csv"
    assert csv.exists() and (tmp_path / "flight_1.png").exists()
    rows = csv.read_text().splitlines()
    assert rows[0].startswith("tick,time_us,quad.east") and len(rows) > 40
    assert "reached max_ticks = 400" in err


def test_sitl_flies_an_fmu_with_ardupilot(tmp_path, ap_fmu_dir):
    model = fmu_model(ap_fmu_dir)
    proc, port, lines = start_sitl(str(fmu_path()), "--port", "0", "--speed", "max",
                                   "--sessions", "1", "--max-time", "0.5", "--log",
                                   str(tmp_path), "--quiet", "--no-plot")
    r = fly(port, "--frames", "199", "--final-frame", "--hover-pwm", repr(model.hover_pwm))
    proc.communicate(timeout=60)
    assert proc.returncode == 0 and r["replies"] == 199 and r["dts"] == [TICK_US / 1e6]
    assert (tmp_path / "flight_1.csv").exists()


def test_sitl_refuses_a_frame_rate_it_cannot_step():
    out = subprocess.run([sys.executable, "-m", "manta.cli", "sitl", str(EXAMPLE),
                          "--autopilot", "ardupilot", "--frame-rate", "1200"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "1200 Hz last 833.333 us" in out.stderr


def test_sitl_abort_after_exits_1_with_the_log_written(tmp_path):
    load_example()
    proc, port, _ = start_sitl(str(EXAMPLE), "--port", "0", "--dt-us", str(TICK_US),
                               "--speed", "max", "--abort-after", "0.5", "--log", str(tmp_path),
                               "--quiet", "--no-plot")
    fly(port, "--frames", "50")          # then silent: the watchdog gives up after 0.5 s
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1 and "gave up waiting for a servo frame" in err
    assert (tmp_path / "flight_1.csv").exists()
