"""The campaign's results on disk as they arrive (manta/campaign/store.py): one Parquet file per
chunk, `resume=True` runs only the missing chunks and ends with an undisturbed campaign's table,
a resume of another campaign is refused naming what differs, and the main process's memory
stays flat over many chunks."""
from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from manta.campaign import monte_carlo, normal
from manta.campaign.store import MANIFEST, ChunkStore, ResumeError

import scale_campaign_model as model

DT = 0.01
RUNS = 14


def _campaign(out=None, **kw):
    kw.setdefault("seed", 100)
    return monte_carlo(model.build, runs=RUNS, duration=0.3, dt=DT, inputs=model.HOVER,
                       dispersions={"quad.body.mass": normal(1.5, 0.1),
                                    "quad.position": normal([0, 0, 5], [0.1, 0.1, 0.1])},
                       chunk=4, client="serial", metrics=model.METRICS, out=out, **kw)


def _columns(result):
    return {n: np.asarray(result[n]) for n in result.columns}


@pytest.fixture(scope="module")
def undisturbed():
    return _columns(_campaign())


def _assert_same(result, undisturbed):
    got = _columns(result)
    assert list(got) == list(undisturbed)
    for name, col in undisturbed.items():
        np.testing.assert_array_equal(got[name], col, err_msg=name)


def test_each_chunk_is_one_parquet_file_with_the_tables_rows(tmp_path, undisturbed):
    res = _campaign(tmp_path)
    _assert_same(res, undisturbed)
    files = sorted(p.name for p in (tmp_path / "results").iterdir())
    assert files == [f"chunk-{k:06d}.parquet" for k in range(4)]   # 14 runs in chunks of 4
    table = pq.read_table(tmp_path / "results").to_pydict()        # the folder is one table
    order = np.argsort(table["run"])
    np.testing.assert_array_equal(np.asarray(table["run"])[order], np.arange(RUNS))
    for name, col in undisturbed.items():
        np.testing.assert_array_equal(np.asarray(table[name])[order], col, err_msg=name)
    assert (tmp_path / MANIFEST).exists() and res.report.out == str(tmp_path)


def test_resume_runs_only_the_missing_chunks(tmp_path, undisturbed):
    _campaign(tmp_path)
    (tmp_path / "results" / "chunk-000001.parquet").unlink()          # lost with the process
    (tmp_path / "results" / "chunk-000003.parquet").unlink()
    (tmp_path / "results" / ".chunk-000003.parquet.77.tmp").write_bytes(b"PAR1 half")  # killed
    written = {p: p.stat().st_mtime_ns for p in (tmp_path / "results").glob("chunk-*")}
    res = _campaign(tmp_path, resume=True)
    _assert_same(res, undisturbed)
    assert res.report.resumed == 2 and res.report.chunks == 4
    assert sum(share.chunks for share in res.report.work.values()) == 2   # ran 2, not 4
    assert "2 chunk(s) were there, 2 run now" in str(res.report)
    assert {p: p.stat().st_mtime_ns for p in written} == written         # the others untouched
    assert not list((tmp_path / "results").glob(".chunk-*"))
    again = _campaign(tmp_path, resume=True)                             # nothing left to do
    assert again.report.resumed == 4 and again.report.scheduler == "serial"
    _assert_same(again, undisturbed)


def test_a_fresh_campaign_in_the_folder_replaces_the_old_one(tmp_path, undisturbed):
    _campaign(tmp_path, seed=5)
    _assert_same(_campaign(tmp_path), undisturbed)


def test_resume_of_another_campaign_is_refused_naming_what_differs(tmp_path):
    with pytest.raises(ResumeError, match="no campaign.json"):
        _campaign(tmp_path, resume=True)
    _campaign(tmp_path)
    with pytest.raises(ResumeError, match=r"seed: 101 \(was 100\).*dispersed values .* changed"):
        _campaign(tmp_path, seed=101, resume=True)
    with pytest.raises(ValueError, match="resume=True needs out="):
        _campaign(None, resume=True)
    (tmp_path / "results" / "chunk-000009.parquet").write_bytes(b"")
    with pytest.raises(ResumeError, match=r"chunk\(s\) \[9\].*edited by hand"):
        _campaign(tmp_path, resume=True)


def test_a_chunk_stored_twice_is_one_file(tmp_path):
    """Dask may finish a chunk twice (its worker died after sending it): one file, one row each."""
    from manta.campaign.store import Manifest
    store = ChunkStore(tmp_path)
    jobs = [type("Job", (), {"index": 0, "first": 0, "count": 2, "seed": 3,
                             "values": {"m": np.array([[1.0], [2.0]])}})()]
    store.open(jobs, Manifest("k", 2, 1.0, 0.1, 3, 2, "vm", "rk4", True, "v"), resume=False)
    chunk = {"metrics": {"z": np.array([1.5, 2.5])}, "diverged": np.array([False, True]),
             "worker": "w", "seconds": 1.0, "span": (0.0, 1.0)}
    store[0] = chunk
    store[0] = chunk
    assert len(list((tmp_path / "results").iterdir())) == 1 and len(store) == 1
    back = store[0]
    np.testing.assert_array_equal(back["metrics"]["z"], [1.5, 2.5])
    np.testing.assert_array_equal(back["diverged"], [False, True])
    assert back["worker"] == "w"


def test_main_process_memory_is_flat_over_many_chunks(tmp_path):
    """20,000 short runs in 100 chunks: RSS after each stored chunk, growth per run printed and
    bounded (measured ~5 B per run; a table row here is ~30 B, a trajectory kilobytes)."""
    res = monte_carlo(model.build, runs=20_000, duration=0.02, dt=DT, inputs=model.HOVER,
                      dispersions={"quad.body.mass": normal(1.5, 0.1)}, seed=1, chunk=200,
                      client="serial", metrics={"final_z": model.final_altitude}, out=tmp_path)
    report = res.report
    print(f"\n20,000 runs: {report.memory()}")
    assert len(report.rss) == 100 and report.rss[-1][0] == 20_000
    assert report.growth_per_run() < 50.0, report.memory()
    assert max(r for _, r in report.rss) - report.rss[len(report.rss) // 4][1] < 4 * 2 ** 20
