"""Batched ticks: copy i of `Sim(world, dt, batch=N, seed=s)` is the unbatched `Sim(seed=s + i)`."""
from __future__ import annotations

import numpy as np
import pytest

import quadrotor as quad_model
from manta import Sim
from manta.runtime.backend import compiler
from manta.stepping.batch import BatchSim

DT = 0.004
N = 4
THROTTLES = np.array([0.70, 0.72, 0.735, 0.75])
_NEEDS_CC = pytest.mark.skipif(compiler() is None, reason="no C compiler: apt-get install gcc")
BACKENDS = ["vm", pytest.param("c", marks=_NEEDS_CC), pytest.param("simd", marks=_NEEDS_CC)]


def _throttles(u):
    return {f"quad.m{k}.throttle": u for k in range(1, 5)}


Z0 = 5.0  # m: the quadrotor starts well clear of any ground the example may grow


@pytest.fixture(scope="module")
def world():
    w = quad_model.build()
    w.craft("quad").position = np.array([0.0, 0.0, Z0])
    return w


def _assert_close(a: dict, b: dict, i: int, exact: bool) -> None:
    for name, v in a.items():
        if exact:
            assert np.array_equal(v, b[name][i]), (name, v, b[name][i])
        else:
            np.testing.assert_allclose(b[name][i], v, rtol=0, atol=1e-12, err_msg=name)


@pytest.mark.parametrize("backend", BACKENDS)
def test_scale_copy_equals_unbatched_seed_plus_i(world, backend):
    batch = Sim(world, DT, batch=N, seed=11, backend=backend)
    assert isinstance(batch, BatchSim) and batch.backend == backend
    steps = 60  # 0.24 s: two GPS fixes (10 Hz, sample-and-hold) and noise on every channel
    for _ in range(steps):
        yb = batch.step(_throttles(THROTTLES))
    for i in range(N):
        single = Sim(world, DT, seed=11 + i)
        for _ in range(steps):
            y = single.step(_throttles(THROTTLES[i]))
        exact = backend == "vm"  # the VM evaluates the same graph in the same order
        _assert_close(single.state, batch.state, i, exact)
        _assert_close(y, yb, i, exact)
        _assert_close(single.outputs, batch.outputs, i, exact)
        assert single.fresh == batch.fresh


@pytest.mark.parametrize("backend", BACKENDS)
def test_scale_batch_of_one(world, backend):
    one = Sim(world, DT, batch=1, seed=4, backend=backend)
    ref = Sim(world, DT, seed=4)
    traj = one.run(0.2, inputs=_throttles(0.72))
    ref.run(0.2, inputs=_throttles(0.72))
    assert traj["quad.position"].shape == (1, 51, 3) and one.state["quad.position"].shape == (1, 3)
    np.testing.assert_allclose(one.state["quad.position"][0], ref.state["quad.position"],
                               atol=1e-12)


@_NEEDS_CC
def test_scale_threads_split_rows(world):
    from manta.runtime.batch_kernel import _row_blocks
    assert _row_blocks(300, 3) == [(0, 128), (128, 256), (256, 300)]
    assert _row_blocks(100, 8) == [(0, 100)]
    u = np.linspace(0.6, 0.8, 300)
    a = Sim(world, DT, batch=300, seed=9, backend="simd", threads=3)
    b = Sim(world, DT, batch=300, seed=9, backend="simd")
    for _ in range(30):
        ya, yb = a.step(_throttles(u)), b.step(_throttles(u))
    for name in ya:
        np.testing.assert_array_equal(ya[name], yb[name])
    np.testing.assert_array_equal(a.state["quad.attitude"], b.state["quad.attitude"])


def test_the_default_threads_pay_only_from_512_copies_a_thread():
    """threads=None: one thread per batch_kernel.THREAD_MIN_COPIES copies (the pool's wake-up
    and barrier, ~1-3 us a tick, under 5 % of a 512-copy block), at most one per usable CPU."""
    from manta.runtime.batch_kernel import THREAD_MIN_COPIES, default_threads, usable_cpus
    assert THREAD_MIN_COPIES == 512
    assert [default_threads(n, cpus=2) for n in (1, 511, 1000, 1023)] == [1, 1, 1, 1]
    assert [default_threads(n, cpus=2) for n in (1024, 10_000, 10**6)] == [2, 2, 2]
    assert default_threads(10_000, cpus=1) == 1 and default_threads(10**6, cpus=128) == 64
    assert default_threads(10_000) == min(usable_cpus(), 19)


@_NEEDS_CC
def test_scale_a_default_batch_of_300_steps_on_one_thread(world):
    sim = Sim(world, DT, batch=300, seed=9, backend="simd")
    assert sim.threads == 1 and sim.kernel.threads == 1


def test_scale_unbatched_sim_unchanged(world):
    sim = Sim(world, DT, seed=3)
    assert type(sim) is Sim and not hasattr(sim, "batch")
    assert type(Sim(world, DT, batch=None)) is Sim


