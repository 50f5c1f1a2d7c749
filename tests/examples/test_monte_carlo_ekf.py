"""The EKF Monte-Carlo example end to end, small: its dispersions, its NEES metric, its report."""
from __future__ import annotations

import numpy as np
import pytest

import monte_carlo_ekf as ex  # noqa: E402  (examples/ is on sys.path: tests/conftest.py)

from manta.campaign import monte_carlo  # noqa: E402


@pytest.mark.slow
def test_scale_example_monte_carlo_ekf(tmp_path):
    res = monte_carlo(ex.build, runs=6, duration=0.5, dt=ex.DT, dispersions=ex.dispersions(0.0),
                      metrics=ex.ekf_consistency, inputs=ex.HOVER, seed=3, client="serial")
    assert set(np.asarray(res["status"])) == {"ok"}
    q = np.stack([res[f"quad.attitude[{j}]"] for j in (1, 2, 3, 4)], axis=1)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    assert np.all(res["quad.body.mass"] == ex.quadrotor.MASS)
    # model-matched: the NEES of 18 tangent dimensions is of order 18, not thousands
    assert 3.0 < np.mean(res["nees_final"]) < 60.0, res["nees_final"]
    text = ex.statistics(res, 18, 0.0)
    assert "final NEES: mean" in text and "GPS NIS" in text
    ex.plot(res, 18, 0.0, tmp_path / "mc.png")
    assert (tmp_path / "mc.png").stat().st_size > 5000
