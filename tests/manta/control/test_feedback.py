"""StateFeedback (an LQR gain traced into the tick): the linearised closed-loop tick's
eigenvalues are the gain's A - B K's, and its runs are LQRController's from Python."""
from __future__ import annotations

import numpy as np
import pytest

import quadrotor as q
from manta import Sim
from manta.control import closed_loop, lqr
from manta.control.feedback import StateFeedback, closed_loop_eigenvalues

DT = 0.01
X0 = {"quad.position": [0.0, 0.0, 0.0], "quad.attitude": [1.0, 0.0, 0.0, 0.0]}
WEIGHTS = {"quad.position": 10.0, "quad.velocity": 1.0, "quad.attitude": 5.0,
           "quad.angular_velocity": 0.5}


@pytest.fixture(scope="module")
def gain():
    return lqr(q.build(noise=False), X0, q.throttles(q.hover_throttle()), Q=WEIGHTS, R=1.0,
               dt=DT)


def test_closed_loop_tick_linearises_to_a_minus_bk(gain):
    world = q.build(noise=False)
    world.craft("quad").add(StateFeedback("lqr", gain))
    eig = closed_loop_eigenvalues(world.compile(DT), X0, q.throttles(q.hover_throttle()),
                                  [s.name for s in gain.layout.slots])
    assert len(eig) == len(gain.eigenvalues) == 12
    for a, b in ((eig, gain.eigenvalues), (gain.eigenvalues, eig)):
        assert max(np.min(np.abs(a - e)) for e in b) < 1e-9


def test_traced_feedback_flies_the_python_controllers_run(gain):
    target = {"quad.position": [0.5, -0.3, 1.0]}
    world = q.build(noise=False)
    world.craft("quad").add(StateFeedback("lqr", gain, limits=(0.0, 1.0), target=target))
    traced = Sim(world, DT).run(6.0)
    python = closed_loop(Sim(q.build(noise=False), DT), gain, 6.0, limits=(0.0, 1.0),
                         target=target)
    for name in ("quad.position", "quad.attitude", "quad.velocity"):
        np.testing.assert_allclose(traced[name], python[name], rtol=0, atol=1e-12)
    np.testing.assert_allclose(traced["quad.position"][-1], [0.5, -0.3, 1.0], atol=1e-3)


def test_a_gain_of_another_dt_is_refused(gain):
    world = q.build(noise=False)
    world.craft("quad").add(StateFeedback("lqr", gain))
    with pytest.raises(ValueError, match="StateFeedback 'lqr'.*dt=0.01 s; compute it with"):
        world.compile(0.004)