def test_scale_parameter_dispersion_closed_form(world):
    """Per-copy masses under one throttle: vertical acceleration 4 F u^2 / m - g."""
    masses = np.array([1.2, 1.5, 1.8, 2.1])
    u = 0.75
    sim = Sim(world, DT, batch=N, noise=False, parameters=["quad.body.mass"])
    sim.reset({"quad.body.mass": masses})
    np.testing.assert_array_equal(sim.parameters["quad.body.mass"], masses)
    t_end = 0.2  # short: drag (rho/2 Cd A v^2 < 1e-3 N) stays negligible
    sim.run(t_end, inputs=_throttles(u))
    accel = 4 * quad_model.MAX_THRUST * u ** 2 / masses - quad_model.G
    np.testing.assert_allclose(sim.state["quad.velocity"][:, 2], accel * t_end, rtol=2e-3)
    np.testing.assert_allclose(sim.state["quad.position"][:, 2] - Z0, accel * t_end ** 2 / 2,
                               rtol=2e-3)
    # and each copy is the unbatched Sim with that mass
    for i in (0, 3):
        one = Sim(world, DT, noise=False, parameters=["quad.body.mass"])
        one.reset({"quad.body.mass": masses[i]})
        for _ in range(sim.n):
            one.step(_throttles(u))
        np.testing.assert_allclose(sim.state["quad.position"][i], one.state["quad.position"],
                                   atol=1e-12)


def test_scale_initial_state_dispersion(world):
    z0 = np.array([0.0, 1.0, 2.0, 5.0])
    start = np.stack([np.zeros(N), np.zeros(N), z0], axis=1)
    sim = Sim(world, DT, batch=N, noise=False)
    sim.reset({"quad.position": start, "quad.velocity": (0.0, 0.0, 1.0)})
    np.testing.assert_array_equal(sim.state["quad.velocity"], np.tile([0.0, 0.0, 1.0], (N, 1)))
    t_end = 0.1
    sim.run(t_end, inputs=_throttles(0.0))
    g = quad_model.G
    np.testing.assert_allclose(sim.state["quad.position"][:, 2], z0 + t_end - g * t_end ** 2 / 2,
                               atol=1e-4)


def test_scale_inputs_broadcast_and_per_copy(world):
    sim = Sim(world, DT, batch=N, noise=False)
    sim.set_inputs({"quad.m1.throttle": 0.5})
    np.testing.assert_array_equal(sim.inputs["quad.m1.throttle"], np.full(N, 0.5))
    sim.set_inputs({"quad.m1.throttle": THROTTLES})
    np.testing.assert_array_equal(sim.inputs["quad.m1.throttle"], THROTTLES)
    with pytest.raises(ValueError, match=r"quad.m1.throttle.*shape \(4, 1\)"):
        sim.set_inputs({"quad.m1.throttle": np.ones(3)})
    with pytest.raises(ValueError, match="finite"):
        sim.set_inputs({"quad.m2.throttle": [0.1, np.nan, 0.2, 0.3]})
    np.testing.assert_array_equal(sim.inputs["quad.m2.throttle"], np.zeros(N))
    with pytest.raises(ValueError, match="not a state, input or promoted parameter"):
        sim.reset({"quad.body.mass": 2.0})
    with pytest.raises(ValueError, match="positive whole number"):
        Sim(world, DT, batch=0)


def test_scale_nonfinite_copies(world):
    sim = Sim(world, DT, batch=N, noise=False, parameters=["quad.body.mass"], nonfinite="mark")
    sim.reset({"quad.body.mass": [1.5, 1.5, 1e-300, 1.5]})  # copy 2 blows up at once
    sim.run(0.02, inputs=_throttles(0.7))
    assert sim.diverged.tolist() == [False, False, True, False]
    assert np.all(np.isfinite(sim.state["quad.position"]))  # frozen at the last finite state
    raising = Sim(world, DT, batch=N, noise=False, parameters=["quad.body.mass"])
    raising.reset({"quad.body.mass": [1.5, 1.5, 1e-300, 1.5]})
    with pytest.raises(FloatingPointError, match=r"copies \[2\]"):
        raising.run(0.02, inputs=_throttles(0.7))


def test_scale_run_trajectory_matches_unbatched_run(world):
    sim = Sim(world, DT, batch=N, seed=5)
    traj = sim.run(0.3, inputs=_throttles(0.73), record=["quad.position", "quad.gps.position"])
    assert traj["quad.position"].shape == (N, 76, 3) and traj.t.shape == (76,)
    one = Sim(world, DT, seed=7).run(0.3, inputs=_throttles(0.73))
    copy = traj.copy(2)
    assert copy.seed == 7
    np.testing.assert_allclose(copy["quad.position"], one["quad.position"], atol=1e-12)
    np.testing.assert_allclose(copy["quad.gps.position"], one["quad.gps.position"], atol=1e-12)
    np.testing.assert_array_equal(copy.fresh["quad.gps.position"], one.fresh["quad.gps.position"])


