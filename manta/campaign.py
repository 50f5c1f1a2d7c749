"""Monte-Carlo campaigns: thousands of noisy, dispersed runs of a world, in batched chunks on Dask.

    from manta.campaign import monte_carlo, normal
    result = monte_carlo(build, runs=10_000, duration=30.0, dt=0.004,
                         dispersions={"quad.body.mass": normal(1.5, 0.05)},
                         metrics={"final_z": lambda traj: traj["quad.position"][:, -1, 2]})
    result.table        # one row per run: run, seed, status, dispersed values, metrics

The runs are split into chunks; each chunk is one `BatchSim` (`Sim(world, dt, batch=n)`) on a
Dask worker. Run k has noise stream `seed + k` and its dispersed values in its row, so
`result.replay(k)` (or `replay(build, row, ...)`) reruns it alone with an unbatched `Sim`.

`client=None` starts a local cluster of worker processes (`workers=` of them; nothing to install
or start); a `distributed.Client`, or a scheduler address ("tcp://host:8786"), runs on that
cluster instead; `client="serial"` runs every chunk in this process (no Dask). A chunk that
raises is retried once and, failing again, reported (its runs get status "failed"); a chunk
whose worker dies is rerun by Dask on another worker and the lost worker is reported. Nothing
is dropped silently: `result.report` says what happened.
"""
from __future__ import annotations

import hashlib
import logging
import math
import os
import sys
import time
import uuid
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping, cast

import numpy as np

if TYPE_CHECKING:
    from .stepping.batch import BatchSim
    from .trace.tick import Tick


_MAX_CHUNK = 256
_CHUNK_BYTES = 256 * 2 ** 20  # recorded trajectory memory per chunk (default record: all)
_SIM_CACHE: dict = {}  # per worker process: BatchSims by (model, dt, copies, ...)
_WORKER_CACHE: dict = {}  # per worker process: what metrics build once (worker_cache)


# -- dispersions ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Dispersion:
    """A per-run random value: `sample(gen, runs)` -> (runs, size) array."""

    kind: str
    a: Any
    b: Any

    def sample(self, gen: np.random.Generator, runs: int) -> np.ndarray:
        a, b = np.atleast_1d(np.asarray(self.a, float)), np.atleast_1d(np.asarray(self.b, float))
        shape = (runs, np.broadcast(a, b).size)
        if self.kind == "normal":
            return gen.normal(a, b, size=shape)
        return gen.uniform(a, b, size=shape)


def normal(mean: Any, sigma: Any) -> Dispersion:
    """Gaussian dispersion (scalars or one value per component)."""
    if np.any(np.asarray(sigma, float) < 0):
        raise ValueError(f"campaign.normal: sigma must be >= 0, got {sigma!r}")
    return Dispersion("normal", mean, sigma)


def uniform(low: Any, high: Any) -> Dispersion:
    """Uniform dispersion on [low, high) (scalars or one value per component)."""
    if np.any(np.asarray(high, float) < np.asarray(low, float)):
        raise ValueError(f"campaign.uniform: need low <= high, got {low!r}, {high!r}")
    return Dispersion("uniform", low, high)


def _draw(spec: Any, gen: np.random.Generator, runs: int, name: str) -> np.ndarray:
    """(runs, size) values from a Dispersion, a scipy.stats frozen distribution, a callable
    `f(gen, runs)` or an array of `runs` values."""
    if isinstance(spec, Dispersion):
        v = spec.sample(gen, runs)
    elif hasattr(spec, "rvs"):
        v = spec.rvs(size=runs, random_state=gen)
    elif callable(spec):
        v = spec(gen, runs)
    else:
        v = spec
    a = np.asarray(v, dtype=float)
    rows = a.reshape(runs, -1) if a.ndim >= 1 and a.size and a.shape[0] == runs else None
    if rows is None or not np.all(np.isfinite(rows)):
        raise ValueError(f"campaign: dispersion {name!r} must give {runs} finite values (one per "
                         f"run, shape ({runs},) or ({runs}, size)); got {spec!r}")
    return rows


