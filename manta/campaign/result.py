"""A campaign's result: its table (one row per run), the report of what happened, and what
replays one run alone."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping, cast

import numpy as np

from .loop import closed_loop, controller_plan, in_tick
from .output import write_csv
from .store import dispersed_columns

if TYPE_CHECKING:
    from ..stepping.batch import BatchSim
    from ..trace.tick import Tick
    from .chunks import Chunk


class WorkerShare:
    """One worker's part of a campaign: its chunks, the wall and CPU seconds inside them (of
    the CPU seconds, building simulators: compiling, once per process and chunk size), its
    process's CPU seconds since it started (its imports and Dask's work too), and the wall clock
    (time.time()) when its first chunk started and its last one ended."""

    chunks: int = 0
    seconds: float = 0.0
    cpu_seconds: float = 0.0
    build_seconds: float = 0.0
    process_cpu: float = 0.0
    first_start: float = math.inf
    last_end: float = -math.inf

    def add(self, res: Mapping[str, Any]) -> None:
        """Count one chunk's result (what `run_chunk` returns)."""
        self.chunks += 1
        self.seconds += res["seconds"]
        self.cpu_seconds += res["cpu_seconds"]
        self.build_seconds += res["build_seconds"]
        self.process_cpu = max(self.process_cpu, res["process_cpu"])
        self.first_start = min(self.first_start, res["span"][0])
        self.last_end = max(self.last_end, res["span"][1])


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
    #: worker -> its WorkerShare (chunks, seconds and CPU seconds in them): the work split
    work: dict = field(default_factory=dict)
    #: this (the client's) process: CPU seconds during the campaign (dispersions, Dask's
    #: scheduler and nannies of a local cluster, the table) and the wall clock at start / end
    main_cpu: float = 0.0
    started: float = 0.0
    ended: float = 0.0
    #: where the model's controller ran (`manta.control.ControllerPlan.line`), "" without one
    controller: str = ""
    #: chunks whose results were already in the `out` folder (`resume=True`): not run again
    resumed: int = 0
    #: the folder the chunks' rows were written to as they arrived ("" without `out`)
    out: str = ""
    #: (runs stored so far, this process's RSS in bytes) after each chunk written to `out`
    rss: list = field(default_factory=list)

    def growth_per_run(self) -> float:
        """Bytes of this process's RSS per run stored, the least-squares slope over the chunks
        after the first quarter of the runs (the first chunks warm up: imports, Dask, caches);
        nan with fewer than 10 such chunks (RSS moves by pages: a few chunks say nothing)."""
        if not self.rss:
            return math.nan
        runs, rss = (np.array(v, float) for v in zip(*self.rss))
        late = runs >= 0.25 * runs[-1]
        if late.sum() < 10 or np.ptp(runs[late]) == 0:
            return math.nan
        return float(np.polyfit(runs[late], rss[late], 1)[0])

    def memory(self) -> str:
        """One line: this process's RSS after the first and the last chunk it stored, its peak
        and its growth per run (`growth_per_run`); "" without `out`."""
        if not self.rss:
            return ""
        mb = [r / 2 ** 20 for _, r in self.rss]
        growth = self.growth_per_run()
        return (f"main process RSS {mb[0]:.1f} MB after the first chunk, {mb[-1]:.1f} MB after "
                f"the last ({self.rss[-1][0]} runs stored), peak {max(mb):.1f} MB"
                + ("" if math.isnan(growth) else
                   f"; growth {growth:.1f} B per run after the first quarter"))

    def overhead(self) -> float:
        """Seconds of the campaign's wall time not spent in chunks on its busiest worker
        (cluster start, dispatch, the table): what keeps N workers from N times one."""
        busiest = max((w.seconds for w in self.work.values()), default=0.0)
        return max(self.seconds - busiest, 0.0)

    def phases(self) -> tuple[float, float, float]:
        """Wall seconds (start, chunks, finish): until the first chunk began on any worker
        (cluster start, dispersions, dispatch), while chunks ran, and after the last one ended
        (results, table, cluster close). Only the middle one can shrink with more workers."""
        if not self.work:
            return self.seconds, 0.0, 0.0
        first = min(w.first_start for w in self.work.values())
        last = max(w.last_end for w in self.work.values())
        return first - self.started, last - first, self.ended - last

    def work_split(self) -> str:
        """One line per worker: its chunks, wall and CPU seconds in chunks (of which building
        its simulators), and its process's CPU seconds in all (imports and Dask included)."""
        return "\n".join(f"  {name}: {w.chunks} chunk(s), {w.seconds:.1f} s in chunks "
                         f"({w.cpu_seconds:.1f} s CPU, {w.build_seconds:.1f} s building); "
                         f"process {w.process_cpu:.1f} CPU s"
                         for name, w in sorted(self.work.items()))

    def __str__(self) -> str:
        lines = [f"{self.runs} runs in {self.chunks} chunks of <= {self.chunk_size} on "
                 f"{self.workers} worker(s) ({self.scheduler}) in {self.seconds:.1f} s"]
        if self.resumed:
            lines.append(f"  resumed {self.out}: {self.resumed} chunk(s) were there, "
                         f"{self.chunks - self.resumed} run now")
        lines += [f"  lost worker {w} while it ran chunk(s) {c}: Dask reran them elsewhere"
                  for w, c in self.lost_workers]
        failed_twice = {c for c, _, _ in self.failed}  # their error is said once, below
        lines += [f"  chunk {c} (runs {r[0]}..{r[-1]}) failed once and was retried: {e}"
                  for c, r, e in self.retried if c not in failed_twice]
        lines += [f"  chunk {c} (runs {r[0]}..{r[-1]}) FAILED twice; its runs have status "
                  f"'failed': {e}" for c, r, e in self.failed]
        if self.controller:
            lines.append(f"  controller {self.controller}")
        if self.rss:
            lines.append(f"  {self.memory()}")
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
    from ..stepping.sim import Sim
    world = build()
    plan = controller_plan(inputs, world, dt)   # in the tick where the campaign had it
    batch: dict[str, Any] = {"batch": 1} if callable(inputs) else {}
    sim = Sim(world, dt, seed=int(row["seed"]), parameters=parameters, **batch, **sim_kwargs)
    if in_tick(plan):
        from ..control.traced import run_in_tick, start
        start(sim, _values_from_row(sim.tick, row))
        return run_in_tick(sim, duration).copy(0)
    sim.reset(_values_from_row(sim.tick, row))
    if not callable(inputs):
        return sim.run(duration, inputs=inputs)
    one = cast("BatchSim", sim)     # Sim(..., batch=1) is a BatchSim of one copy
    return one.run(duration, inputs=closed_loop(inputs, one)).copy(0)


