"""Executing a campaign's chunks: in this process (`client="serial"`), on a local Dask cluster
of worker processes that we start and close, or on a cluster the user gives (a
`distributed.Client` or a scheduler address). A chunk that raises is retried once and, failing
again, reported; a chunk whose worker dies is rerun by Dask elsewhere and the lost worker is
reported.
"""
from __future__ import annotations

import logging
import os
import time
import uuid
from collections.abc import MutableMapping
from typing import Any

from .chunks import Chunk, run_chunk
from .result import CampaignReport


def execute(jobs: list[Chunk], client: Any, workers: int, bar: Any,
            done: MutableMapping | None = None) -> tuple[MutableMapping, CampaignReport]:
    """Run every chunk on `client` (see the module docstring); the results by chunk index (in
    `done`, a dict by default or a `store.ChunkStore`, which writes each one as it arrives) and
    the report of what happened (its runs, sizes and timings are filled in by the caller)."""
    done = {} if done is None else done
    report = CampaignReport(runs=0, chunks=len(jobs), chunk_size=0, seconds=0.0, workers=1,
                            scheduler="serial")
    if isinstance(client, str) and client == "serial":
        return _execute_serial(jobs, report, bar, done), report
    own = None
    if client is None:
        own = _local_cluster(workers)
        client = own[1]
    elif isinstance(client, str):
        from distributed import Client
        client = Client(client)
        own = (None, client)
    try:
        report.scheduler = client.scheduler.address
        report.workers = len(client.scheduler_info().get("workers", {})) or workers
        return _execute_dask(jobs, client, report, bar, done), report
    finally:
        if own is not None:
            _quiet_close(*own)


#: Loggers that report a closing cluster's connections breaking (CommClosedError tracebacks).
_SHUTDOWN_LOGGERS = ("distributed", "tornado", "asyncio")


def _quiet_close(cluster: Any, client: Any) -> None:
    """Close our client, then our cluster, without the connection-closed tracebacks
    Distributed logs while it tears down. The campaign's results (and its real errors, in
    the report) are all in by now; nothing said during the teardown could change them."""
    loggers = [logging.getLogger(name) for name in _SHUTDOWN_LOGGERS]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    try:
        for closing in (client, cluster):
            if closing is None:
                continue
            try:
                closing.close()
            except (OSError, TimeoutError, RuntimeError):  # CommClosedError is an OSError
                pass
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)


#: What our own local cluster's workers start from (Linux, macOS): a fork server, a
#: single-threaded process that imports these once; each worker is a fork of it, ready in a
#: fraction of a second, where spawn re-imports numpy, casadi and manta in every worker
#: (seconds of a campaign, more on a busy machine). A fork of this process itself would be
#: faster still but is unsafe: a thread here (Dask's own, logging) may hold a lock that the
#: copy then waits on forever. A worker Dask restarts later (one that died) starts as Dask's
#: configuration says (spawn by default).
_WORKER_PRELOAD = ["distributed", "numpy", "casadi", "manta.campaign", "manta.stepping.batch"]
#: ... and, for a campaign that says which chunk comes first, the module that builds that
#: chunk's simulator in the server (`_warm`), so the workers fork with it built.
_WARM_MODULE = "manta.campaign._warm"


def worker_start_method(warm: Chunk | None = None) -> str:
    """The start method of our local cluster's workers: "forkserver" where there is one (it is
    started now, with `warm`'s simulator built in it: see `_warm`), else Dask's setting."""
    import multiprocessing

    import dask
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return dask.config.get("distributed.worker.multiprocessing-method")
    from distributed.utils import get_mp_context
    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        get_mp_context()  # Dask sets its own preload list on its first use: ours replaces it
    from multiprocessing import forkserver
    # One fork server per process, started once: a later campaign of this process with another
    # simulator finds it without its build (its workers build it, as without a server).
    # (Restarting it would wait for every worker ever forked from it to exit.)
    if not _server_started:
        path = None if warm is None else _write_warm(warm)
        preload = _WORKER_PRELOAD + ([_WARM_MODULE] if path else [])
        multiprocessing.get_context("forkserver").set_forkserver_preload(preload)
        if path:
            os.environ["MANTA_CAMPAIGN_WARM"] = path   # read (and dropped) by the server
        try:
            forkserver.ensure_running()  # it imports (and builds) while this process goes on
        finally:
            os.environ.pop("MANTA_CAMPAIGN_WARM", None)
        _server_started.append(path or "")
    return "forkserver"


#: the warm file of the fork server this process started (one entry: it was started)
_server_started: list[str] = []


