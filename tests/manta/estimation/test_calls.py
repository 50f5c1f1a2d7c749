"""Each EKF kernel is one call (manta/estimation/calls.py): the `_manta_ekf` extension's C and
its Python twin keep one contract (None: convert z first, False: refused and nothing changed,
else the innovations), give the same numbers to the last bit as each other and as the casadi
VM, and an update agrees with the scalar Kalman closed form."""
from __future__ import annotations

import numpy as np
import pytest

import quadrotor as quadmodel
from est_worlds import DT, p0, quad_world
from manta import Sim
from manta.estimation import EKF, calls
from manta.runtime.backend import compiler

needs_c = pytest.mark.skipif(compiler() is None, reason="needs a C compiler (apt install gcc)")
GPS = "quad.gps.position"


@pytest.fixture(scope="module")
def world():
    return quad_world()


@pytest.fixture
def no_extension(monkeypatch):
    """The compiled kernels called through casadi and the Python twin (no `_manta_ekf`)."""
    monkeypatch.setattr(calls, "extension", lambda: None)


def _snapshot(ekf):
    return ekf.covariance, {k: v.copy() for k, v in ekf.state.items()}, ekf.n


def _unchanged(ekf, snap):
    P, x, n = snap
    return np.array_equal(ekf.covariance, P) and ekf.n == n and all(
        np.array_equal(ekf.state[k], v) for k, v in x.items())


def _fly(ekf, sim_seed=3, steps=25):
    """A hover flight: predict every tick, every GPS fix folded in; the innovations' numbers."""
    sim = Sim(ekf.world, DT, seed=sim_seed)
    u = quadmodel.throttles(quadmodel.hover_throttle() + 0.02)
    got = []
    for _ in range(steps):
        y = sim.step(u)
        for name, inn in ekf.step(u, y).items():
            got.append((name, inn.t, inn.residual.tolist(), inn.S.tolist(), inn.nis))
    return got


def _same_to_the_bit(a, b):
    assert a.n == b.n and np.array_equal(a.covariance, b.covariance)
    for k, v in a.state.items():
        assert np.array_equal(b.state[k], v), k


@needs_c
def test_the_extension_is_what_a_compiled_filter_calls(world):
    if calls.extension() is None:
        pytest.skip("the _manta_ekf extension did not build here (no Python.h?)")
    ekf = EKF(world, DT, P0=p0(), backend="c")
    assert type(ekf._predict.call.__self__).__name__ == "KernelCall"
    assert ekf._predict.commits


@needs_c
@pytest.mark.parametrize("fused", [False, True])
def test_c_calls_equal_the_python_twin_and_the_vm_to_the_bit(world, fused, monkeypatch):
    """The same flight three ways: compiled kernels called by the extension, by the Python twin
    through casadi, and the VM (no FMA contraction: the compiled C rounds exactly as the VM)."""
    c = EKF(world, DT, P0=p0(), backend="c", fused=fused)
    vm = EKF(world, DT, P0=p0(), backend="vm", fused=fused)
    runs = [_fly(c), _fly(vm)]
    monkeypatch.setattr(calls, "extension", lambda: None)   # kernels are built as they are due
    twin = EKF(world, DT, P0=p0(), backend="c", fused=fused)
    runs.append(_fly(twin))
    kernels = [twin._predict, *twin._updates.values(), *twin._fused.values()]
    assert len(kernels) > 1 and all(isinstance(k.call.__self__, calls.PyKernelCall) and k.commits
                                    for k in kernels)
    assert any(name == GPS for name, *_ in runs[0])
    assert runs[0] == runs[1] == runs[2]
    _same_to_the_bit(c, twin)
    _same_to_the_bit(c, vm)


