"""`manta sitl MODEL --px4 BUILD` / `--ardupilot PATH` end to end against fake autopilots: one
command starts them with their environment, instance numbers, folders and ports, waits until
they are ready, and ends when they have exited; bad input is an error before anything starts;
Ctrl-C and kill -9 of manta leave no autopilot behind. Instance numbers 16-19."""
from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import launch_fakes as fakes

ROOT = Path(__file__).resolve().parents[3]
QUAD = ROOT / "examples" / "px4_quadrotor.py"


def sitl(*args: str, cwd: Path, **kw) -> subprocess.Popen:
    # SIGINT at its default in manta, as at a terminal: a suite started in the background by a
    # non-interactive shell (`make test &`) inherits SIGINT ignored, and Python then installs no
    # KeyboardInterrupt handler, so the Ctrl-C test would test the shell, not manta
    return subprocess.Popen([sys.executable, "-m", "manta.cli", "sitl", str(QUAD), "--quiet",
                             "--no-plot", "--speed", "max", "--log", str(cwd / "out"), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            cwd=ROOT, preexec_fn=_sigint_default, **kw)


def _sigint_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def read_until(proc: subprocess.Popen, pattern: str, timeout_s: float = 120.0) -> str:
    """manta's output up to the first line matching `pattern` (fails on exit or timeout)."""
    lines: list[str] = []
    deadline = time.monotonic() + timeout_s
    for line in proc.stdout:
        lines.append(line)
        if re.search(pattern, line):
            return "".join(lines)
        assert time.monotonic() < deadline, "".join(lines)
    raise AssertionError(f"manta exited ({proc.wait()}) before {pattern!r}:\n{''.join(lines)}")


def test_one_command_starts_px4_waits_until_ready_and_ends_when_it_exits(tmp_path):
    build = fakes.px4_build(tmp_path / "build", ready_s="1", exit_s="3")
    proc = sitl("--px4", str(build), "--airframe", "4001_gz_x500", "--instance", "16",
                cwd=tmp_path)
    out, _ = proc.communicate(timeout=180)
    assert proc.returncode == 0, out
    assert "waiting for PX4 on 127.0.0.1:4576" in out
    assert re.search(r"\[launch\] PX4 instance 16 \(gz_x500\) ready after [\d.]+ s", out), out
    # the fake PX4 exits with the bridge's frames unread or not: a FIN or a reset, both are PX4
    # leaving
    assert re.search(r"closed the connection|gone: peer .* ECONNRESET", out), out
    assert "[launch] stopped PX4 instance 16 (gz_x500)" in out
    rec = fakes.fake_record(tmp_path / "out" / "autopilots" / "px4_16")
    assert rec["model"] == "gz_x500" and rec["argv"][:4] == ["-i", "16", "-d", "-w"]
    assert rec["cwd"] == str(tmp_path / "out" / "autopilots" / "px4_16")
    log = (tmp_path / "out" / "autopilots" / "px4_16" / "autopilot.log").read_text()
    assert "Ready for takeoff!" in log
    assert (tmp_path / "out" / "flight_1.csv").exists()
    assert fakes.wait_gone([rec["pid"], rec["helper"]], 10) == []


def test_a_missing_px4_is_an_error_before_the_model_is_loaded(tmp_path):
    proc = sitl("--px4", str(tmp_path / "none"), "--instance", "16", cwd=tmp_path)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert f"no program {tmp_path}/none/bin/px4. Build it:" in out
    assert "craft 'quad'" not in out and "waiting for" not in out, "nothing loaded or started"


def test_a_port_in_use_is_an_error_before_the_model_is_loaded(tmp_path):
    build = fakes.px4_build(tmp_path / "build")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 18586))
        proc = sitl("--px4", str(build), "--instance", "16", cwd=tmp_path)
        out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert "PX4 instance 16 (none_iris): UDP port 18586 (its ground-station link) is in use" in out
    assert "craft 'quad'" not in out and not (tmp_path / "out" / "autopilots").exists()


def test_an_autopilot_exiting_at_start_ends_the_command_with_its_last_log_lines(tmp_path):
    build = fakes.px4_build(tmp_path / "build", mode="exit")
    proc = sitl("--px4", str(build), "--instance", "17", cwd=tmp_path)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 2, out
    assert re.search(r"PX4 instance 17 \(none_iris\) exited .*\(exit status 3;", out), out
    assert "| ERROR [init] unknown PX4_SIM_MODEL: no airframe file found" in out


def test_more_instances_than_crafts_is_an_error_naming_the_fix(tmp_path):
    build = fakes.px4_build(tmp_path / "build")
    proc = sitl("--px4", str(build), "--instance", "17", "--instances", "2", cwd=tmp_path)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 2
    assert "--instances 2, but the model has 1 craft(s) for px4" in out
    assert "MANTA_SWARM_N=2" in out and not (tmp_path / "out" / "autopilots").exists()


def test_ardupilot_is_started_on_the_json_backend_and_ready_on_gps_and_ekf(tmp_path):
    parm = tmp_path / "quad.parm"
    parm.write_text("FRAME_CLASS 1\n")
    # exit_s is sim time, which runs several times faster than the wall: the launcher asks
    # for the GPS and EKF streams some wall time after connecting, so the fake must fly long
    # enough past ready_s to be seen ready
    ap = fakes.ardupilot(tmp_path / "arducopter", ready_s="0.5", exit_s="20")
    proc = sitl("--ardupilot", str(ap), "--defaults", str(parm), "--instance", "18",
                "--home", "47.4,8.5,500", cwd=tmp_path)
    out, _ = proc.communicate(timeout=180)
    assert proc.returncode == 0, out
    assert re.search(r"ArduPilot instance 18 \(arducopter\) ready after [\d.]+ s", out), out
    rec = fakes.fake_record(tmp_path / "out" / "autopilots" / "ardupilot_18")
    assert rec["argv"] == ["--model", "JSON:127.0.0.1", "-I", "18", "--speedup", "100",
                           "--home", "47.4,8.5,500,0", "--defaults", str(parm)]
    assert rec["cwd"] == str(tmp_path / "out" / "autopilots" / "ardupilot_18")
    assert fakes.wait_gone([rec["pid"], rec["helper"]], 10) == []


def flying(tmp_path: Path) -> tuple[subprocess.Popen, dict]:
    """manta with a fake PX4 (instance 19) it started, once that is ready: (manta, the fake's
    record)."""
    build = fakes.px4_build(tmp_path / "build")
    proc = sitl("--px4", str(build), "--instance", "19", cwd=tmp_path)
    read_until(proc, r"every autopilot is ready")
    return proc, fakes.fake_record(tmp_path / "out" / "autopilots" / "px4_19")


def test_ctrl_c_stops_manta_and_its_autopilots(tmp_path):
    proc, rec = flying(tmp_path)
    try:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert fakes.wait_gone([rec["pid"], rec["helper"]], 10) == []


def test_kill_9_of_manta_leaves_no_autopilot_behind(tmp_path):
    proc, rec = flying(tmp_path)
    try:
        sentinels = fakes.sentinels_of(proc.pid)
        assert sentinels and fakes.alive(rec["pid"])
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    assert fakes.wait_gone([rec["pid"], rec["helper"], *sentinels], 15) == []
