"""`monte_carlo`: a campaign from start to table (draw the dispersions, split the runs into
chunks, execute them, tabulate what came back)."""
from __future__ import annotations

import os
import sys
import time
import warnings
from typing import Any, Callable, Mapping

import numpy as np

from .chunks import Chunk, build_key, chunk_size
from .dispersions import dispersed_values, promoted
from .execution import execute, worker_start_method
from .metrics import final_state
from .result import CampaignFailureWarning, CampaignResult, tabulate
from .store import ChunkStore, Manifest, values_digest


def monte_carlo(build: Callable, *, runs: int, duration: float, dt: float,
                dispersions: Mapping[str, Any] | None = None, metrics: Any = final_state,
                client: Any = None, inputs: Any = None, seed: int = 0, chunk: int | None = None,
                workers: int | None = None, backend: str = "auto", integrator: str = "rk4",
                noise: bool = True, record: Any = None, every: int = 1,
                progress: bool | None = None, out: Any = None,
                resume: bool = False) -> CampaignResult:
    """Run `runs` copies of `build()` for `duration` s at step `dt`; one table row per run.

    `dispersions`: state, input or promoted-parameter name -> `normal(...)`, `uniform(...)`, a
    scipy.stats frozen distribution, `f(gen, runs)` or an array of per-run values (parameters
    named here are promoted automatically). `metrics`: name -> `f(traj) -> (n,)` or one
    callable returning such a dict, where `traj` is a chunk's `BatchTrajectory` (arrays (n, K,
    ...), `traj.seeds`); default `final_state`. `inputs`: a dict (constant) or
    `f(t, sim) -> dict` (closed loop: `sim` is the chunk's BatchSim, arrays of its n).
    `record` limits what chunks keep for the metrics (default all), `every` decimates it.
    `out`: a folder where each chunk's rows are written as they arrive (`store`), which
    `resume=True` finishes, running only the chunks it lacks.
    See `manta.campaign` for `client`, retries and the report.
    """
    runs = _positive_int(runs, "runs")
    if resume and out is None:
        raise ValueError("campaign: resume=True needs out=, the folder of the campaign to finish")
    t_start, cpu_start, started = time.perf_counter(), time.process_time(), time.time()
    if metrics is final_state and every == 1:
        every = max(1, int(round(duration / dt)))  # the final state needs only the last sample
    n_workers = workers or _default_workers()
    store = None if out is None else ChunkStore(out)
    size = (chunk or (store.started_chunk() if store is not None and resume else None)
            or chunk_size(build, runs, duration, dt, n_workers, record, every))
    key = build_key(build)
    world = build() if dispersions else None
    if client is None and not resume:
        # the local cluster's fork server starts now, building the first chunk's simulator
        # while this process draws the dispersions (checking them traces the tick) and starts
        # the cluster (`execution.worker_start_method`)
        warm = Chunk(0, 0, min(size, runs), seed, {}, build, dt, duration,
                     promoted(world, dispersions or {}), inputs, metrics, record, every,
                     backend, integrator, noise, key)
        worker_start_method(warm=warm)
    values, parameters = dispersed_values(build, dispersions or {}, runs, seed, world=world)
    jobs = [Chunk(k, first, min(size, runs - first), seed,
                  {n: v[first:first + size] for n, v in values.items()}, build, dt, duration,
                  parameters, inputs, metrics, record, every, backend, integrator, noise, key)
            for k, first in enumerate(range(0, runs, size))]
    todo = jobs if store is None else store.open(jobs, Manifest(
        key, runs, duration, dt, seed, size, backend, integrator, noise, values_digest(values)),
        resume=resume)
    if client is None and resume and todo:
        worker_start_method(warm=todo[0])   # (resumed: the first chunk left to run)
    from ..progress import progress_bar
    shown = sys.stderr.isatty() if progress is None else progress  # campaigns are long runs
    with progress_bar(runs, "campaign", enabled=shown, unit="run") as bar:
        bar.update(sum(job.count for job in jobs) - sum(job.count for job in todo))
        # (nothing left to run: no cluster is started for it)
        done, report = execute(todo, client if todo else "serial", n_workers, bar, store)
    report.chunks, report.resumed, report.out = len(jobs), len(jobs) - len(todo), str(out or "")
    report.runs, report.chunk_size = runs, size
    if not done:
        raise RuntimeError(f"manta campaign: every chunk failed, twice; nothing to tabulate. "
                           f"First error: {report.failed[0][2] if report.failed else '?'}. Fix "
                           f"the model or metrics (try one chunk with client='serial').")
    table, columns, dispersed = tabulate(jobs, done, values, report, runs, seed)
    report.seconds = time.perf_counter() - t_start
    report.main_cpu, report.started = time.process_time() - cpu_start, started
    report.ended = started + report.seconds
    if report.failed:
        warnings.warn("manta campaign: some chunks failed twice and are reported:\n"
                      + str(report), CampaignFailureWarning, stacklevel=2)
    return CampaignResult(table, report, build, dt, duration, parameters, inputs, seed, columns,
                          ("seed", *dispersed), integrator, noise)


def _positive_int(v: Any, what: str) -> int:
    if not isinstance(v, (int, np.integer)) or v < 1:
        raise ValueError(f"campaign: {what} must be a positive whole number, got {v!r}")
    return int(v)


def _default_workers() -> int:
    return max(1, min(os.cpu_count() or 1, 8))