def _write_warm(job: Chunk) -> str | None:
    """`job` without its runs' values, pickled into a temporary file for the fork server (it
    deletes the file); None where it does not pickle (the workers then build as usual)."""
    import dataclasses
    import tempfile

    import cloudpickle
    try:
        data = cloudpickle.dumps(dataclasses.replace(job, values={}))
    except Exception:  # noqa: BLE001 - whatever cannot travel here cannot be warmed
        return None
    fd, path = tempfile.mkstemp(prefix="manta_warm_", suffix=".pkl")
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    return path


#: Our own cluster's housekeeping, slowed down: each worker's profiler samples its stack every
#: 10 ms and each nanny checks memory every 100 ms by default (3-4 % of a core per worker, and
#: as much again in this process, measured idle), all of it taken from the chunks on a machine
#: with one core per worker. A nanny still stops a worker over its memory limit within 1 s.
_CLUSTER_CONFIG = {"distributed.worker.profile.enabled": False,
                   "distributed.worker.memory.monitor-interval": "1s",
                   "distributed.admin.system-monitor.interval": "2s"}


LOOPBACK = "127.0.0.1"


def _local_cluster(workers: int) -> tuple[Any, Any]:
    import dask
    from distributed import Client, LocalCluster
    config = {**_CLUSTER_CONFIG, "distributed.worker.multiprocessing-method":
              worker_start_method()}
    try:
        # Workers log at CRITICAL only: a chunk's error comes back with its future and is
        # reported once, with its runs; teardown chatter (CommClosedError) is not an error.
        with dask.config.set(config):
            # loopback only, scheduler and dashboard: a cluster runs whatever it is sent
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   host=LOOPBACK, dashboard_address=f"{LOOPBACK}:0",
                                   silence_logs=logging.CRITICAL)
    except RuntimeError as e:
        raise RuntimeError(
            f"manta campaign: the local Dask cluster did not start ({e}). Worker processes "
            f"re-import the main script: put the campaign under `if __name__ == \"__main__\":`, "
            f"or pass client='serial' to run without Dask.") from e
    return cluster, Client(cluster)


def _execute_serial(jobs: list[Chunk], report: CampaignReport, bar: Any,
                    done: MutableMapping) -> MutableMapping:
    for job in jobs:
        for attempt in (0, 1):
            try:
                done[job.index] = run_chunk(job)
                break
            except Exception as e:  # noqa: BLE001 - any failure of user code: retry, then report
                _record_failure(report, job, attempt, e)
        bar.update(job.count)
    return done


def _record_failure(report: CampaignReport, job: Chunk, attempt: int,
                    exc: BaseException) -> None:
    msg = f"{type(exc).__name__}: {exc}".strip()[:500]
    if attempt == 0:
        report.retried.append((job.index, list(range(job.first, job.first + job.count)), msg))
    else:
        report.failed.append((job.index, list(range(job.first, job.first + job.count)), msg))


def _execute_dask(jobs: list[Chunk], client: Any, report: CampaignReport, bar: Any,
                  done: MutableMapping) -> MutableMapping:
    from distributed import as_completed
    tag = uuid.uuid4().hex[:8]
    t_events = time.time()
    futures, submitted = {}, []
    for job in jobs:
        fut = client.submit(run_chunk, job, key=f"manta-chunk-{tag}-{job.index}-0", pure=False)
        futures[fut.key] = (job, 0)
        submitted.append(fut)
    pending = as_completed(submitted)
    for fut in pending:
        job, attempt = futures[fut.key]
        if fut.status == "finished":
            done[job.index] = fut.result()
            bar.update(job.count)
        else:
            exc = fut.exception()
            _record_failure(report, job, attempt, exc)
            if attempt == 0:
                again = client.submit(run_chunk, job, key=f"manta-chunk-{tag}-{job.index}-1",
                                      pure=False)
                futures[again.key] = (job, 1)
                pending.add(again)
            else:
                bar.update(job.count)
        fut.release()
    report.lost_workers = _lost_workers(client, t_events, futures)
    return done


def _lost_workers(client: Any, since: float, futures: dict) -> list:
    """Workers the scheduler removed unexpectedly during the campaign, with our chunks on them."""
    lost: list = []
    try:
        events = client.get_events("all")
    except Exception:  # noqa: BLE001 - an old scheduler without events: report nothing extra
        return lost
    for stamp, msg in events:
        if stamp < since or not isinstance(msg, dict) or msg.get("action") != "remove-worker":
            continue
        if msg.get("expected"):
            continue
        keys = [str(k) for k in msg.get("processing-tasks", ())]
        chunks = sorted({futures[k][0].index for k in keys if k in futures})
        lost.append((msg.get("worker", "?"), chunks))
    return lost


