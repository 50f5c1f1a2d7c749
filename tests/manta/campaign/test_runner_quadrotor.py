"""The README's campaign: the example quadrotor under its controller, dispersed, with metrics a
user reads (altitude error after 10 s, peak tilt, settling time); percentiles, failed runs."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from manta.model_file import load_model

ROOT = Path(__file__).resolve().parents[3]
QUAD = ROOT / "examples" / "quadrotor.py"
METRICS = ["altitude_error_m", "peak_tilt_deg", "settling_time_s"]


@pytest.fixture(scope="module")
def result():
    return load_model(QUAD).campaign(runs=6, duration=11.0, dt=0.01, client="serial", seed=3)


def test_scale_quadrotor_campaign_disperses_and_measures(result):
    import quadrotor as q
    assert result.metric_names == METRICS  # the histograms: metrics only, no dispersed inputs
    assert set(np.asarray(result["status"])) == {"ok"}
    mass = result["quad.body.mass"]
    assert np.std(mass) > 0.01 and abs(np.mean(mass) - q.MASS) < 0.1
    k = np.stack([result[f"quad.{n}.force_quadratic[3]"] for n, *_ in q.ROTORS], axis=1)
    k = k / q.MAX_THRUST
    # PD hold on the nominal airframe, no integral action: at rest the rotors deliver the
    # torque-free split d of the true weight, so the commanded total is m g sum(d_i / k_i);
    # the altitude loop's 4 (z_ref - z) makes up the difference to m0 g.
    d = q.MIXER[:, 0]
    err = (mass * q.G * np.sum(d / k, axis=1) / q.MASS - q.G) / 4.0
    np.testing.assert_allclose(result["altitude_error_m"], np.abs(err), atol=0.01)
    assert np.all(result["peak_tilt_deg"] < 10.0) and np.all(result["peak_tilt_deg"] > 0.01)
    settled = np.abs(err) < q.SETTLE_BAND - 0.03
    assert np.all(np.isfinite(result["settling_time_s"][settled]))
    assert np.all((result["settling_time_s"][settled] > 0.8)
                  & (result["settling_time_s"][settled] < 6.0))


def test_scale_quadrotor_campaign_summary_percentiles(result):
    text = result.summary()
    assert "6 of 6 runs ok" in text
    for name in METRICS:
        v = np.asarray(result[name], float)
        v = v[np.isfinite(v)]
        row = next(ln for ln in text.splitlines() if ln.strip().startswith(name)).split()
        np.testing.assert_allclose([float(x) for x in row[1:4]],
                                   np.percentile(v, [5, 50, 95]), rtol=1e-3)


def _write_broken_model(tmp_path: Path) -> Path:
    p = tmp_path / "broken.py"
    p.write_text(f"""\
import numpy as np
from manta.campaign import normal
import sys
sys.path.insert(0, {str(ROOT / "examples")!r})
import quadrotor

build = quadrotor.build
inputs = quadrotor.throttles(quadrotor.hover_throttle())
dispersions = {{"quad.body.mass": normal(1.5, 0.05)}}


def z(traj):
    if int(traj.seeds[0]) == 4:
        raise RuntimeError("boom in the metric")
    return traj["quad.position"][:, -1, 2]


metrics = {{"z": z}}
""")
    return p


def test_scale_quadrotor_campaign_lists_failed_runs(tmp_path):
    model = load_model(_write_broken_model(tmp_path))
    with pytest.warns(RuntimeWarning, match="failed twice"):
        res = model.campaign(runs=8, duration=0.1, dt=0.01, client="serial", chunk=4)
    text = res.summary()
    assert "4 of 8 runs ok" in text and "4 run(s) failed: 4, 5, 6, 7" in text
    assert str(res.report).count("boom in the metric") == 1  # the error once, with its runs
    assert "chunk 1 (runs 4..7) FAILED twice" in str(res.report)


@pytest.mark.slow
def test_scale_quadrotor_campaign_terminal_shows_errors_not_shutdown_noise(tmp_path):
    """Two local workers, a chunk that always fails: the terminal shows its error once with
    its runs, and none of Distributed's teardown tracebacks."""
    out = tmp_path / "c"
    proc = subprocess.run([sys.executable, "-m", "manta.cli", "campaign",
                           str(_write_broken_model(tmp_path)), "--runs", "8", "--duration",
                           "0.1", "--dt", "0.01", "--chunk", "4", "--workers", "2", "--out",
                           str(out)], capture_output=True, text=True, cwd=tmp_path, timeout=600)
    both = proc.stdout + proc.stderr
    assert proc.returncode == 1, both  # some runs failed
    assert both.count("boom in the metric") == 1, both
    assert "runs 4..7" in both and "4 run(s) failed: 4, 5, 6, 7" in both
    for noise in ("Traceback", "CommClosedError", "distributed."):
        assert noise not in proc.stderr, proc.stderr
    assert (out / "summary.png").stat().st_size > 5000