@pytest.fixture(scope="module")
def three_filters(world):
    """A filter whose GPS update kernel is called by the extension, one by the Python twin
    (compiled kernels through casadi) and one on the VM; each kernel built and its R loaded."""
    made = {}
    for way in ("c", "twin", "vm"):
        if way != "vm" and compiler() is None:
            continue
        with pytest.MonkeyPatch.context() as m:
            if way == "twin":
                m.setattr(calls, "extension", lambda: None)
            ekf = made[way] = EKF(world, DT, P0=p0(), backend="vm" if way == "vm" else "c")
            ekf.update(GPS, np.zeros(3))
    return made


@pytest.fixture(params=["c", "twin", "vm"])
def kernel(request, three_filters):
    """One of the three filters after a reset and a predict, and its GPS update kernel."""
    if request.param not in three_filters:
        pytest.skip("needs a C compiler (apt install gcc)")
    ekf = three_filters[request.param]
    ekf.reset()
    ekf.predict(quadmodel.throttles(quadmodel.hover_throttle()))
    k = ekf._updates[GPS]
    assert isinstance(k.call.__self__, calls.PyKernelCall) == (
        request.param != "c" or calls.extension() is None)
    return ekf, k


@pytest.mark.parametrize("z", [[0.0, 0.0, 10.0], np.zeros(3, dtype=np.float32), np.zeros(4),
                               np.zeros((3, 1)), np.zeros(6)[::2], (0.0, 0.0, 10.0)])
def test_a_z_that_is_not_a_float64_vector_touches_nothing(kernel, z):
    ekf, k = kernel
    snap, z_buf = _snapshot(ekf), k.ev.args[5].copy()
    assert k.call(ekf.t, (z,)) is None
    assert _unchanged(ekf, snap) and np.array_equal(k.ev.args[5], z_buf)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_z_is_refused_before_anything_is_written(kernel, bad):
    ekf, k = kernel
    snap, z_buf = _snapshot(ekf), k.ev.args[5].copy()
    assert k.call(ekf.t, (np.array([0.0, bad, 10.0]),)) is False
    assert _unchanged(ekf, snap) and np.array_equal(k.ev.args[5], z_buf)


def test_a_call_returns_copies_of_the_innovation(kernel):
    ekf, k = kernel
    z = np.array([0.1, -0.2, 10.3])
    (nu, S, nis), = k.call(ekf.t, (z,))
    assert nu.shape == (3,) and S.shape == (3, 3) and type(nis) is float
    assert np.array_equal(S, S.T) and nis == pytest.approx(nu @ np.linalg.solve(S, nu), rel=1e-12)
    assert nu is not k.ev.res[2] and not np.shares_memory(nu, k.ev.res[2])
    before = nu.copy()
    k.call(ekf.t, (z + 1.0,))
    assert np.array_equal(nu, before)   # a later call does not overwrite an earlier result


def test_update_takes_any_array_like_fix_with_the_same_result(world):
    """A list, a read-only or a strided float64 array, float32: converted, the same bits."""
    z = np.array([0.1, -0.2, 10.3])
    strided = np.repeat(z, 2)[::2]
    read_only = z.copy()
    read_only.flags.writeable = False
    results = []
    for fix in (z, z.tolist(), read_only, strided):
        ekf = EKF(world, DT, P0=p0())
        inn = ekf.update(GPS, fix)
        results.append((inn.residual.tolist(), inn.S.tolist(), inn.nis, ekf.covariance.tolist()))
    assert all(r == results[0] for r in results)


@pytest.mark.parametrize("backend", ["c", "vm"])
def test_a_gps_update_is_the_scalar_kalman_closed_form(backend):
    """From a diagonal P0 and a GPS that measures the position (R = sigma^2 I): per axis the
    gain is p / (p + r), the mean moves by gain * residual and the variance becomes p r / (p + r).
    (The Joseph form rounds differently from these scalar formulas: rel 1e-12.)"""
    if backend == "c" and compiler() is None:
        pytest.skip("needs a C compiler (apt install gcc)")
    world = quad_world()
    ekf = EKF(world, DT, P0=p0(), backend=backend)
    p, r = p0()["quad.position"], 0.3 ** 2    # the example GPS: sigma 0.3 m
    x0 = ekf.state["quad.position"].copy()
    inn = ekf.update(GPS, x0 + np.array([0.4, -0.1, 0.25]))
    gain = p / (p + r)
    np.testing.assert_allclose(inn.S, (p + r) * np.eye(3), rtol=1e-12)
    np.testing.assert_allclose(ekf.state["quad.position"], x0 + gain * inn.residual, rtol=1e-12)
    pos = ekf.layout["quad.position"].index
    np.testing.assert_allclose(ekf.covariance[pos, pos], p * r / (p + r) * np.eye(3), rtol=1e-12,
                               atol=1e-18)
    assert inn.nis == pytest.approx(float(inn.residual @ inn.residual) / (p + r), rel=1e-12)


