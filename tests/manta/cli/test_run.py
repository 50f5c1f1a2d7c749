"""`manta run MODEL.py`: the model's controller flies it; a plot by default, none on request."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from manta.cli import main
from manta.model_file import load_model

ROOT = Path(__file__).resolve().parents[3]
QUAD = str(ROOT / "examples" / "quadrotor.py")


def _final(out: str, name: str) -> np.ndarray:
    line = next(ln for ln in out.splitlines() if ln.startswith(name + " "))
    return np.array(line[len(name):].strip().strip("[]").split(), float)


def test_model_run_quadrotor_climbs_to_2_m_and_hovers(tmp_path, capsys):
    png = tmp_path / "q.png"
    assert main(["run", QUAD, "--duration", "10", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    import quadrotor
    p, v = _final(out, "quad.position"), _final(out, "quad.velocity")
    assert p[2] == pytest.approx(quadrotor.TARGET_ALTITUDE, abs=0.02)  # noise on: within 2 cm
    assert np.hypot(p[0], p[1]) < 0.05 and np.linalg.norm(v) < 0.02   # hovering in place
    assert "metric settling_time_s" in out and f"plot  {png}" in out
    assert png.stat().st_size > 20_000


def test_model_run_no_plot_writes_none(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", QUAD, "--duration", "0.2", "--no-plot"]) == 0
    assert "plot" not in capsys.readouterr().out and not (tmp_path / "out").exists()


def test_model_run_settles_like_the_closed_form(tmp_path):
    """Nominal airframe, noise off: the altitude loop z'' = 4 (2 - z) - 3 z' from rest at 0
    (roots -1.5 +- 1.32j); the sim follows its closed form to a few mm."""
    model = load_model(QUAD)
    traj = model.run(6.0, dt=0.004, noise=False)
    t = traj.t - 1.0
    s = t >= 0
    wd, a = np.sqrt(4.0 - 1.5 ** 2), 1.5
    z = 2.0 * (1 - np.exp(-a * t[s]) * (np.cos(wd * t[s]) + a / wd * np.sin(wd * t[s])))
    np.testing.assert_allclose(traj["quad.position"][s, 2], z, atol=0.01)


def test_model_run_bad_model_is_a_usage_error(tmp_path, capsys):
    bad = tmp_path / "bad.py"
    bad.write_text("def build():\n    return 1\n")
    assert main(["run", str(bad), "--no-plot"]) == 2
    assert f"{bad}:1: build() must return a manta.World" in capsys.readouterr().err