# -- metrics -------------------------------------------------------------------------------
def worker_cache(key: Any, factory: Callable[[], Any]) -> Any:
    """`factory()` built once per worker process under `key` and reused by every chunk there
    (for what a metric needs and is slow to build: an EKF, a compiled model)."""
    if key not in _WORKER_CACHE:
        _WORKER_CACHE[key] = factory()
    return _WORKER_CACHE[key]


def final_state(traj: Any) -> dict[str, np.ndarray]:
    """The default metrics: every state slot at the end of the run (`final.<name>` columns)."""
    return {f"final.{name}": v[:, -1] for name, v in traj.states.items()}


def metric_columns(metrics: Any, traj: Any) -> dict[str, np.ndarray]:
    """Evaluate the metrics on a chunk's trajectory: name -> (n,) float columns."""
    n = traj.batch
    raw = metrics(traj) if callable(metrics) else {k: f(traj) for k, f in metrics.items()}
    out: dict[str, np.ndarray] = {}
    for name, v in raw.items():
        a = np.asarray(v, dtype=float)
        if a.shape[:1] != (n,):
            raise ValueError(f"campaign: metric {name!r} must return one value per run (shape "
                             f"({n},) or ({n}, k)), got shape {a.shape}")
        a = a.reshape(n, -1)
        if a.shape[1] == 1:
            out[name] = a[:, 0]
        else:
            out.update({f"{name}[{j + 1}]": a[:, j] for j in range(a.shape[1])})
    return out


# -- chunks --------------------------------------------------------------------------------
@dataclass
class _Job:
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


def _build_key(build: Any) -> str:
    """What identifies `build` across processes: its pickle (by value for functions of
    `__main__` and closures, constants and captured values included), hashed."""
    import cloudpickle
    # A MODEL.py's ModelFile pickles as its path and content digest: an edited model is a new key.
    return hashlib.sha256(cloudpickle.dumps(build)).hexdigest()


def _simulator(job: _Job) -> Any:
    from .stepping.batch import BatchSim
    key = (job.build_key, job.dt, job.count, job.parameters, job.backend, job.integrator,
           job.noise)
    sim = _SIM_CACHE.get(key)
    if sim is None:
        if len(_SIM_CACHE) > 8:
            _SIM_CACHE.clear()
        sim = BatchSim(job.build(), job.dt, batch=job.count, integrator=job.integrator,
                       noise=job.noise, backend=job.backend, parameters=job.parameters,
                       nonfinite="mark")
        _SIM_CACHE[key] = sim
    return sim


def run_chunk(job: _Job) -> dict:
    """One chunk on this process: runs first .. first + count - 1 in one BatchSim."""
    t0, cpu0 = time.perf_counter(), time.process_time()
    sim = _simulator(job)
    sim.reseed(job.seed + job.first)
    sim.reset(job.values)
    traj = sim.run(job.duration, inputs=_closed_loop(job.inputs, sim), record=job.record,
                   every=job.every)
    cols = metric_columns(job.metrics, traj)
    return {"index": job.index, "metrics": cols, "diverged": sim.diverged.copy(),
            "worker": _worker_name(), "seconds": time.perf_counter() - t0,
            "cpu_seconds": time.process_time() - cpu0}


def _worker_name() -> str:
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return f"pid {os.getpid()}"


