"""Monte-Carlo campaigns: thousands of noisy, dispersed runs of a world, in batched chunks on Dask.

    from manta.campaign import monte_carlo, normal
    result = monte_carlo(build, runs=10_000, duration=30.0, dt=0.004,
                         dispersions={"quad.body.mass": normal(1.5, 0.05)},
                         metrics={"final_z": lambda traj: traj["quad.position"][:, -1, 2]})
    result.table        # one row per run: run, seed, status, dispersed values, metrics

The runs are split into chunks of one size, the same number for every worker; each chunk is
one `BatchSim` (`Sim(world, dt, batch=n)`) on a Dask worker, built once per worker process
and reused. A MODEL.py `controller` runs on the fast path: once per step for the whole chunk,
on arrays, its commands written into the batch's inputs (`ArrayControl`, the same
trajectories as the dict path bit for bit). Run k has noise stream `seed + k` and its dispersed values in its row, so
`result.replay(k)` (or `replay(build, row, ...)`) reruns it alone with an unbatched `Sim`.

`client=None` starts a local cluster of worker processes (`workers=` of them; nothing to install
or start; they fork from a server that has imported manta once, so they start in a fraction of
a second); a `distributed.Client`, or a scheduler address ("tcp://host:8786"), runs on that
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
    t0, cpu0, started = time.perf_counter(), time.process_time(), time.time()
    sim = _simulator(job)
    built = time.perf_counter() - t0
    sim.reseed(job.seed + job.first)
    sim.reset(job.values)
    controller = _model_controller(job.inputs)
    if controller is not None:   # the fast path: arrays in and out, checked once
        traj = sim.run_arrays(job.duration, control=ArrayControl(controller, sim),
                              record=job.record, every=job.every)
    else:
        traj = sim.run(job.duration, inputs=_closed_loop(job.inputs, sim), record=job.record,
                       every=job.every)
    cols = metric_columns(job.metrics, traj)
    return {"index": job.index, "metrics": cols, "diverged": sim.diverged.copy(),
            "worker": _worker_name(), "seconds": time.perf_counter() - t0,
            "cpu_seconds": time.process_time() - cpu0, "build_seconds": built,
            "span": (started, time.time()), "process_cpu": _process_cpu()}


def _model_controller(inputs: Any) -> Callable | None:
    """The `controller(t, outputs, state)` behind a campaign's `inputs`, or None: what a
    MODEL.py's controller (`model_file.ControllerInputs`) offers by its `controller()` method
    (looked up by name: the model loader imports this module, not the other way round)."""
    offer = getattr(inputs, "controller", None)
    return offer() if callable(offer) else None


def _process_cpu() -> float:
    """CPU seconds of this whole process so far (imports, Dask and builds included)."""
    import resource
    use = resource.getrusage(resource.RUSAGE_SELF)
    return use.ru_utime + use.ru_stime


class ArrayControl:
    """A `controller(t, outputs, state) -> dict` driving a BatchSim through its flat arrays
    (`BatchSim.run_arrays`): a campaign's fast input path.

    The controller gets the published outputs and the state as mappings name -> array that
    copy a slot out of `sim.y` / `sim.state_vector` when it is first read in a step, in the
    layout `sim.outputs` / `sim.state` give (C-ordered (n, size), (n,) for a scalar), so it
    computes exactly what it computes on those dicts while only the slots it reads are
    copied. Its commands are written into `sim.u` by column. The first commands, and any
    whose names or shapes differ from those, go through `sim.set_inputs` (unknown names, bad
    shapes and non-finite values are refused there, naming them); later ones only have their
    values checked finite (else the same refusal). So the trajectory is the dict path's, bit
    for bit.
    """

    def __init__(self, controller: Callable, sim: Any) -> None:
        self.controller, self.sim = controller, sim
        self.state = _StepSlots(sim.tick.state)
        self.outputs = _StepSlots(sim.tick.output)
        self.plan: dict[str, tuple[Any, tuple]] = {}   # name -> (column(s) of u, shapes taken)

    def __call__(self, t: float) -> None:
        sim = self.sim
        commands = self.controller(t, self.outputs.at(sim.y), self.state.at(sim.state_vector))
        if commands and not self._write(commands):
            sim.set_inputs(commands)   # checks everything; raises before writing anything
            self.plan = self._plan(commands)

    def _write(self, commands: Mapping[str, Any]) -> bool:
        """Write commands of the planned names and shapes, all finite, into `sim.u`; False
        (nothing written) for anything else."""
        plan = self.plan
        if commands.keys() != plan.keys():
            return False
        staged = []
        for name, value in commands.items():
            a = value if type(value) is np.ndarray else np.asarray(value)
            cols, shapes = plan[name]
            if a.dtype != np.float64 or a.shape not in shapes:
                return False
            if not math.isfinite(np.add.reduce(a, axis=None)):  # NaN, inf (or an overflow)
                return False
            staged.append((cols, a))
        u = self.sim.u
        for cols, a in staged:
            u[:, cols] = a
        return True

    def _plan(self, commands: Mapping[str, Any]) -> dict[str, tuple[Any, tuple]]:
        """Where each accepted command goes, and the shapes that need no other check."""
        n, lay = self.sim.batch, self.sim.tick.inputs
        plan = {}
        for name in commands:
            s = lay[name]
            shapes = ((), (1,), (n,)) if s.size == 1 else ((s.size,), (n, s.size))
            plan[name] = (s.offset if s.size == 1 else s.index, shapes)
        return plan


class _StepSlots(Mapping):
    """One step's slots of an (n, size) block by name, each copied out when first read."""

    def __init__(self, layout: Any) -> None:
        self.cuts = {s.name: s.offset if s.size == 1 else s.index for s in layout.slots}
        self.block = np.zeros((0, layout.size))   # the step's (n, size) block, set by `at`
        self.taken: dict[str, np.ndarray] = {}

    def at(self, block: np.ndarray) -> "_StepSlots":
        self.block, self.taken = block, {}
        return self

    def __getitem__(self, name: str) -> np.ndarray:
        v = self.taken.get(name)
        if v is None:
            v = self.taken[name] = self.block[:, self.cuts[name]].copy()
        return v

    def __contains__(self, name: object) -> bool:
        return name in self.cuts   # (Mapping's own would copy the slot to find out)

    def __iter__(self) -> Any:
        return iter(self.cuts)

    def __len__(self) -> int:
        return len(self.cuts)


