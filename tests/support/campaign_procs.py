"""Real processes for the campaign's resilience tests: `manta campaign` as a command, an
external Dask scheduler and its workers (`dask scheduler`, `dask worker`), the part files a
campaign has written so far, and kill -9 of any of them. Every process starts in its own
session and `stop()` kills its whole group, whatever the test did."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil

CLI_MODEL = str(Path(__file__).resolve().parent / "slow_campaign_model.py")


def _env() -> dict[str, str]:
    env = dict(os.environ)
    here = str(Path(__file__).resolve().parent)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (here, env.get("PYTHONPATH", "")) if p)
    return env


def start(argv: list[str], log: Path) -> subprocess.Popen:
    """`argv` in a new session (its own process group), stdout and stderr into `log`."""
    with log.open("wb") as f:
        return subprocess.Popen(argv, stdout=f, stderr=subprocess.STDOUT, env=_env(),
                                start_new_session=True)


def manta_campaign(args: list[str], log: Path) -> subprocess.Popen:
    return start([sys.executable, "-m", "manta.cli", "campaign", CLI_MODEL, *args], log)


def stop(*procs: subprocess.Popen) -> None:
    """kill -9 every process of each one's group (a killed manta's orphaned workers too)."""
    for p in procs:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        p.wait(timeout=30)


def parts(out: Path) -> int:
    """How many chunks `out`/results holds (whole files only: a dot-name is being written)."""
    folder = out / "results"
    return len(list(folder.glob("chunk-*.parquet"))) if folder.exists() else 0


def wait_until(what, *, timeout: float, proc: subprocess.Popen | None = None,
               log: Path | None = None, every: float = 0.02):
    """Poll `what()` until it is true (returns it); fail naming the log's tail on a timeout or
    when `proc` ended first."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        got = what()
        if got:
            return got
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"process ended (rc {proc.returncode}) before the condition; "
                                 f"log:\n{_tail(log)}")
        time.sleep(every)
    raise AssertionError(f"timed out after {timeout} s; log:\n{_tail(log)}")


def _tail(log: Path | None) -> str:
    return log.read_text()[-3000:] if log is not None and log.exists() else "(no log)"


def dask_workers_of(proc: subprocess.Popen) -> list[psutil.Process]:
    """The Dask worker processes under `proc` (a local cluster's): its descendants that listen
    on a TCP port (the fork server and the resource tracker do not)."""
    found = []
    for child in psutil.Process(proc.pid).children(recursive=True):
        try:
            if any(c.status == psutil.CONN_LISTEN for c in child.net_connections(kind="inet")):
                found.append(child)
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            continue
    return found


def dask_scheduler(folder: Path) -> tuple[subprocess.Popen, str]:
    """An external scheduler on loopback; it and its address (from its scheduler file)."""
    file = folder / "scheduler.json"
    proc = start([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                  "--port", "0", "--no-dashboard", "--no-show", "--scheduler-file", str(file)],
                 folder / "scheduler.log")
    wait_until(file.exists, timeout=60, proc=proc, log=folder / "scheduler.log")
    address = wait_until(lambda: _address(file), timeout=10)
    return proc, address


def _address(file: Path) -> str:
    try:
        return json.loads(file.read_text())["address"]
    except (ValueError, KeyError):
        return ""


def dask_worker(address: str, folder: Path, name: str) -> subprocess.Popen:
    """One external worker process (no nanny: kill -9 of it is the worker's end), one thread."""
    return start([sys.executable, "-m", "distributed.cli.dask_worker", address, "--name", name,
                  "--nthreads", "1", "--no-nanny", "--host", "127.0.0.1", "--no-dashboard"],
                 folder / f"{name}.log")
