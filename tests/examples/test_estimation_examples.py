"""The estimation examples run and write their plots."""
from __future__ import annotations

import sys

import numpy as np

import ekf_quadrotor
import lqr_hover


def test_lqr_hover_example_writes_its_plot(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["lqr_hover.py", "--out", str(tmp_path)])
    lqr_hover.main()
    assert (tmp_path / "lqr_hover.png").stat().st_size > 10_000
    assert "closed form" in capsys.readouterr().out


def test_ekf_example_tracks_the_flight():
    r = ekf_quadrotor.run(duration=2.0, backend="vm")
    L = r["layout"]
    err = r["err"][-1]
    assert np.linalg.norm(err[L["quad.position"].index]) < 0.5
    assert np.degrees(np.linalg.norm(err[L["quad.attitude"].index])) < 1.0
    assert set(r["nis"]) == {"quad.imu.accel", "quad.imu.gyro", "quad.mag.B",
                             "quad.gps.position"}
