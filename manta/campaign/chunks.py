"""Chunks: a campaign's runs split into batches of one size, each one `BatchSim` run on a worker.

A worker process builds each simulator once (per model, step, chunk size, ...) and reuses it
for every chunk it gets; `run_chunk` is what Dask (or the serial loop) calls.
"""
from __future__ import annotations

import hashlib
import math
import os
import time
from dataclasses import dataclass
from typing import Any

from .loop import controller_plan, in_tick, run_batch
from .metrics import metric_columns

MAX_CHUNK = 256
CHUNK_BYTES = 256 * 2 ** 20  # recorded trajectory memory per chunk (default record: all)
_SIM_CACHE: dict = {}  # per worker process: BatchSims by (model, dt, copies, ...)


@dataclass
class Chunk:
    """One chunk's work: runs `first` .. `first + count - 1`, their dispersed `values`, and
    everything a worker needs to build and run their simulator."""

    index: int
    first: int
    count: int
    seed: int
    values: dict
    build: Any
    dt: float
    duration: float
    parameters: tuple
    inputs: Any
    metrics: Any
    record: Any
    every: int
    backend: str
    integrator: str
    noise: bool
    build_key: str = ""


def build_key(build: Any) -> str:
    """What identifies `build` across processes: its pickle (by value for functions of
    `__main__` and closures, constants and captured values included), hashed."""
    import cloudpickle
    # A MODEL.py's ModelFile pickles as its path and content digest: an edited model is a new key.
    return hashlib.sha256(cloudpickle.dumps(build)).hexdigest()


def chunk_size(build: Any, runs: int, duration: float, dt: float, workers: int, record: Any,
               every: int) -> int:
    """Chunks of one size (the last may be smaller) within the memory budget, at least 4 per
    worker where there are runs enough, their number rounded up to whole rounds of the workers
    where one size allows it: every worker gets the same work (4000 runs: 16 chunks of 250 on
    1 or 2 workers), so none waits for another's larger last chunk."""
    cap = min(MAX_CHUNK, max(1, math.ceil(runs / (4 * workers))))
    width = 64 if record is None else 8 * len(list(record))  # rough doubles per sample
    samples = max(1, int(round(duration / dt)) // max(every, 1) + 1)
    per_run = samples * width * 8
    cap = max(1, min(cap, CHUNK_BYTES // max(per_run, 1)))
    chunks = math.ceil(math.ceil(runs / cap) / workers) * workers  # whole rounds of workers
    return max(1, math.ceil(runs / chunks))


def simulator(job: Chunk) -> tuple[Any, Any]:
    """The chunk's BatchSim (built once per worker) and its controller's plan (None: no
    controller; traced: the controller runs in the tick)."""
    from ..stepping.batch import BatchSim
    key = (job.build_key, job.dt, job.count, job.parameters, job.backend, job.integrator,
           job.noise)
    got = _SIM_CACHE.get(key)
    if got is None:
        if len(_SIM_CACHE) > 8:
            _SIM_CACHE.clear()
        world = job.build()
        plan = controller_plan(job.inputs, world, job.dt)
        sim = BatchSim(world, job.dt, batch=job.count, integrator=job.integrator,
                       noise=job.noise, backend=job.backend, parameters=job.parameters,
                       nonfinite="mark", threads=1)   # one worker process per core
        got = _SIM_CACHE[key] = (sim, plan)
    return got


def run_chunk(job: Chunk) -> dict:
    """One chunk on this process: runs first .. first + count - 1 in one BatchSim."""
    t0, cpu0, started = time.perf_counter(), time.process_time(), time.time()
    sim, plan = simulator(job)
    # CPU seconds, as `cpu_seconds` (of which they are part): on a loaded machine the wall
    # time of a build (compiler waits included) says nothing of the chunk's own work
    built = time.process_time() - cpu0
    if in_tick(plan):
        from ..control.traced import run_in_tick, start
        start(sim, job.values, seed=job.seed + job.first)
        traj = run_in_tick(sim, job.duration, record=job.record, every=job.every)
    else:
        sim.reseed(job.seed + job.first)
        sim.reset(job.values)
        traj = run_batch(sim, job.duration, job.inputs, record=job.record, every=job.every)
    cols = metric_columns(job.metrics, traj)
    return {"index": job.index, "metrics": cols, "diverged": sim.diverged.copy(),
            "worker": _worker_name(), "seconds": time.perf_counter() - t0,
            "cpu_seconds": time.process_time() - cpu0, "build_seconds": built,
            "span": (started, time.time()), "process_cpu": _process_cpu(),
            "controller": plan.line if plan is not None else ""}


def _process_cpu() -> float:
    """CPU seconds of this whole process so far (imports, Dask and builds included)."""
    import resource
    use = resource.getrusage(resource.RUSAGE_SELF)
    return use.ru_utime + use.ru_stime


def _worker_name() -> str:
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return f"pid {os.getpid()}"
