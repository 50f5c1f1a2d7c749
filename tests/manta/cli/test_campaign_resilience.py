"""`manta campaign` losing processes, for real (every one a process this test starts and kills
with SIGKILL): a local cluster's worker killed halfway, an external cluster's worker (`dask
worker`, `--scheduler`) killed halfway, and the manta command itself killed and then finished
with `--resume OUT`. Each time every run is in the results exactly once, with the numbers of an
undisturbed campaign (a run is a pure function of its seed and dispersed values)."""
from __future__ import annotations

import os
import signal

import numpy as np
import pyarrow.parquet as pq
import pytest

from manta.cli import main

import campaign_procs as procs

#: 48 runs in 16 chunks of 3, each chunk held 0.25 s (slow_campaign_model): seconds in all
SETTINGS = ["--runs", "48", "--chunk", "3", "--duration", "0.5", "--dt", "0.01", "--seed", "7"]
CHUNKS = 16


@pytest.fixture(scope="module")
def undisturbed(tmp_path_factory):
    out = tmp_path_factory.mktemp("undisturbed")
    assert main(["campaign", procs.CLI_MODEL, *SETTINGS, "--serial", "--out", str(out)]) == 0
    return (out / "results.csv").read_text()


def _assert_complete(out, undisturbed):
    """Every run once, in the part files and in the table, equal to the undisturbed campaign's."""
    runs = np.sort(pq.read_table(out / "results", columns=["run"])["run"].to_numpy())
    np.testing.assert_array_equal(runs, np.arange(48))
    assert procs.parts(out) == CHUNKS
    assert (out / "results.csv").read_text() == undisturbed


def _kill_halfway(proc, log, out, victims):
    """SIGKILL one of `victims()` once half the chunks are stored; the killed pid."""
    procs.wait_until(lambda: procs.parts(out) >= CHUNKS // 2, timeout=240, proc=proc, log=log)
    victim = procs.wait_until(victims, timeout=10)[0]
    os.kill(victim.pid, signal.SIGKILL)
    assert procs.parts(out) < CHUNKS, "the campaign ended before the kill"
    return victim.pid


@pytest.mark.slow
def test_a_local_worker_killed_halfway_loses_no_run(tmp_path, undisturbed):
    out, log = tmp_path / "out", tmp_path / "manta.log"
    proc = procs.manta_campaign([*SETTINGS, "--workers", "2", "--out", str(out)], log)
    try:
        pid = _kill_halfway(proc, log, out, lambda: procs.dask_workers_of(proc))
        assert proc.wait(timeout=240) == 0, log.read_text()[-3000:]
    finally:
        procs.stop(proc)
    report = (out / "report.txt").read_text()
    assert "lost worker" in report, report
    assert not _alive(pid)
    _assert_complete(out, undisturbed)


@pytest.mark.slow
def test_an_external_worker_killed_halfway_loses_no_run(tmp_path, undisturbed):
    from distributed import Client
    scheduler, address = procs.dask_scheduler(tmp_path)
    workers = [procs.dask_worker(address, tmp_path, f"w{k}") for k in (1, 2)]
    out, log = tmp_path / "out", tmp_path / "manta.log"
    proc = None
    try:
        with Client(address) as client:
            client.wait_for_workers(2, timeout=120)
        proc = procs.manta_campaign([*SETTINGS, "--scheduler", address, "--out", str(out)], log)
        pid = _kill_halfway(proc, log, out, lambda: [_process(workers[0])])
        assert proc.wait(timeout=240) == 0, log.read_text()[-3000:]
        assert workers[0].wait(timeout=10) == -signal.SIGKILL and workers[0].pid == pid
        assert workers[1].poll() is None      # the other one finished the campaign
    finally:
        procs.stop(*([proc] if proc is not None else []), *workers, scheduler)
    report = (out / "report.txt").read_text()
    assert "lost worker" in report and "2 worker(s)" in report, report
    _assert_complete(out, undisturbed)


@pytest.mark.slow
def test_the_command_killed_then_resumed_redoes_only_the_missing_chunks(tmp_path, undisturbed,
                                                                          capsys):
    out, log = tmp_path / "out", tmp_path / "manta.log"
    proc = procs.manta_campaign([*SETTINGS, "--serial", "--out", str(out)], log)
    try:
        procs.wait_until(lambda: procs.parts(out) >= 5, timeout=240, proc=proc, log=log)
        os.kill(proc.pid, signal.SIGKILL)                  # the manta process, nothing else
        assert proc.wait(timeout=30) == -signal.SIGKILL
    finally:
        procs.stop(proc)
    kept = {p.name: p.stat().st_mtime_ns for p in (out / "results").glob("chunk-*.parquet")}
    assert 5 <= len(kept) < CHUNKS and not (out / "results.csv").exists()
    # the settings come from OUT/campaign.json; a contradicting one is refused first
    assert main(["campaign", procs.CLI_MODEL, "--resume", str(out), "--runs", "49"]) == 2
    assert "--runs 49 (it was started with 48)" in capsys.readouterr().err
    assert main(["campaign", procs.CLI_MODEL, "--resume", str(out), "--serial"]) == 0
    report = (out / "report.txt").read_text()
    assert f"{len(kept)} chunk(s) were there, {CHUNKS - len(kept)} run now" in report, report
    assert {n: (out / "results" / n).stat().st_mtime_ns for n in kept} == kept  # not redone
    _assert_complete(out, undisturbed)


def test_resume_of_a_folder_without_a_campaign_says_so(tmp_path, capsys):
    assert main(["campaign", procs.CLI_MODEL, "--resume", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "no campaign.json" in err and "without --resume" in err


def _alive(pid: int) -> bool:
    import psutil
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _process(popen):
    import psutil
    return psutil.Process(popen.pid)
