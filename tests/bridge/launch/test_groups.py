"""No orphans: the process that started the autopilots dies by kill -9, and its sentinel
(bridge/launch/sentinel.py) stops their whole process groups (the helper each fake forks too);
a normal stop leaves the sentinel nothing to do and it ends on its pipe's EOF."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import launch_fakes as fakes

from bridge.launch.groups import Groups

DRIVER = textwrap.dedent("""
    import sys, time
    from bridge.launch import Launch, px4_specs
    launch = Launch(px4_specs(sys.argv[1], instances=(14, 15)), work=sys.argv[2])
    launch.start()
    print("started", flush=True)
    time.sleep(600)
""")


def test_kill_9_of_the_launching_process_leaves_no_autopilot_behind(tmp_path):
    build = fakes.px4_build(tmp_path / "build", mode="hang")
    work = tmp_path / "w"
    driver = subprocess.Popen([sys.executable, "-c", DRIVER, str(build), str(work)],
                              stdout=subprocess.PIPE, text=True, cwd=os.getcwd())
    try:
        assert driver.stdout.readline().strip() == "started"
        recs = [fakes.fake_record(work / f"px4_{i}") for i in (14, 15)]
        pids = [p for r in recs for p in (r["pid"], r["helper"])]
        sentinels = fakes.sentinels_of(driver.pid)
        assert len(sentinels) == 1 and all(fakes.alive(p) for p in pids)
    finally:
        driver.send_signal(signal.SIGKILL)
        driver.wait()
    assert fakes.wait_gone(pids + sentinels, 15) == [], "orphans after kill -9"


def test_a_normal_stop_ends_the_group_then_the_sentinel(tmp_path):
    groups = Groups(grace_s=0.5)
    sentinel = groups.sentinel_pid
    with open(tmp_path / "log", "wb") as log:
        proc = groups.start([sys.executable, "-c", "import subprocess, sys, time; "
                             "subprocess.Popen([sys.executable, '-c', 'import time; "
                             "time.sleep(600)']); print('up', flush=True); time.sleep(600)"],
                            cwd=tmp_path, env=os.environ, log=log)
        assert os.getpgid(proc.pid) == proc.pid != os.getpgid(0)
        assert groups.stop(proc, timeout_s=2.0) == -signal.SIGTERM
        groups.close()
    assert fakes.wait_gone([sentinel], 10) == []
