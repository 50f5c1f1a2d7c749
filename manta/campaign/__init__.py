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
trajectories as the dict path bit for bit). Run k has noise stream `seed + k` and its
dispersed values in its row, so `result.replay(k)` (or `replay(build, row, ...)`) reruns it
alone with an unbatched `Sim`.

`client=None` starts a local cluster of worker processes (`workers=` of them; nothing to install
or start; they fork from a server that has imported manta once, so they start in a fraction of
a second); a `distributed.Client`, or a scheduler address ("tcp://host:8786"), runs on that
cluster instead; `client="serial"` runs every chunk in this process (no Dask). A chunk that
raises is retried once and, failing again, reported (its runs get status "failed"); a chunk
whose worker dies is rerun by Dask on another worker and the lost worker is reported. Nothing
is dropped silently: `result.report` says what happened.

One module per concept: `dispersions` (what varies per run), `metrics` (what is measured),
`loop` (how inputs or a controller drive the sim: the closed-loop rule, written once),
`chunks` (a batch of runs on a worker), `execution` (serial or on Dask), `result` (the table,
the report, replays), `output` (CSV, histograms), `store` (with `out=`: each chunk's rows on
disk as they arrive, Parquet, and `resume=True`, which runs only the chunks not there) and
`runner` (`monte_carlo`).
"""
from __future__ import annotations

from .chunks import Chunk, run_chunk
from .dispersions import Dispersion, Normal, Uniform, normal, uniform
from .loop import ArrayControl, closed_loop
from .metrics import final_state, metric_columns, worker_cache
from .output import summary_plot, write_csv
from .result import (CampaignFailureWarning, CampaignReport, CampaignResult, WorkerShare,
                     replay)
from .runner import monte_carlo

__all__ = ["ArrayControl", "CampaignFailureWarning", "CampaignReport", "CampaignResult", "Chunk",
           "Dispersion", "Normal", "Uniform", "WorkerShare", "closed_loop", "final_state",
           "metric_columns", "monte_carlo", "normal", "replay", "run_chunk", "summary_plot",
           "uniform", "worker_cache", "write_csv"]
