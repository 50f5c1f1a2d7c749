"""The batch kernel's C tick (`CBatchEngine`, csrc/manta_batch_tick.c) against the reference
`StepEngine` of N copies on casadi's mapped VM step, bit for bit: latching, hold, fresh sets, the
noise of every copy (four lanes at a time, the ziggurat's slow draws included), refusals in
both nonfinite modes, reseed with a state, and split over threads."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import Sim
from manta.runtime import rng
from manta.runtime.c_engine import CBatchEngine
from manta.stepping.noise import noise_rates
from manta.stepping.rates import due
from manta.stepping.rules import StepEngine
from quadrotor import hover_throttle, throttles
from sampled_world import DT, sampled_world as _world


def _pair(n: int, **kw):
    world = _world()
    c = Sim(world, DT, batch=n, seed=3, backend="simd", **kw)
    vm = Sim(world, DT, batch=n, seed=3, backend="vm", **kw)
    assert isinstance(c.runtime, CBatchEngine) and type(vm.runtime) is StepEngine
    return c, vm


def _same(c, vm) -> None:
    assert c.n == vm.n and c.fresh == vm.fresh
    for a, b in ((c.state_vector, vm.state_vector), (c.y, vm.y), (c.u_applied, vm.u_applied),
                 (c.diverged, vm.diverged)):
        assert np.array_equal(a, b, equal_nan=True)


@pytest.mark.parametrize("threads", [1, 2])
def test_the_c_batch_tick_is_the_reference_bit_for_bit(threads):
    c, vm = _pair(261, threads=threads)   # not a multiple of the 4 lanes nor of a thread block
    cmd = np.linspace(-1.0, 1.0, 261)
    for i in range(150):
        u = {**throttles(hover_throttle() * (1 + 0.02 * math.sin(0.05 * i))),
             "quad.s.cmd": cmd * math.cos(0.2 * i)}
        yc, yv = c.step(u), vm.step(u)
        assert all(np.array_equal(yc[k], yv[k]) for k in yv)
        _same(c, vm)
    for sim in (c, vm):
        sim.reseed(40, {"quad.position": [0.0, 0.0, 5.0], "quad.s.cmd": cmd})
    _same(c, vm)
    for _ in range(30):
        c.step()
        vm.step()
    _same(c, vm)


def test_the_lanes_draw_the_generators_numbers():
    """Noise block n of every copy (ziggurat slow draws: about 1.5 % of 1001 x 18 x 40); the
    10 Hz GPS's position noise only for the ticks that publish the GPS, left alone between."""
    c, _ = _pair(1001)
    rt = c.runtime
    nw = c.tick.noise.size
    rates = noise_rates(c.tick)
    gps = c.tick.noise["quad.gps.position_noise"].index
    assert np.all(rates[gps] == 10.0) and np.count_nonzero(rates) == 3
    skipped = 0
    for n in range(40):
        before = c.kernel.w.copy()
        c.kernel.begin(n, 0.0, True)
        expected = rng.normals_batch(rt.seeds, n + 1, nw) * rt.sigma
        drawn = np.array([due(n + 1, DT, r or None) for r in rates], dtype=bool)
        assert np.array_equal(c.kernel.w[:, drawn], expected[:, drawn])
        assert np.array_equal(c.kernel.w[:, ~drawn], before[:, ~drawn])
        skipped += int(not drawn.all())
    assert skipped == 39   # of ticks 1 .. 40 the 10 Hz GPS publishes at tick 25 only


@pytest.mark.parametrize("mode", ["raise", "mark"])
def test_refused_copies_as_the_reference(mode):
    c, vm = _pair(9, nonfinite=mode)
    scale = np.ones(9)
    scale[[2, 7]] = -1.0   # sqrt of a negative number: those copies' outputs are NaN
    for sim in (c, vm):
        sim.run(4 * DT, inputs=throttles(0.7))
        sim.set_inputs({"quad.s.scale": scale})
    if mode == "raise":
        messages = []
        for sim in (c, vm):
            with pytest.raises(FloatingPointError, match=r"copies \[2, 7\]") as e:
                sim.step()
            messages.append(str(e.value))
        assert messages[0] == messages[1]
    else:
        for _ in range(5):
            c.step()
            vm.step()
        assert list(np.flatnonzero(c.diverged)) == [2, 7]
    _same(c, vm)


@pytest.mark.parametrize("mode", ["raise", "mark"])
def test_a_run_refused_inside_its_c_loop_is_the_steps_one_by_one(mode):
    """BatchSim.run's C loop between samples (`run_ticks`) stops at a refused tick as `advance`
    does: raise with nothing committed, or mark and go on (a frozen copy is refused again on
    every later tick, so each tick of the loop takes the refusal path)."""
    c, vm = _pair(9, nonfinite=mode)
    scale = np.ones(9)
    scale[[2, 7]] = -1.0
    for sim in (c, vm):
        sim.run(3 * DT, inputs=throttles(0.7))
        sim.set_inputs({"quad.s.scale": scale})
    if mode == "raise":
        with pytest.raises(FloatingPointError, match=r"copies \[2, 7\]"):
            c.runtime.run_ticks(10)
        with pytest.raises(FloatingPointError, match=r"copies \[2, 7\]"):
            vm.step()
    else:
        tc, tv = (sim.run(20 * DT, record=["quad.position", "quad.s.live"], every=10)
                  for sim in (c, vm))
        for name in ("quad.position", "quad.s.live"):
            assert np.array_equal(tc[name], tv[name], equal_nan=True)
        assert list(np.flatnonzero(c.diverged)) == [2, 7]
    _same(c, vm)
