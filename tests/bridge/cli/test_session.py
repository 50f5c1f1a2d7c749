"""`manta sitl` as one session for every autopilot: usage errors, and a mixed fleet from a map
file (a PX4 and an ArduPilot flying one world), end to end in separate processes."""
from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest
from fleet_peers import AP_PEER, PX4_PEER, spawn
from peer_process import collect

from bridge.cli.session import UsageError, exposure_warning, parse_speed

from px4_testkit import EXAMPLE, ROOT

SWARM = ROOT / "examples" / "swarm.py"


def sitl(*args: str, env=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "manta.cli", "sitl", *args],
                          capture_output=True, text=True, timeout=120, env=env)


@pytest.mark.parametrize("text", ["fast", "-2", "0.0x", "inf", "nan"])
def test_a_bad_speed_is_a_usage_error(text):
    with pytest.raises(UsageError, match=f"--speed '{re.escape(text)}': pass a real-time"):
        parse_speed(text)


def test_speeds_that_mean_something():
    assert parse_speed("max") is None and parse_speed("0") is None and parse_speed("4") == 4.0


def test_the_command_exits_2_on_a_bad_speed_without_a_traceback():
    out = sitl(str(EXAMPLE), "--speed", "fast")
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "manta sitl: --speed 'fast': pass a real-time factor > 0" in out.stderr


def test_the_command_names_a_bad_autopilot_in_the_map(tmp_path):
    bad = tmp_path / "map.toml"
    bad.write_text('craft = "quad"\nautopilot = "inav"\n')
    out = sitl(str(EXAMPLE), "--map", str(bad))
    assert out.returncode == 2
    assert "craft 'quad': autopilot 'inav' is not one of px4, ardupilot" in out.stderr


def test_a_map_file_flies_a_px4_and_an_ardupilot_in_one_world(tmp_path):
    import quadrotor
    mapping = tmp_path / "fleet.toml"
    mapping.write_text('[crafts.quad0]\nautopilot = "px4"\nport = 0\n'
                       '[crafts.quad1]\nautopilot = "ardupilot"\nport = 0\n')
    env = {**os.environ, "MANTA_SWARM_N": "2"}
    proc = subprocess.Popen([sys.executable, "-m", "manta.cli", "sitl", str(SWARM), "--map",
                             str(mapping), "--speed", "max", "--sessions", "1", "--log",
                             str(tmp_path), "--quiet", "--no-plot"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    lines, ports = [], {}
    for line in proc.stdout:
        lines.append(line)
        for kind, pattern in (("px4", r"waiting for PX4 on 127\.0\.0\.1:(\d+)"),
                              ("ap", r"waiting for ArduPilot on UDP 127\.0\.0\.1:(\d+)")):
            if (m := re.search(pattern, line)):
                ports[kind] = int(m.group(1))
        if len(ports) == 2:
            break
    else:
        proc.kill()
        pytest.fail(f"manta sitl did not start: {''.join(lines)}{proc.stderr.read()}")
    hover = quadrotor.hover_throttle()
    # PX4 flies 2 s, ArduPilot 1 s: ArduPilot's silence after it is noticed within the
    # watchdog's window while PX4 still flies (not the 10 s of a lone ArduPilot)
    px4 = spawn(PX4_PEER, "fly", "--port", str(ports["px4"]), "--ticks", "500", "--control",
                "hover", "--hover", repr(hover))
    ap = spawn(AP_PEER, "--port", str(ports["ap"]), "--frames", "1000", "--rate", "1000",
               "--hover-pwm", repr(1000 + 1000 * hover))
    r_px4, r_ap = collect(px4, 120), collect(ap, 120)
    out, err = proc.communicate(timeout=120)
    text = "".join(lines)
    assert proc.returncode == 0, err
    assert "craft 'quad0':" in text and "craft 'quad1' (ArduPilot JSON):" in text
    assert "one clock: world tick 1000 us; PX4 every 4000 us, ArduPilot every 1000 us" in text
    assert r_px4["sensor"] == 500 and r_px4["dt_set"] == [4000]
    assert r_ap["replies"] == 1000 and r_ap["dts"] == [0.001] and r_ap["problems"] == []
    assert "joined craft 'quad0'" in err and "joined craft 'quad1'" in err
    assert "left craft 'quad1'" in err and "flying on: quad0" in err
    assert "left craft 'quad0'" in err and (tmp_path / "flight_1.csv").exists()


# -- exposure (issue 28 item 4): loopback by default, a warning for any other host ------------
@pytest.mark.parametrize("host", ["127.0.0.1", "127.0.0.2", "::1", "localhost"])
def test_a_loopback_host_exposes_nothing(host):
    assert exposure_warning(host) is None


@pytest.mark.parametrize("host", ["0.0.0.0", "::", "192.168.1.20", "10.0.0.1"])
def test_any_other_host_warns_that_anyone_on_the_network_can_drive_the_vehicle(host):
    warning = exposure_warning(host)
    assert warning and f"--host {host}" in warning
    assert "anyone on the network" in warning and "drive the vehicle" in warning


def test_the_ports_listen_on_loopback_by_default():
    import argparse

    from bridge.cli import add_arguments
    from bridge.transports.tcp import TcpServer
    from bridge.transports.udp import UdpEndpoint
    p = argparse.ArgumentParser()
    add_arguments(p)
    assert p.parse_args(["m.py"]).host == "127.0.0.1"
    tcp, udp = TcpServer(port=0), UdpEndpoint(port=0)
    try:
        assert tcp.host == "127.0.0.1" and udp.host == "127.0.0.1"
    finally:
        tcp.close()
        udp.close()


def test_the_command_warns_for_host_0_0_0_0_and_not_by_default():
    exposed = sitl(str(EXAMPLE), "--host", "0.0.0.0", "--speed", "fast")
    assert "manta sitl: warning: --host 0.0.0.0 listens beyond this machine: anyone on the " \
           "network" in exposed.stderr
    quiet = sitl(str(EXAMPLE), "--speed", "fast")
    assert quiet.returncode == 2 and "warning: --host" not in quiet.stderr