def _values_from_row(tick: Tick, row: Mapping[str, Any]) -> dict:
    out = {}
    for layout in (tick.state, tick.inputs, tick.params):
        for s in layout.slots:
            names = s.component_names()
            if all(n in row for n in names):
                out[s.name] = np.array([float(row[n]) for n in names])
    return out


def tabulate(jobs: list[Chunk], done: Mapping, values: dict, report: CampaignReport,
             runs: int, seed: int) -> tuple[Any, dict[str, np.ndarray], tuple[str, ...]]:
    """One row per run: run, seed, status, the dispersed values and the metrics (the table,
    its columns, the dispersed columns' names). `done` holds the chunks' results by index (a
    dict, or the `store.ChunkStore` they were written to, read back one chunk at a time)."""
    status = np.full(runs, "failed", dtype="U8")
    metric_cols: dict[str, np.ndarray] = {}
    for job in jobs:
        res = done.get(job.index)
        if res is None:
            continue
        sl = slice(job.first, job.first + job.count)
        status[sl] = np.where(res["diverged"], "diverged", "ok")
        if not res.get("resumed"):   # the work split is this campaign's, not an earlier one's
            report.work.setdefault(res["worker"], WorkerShare()).add(res)
        report.controller = report.controller or res.get("controller", "")
        for name, col in res["metrics"].items():
            metric_cols.setdefault(name, np.full(runs, np.nan))[sl] = col
    report.diverged = int(np.sum(status == "diverged"))
    report.rss = list(getattr(done, "rss", ()))   # a ChunkStore's memory samples
    columns: dict[str, np.ndarray] = {"run": np.arange(runs), "seed": seed + np.arange(runs),
                                      "status": status}
    spread = dispersed_columns(values)
    columns.update(spread)
    dispersed = list(spread)
    for name, col in metric_cols.items():
        columns[name if name not in columns else f"metric.{name}"] = col
    return as_table(columns), columns, tuple(dispersed)


def as_table(columns: dict[str, np.ndarray]) -> Any:
    try:
        import pandas as pd
    except ImportError:
        dtype = [(k, v.dtype) for k, v in columns.items()]
        table = np.zeros(len(columns["run"]), dtype=dtype)
        for k, v in columns.items():
            table[k] = v
        return table
    return pd.DataFrame(columns)
