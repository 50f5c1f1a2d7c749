"""`manta sitl MODEL --px4 BUILD --ardupilot PATH`: a mixed fleet in one command, against the
fake autopilots (tests/support/launch_fakes.py). Each craft is flown by the autopilot its map
table names; the launcher starts a PX4 and an ArduPilot, both numbered from --instance, waits
until both are ready, ends the run when both have exited, and a kill -9 of manta takes both.
The fake ArduPilot frames at 400 Hz, so its craft gets `frame_rate = 400` in the map (a craft's
own rate beside PX4's 4 ms: a 500 us world). Instances 14 and 15."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import launch_fakes as fakes
import pytest

from tests.bridge.launch.test_command import read_until

ROOT = Path(__file__).resolve().parents[3]
SWARM = ROOT / "examples" / "swarm.py"
FLEET = """\
[crafts.quad0]
autopilot = "px4"
[crafts.quad1]
autopilot = "ardupilot"
frame_rate = 400
"""


def mixed(tmp_path: Path, *args: str, fleet: str = FLEET) -> subprocess.Popen:
    (tmp_path / "fleet.toml").write_text(fleet)
    return subprocess.Popen(
        [sys.executable, "-m", "manta.cli", "sitl", str(SWARM), "--map",
         str(tmp_path / "fleet.toml"), "--quiet", "--no-plot", "--speed", "max", "--dt-us", "500",
         "--backend", "vm", "--log", str(tmp_path / "out"), *args],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT,
        env={**os.environ, "MANTA_SWARM_N": "2"})


def autopilots(tmp_path: Path, px4: dict | None = None, ap: dict | None = None) -> list[str]:
    build = fakes.px4_build(tmp_path / "build", **(px4 or {}))
    arducopter = fakes.ardupilot(tmp_path / "arducopter", **(ap or {}))
    return ["--px4", str(build), "--ardupilot", str(arducopter)]


def test_px4_and_ardupilot_start_together_get_ready_and_end_when_both_have_exited(tmp_path):
    # (sim time: PX4 leaves first, ArduPilot flies on alone, then the run ends)
    flags = autopilots(tmp_path, px4=dict(ready_s="0.5", exit_s="2.5"),
                       ap=dict(ready_s="0.5", exit_s="4"))
    proc = mixed(tmp_path, *flags, "--instance", "14")
    out, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, out
    assert "waiting for PX4 on 127.0.0.1:4574" in out and "UDP 127.0.0.1:9142" in out, out
    assert re.search(r"one clock: world tick 500 us; PX4 every 4000 us, ArduPilot every 2500 us",
                     out), out
    for name in ("PX4 instance 14 (none_iris)", "ArduPilot instance 14 (arducopter)"):
        assert re.search(rf"\[launch\] {re.escape(name)} ready after [\d.]+ s", out), out
    assert re.search(r"every autopilot is ready: PX4 instance 14 .*, ArduPilot instance 14", out)
    assert re.search(r"PX4 instance 0 \(127.0.0.1:4574\) left craft 'quad0' at sim time 2.5\d+ s"
                     r".*flying on: quad1", out), out
    assert "[launch] every started autopilot has exited" in out, out
    px4 = fakes.fake_record(tmp_path / "out" / "autopilots" / "px4_14")
    ap = fakes.fake_record(tmp_path / "out" / "autopilots" / "ardupilot_14")
    assert px4["argv"][:2] == ["-i", "14"] and px4["model"] == "none_iris"
    assert ap["argv"][:4] == ["--model", "JSON:127.0.0.1", "-I", "14"]
    # each flew its own craft: neither left for a wrong rate, both until they exited
    assert "sends frames at" not in out and "refused" not in out, out
    assert fakes.wait_gone([px4["pid"], px4["helper"], ap["pid"], ap["helper"]], 10) == []


def test_kill_9_of_manta_takes_both_autopilots(tmp_path):
    proc = mixed(tmp_path, *autopilots(tmp_path), "--instance", "15")
    try:
        read_until(proc, r"every autopilot is ready", timeout_s=240)
        px4 = fakes.fake_record(tmp_path / "out" / "autopilots" / "px4_15")
        ap = fakes.fake_record(tmp_path / "out" / "autopilots" / "ardupilot_15")
        sentinels = fakes.sentinels_of(proc.pid)
        assert len(sentinels) == 1 and fakes.alive(px4["pid"]) and fakes.alive(ap["pid"])
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    left = fakes.wait_gone([px4["pid"], px4["helper"], ap["pid"], ap["helper"], *sentinels], 15)
    assert left == []


def sitl_args(tmp_path: Path, *argv: str):
    """`manta sitl SWARM ...` parsed by the command's own parser (in this process)."""
    import argparse

    from bridge.cli import register
    parser = argparse.ArgumentParser(prog="manta")
    register(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(["sitl", str(SWARM), "--log", str(tmp_path / "out"), *argv])


def test_with_both_the_options_that_name_one_kind_are_refused_before_anything_starts(tmp_path):
    from bridge.launch.command import plan
    flags = autopilots(tmp_path)
    for extra, says in ((["--instances", "2"], "--instances with both --px4 and --ardupilot"),
                        (["--port", "4574"], "--port with both --px4 and --ardupilot: pass "
                                             "--instance K")):
        with pytest.raises(ValueError, match=re.escape(says)):
            plan(sitl_args(tmp_path, *flags, *extra), None)
    assert not (tmp_path / "out" / "autopilots").exists()
    args = sitl_args(tmp_path, *flags, "--instance", "15", "--speedup", "50", "--airframe",
                     "gazebo-classic_iris")
    p = plan(args, None)
    assert p is not None and p.kinds == ["px4", "ardupilot"]
    assert p.ports == {"px4": 4575, "ardupilot": 9152} == args.autopilot_ports
    px4, ap = p.specs()
    assert px4.env["PX4_SIM_MODEL"] == "gazebo-classic_iris" and px4.index == 15
    assert ap.argv[ap.argv.index("--speedup") + 1] == "50" and ap.index == 15
    with pytest.raises(ValueError, match="--defaults and --speedup are ArduPilot's"):
        plan(sitl_args(tmp_path, "--px4", flags[1], "--speedup", "50"), None)


def test_a_kind_started_for_no_craft_is_an_error_naming_the_map_key(tmp_path):
    from types import SimpleNamespace

    from bridge.launch.command import launch_specs, plan
    from bridge.px4.link import Px4Link
    p = plan(sitl_args(tmp_path, *autopilots(tmp_path), "--instance", "15"), None)
    px4_only = SimpleNamespace(links=[Px4Link.__new__(Px4Link)])
    px4_only.links[0].transport = SimpleNamespace(port=4575)
    with pytest.raises(ValueError, match=re.escape(
            "--ardupilot, but no craft flies with ardupilot: give the crafts it is to fly "
            '`autopilot = "ardupilot"` in their [crafts.NAME] tables of the map file (--map)')):
        launch_specs(px4_only, p)
