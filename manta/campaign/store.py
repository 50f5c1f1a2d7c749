"""A campaign's results on disk as they arrive, and what `--resume` needs to finish it.

    out/campaign.json               what the campaign is (model digest, runs, seed, chunking)
    out/results/chunk-000017.parquet  chunk 17's rows: run, seed, status, dispersed, metrics

One Parquet file per chunk, written under a dot-name in the same folder and renamed into place
(`os.replace`, atomic on POSIX): a kill -9 at any instant leaves every chunk either whole or
absent, never half written, and a chunk's name is its index, so a chunk Dask ran twice (its
worker died after the result left it) is still one file. That is why part files and not row
groups appended to one file: a killed writer leaves a Parquet file without its footer, which
nothing can read. The set of files is the record of what is done, so `--resume` reruns exactly
the chunks that have none (those lost with the process, and those that failed twice).

`ChunkStore` is the mapping chunk index -> chunk result that the executor fills (`done[k] =
res` writes the file and keeps nothing of the rows in memory: a campaign of any size holds only
its chunks' indices and timings), and that the table reads back (`done.get(k)`). The folder
reads as one table with any Parquet reader: `pandas.read_parquet("out/results")`.
"""
from __future__ import annotations

import hashlib
import json
import os
from collections.abc import MutableMapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator

import numpy as np

if TYPE_CHECKING:
    from .chunks import Chunk

MANIFEST = "campaign.json"
RESULTS = "results"
FORMAT = 1
_ROW_KEYS = ("run", "seed", "status")   # every row's first columns, before the dispersed ones


class ResumeError(ValueError):
    """A folder that cannot be resumed as asked: no campaign there, another campaign, or files
    that are not its own; the message says which and what to do."""


@dataclass(frozen=True)
class Manifest:
    """What identifies a campaign across processes: a resumed one must equal it field by field
    (`model` is the build's digest, `chunks.build_key`: a MODEL.py's path and content;
    `values` the digest of the dispersed values drawn from the seed)."""

    model: str
    runs: int
    duration: float
    dt: float
    seed: int
    chunk: int
    backend: str
    integrator: str
    noise: bool
    values: str
    format: int = FORMAT

    @classmethod
    def read(cls, folder: Path) -> "Manifest":
        path = folder / MANIFEST
        try:
            raw = json.loads(path.read_text())
            return cls(**raw)
        except FileNotFoundError:
            raise ResumeError(
                f"campaign --resume {folder}: there is no {MANIFEST} in it, so no campaign was "
                f"started there; run without --resume (and --out {folder}) to start one") from None
        except (ValueError, TypeError) as e:
            raise ResumeError(f"campaign --resume {folder}: {path} is not a manta campaign "
                             f"manifest ({e}); start again without --resume") from None

    def write(self, folder: Path) -> None:
        _replace_text(folder / MANIFEST, json.dumps(asdict(self), indent=1) + "\n")

    def differences(self, other: "Manifest") -> list[str]:
        """`name value (was other's)` for every field that differs."""
        mine, theirs = asdict(self), asdict(other)
        what = {"model": "the model (build or MODEL.py content)",
                "values": "the dispersed values (dispersions or seed)"}
        return [f"{what.get(k, k)}: {mine[k]!r} (was {theirs[k]!r})" if k not in what
                else f"{what[k]} changed" for k in mine if mine[k] != theirs[k]]


