"""`manta sitl` end to end: the command in one process, the PX4 peer in another."""
from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from px4_testkit import EXAMPLE, PEER, load_example

HOVER = "0.7249"


def start_sitl(*args: str) -> tuple[subprocess.Popen, int, list[str]]:
    proc = subprocess.Popen([sys.executable, "-m", "manta.cli", "sitl", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in proc.stdout:
        lines.append(line)
        m = re.search(r"waiting for PX4 on 127\.0\.0\.1:(\d+)", line)
        if m:
            return proc, int(m.group(1)), lines
    proc.wait(10)
    pytest.fail(f"manta sitl did not start: {''.join(lines)}{proc.stderr.read()}")


def fly(port: int, *extra: str) -> dict:
    out = subprocess.run([sys.executable, str(PEER), "fly", "--port", str(port), *extra],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_sitl_flies_the_example_and_writes_log_and_plot(tmp_path):
    load_example()
    proc, port, lines = start_sitl(str(EXAMPLE), "--port", "0", "--speed", "max",
                                   "--sessions", "1", "--log", str(tmp_path), "--quiet")
    r = fly(port, "--ticks", "600", "--control", "pid", "--hover", HOVER, "--armed")
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    text = "".join(lines)
    assert "controls[0] -> quad.m1.throttle" in text and "HIL_GPS" in text
    assert r["sensor"] == 600
    csv = tmp_path / "flight_1.csv"
    assert csv.exists() and (tmp_path / "flight_1.png").exists()
    rows = csv.read_text().splitlines()
    assert rows[0].startswith("tick,time_us,quad.east") and len(rows) > 50
    assert "session ended" in err


def test_sitl_reports_a_bad_map_and_exits(tmp_path):
    bad = tmp_path / "map.toml"
    bad.write_text('imu = "quad.nope"\n')
    out = subprocess.run([sys.executable, "-m", "manta.cli", "sitl", str(EXAMPLE), "--map",
                          str(bad)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "IMU accel 'quad.nope.accel'" in out.stderr


def test_sitl_flies_an_fmu_with_a_map(tmp_path, fmu_dir):
    from px4_testkit import _fmu_model
    model = _fmu_model(fmu_dir)
    from px4_testkit import _FMU_CACHE
    mapping = tmp_path / "map.toml"
    mapping.write_text('craft = "quad"\nimu = "quad.imu"\n[actuators]\n' + "".join(
        f'{i} = "quad.m{i + 1}.throttle"\n' for i in range(4)))
    proc, port, lines = start_sitl(str(_FMU_CACHE["path"]), "--map", str(mapping), "--port",
                                   "0", "--speed", "max", "--sessions", "1", "--log",
                                   str(tmp_path), "--quiet", "--no-plot")
    r = fly(port, "--ticks", "300", "--control", "hover", "--hover", repr(model.hover))
    proc.communicate(timeout=60)
    assert proc.returncode == 0 and r["sensor"] == 300 and r["dt_set"] == [4000]
    assert (tmp_path / "flight_1.csv").exists()


def test_sitl_abort_after_exits_with_a_message_and_a_log(tmp_path):
    load_example()
    proc, port, _ = start_sitl(str(EXAMPLE), "--port", "0", "--speed", "max", "--sessions", "1",
                               "--log", str(tmp_path), "--quiet", "--no-plot", "--abort-after",
                               "0.5")
    peer = subprocess.Popen([sys.executable, str(PEER), "fly", "--port", str(port), "--ticks",
                             "100", "--pause-at", "40", "--pause-s", "3"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = proc.communicate(timeout=60)
    peer.communicate(timeout=60)
    assert proc.returncode == 1, err
    assert "gave up waiting for HIL_ACTUATOR_CONTROLS" in err and "tick 40" in err
    assert (tmp_path / "flight_1.csv").exists()
