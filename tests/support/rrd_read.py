"""Reading a .rrd back with Rerun's own reader: entity -> {column: values} (time in s)."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

import numpy as np


def read_rrd(path: str | Path) -> dict[str, dict[str, list]]:
    """Every chunk of the first recording in `path`, merged by entity path (rows in time
    order); the `sim` timeline comes back as seconds."""
    import warnings

    from rerun.chunk import RrdReader
    out: dict[str, dict[str, list]] = {}
    with warnings.catch_warnings():  # a file still being written has no footer yet: fine
        warnings.filterwarnings("ignore", message="RRD file has no footer")
        store = RrdReader(str(path)).stream().collect()
    for chunk in store.stream():
        import pyarrow as pa
        batch = chunk.to_record_batch()
        cols = {}
        for name in batch.schema.names:
            col = batch.column(name)
            if pa.types.is_temporal(col.type):  # timelines: seconds (sim) or ns (log_time)
                ns = col.cast(pa.int64()).to_pylist()
                cols[name] = [n * 1e-9 for n in ns] if name == "sim" else ns
            elif name != "rerun.controls.RowId":
                cols[name] = col.to_pylist()
        entity = out.setdefault(chunk.entity_path, {})
        for k, v in cols.items():
            entity.setdefault(k, []).extend(v)
    for entity in out.values():  # chunks may arrive out of order: sort rows by time
        if "sim" in entity:
            order = np.argsort(entity["sim"], kind="stable")
            for k in entity:
                entity[k] = [entity[k][i] for i in order]
    return out


@contextmanager
def rerun_process(args: list[str], **popen: Any) -> Iterator[subprocess.Popen]:
    """`rerun ARGS` in its own process group, stopped with all its children on exit: the
    `rerun` console script runs the viewer binary as a child, which a plain terminate() of the
    script would leave running."""
    exe = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    proc = subprocess.Popen([exe, *args], start_new_session=True, **popen)
    try:
        yield proc
    finally:
        for sig, wait in ((signal.SIGTERM, 10), (signal.SIGKILL, 10)):
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                proc.wait(wait)
                break
            except subprocess.TimeoutExpired:
                continue
