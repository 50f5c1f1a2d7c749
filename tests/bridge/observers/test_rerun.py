"""`manta sitl --rrd`: a PX4 flight and an ArduPilot flight (each autopilot's peer in another
process) as recordings, read back with Rerun's reader."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rerun", reason="pip install 'manta-sim[view]' (or pip install rerun-sdk)")

from peer_process import collect  # noqa: E402
from rrd_read import read_rrd  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
MODEL = ROOT / "examples" / "quadrotor.py"
HOVER = 0.7249
#: autopilot -> (extra sitl arguments, the line with its port, peer command, tick in s)
AUTOPILOTS = {
    "px4": ([], r"waiting for PX4 on 127\.0\.0\.1:(\d+)",
            [str(ROOT / "tests" / "support" / "px4_peer.py"), "fly", "--ticks", "600", "--control",
             "pid", "--hover", str(HOVER), "--armed"], 0.004),
    "ardupilot": (["--autopilot", "ardupilot", "--dt-us", "2500", "--max-time", "1.5"],
                  r"waiting for ArduPilot on UDP 127\.0\.0\.1:(\d+)",
                  [str(ROOT / "tests" / "support" / "ap_peer.py"), "--frames", "599",
                   "--final-frame", "--control", "pid", "--hover-pwm", str(1000 + 1000 * HOVER)],
                  0.0025),
}


@pytest.mark.parametrize("autopilot", sorted(AUTOPILOTS))
def test_view_sitl_flight_recording(tmp_path, autopilot):
    extra, waiting, peer, dt = AUTOPILOTS[autopilot]
    rrd = tmp_path / "flight.rrd"
    proc = subprocess.Popen([sys.executable, "-m", "manta.cli", "sitl", str(MODEL), "--port",
                             "0", "--speed", "max", "--sessions", "1", "--log", str(tmp_path),
                             "--quiet", "--no-plot", "--rrd", str(rrd), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    port = next((int(m.group(1)) for line in proc.stdout
                 if (m := re.search(waiting, line))), None)
    assert port is not None, proc.stderr.read()
    collect(subprocess.Popen([sys.executable, *peer, "--port", str(port)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True), 120)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    rec = read_rrd(rrd)
    pose = rec["/world/quad"]
    t = np.array(pose["sim"])
    assert len(t) >= 70 and np.all(np.diff(t) > 0) and t[-1] > 1.4   # 50 Hz of sim time
    z = np.array([r[0] for r in pose["Transform3D:translation"]])[:, 2]
    csv = (tmp_path / "flight_1.csv").read_text().splitlines()
    head, last = csv[0].split(","), csv[-1].split(",")
    assert z[-1] == pytest.approx(float(last[head.index("quad.up")]), abs=0.05)
    thrust = np.array([r[0] for r in rec["/world/quad/m1/thrust"]["Arrows3D:vectors"]])
    u = np.array([r[0] for r in rec["/timeseries/quad.m1.throttle"]["Scalars:scalars"]])
    assert len(u) == len(thrust) and u[-1] > 0.5  # the peer's PID holds it up
    np.testing.assert_allclose(thrust[:, 2], 0.02 * 7.0 * u ** 2, rtol=1e-6)  # Thruster law
    assert np.all(thrust[:, :2] == 0)
    assert "/world/quad/imu" in rec and "/paths/quad" in rec
    assert any(k.startswith("/timeseries/quad.imu") for k in rec)