# -- the result ----------------------------------------------------------------------------
@dataclass
class CampaignReport:
    """What happened: chunks, retries, failures, lost workers, timings."""

    runs: int
    chunks: int
    chunk_size: int
    seconds: float
    workers: int
    scheduler: str
    retried: list = field(default_factory=list)      # (chunk, runs, first error)
    failed: list = field(default_factory=list)       # (chunk, runs, error): runs marked failed
    lost_workers: list = field(default_factory=list)  # (worker, chunks it was running)
    diverged: int = 0
    #: worker -> [chunks, seconds inside run_chunk, CPU seconds there]: the work split
    work: dict = field(default_factory=dict)

    def overhead(self) -> float:
        """Seconds of the campaign's wall time not spent in chunks on its busiest worker
        (cluster start, dispatch, the table): what keeps N workers from N times one."""
        busiest = max((w[1] for w in self.work.values()), default=0.0)
        return max(self.seconds - busiest, 0.0)

    def work_split(self) -> str:
        """One line per worker: its chunks, wall and CPU seconds in chunks."""
        return "\n".join(f"  {name}: {c} chunk(s), {wall:.1f} s in chunks ({cpu:.1f} s CPU)"
                         for name, (c, wall, cpu) in sorted(self.work.items()))

    def __str__(self) -> str:
        lines = [f"{self.runs} runs in {self.chunks} chunks of <= {self.chunk_size} on "
                 f"{self.workers} worker(s) ({self.scheduler}) in {self.seconds:.1f} s"]
        lines += [f"  lost worker {w} while it ran chunk(s) {c}: Dask reran them elsewhere"
                  for w, c in self.lost_workers]
        failed_twice = {c for c, _, _ in self.failed}  # their error is said once, below
        lines += [f"  chunk {c} (runs {r[0]}..{r[-1]}) failed once and was retried: {e}"
                  for c, r, e in self.retried if c not in failed_twice]
        lines += [f"  chunk {c} (runs {r[0]}..{r[-1]}) FAILED twice; its runs have status "
                  f"'failed': {e}" for c, r, e in self.failed]
        if self.diverged:
            lines.append(f"  {self.diverged} run(s) diverged (non-finite state): status "
                         f"'diverged', metrics at the last finite state")
        return "\n".join(lines)


class CampaignFailureWarning(RuntimeWarning):
    """Some chunks failed twice (their runs have status 'failed'); the report says which."""


@dataclass
class CampaignResult:
    """`table` (pandas DataFrame if pandas is installed, else a numpy structured array: one row
    per run), `report` (CampaignReport) and what replays a run alone (`replay(k)`)."""

    table: Any
    report: CampaignReport
    build: Any
    dt: float
    duration: float
    parameters: tuple
    inputs: Any
    seed: int
    columns: dict
    replay_columns: tuple = ("seed",)   # the seed and the dispersed values (not the metrics)
    integrator: str = "rk4"
    noise: bool = True

    def __getitem__(self, name: str) -> np.ndarray:
        return np.asarray(self.table[name])

    def __len__(self) -> int:
        return len(self.table)

    def to_csv(self, path: str | Path) -> Path:
        return write_csv(self.table, path)

    @property
    def metric_names(self) -> list[str]:
        """The metric columns (not run, seed, status nor the dispersed values)."""
        skip = {"run", "status", *self.replay_columns}
        return [n for n in self.columns if n not in skip]

    def summary(self) -> str:
        """p5 / p50 / p95 of every metric over the runs that finished, then the runs that
        did not (diverged or failed), by number."""
        status = np.asarray(self.columns["status"])
        ok = status == "ok"
        names = self.metric_names
        width = max([len(n) for n in names] + [6])
        lines = [f"{int(ok.sum())} of {len(status)} runs ok; metrics over those runs:",
                 f"  {'metric':{width}s} {'p5':>11s} {'p50':>11s} {'p95':>11s}  no value"]
        for name in names:
            v = np.asarray(self.columns[name], float)[ok]
            finite = v[np.isfinite(v)]
            p5, p50, p95 = np.percentile(finite, [5, 50, 95]) if finite.size else (np.nan,) * 3
            lines.append(f"  {name:{width}s} {p5:11.4g} {p50:11.4g} {p95:11.4g}  "
                         f"{v.size - finite.size}")
        for what in ("diverged", "failed"):
            runs = np.flatnonzero(status == what)
            if runs.size:
                shown = ", ".join(str(r) for r in runs[:20]) + (" ..." if runs.size > 20 else "")
                lines.append(f"{runs.size} run(s) {what}: {shown}")
        return "\n".join(lines)

    def replay(self, run: int, **kwargs: Any) -> Any:
        """Run `run` alone (unbatched `Sim`, its seed and dispersed values); a Trajectory."""
        row = {k: np.asarray(self.columns[k])[run] for k in self.replay_columns}
        kwargs = {"integrator": self.integrator, "noise": self.noise, **kwargs}
        return replay(self.build, row, duration=self.duration, dt=self.dt,
                      parameters=self.parameters, inputs=self.inputs, **kwargs)