def _worker_name() -> str:
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return f"pid {os.getpid()}"


# -- the result ----------------------------------------------------------------------------
@dataclass
class WorkerShare:
    """One worker's part of a campaign: its chunks, the wall and CPU seconds inside them (of
    which building simulators: compiling, once per process and chunk size), its process's CPU
    seconds since it started (its imports and Dask's work too), and the wall clock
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
    t_start, cpu_start, started = time.perf_counter(), time.process_time(), time.time()
    if metrics is final_state and every == 1:
        every = max(1, int(round(duration / dt)))  # the final state needs only the last sample
    if client is None:
        _worker_start_method()  # the local cluster's fork server starts now, in parallel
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
    """Chunks of one size (the last may be smaller) within the memory budget, at least 4 per
    worker where there are runs enough, their number rounded up to whole rounds of the workers
    where one size allows it: every worker gets the same work (4000 runs: 16 chunks of 250 on
    1 or 2 workers), so none waits for another's larger last chunk."""
    cap = min(_MAX_CHUNK, max(1, math.ceil(runs / (4 * workers))))
    width = 64 if record is None else 8 * len(list(record))  # rough doubles per sample
    samples = max(1, int(round(duration / dt)) // max(every, 1) + 1)
    per_run = samples * width * 8
    cap = max(1, min(cap, _CHUNK_BYTES // max(per_run, 1)))
    chunks = math.ceil(math.ceil(runs / cap) / workers) * workers  # whole rounds of workers
    return max(1, math.ceil(runs / chunks))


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


#: What our own local cluster's workers start from (Linux, macOS): a fork server, a
#: single-threaded process that imports these once; each worker is a fork of it, ready in a
#: fraction of a second, where spawn re-imports numpy, casadi and manta in every worker
#: (seconds of a campaign, more on a busy machine). A fork of this process itself would be
#: faster still but is unsafe: a thread here (Dask's own, logging) may hold a lock that the
#: copy then waits on forever. A worker Dask restarts later (one that died) starts as Dask's
#: configuration says (spawn by default).
_WORKER_PRELOAD = ["distributed", "numpy", "casadi", "manta.campaign", "manta.stepping.batch"]


def _worker_start_method() -> str:
    import multiprocessing

    import dask
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return dask.config.get("distributed.worker.multiprocessing-method")
    from distributed.utils import get_mp_context
    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        get_mp_context()  # Dask sets its own preload list on its first use: ours replaces it
    multiprocessing.get_context("forkserver").set_forkserver_preload(_WORKER_PRELOAD)
    from multiprocessing import forkserver
    forkserver.ensure_running()  # it imports while this process draws the dispersions
    return "forkserver"


#: Our own cluster's housekeeping, slowed down: each worker's profiler samples its stack every
#: 10 ms and each nanny checks memory every 100 ms by default (3-4 % of a core per worker, and
#: as much again in this process, measured idle), all of it taken from the chunks on a machine
#: with one core per worker. A nanny still stops a worker over its memory limit within 1 s.
_CLUSTER_CONFIG = {"distributed.worker.profile.enabled": False,
                   "distributed.worker.memory.monitor-interval": "1s",
                   "distributed.admin.system-monitor.interval": "2s"}


def _local_cluster(workers: int) -> tuple[Any, Any]:
    import dask
    from distributed import Client, LocalCluster
    config = {**_CLUSTER_CONFIG, "distributed.worker.multiprocessing-method":
              _worker_start_method()}
    try:
        # Workers log at CRITICAL only: a chunk's error comes back with its future and is
        # reported once, with its runs; teardown chatter (CommClosedError) is not an error.
        with dask.config.set(config):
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
        report.work.setdefault(res["worker"], WorkerShare()).add(res)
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
