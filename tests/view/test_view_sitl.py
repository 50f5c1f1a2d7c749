"""`manta sitl --rrd`: a PX4 flight (the pymavlink peer in another process) as a recording."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rerun", reason="pip install 'manta[view]' (or pip install rerun-sdk)")

from rrd_read import read_rrd  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
PEER = ROOT / "tests" / "bridge" / "peer.py"
MODEL = ROOT / "examples" / "quadrotor.py"


def test_view_sitl_flight_recording(tmp_path):
    rrd = tmp_path / "flight.rrd"
    proc = subprocess.Popen([sys.executable, "-m", "manta.cli", "sitl", str(MODEL), "--port",
                             "0", "--speed", "max", "--sessions", "1", "--log", str(tmp_path),
                             "--quiet", "--no-plot", "--rrd", str(rrd)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    port = None
    for line in proc.stdout:
        m = re.search(r"waiting for PX4 on 127\.0\.0\.1:(\d+)", line)
        if m:
            port = int(m.group(1))
            break
    assert port is not None, proc.stderr.read()
    fly = subprocess.run([sys.executable, str(PEER), "fly", "--port", str(port), "--ticks",
                          "600", "--control", "pid", "--hover", "0.7249", "--armed"],
                         capture_output=True, text=True, timeout=120)
    assert fly.returncode == 0, fly.stderr
    assert json.loads(fly.stdout.strip().splitlines()[-1])["sensor"] == 600
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    rec = read_rrd(rrd)
    pose = rec["/world/quad"]
    t = np.array(pose["sim"])
    assert len(t) >= 100 and np.all(np.diff(t) > 0)          # 50 Hz of sim time over 2.4 s
    assert t[-1] == pytest.approx(599 * 0.004, abs=0.021)
    z = np.array([r[0] for r in pose["Transform3D:translation"]])[:, 2]
    csv = (tmp_path / "flight_1.csv").read_text().splitlines()
    head = csv[0].split(",")
    last = csv[-1].split(",")
    assert z[-1] == pytest.approx(float(last[head.index("quad.up")]), abs=0.05)
    thrust = np.array([r[0] for r in rec["/world/quad/m1/thrust"]["Arrows3D:vectors"]])
    u = np.array([r[0] for r in rec["/timeseries/quad.m1.throttle"]["Scalars:scalars"]])
    assert len(u) == len(thrust) and u[-1] > 0.5  # the peer's PID holds it up
    np.testing.assert_allclose(thrust[:, 2], 0.02 * 7.0 * u ** 2, rtol=1e-6)  # Thruster law
    assert np.all(thrust[:, :2] == 0)
    assert "/world/quad/imu" in rec and "/paths/quad" in rec
    assert any(k.startswith("/timeseries/quad.imu") for k in rec)