def test_scale_closed_loop_inputs(world):
    """A callable gets (t, outputs) and returns per-copy commands: a per-copy altitude hold."""
    targets = Z0 + np.array([0.5, 1.0, 1.5, 2.0])
    m, g, F = quad_model.MASS, quad_model.G, quad_model.MAX_THRUST

    sim = Sim(world, DT, batch=N, noise=False)

    def hold(t, outputs):
        assert outputs["quad.gps.position"].shape == (N, 3)
        z, vz = sim.state["quad.position"][:, 2], sim.state["quad.velocity"][:, 2]
        thrust = m * (g + 4.0 * (targets - z) - 3.0 * vz)
        return _throttles(np.clip(np.sqrt(np.maximum(thrust, 0) / (4 * F)), 0, 1))

    sim.run(8.0, inputs=hold, record=["quad.position"], every=50)
    np.testing.assert_allclose(sim.state["quad.position"][:, 2], targets, atol=0.02)


@_NEEDS_CC
def test_scale_simd_kernel_on_helpers_world():
    """casadi's multi-line helpers (fmax, fabs, log1p) make it into the kernel: the bouncing
    ball's contact model, batched, is the unbatched ball."""
    import bouncing_ball
    world = bouncing_ball.build()
    batch = Sim(world, 0.01, batch=3, seed=2, backend="simd")
    assert batch.backend == "simd"
    single = Sim(world, 0.01, seed=3)
    for _ in range(150):
        batch.step()
        single.step()
    _assert_close(single.state, batch.state, 1, exact=False)


@_NEEDS_CC
def test_scale_simd_falls_back_to_casadi_map(world, monkeypatch):
    from manta.runtime import batch_kernel
    assert batch_kernel.kernel_source("int main(void) { return 0; }", {})[0] is None
    monkeypatch.setattr(batch_kernel, "_self_check", lambda kernel, tick: "broken on purpose")
    with pytest.warns(RuntimeWarning, match="broken on purpose"):
        sim = Sim(world, DT, batch=2, backend="simd")
    assert sim.backend == "c"
    assert Sim(world, DT, batch=2).backend == "c"  # auto: silently the compiled map


def _throttle(t):
    return {"quad.m1.throttle": round(t / 0.004) * 0.1}


def test_recorded_inputs_are_the_applied_ones_as_in_sim():
    w = quad_model.build()
    s = Sim(w, 0.004, seed=0)
    b = Sim(w, 0.004, batch=2, seed=0, backend="vm")
    ts = s.run(0.02, inputs=lambda t, out: _throttle(t))
    tb = b.run(0.02, inputs=lambda t, out: _throttle(t))
    assert np.array_equal(tb["quad.m1.throttle"][0], ts["quad.m1.throttle"])
    s2 = Sim(w, 0.004, seed=0)
    b2 = Sim(w, 0.004, batch=2, seed=0, backend="vm")
    d = {"quad.m1.throttle": 0.7}
    assert np.array_equal(b2.run(0.02, inputs=d)["quad.m1.throttle"][0],
                          s2.run(0.02, inputs=d)["quad.m1.throttle"])


def test_refused_reset_and_set_parameters_change_nothing():
    b = Sim(quad_model.build(), 0.004, batch=3, seed=0, backend="vm", parameters=["quad.body.mass"])
    for _ in range(5):
        b.step(quad_model.throttles(0.72))
    before, n = b.state, b.n
    with pytest.raises(ValueError):
        b.reset({"quad.position": (0.0, 1.0)})
    with pytest.raises(ValueError):
        b.set_parameters({"quad.body.mass": [9.0, 9.0]})          # N - 1 values
    with pytest.raises(KeyError):
        b.set_parameters({"quad.body.mass": 9.0, "nope": 1.0})
    assert b.n == n and all(np.array_equal(b.state[k], v) for k, v in before.items())
    assert np.all(b.parameters["quad.body.mass"] == 1.5)


def test_editing_returned_outputs_does_not_change_held_values():
    b = Sim(quad_model.build(), 0.004, batch=2, seed=1, backend="vm")
    y = b.step(quad_model.throttles(0.72))
    held = y["quad.gps.position"].copy()
    y["quad.gps.position"][...] = 999.0
    assert np.array_equal(b.step()["quad.gps.position"], held)


def test_64_bit_seed_matches_the_unbatched_sim():
    b = Sim(quad_model.build(), 0.004, batch=2, seed=2**63 + 1, backend="vm")
    s = Sim(quad_model.build(), 0.004, seed=2**63 + 2)
    assert np.array_equal(b.step()["quad.imu.gyro"][1], s.step()["quad.imu.gyro"])