def values_digest(values: dict[str, np.ndarray]) -> str:
    """A digest of the dispersed values (names, shapes and bits): the same seed and dispersions
    draw the same values, and a resumed campaign must continue the same draw."""
    h = hashlib.sha256()
    for name in sorted(values):
        a = np.ascontiguousarray(values[name], dtype=float)
        h.update(f"{name}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()[:32]


def _replace_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


class ChunkStore(MutableMapping):
    """Chunk index -> chunk result (what `chunks.run_chunk` returns), kept as one Parquet file
    per chunk under `folder/results` (see the module docstring). `expect(jobs)` must name the
    campaign's chunks before results are stored: their rows' run numbers, seeds and dispersed
    values come from there."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.parts = self.folder / RESULTS
        self.jobs: dict[int, Chunk] = {}
        self._have: set[int] = set()
        self.resumed: set[int] = set()   # chunks found on disk when the campaign was opened
        #: (runs stored by this process, its RSS in bytes) after each chunk it stored: the
        #: main process's memory along the campaign (`CampaignReport.memory`)
        self.rss: list[tuple[int, int]] = []
        self._stored_runs = 0

    # -- opening -------------------------------------------------------------------------------
    def started_chunk(self) -> int | None:
        """The chunk size of the campaign started in the folder (None: none was): a resumed
        campaign keeps its chunks whatever its worker count now."""
        return Manifest.read(self.folder).chunk if (self.folder / MANIFEST).exists() else None

    def open(self, jobs: list[Chunk], manifest: Manifest, *, resume: bool) -> list[Chunk]:
        """Begin the campaign `manifest` describes, of these `jobs` (resume=False: an earlier
        campaign's parts in the folder are removed), or go on with it (resume=True: the
        manifest must equal the folder's, else ValueError listing every difference); the jobs
        that have no results yet."""
        _check_pyarrow()
        self.parts.mkdir(parents=True, exist_ok=True)
        for stale in self.parts.glob(".chunk-*"):   # a writer killed before its rename
            stale.unlink(missing_ok=True)
        self.jobs = {job.index: job for job in jobs}
        if resume:
            found = Manifest.read(self.folder)
            diff = manifest.differences(found)
            if diff:
                raise ResumeError(
                    f"campaign --resume {self.folder}: this is not the campaign started there: "
                    + "; ".join(diff) + ". Resume with the arguments it was started with, or "
                    f"start a new campaign (without --resume, or with another --out)")
            self._have = {k for k in (_index(p) for p in self.parts.glob("chunk-*.parquet"))
                          if k is not None}
            unknown = sorted(self._have - set(self.jobs))
            if unknown:
                raise ResumeError(f"campaign --resume {self.folder}: results for chunk(s) "
                                 f"{unknown[:10]} that this campaign does not have (the folder "
                                 f"was edited by hand); remove {self.parts} and start again")
            self.resumed = set(self._have)
        else:
            for old in self.parts.glob("chunk-*.parquet"):
                old.unlink()
            self._have = set()
        manifest.write(self.folder)
        return [job for job in jobs if job.index not in self._have]

    # -- the mapping -------------------------------------------------------------------------
    def __setitem__(self, index: int, res: dict) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq
        job = self.jobs[index]
        rows = chunk_rows(job, res)
        meta = {k: res[k] for k in ("worker", "seconds", "cpu_seconds", "build_seconds", "span",
                                    "process_cpu", "controller") if k in res}
        meta["metrics"] = list(res["metrics"])
        table = pa.table(rows).replace_schema_metadata({"manta": json.dumps(meta)})
        path = self._path(index)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, path)
        self._have.add(index)
        self._stored_runs += job.count
        self.rss.append((self._stored_runs, _rss()))

    def __getitem__(self, index: int) -> dict:
        if index not in self._have:
            raise KeyError(index)
        import pyarrow.parquet as pq
        path = self._path(index)
        table = pq.read_table(path)
        meta = json.loads((table.schema.metadata or {})[b"manta"])
        names = meta.pop("metrics")
        job = self.jobs[index]
        cols = {c: table.column(c).to_numpy() for c in table.column_names}
        if not np.array_equal(cols["run"], np.arange(job.first, job.first + job.count)):
            raise ResumeError(f"campaign: {path} holds runs {cols['run'][:1]}.. that are not chunk "
                             f"{index}'s ({job.first}..{job.first + job.count - 1}); remove it "
                             f"and resume again")
        table_names = metric_table_names(job, names)
        res = {**meta, "index": index, "span": tuple(meta.get("span", (0.0, 0.0))),
               "metrics": {n: cols[t] for n, t in zip(names, table_names)},
               "diverged": cols["status"] == "diverged", "resumed": index in self.resumed}
        return res

    def __delitem__(self, index: int) -> None:
        self._path(index).unlink(missing_ok=True)
        self._have.discard(index)

    def __contains__(self, index: object) -> bool:
        return index in self._have

    def __iter__(self) -> Iterator[int]:
        return iter(sorted(self._have))

    def __len__(self) -> int:
        return len(self._have)

    def _path(self, index: int) -> Path:
        return self.parts / f"chunk-{index:06d}.parquet"


def _rss() -> int:
    import psutil   # (a dependency of distributed)
    return int(psutil.Process().memory_info().rss)


def _index(path: Path) -> int | None:
    try:
        return int(path.name[len("chunk-"):-len(".parquet")])
    except ValueError:
        return None


def metric_table_names(job: Chunk, names: list[str]) -> list[str]:
    """The table's column for each metric: its name, or `metric.<name>` where a dispersed
    value's column has it (as `result.tabulate` names them)."""
    taken = set(_ROW_KEYS) | set(dispersed_columns(job.values))
    return [n if n not in taken else f"metric.{n}" for n in names]


def dispersed_columns(values: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The table's columns of the dispersed values: `name`, or `name[1]`, `name[2]`, ... for a
    value of several components."""
    out: dict[str, np.ndarray] = {}
    for name, v in values.items():
        v = np.asarray(v, float).reshape(len(v), -1)
        names = [name] if v.shape[1] == 1 else [f"{name}[{j + 1}]" for j in range(v.shape[1])]
        out.update({n: v[:, j] for j, n in enumerate(names)})
    return out


def chunk_rows(job: Chunk, res: dict) -> dict[str, np.ndarray]:
    """A finished chunk's rows, the table's columns in its order: run, seed, status, the
    dispersed values, the metrics."""
    runs = np.arange(job.first, job.first + job.count)
    rows: dict[str, np.ndarray] = {
        "run": runs, "seed": job.seed + runs,
        "status": np.where(np.asarray(res["diverged"], bool), "diverged", "ok")}
    rows.update(dispersed_columns(job.values))
    names = list(res["metrics"])
    for name, table_name in zip(names, metric_table_names(job, names)):
        rows[table_name] = np.asarray(res["metrics"][name], float)
    return rows


def _check_pyarrow() -> None:
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError as e:
        raise ImportError(f"manta campaign: writing results as they arrive needs pyarrow ({e}); "
                          f"pip install pyarrow (a dependency of manta-sim: reinstall it)") from e