def replay(build: Callable, row: Mapping[str, Any], *, duration: float, dt: float,
           parameters: Any = (), inputs: Any = None, **sim_kwargs: Any) -> Any:
    """One run of a campaign again, alone: `row` holds its `seed` and dispersed values (the
    table's columns, `name` or `name[1]`, `name[2]`, ...); returns its Trajectory. With dict
    inputs this is the unbatched `Sim`; closed-loop `inputs(t, sim)` get a batch of one
    (copy 0 of a batch is the unbatched Sim), so they see the shapes they saw in the campaign."""
    from .stepping.sim import Sim
    world = build()
    batch: dict[str, Any] = {"batch": 1} if callable(inputs) else {}
    sim = Sim(world, dt, seed=int(row["seed"]), parameters=parameters, **batch, **sim_kwargs)
    sim.reset(_values_from_row(sim.tick, row))
    if not callable(inputs):
        return sim.run(duration, inputs=inputs)
    one = cast("BatchSim", sim)     # Sim(..., batch=1) is a BatchSim of one copy
    return one.run(duration, inputs=_closed_loop(inputs, one)).copy(0)


def _closed_loop(inputs: Any, sim: BatchSim) -> Any:
    """A campaign's `inputs(t, sim)` as the `inputs(t, outputs)` that BatchSim.run calls."""
    if not callable(inputs):
        return inputs
    return lambda t, outputs: inputs(t, sim)


def _values_from_row(tick: Tick, row: Mapping[str, Any]) -> dict:
    out = {}
    for layout in (tick.state, tick.inputs, tick.params):
        for s in layout.slots:
            names = s.component_names()
            if all(n in row for n in names):
                out[s.name] = np.array([float(row[n]) for n in names])
    return out


# -- the campaign --------------------------------------------------------------------------
def monte_carlo(build: Callable, *, runs: int, duration: float, dt: float,
                dispersions: Mapping[str, Any] | None = None, metrics: Any = final_state,
                client: Any = None, inputs: Any = None, seed: int = 0, chunk: int | None = None,
                workers: int | None = None, backend: str = "auto", integrator: str = "rk4",
                noise: bool = True, record: Any = None, every: int = 1,
                progress: bool | None = None) -> CampaignResult:
    """Run `runs` copies of `build()` for `duration` s at step `dt`; one table row per run.

    `dispersions`: state, input or promoted-parameter name -> `normal(...)`, `uniform(...)`, a
    scipy.stats frozen distribution, `f(gen, runs)` or an array of per-run values (parameters
    named here are promoted automatically). `metrics`: name -> `f(traj) -> (n,)` or one
    callable returning such a dict, where `traj` is a chunk's `BatchTrajectory` (arrays (n, K,
    ...), `traj.seeds`); default `final_state`. `inputs`: a dict (constant) or
    `f(t, sim) -> dict` (closed loop: `sim` is the chunk's BatchSim, arrays of its n).
    `record` limits what chunks keep for the metrics (default all), `every` decimates it.
    See the module docstring for `client`, retries and the report.
    """
    runs = _positive_int(runs, "runs")
    t_start = time.perf_counter()
    if metrics is final_state and every == 1:
        every = max(1, int(round(duration / dt)))  # the final state needs only the last sample
    values, parameters = _dispersed_values(build, dispersions or {}, runs, seed)
    n_workers = workers or _default_workers()
    size = chunk or _chunk_size(build, runs, duration, dt, n_workers, record, every)
    key = _build_key(build)
    jobs = [_Job(k, first, min(size, runs - first), seed,
                 {n: v[first:first + size] for n, v in values.items()}, build, dt, duration,
                 parameters, inputs, metrics, record, every, backend, integrator, noise, key)
            for k, first in enumerate(range(0, runs, size))]
    from .progress import progress_bar
    shown = sys.stderr.isatty() if progress is None else progress  # campaigns are long runs
    with progress_bar(runs, "campaign", enabled=shown, unit="run") as bar:
        done, report = _execute(jobs, client, n_workers, bar)
    report.runs, report.chunk_size = runs, size
    if not done:
        raise RuntimeError(f"manta campaign: every chunk failed, twice; nothing to tabulate. "
                           f"First error: {report.failed[0][2] if report.failed else '?'}. Fix "
                           f"the model or metrics (try one chunk with client='serial').")
    table, columns, dispersed = _table(jobs, done, values, report, runs, seed)
    report.seconds = time.perf_counter() - t_start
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


