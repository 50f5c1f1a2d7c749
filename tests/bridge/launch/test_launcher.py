"""The launcher against fake autopilots (tests/support/fake_px4.py, fake_ardupilot.py): bad input
is an error before anything starts, an autopilot that exits at start shows its last log lines,
readiness is judged on what the autopilot says, and stopping takes the whole process group,
SIGKILL where SIGTERM is ignored. Instance numbers 10-13 (this engineer's range)."""
from __future__ import annotations

import socket
import threading
import time

import launch_fakes as fakes
import pytest
from standin import StandinQuad

from bridge.core.report import Collect
from bridge.core.scheduler import LockstepOptions, close
from bridge.launch import Launch, LaunchError, ardupilot_specs, px4_specs
from bridge.px4.assemble import px4_lockstep


def test_a_missing_program_is_an_error_naming_it_and_the_build_before_anything_starts(tmp_path):
    launch = Launch(px4_specs(tmp_path / "nowhere", instances=(10,)), work=tmp_path / "w")
    with pytest.raises(LaunchError, match=r"no program .*nowhere/bin/px4\. Build it: .*make "
                                          r"px4_sitl"):
        launch.start()
    assert launch.instances == [] and not (tmp_path / "w").exists()


def test_a_px4_folder_without_etc_and_a_file_that_is_not_executable_are_both_reported(tmp_path):
    build = fakes.px4_build(tmp_path / "build")
    (build / "etc").rmdir()
    ap = tmp_path / "arducopter"
    ap.write_text("not a program")
    launch = Launch(px4_specs(build, instances=(10,)) + ardupilot_specs(ap, instances=(10,)),
                    work=tmp_path / "w")
    problems = launch.problems()
    assert any("has no etc/ folder" in p for p in problems), problems
    spaced = Launch(px4_specs(build, instances=(10,)), work=tmp_path / "a b").problems()
    assert any("path has a space" in p for p in spaced), spaced
    assert any(f"{ap} is not an executable file" in p for p in problems), problems


def test_a_port_in_use_is_an_error_naming_the_port_and_what_it_is(tmp_path):
    build = fakes.px4_build(tmp_path / "build")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken, \
            socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sim:
        taken.bind(("127.0.0.1", 18581))
        sim.bind(("127.0.0.1", 4571))
        sim.listen()
        launch = Launch(px4_specs(build, instances=(11,)), work=tmp_path / "w")
        with pytest.raises(LaunchError) as e:
            launch.check(sim_ports=True)
        assert "UDP port 18581 (its ground-station link) is in use" in str(e.value)
        assert "TCP port 4571 (manta's simulator port for it) is in use" in str(e.value)
        with pytest.raises(LaunchError, match="18581"):
            launch.start()
    assert launch.instances == []


def test_an_autopilot_that_exits_at_start_shows_its_last_log_lines(tmp_path):
    build = fakes.px4_build(tmp_path / "build", mode="exit")
    launch = Launch(px4_specs(build, instances=(10,)), work=tmp_path / "w")
    with pytest.raises(LaunchError) as e:
        with launch:            # start() when it exits at once, else wait_ready()
            launch.wait_ready(timeout_s=60)
    text = str(e.value)
    assert "PX4 instance 10 (none_iris) exited " in text and "(exit status 3;" in text
    assert "| ERROR [px4] Startup script returned with return value: 256" in text
    assert (tmp_path / "w" / "px4_10" / "autopilot.log").exists()
    pids = fakes.sentinels_of(__import__("os").getpid())
    assert fakes.wait_gone(pids, 10) == []


def test_stop_takes_the_whole_group_and_kills_what_ignores_sigterm(tmp_path):
    build = fakes.px4_build(tmp_path / "build", mode="stubborn")
    launch = Launch(px4_specs(build, instances=(12,)), work=tmp_path / "w", heartbeat=False)
    launch.start()
    rec = fakes.fake_record(tmp_path / "w" / "px4_12")
    assert rec["pgid"] == rec["pid"] == launch.instances[0].pid, "its own process group"
    codes = launch.stop(timeout_s=0.5)
    assert codes == {12: -9}, "SIGTERM ignored: SIGKILL after the timeout"
    assert fakes.wait_gone([rec["pid"], rec["helper"]], 10) == []
    assert launch.stop() == {12: -9}, "idempotent"


def test_an_autopilot_that_never_gets_ready_times_out_naming_what_it_waited_for(tmp_path):
    build = fakes.px4_build(tmp_path / "build", mode="hang")
    with Launch(px4_specs(build, instances=(13,)), work=tmp_path / "w") as launch:
        rec = fakes.fake_record(tmp_path / "w" / "px4_13")    # it has started, and said so
        with pytest.raises(LaunchError) as e:
            launch.wait_ready(timeout_s=1.0)
    assert "PX4 instance 13 (none_iris) was not ready after 1 s (no HEARTBEAT on " \
           "udpout:127.0.0.1:18583)" in str(e.value)
    assert "| INFO  [init] PX4_SIM_MODEL: none_iris" in str(e.value)
    assert fakes.wait_gone([rec["pid"], rec["helper"]], 10) == []


def test_px4_is_ready_on_its_heartbeat_and_ready_for_takeoff_while_manta_steps(tmp_path):
    """The Lockstep first (it listens on 4560 + 10), then the Launch; serving in a thread."""
    build = fakes.px4_build(tmp_path / "build", ready_s="1.0")
    rep = Collect()
    ls = px4_lockstep(StandinQuad(), port=4570, reporter=rep,
                      lockstep=LockstepOptions(prestart_speed=None))
    server = threading.Thread(target=ls.serve, args=(1,), daemon=True)
    server.start()
    try:
        with Launch(px4_specs(build, instances=(10,)), work=tmp_path / "w",
                    reporter=rep) as launch:
            (inst,) = launch.wait_ready(timeout_s=60)
            assert inst.ready is not None and inst.link.seen.heartbeat is not None
            assert inst.said("Ready for takeoff"), "in its log"
            assert ls.n >= 249, "ready after 1 s of sim time (250 ticks of 4 ms)"
            deadline = time.monotonic() + 10
            while not inst.link.seen.said("Ready for takeoff"):     # and as a STATUSTEXT
                assert time.monotonic() < deadline, list(inst.link.seen.texts)
                time.sleep(0.02)
            rec = fakes.fake_record(inst.work)
    finally:
        ls.stop.set()
        server.join(10)
        close(ls)
    assert rec["model"] == "none_iris" and rec["cwd"] == str(tmp_path / "w" / "px4_10")
    assert ("launch", f"PX4 instance 10 (none_iris) ready after {inst.ready:.1f} s") \
        in rep.events
    assert fakes.wait_gone([rec["pid"], rec["helper"]], 10) == []
