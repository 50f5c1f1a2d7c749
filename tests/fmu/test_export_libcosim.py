"""The FMU in DNV's libcosim (through libcosimpy): alone and two instances connected."""
from __future__ import annotations

import numpy as np
import pytest

from fmu_reference import Reference

pytest.importorskip("libcosimpy", reason="libcosimpy (OSP master), the second FMI peer, is a "
                    "test dependency: pip install -e '.[test]'")

from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402

NS = 1_000_000_000


def _execution(path, names, dt):
    ex = CosimExecution.from_step_size(step_size=int(round(dt * NS)))
    idx = [_add(ex, path, n) for n in names]
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx[0])}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    return ex, idx, vr, obs


def _add(ex, path, name):
    from libcosimpy.CosimSlave import CosimLocalSlave
    i = ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=name))
    assert i >= 0, f"libcosim could not load {path}"
    return i


def test_libcosim_run_matches_reference(osc_fmu, osc_tick):
    dt, steps = osc_tick.dt, 50
    ex, (i,), vr, obs = _execution(osc_fmu, ["osc"], dt)
    ex.integer_initial_value(i, vr["noise_seed"], 4)
    ex.real_initial_value(i, vr["osc.damping"], 0.9)
    assert ex.simulate_until(target_time=int(round(steps * dt * NS)))
    names = osc_tick.output.component_names()
    got = np.array(obs.last_real_values(i, [vr[n] for n in names]))
    ref = Reference(osc_tick, seed=4, params={"osc.damping": 0.9})
    for _ in range(steps):
        want = ref.step()
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_two_instances_connected(osc_fmu, osc_tick):
    """a's energy drives b's force: b matches a reference fed with a's published energy."""
    dt, steps = osc_tick.dt, 40
    ex, (a, b), vr, obs = _execution(osc_fmu, ["a", "b"], dt)
    ex.boolean_initial_value(a, vr["noise_enabled"], False)
    ex.boolean_initial_value(b, vr["noise_enabled"], False)
    assert ex.connect_real_variables(a, vr["osc.energy"], b, vr["osc.force"]) == 0  # C status
    assert ex.simulate_until(target_time=int(round(steps * dt * NS)))
    names = osc_tick.output.component_names()
    got = np.array(obs.last_real_values(b, [vr[n] for n in names]))
    ra, rb = Reference(osc_tick, noise=False), Reference(osc_tick, noise=False)
    energy = osc_tick.output["osc.energy"].offset
    for _ in range(steps):
        rb.set_inputs({"osc.force": ra.y[energy]})
        ra.step()
        want = rb.step()
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    alone = Reference(osc_tick, noise=False)
    for _ in range(steps):
        unconnected = alone.step()
    assert np.abs(got - unconnected).max() > 1e-3


def _quad_sim(quad_module, seed, inputs):
    import manta
    sim = manta.Sim(quad_module.build(), 0.004, seed=seed)
    sim.reset(inputs)
    return sim


def _quad_inputs(quad_module):
    hv = quad_module.hover_throttle()
    return {f"quad.m{i}.throttle": hv * (1.04 if i == 1 else 1.02) for i in range(1, 5)}


def test_libcosim_quadrotor_matches_sim(quad_fmu, quad_module):
    dt, steps = 0.004, 250
    ex, (i,), vr, obs = _execution(quad_fmu, ["quad"], dt)
    ex.integer_initial_value(i, vr["noise_seed"], 21)
    for k, v in _quad_inputs(quad_module).items():
        ex.real_initial_value(i, vr[k], v)
    assert ex.simulate_until(target_time=int(round(steps * dt * NS)))
    sim = _quad_sim(quad_module, 21, _quad_inputs(quad_module))
    for _ in range(steps):
        y = sim.step()
    names = [c for s in sim.tick.output.slots for c in s.component_names()]
    want = np.concatenate([np.atleast_1d(y[s.name]) for s in sim.tick.output.slots])
    got = np.array(obs.last_real_values(i, [vr[n] for n in names]))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_two_quadrotors_connected(quad_fmu, quad_module):
    """a's held 10 Hz GPS altitude is b's rotor-1 throttle offset source."""
    dt, steps = 0.004, 250
    ex, (a, b), vr, obs = _execution(quad_fmu, ["a", "b"], dt)
    inputs = _quad_inputs(quad_module)
    for idx, seed in ((a, 1), (b, 2)):
        ex.integer_initial_value(idx, vr["noise_seed"], seed)
        for k, v in inputs.items():
            ex.real_initial_value(idx, vr[k], v)
    src, dst = vr["quad.gps.position[3]"], vr["quad.m1.throttle"]
    assert ex.connect_real_variables(a, src, b, dst) == 0
    assert ex.simulate_until(target_time=int(round(steps * dt * NS)))
    sa = _quad_sim(quad_module, 1, inputs)
    sb = _quad_sim(quad_module, 2, dict(inputs, **{
        "quad.m1.throttle": float(sa.outputs["quad.gps.position"][2])}))
    for _ in range(steps):
        sb.set_inputs({"quad.m1.throttle": float(sa.outputs["quad.gps.position"][2])})
        sa.step()
        y = sb.step()
    names = [c for s in sb.tick.output.slots for c in s.component_names()]
    want = np.concatenate([np.atleast_1d(y[s.name]) for s in sb.tick.output.slots])
    got = np.array(obs.last_real_values(b, [vr[n] for n in names]))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