def _dispersed_values(build: Callable, dispersions: Mapping[str, Any], runs: int,
                      seed: int) -> tuple[dict, tuple]:
    """Draw every dispersion once, here, from the campaign seed: the table records them."""
    if not dispersions:
        return {}, ()
    world = build()
    known = set(world.initial_state())
    parameters = tuple(k for k in dispersions if k not in known)
    gen = np.random.default_rng(np.random.SeedSequence([int(seed) % 2 ** 63, 0x6D616E7461]))
    values = {k: _draw(spec, gen, runs, k) for k, spec in dispersions.items()}
    if parameters:  # check the names now, with one message, not on every worker
        tick = world.compile(1.0, parameters=parameters)
        layouts = {s.name: s for lay in (tick.state, tick.inputs, tick.params) for s in lay.slots}
        bad = [f"{k!r} takes {layouts[k].size} value(s) per run, got {v.shape[1]}"
               for k, v in values.items() if k in layouts and layouts[k].size != v.shape[1]]
        if bad:
            raise ValueError("campaign: dispersions: " + "; ".join(bad))
    return values, parameters


def _chunk_size(build: Callable, runs: int, duration: float, dt: float, workers: int,
                record: Any, every: int) -> int:
    """Enough chunks to balance the workers (4 per worker), each within the memory budget."""
    size = min(_MAX_CHUNK, max(1, math.ceil(runs / (4 * workers))))
    width = 64 if record is None else 8 * len(list(record))  # rough doubles per sample
    samples = max(1, int(round(duration / dt)) // max(every, 1) + 1)
    per_run = samples * width * 8
    return max(1, min(size, _CHUNK_BYTES // max(per_run, 1)))


def _execute(jobs: list[_Job], client: Any, workers: int, bar: Any) -> tuple[dict, CampaignReport]:
    report = CampaignReport(runs=0, chunks=len(jobs), chunk_size=0, seconds=0.0, workers=1,
                            scheduler="serial")
    if isinstance(client, str) and client == "serial":
        return _execute_serial(jobs, report, bar), report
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
        return _execute_dask(jobs, client, report, bar), report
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


def _local_cluster(workers: int) -> tuple[Any, Any]:
    from distributed import Client, LocalCluster
    try:
        # Workers log at CRITICAL only: a chunk's error comes back with its future and is
        # reported once, with its runs; teardown chatter (CommClosedError) is not an error.
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=logging.CRITICAL)
    except RuntimeError as e:
        raise RuntimeError(
            f"manta campaign: the local Dask cluster did not start ({e}). Worker processes "
            f"re-import the main script: put the campaign under `if __name__ == \"__main__\":`, "
            f"or pass client='serial' to run without Dask.") from e
    return cluster, Client(cluster)


def _execute_serial(jobs: list[_Job], report: CampaignReport, bar: Any) -> dict:
    done = {}
    for job in jobs:
        for attempt in (0, 1):
            try:
                done[job.index] = run_chunk(job)
                break
            except Exception as e:  # noqa: BLE001 - any failure of user code: retry, then report
                _record_failure(report, job, attempt, e)
        bar.update(job.count)
    return done


def _record_failure(report: CampaignReport, job: _Job, attempt: int, exc: BaseException) -> None:
    msg = f"{type(exc).__name__}: {exc}".strip()[:500]
    if attempt == 0:
        report.retried.append((job.index, list(range(job.first, job.first + job.count)), msg))
    else:
        report.failed.append((job.index, list(range(job.first, job.first + job.count)), msg))


def _execute_dask(jobs: list[_Job], client: Any, report: CampaignReport, bar: Any) -> dict:
    from distributed import as_completed
    tag = uuid.uuid4().hex[:8]
    t_events = time.time()
    futures, submitted = {}, []
    for job in jobs:
        fut = client.submit(run_chunk, job, key=f"manta-chunk-{tag}-{job.index}-0", pure=False)
        futures[fut.key] = (job, 0)
        submitted.append(fut)
    done = {}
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


def _table(jobs: list[_Job], done: dict, values: dict, report: CampaignReport, runs: int,
           seed: int) -> tuple[Any, dict[str, np.ndarray], tuple[str, ...]]:
    """One row per run: run, seed, status, the dispersed values and the metrics (the table,
    its columns, the dispersed columns' names)."""
    status = np.full(runs, "failed", dtype="U8")
    metric_cols: dict[str, np.ndarray] = {}
    for job in jobs:
        res = done.get(job.index)
        if res is None:
            continue
        sl = slice(job.first, job.first + job.count)
        status[sl] = np.where(res["diverged"], "diverged", "ok")
        work = report.work.setdefault(res["worker"], [0, 0.0, 0.0])
        work[0] += 1
        work[1] += res["seconds"]
        work[2] += res.get("cpu_seconds", 0.0)
        for name, col in res["metrics"].items():
            metric_cols.setdefault(name, np.full(runs, np.nan))[sl] = col
    report.diverged = int(np.sum(status == "diverged"))
    columns: dict[str, np.ndarray] = {"run": np.arange(runs), "seed": seed + np.arange(runs),
                                      "status": status}
    dispersed: list[str] = []
    for name, v in values.items():
        names = [name] if v.shape[1] == 1 else [f"{name}[{j + 1}]" for j in range(v.shape[1])]
        columns.update({n: v[:, j] for j, n in enumerate(names)})
        dispersed += names
    for name, col in metric_cols.items():
        columns[name if name not in columns else f"metric.{name}"] = col
    return _as_table(columns), columns, tuple(dispersed)


def _as_table(columns: dict[str, np.ndarray]) -> Any:
    try:
        import pandas as pd
    except ImportError:
        dtype = [(k, v.dtype) for k, v in columns.items()]
        table = np.zeros(len(columns["run"]), dtype=dtype)
        for k, v in columns.items():
            table[k] = v
        return table
    return pd.DataFrame(columns)


def write_csv(table: Any, path: str | Path) -> Path:
    """The table as CSV (pandas' writer, or a plain one for structured arrays)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if hasattr(table, "to_csv"):
        table.to_csv(path, index=False)
        return path
    names = table.dtype.names
    with path.open("w") as f:
        f.write(",".join(names) + "\n")
        for row in table:
            f.write(",".join(repr(float(v)) if isinstance(v, (float, np.floating)) else str(v)
                             for v in row) + "\n")
    return path


def summary_plot(result: CampaignResult, path: str | Path, *, max_metrics: int = 12) -> Path:
    """Histograms of the metrics (the first `max_metrics`; not the dispersed values) over the
    runs that finished, each marked at its p5 / p50 / p95, written with matplotlib Agg."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = result.metric_names[:max_metrics]
    ok = np.asarray(result.columns["status"]) == "ok"
    cols = min(3, max(1, len(names)))
    rows = max(1, math.ceil(len(names) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    for ax, name in zip(axes.ravel(), names):
        v = np.asarray(result.columns[name], float)[ok]
        v = v[np.isfinite(v)]
        ax.hist(v, bins=min(50, max(5, int(np.sqrt(v.size)))), color="#4477aa")
        if v.size:
            for q, style in zip(np.percentile(v, [5, 50, 95]), (":", "-", ":")):
                ax.axvline(q, color="k", ls=style, lw=1)
        ax.set_title(f"{name} ({v.size} runs; p5, p50, p95)", fontsize=9)
        ax.set_ylabel("runs", fontsize=8)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    from .run_plot import save_figure
    bad = int((~ok).sum())
    return save_figure(fig, path, title=f"manta campaign: {len(result)} runs, {int(ok.sum())} ok"
                       + (f", {bad} not ok" if bad else ""), dpi=100)
