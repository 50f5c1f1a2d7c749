"""A bad measurement refuses the whole EKF step: nothing is predicted or folded in."""
from __future__ import annotations

import numpy as np
import pytest

import quadrotor as quadmodel
from est_worlds import DT, p0, quad_world
from manta import Sim
from manta.estimation import EKF
from manta.runtime.backend import compiler


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("backend", ["vm", "c"])
@pytest.mark.parametrize("fused", [False, True])
def test_a_non_finite_fix_refuses_the_whole_step(fused, backend, dtype):
    """float32 too: measurement.check_z passes a float32 (m,) array as it is, so its finiteness
    is checked after the conversion, before the predict (it used to be found after it)."""
    if backend == "c" and compiler() is None:
        pytest.skip("needs a C compiler (apt install gcc)")
    world = quad_world()
    sim = Sim(world, DT, seed=1)
    ekf = EKF(world, DT, P0=p0(), backend=backend, fused=fused)
    u = quadmodel.throttles(quadmodel.hover_throttle())
    out = None
    while out is None or "quad.gps.position" not in sim.fresh:
        out = sim.step(u)
        if "quad.gps.position" not in sim.fresh:
            ekf.step(u, out)
    bad = dict(out)
    bad["quad.gps.position"] = np.array([np.nan, 0.0, 0.0], dtype=dtype)
    x, P, n = ekf.state, ekf.covariance.copy(), ekf.n
    with pytest.raises(ValueError, match=r"EKF.step\(quad.gps.position\): the measurement must "
                                         r"be finite"):
        ekf.step(u, bad)
    assert ekf.n == n and np.array_equal(ekf.covariance, P)
    assert all(np.array_equal(ekf.state[k], v) for k, v in x.items())
    with pytest.raises(ValueError, match="must be finite"):
        ekf.update("quad.gps.position", bad["quad.gps.position"])
    assert np.array_equal(ekf.covariance, P)
    ekf.step(u, out)   # the good fix still folds in afterwards
    assert ekf.n == n + 1


def test_complex_measurements_are_refused():
    ekf = EKF(quad_world(), DT, P0=p0(), backend="vm")
    with pytest.raises(ValueError, match="must be real"):
        ekf.update("quad.gps.position", np.array([1 + 2j, 0, 0]))