@pytest.mark.parametrize("backend", ["c", "vm"])
def test_a_zero_quaternion_is_refused_and_the_filter_kept(backend, world):
    if backend == "c" and compiler() is None:
        pytest.skip("needs a C compiler (apt install gcc)")
    ekf = EKF(world, DT, P0=p0(), backend=backend)
    ekf.predict(quadmodel.throttles(quadmodel.hover_throttle()))
    snap = _snapshot(ekf)
    with pytest.raises(ValueError, match="non-zero quaternion"):
        ekf.reset({"quad.attitude": [0.0, 0.0, 0.0, 0.0]})
    assert _unchanged(ekf, snap)


@needs_c
def test_without_the_extension_the_compiled_kernels_still_commit(world, no_extension):
    ekf = EKF(world, DT, P0=p0(), backend="c")
    assert ekf._predict.commits and isinstance(ekf._predict.call.__self__, calls.PyKernelCall)
    vm = EKF(world, DT, P0=p0(), backend="vm")
    assert _fly(ekf, steps=12) == _fly(vm, steps=12)
    _same_to_the_bit(ekf, vm)


def test_set_inputs_writes_scalar_floats_or_nothing(kernel, three_filters):
    """The predict call's `set_inputs` (C where the extension builds): all the dict's finite
    float scalar inputs, or False and nothing written (the runtime's rule then decides)."""
    ekf, _ = kernel
    way = next(w for w, f in three_filters.items() if f is ekf)
    in_c = way == "c" and calls.extension() is not None
    u = ekf.runtime.u
    before = u.copy()
    for d in ({"quad.m1.throttle": 0.5, "quad.m9.throttle": 0.5},   # an unknown name
              {"quad.m1.throttle": 0.5, "quad.m2.throttle": float("nan")},
              {"quad.m1.throttle": 0.5, "quad.m2.throttle": 1},    # an int: the rule's
              {"quad.m1.throttle": np.float64(0.5)}):
        assert ekf._predict.set_inputs(d) is False
        assert np.array_equal(u, before)
    assert ekf._predict.set_inputs({"quad.m1.throttle": 0.25, "quad.m4.throttle": 0.75}) is in_c
    if in_c:
        i1, i4 = (ekf.tick.inputs[f"quad.m{i}.throttle"].offset for i in (1, 4))
        expected = before.copy()
        expected[[i1, i4]] = [0.25, 0.75]
        assert np.array_equal(u, expected)


def test_predict_refuses_a_bad_input_dict_and_keeps_everything(kernel):
    ekf, _ = kernel
    snap, u = _snapshot(ekf), ekf.runtime.u.copy()
    with pytest.raises(ValueError, match="input 'quad.m2.throttle' must be finite"):
        ekf.predict({"quad.m1.throttle": 0.5, "quad.m2.throttle": float("inf")})
    with pytest.raises(KeyError, match="quad.m9.throttle"):
        ekf.predict({"quad.m1.throttle": 0.5, "quad.m9.throttle": 0.5})
    assert _unchanged(ekf, snap) and np.array_equal(ekf.runtime.u, u)
    ekf.predict({"quad.m1.throttle": 1})   # an int: through the runtime's rule, as a float
    assert ekf.runtime.u[ekf.tick.inputs["quad.m1.throttle"].offset] == 1.0
