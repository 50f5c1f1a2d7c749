"""The compiled EKF kernels commit their own result (manta/estimation/kernels.py): an accepted
predict or update writes the new mean and covariance inside the C call, a refused one leaves
both untouched, bit for bit, and the filter's numbers equal the VM's."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import quadrotor as quadmodel
from est_worlds import DT, p0, quad_world
from manta.estimation import EKF
from manta.estimation.kernels import Commit, committing_source, compile_kernel
from manta.runtime.backend import Evaluator, compiler

pytestmark = pytest.mark.skipif(compiler() is None, reason="needs a C compiler (apt install gcc)")


@pytest.fixture(scope="module")
def filters():
    world = quad_world()
    return EKF(world, DT, P0=p0(), backend="c"), EKF(world, DT, P0=p0(), backend="vm")


def _snapshot(ekf):
    return ekf.covariance, {k: v.copy() for k, v in ekf.state.items()}


def _same(ekf, snap):
    P, x = snap
    return np.array_equal(ekf.covariance, P) and all(
        np.array_equal(ekf.state[k], v) for k, v in x.items())


def test_the_compiled_kernels_commit_and_match_the_vm_over_many_steps(filters):
    c, vm = filters
    assert c._predict.commits and not vm._predict.commits
    u = quadmodel.throttles(quadmodel.hover_throttle() + 0.01)
    rng = np.random.default_rng(5)
    for f in (c, vm):
        f.reset(u)
    for k in range(60):
        z = rng.normal(0.0, 0.3, 3) + np.array([0.0, 0.0, 10.0])
        for f in (c, vm):
            f.predict()
            if k % 3 == 0:
                f.update("quad.gps.position", z)
        assert c.innovation.nis == pytest.approx(vm.innovation.nis, rel=1e-9)
    assert c._updates["quad.gps.position"].commits   # the update kernel commits too
    np.testing.assert_allclose(c.covariance, vm.covariance, rtol=1e-9, atol=1e-15)
    for name, v in vm.state.items():
        np.testing.assert_allclose(c.state[name], v, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(c.innovation.residual, vm.innovation.residual, rtol=1e-8,
                               atol=1e-13)
    np.testing.assert_allclose(c.innovation.S, vm.innovation.S, rtol=1e-10)


@pytest.mark.parametrize("z", [[np.nan, 0.0, 0.0], [0.0, np.inf, 10.0]])
def test_a_non_finite_measurement_array_changes_nothing(filters, z):
    c, _ = filters
    c.reset(quadmodel.throttles(quadmodel.hover_throttle()))
    c.predict()
    snap, n, inn = _snapshot(c), c.n, c.innovation
    with pytest.raises(ValueError, match=r"EKF.update\(quad.gps.position\): the measurement "
                                         r"must be finite"):
        c.update("quad.gps.position", np.array(z))
    assert _same(c, snap) and c.n == n and c.innovation is inn
    c.update("quad.gps.position", np.array([0.0, 0.0, 10.0]))   # a good fix still folds in
    assert not _same(c, snap)


def test_a_diverging_predict_changes_nothing(filters):
    c, _ = filters
    c.reset(quadmodel.throttles(quadmodel.hover_throttle()))
    c.predict()
    snap, n = _snapshot(c), c.n
    with pytest.raises(FloatingPointError, match="EKF.predict: the mean or covariance became "
                                                 "non-finite"):
        c.predict(quadmodel.throttles(1e300))   # finite inputs, overflowing forces
    assert _same(c, snap) and c.n == n


def test_a_kernel_commits_only_a_finite_check():
    """kernels.py on a tiny function: out 0 over in 0 when out 1 (the check) is finite."""
    x, k = ca.SX.sym("x", 2), ca.SX.sym("k")
    fn = ca.Function("commit_probe", [x, k], [2 * x + k, ca.sum1(x) * k])
    kernel, commits = compile_kernel(fn, "c", Commit(writes=((0, 0),), check=1))
    assert commits
    ev = Evaluator(kernel)
    ev.args[0][:] = [1.0, 2.0]
    ev.args[1][:] = 1.0
    ev()
    assert list(ev.args[0]) == [3.0, 5.0] and ev.res[1][0] == 3.0
    ev.args[1][:] = np.inf   # check inf: refused, the input stays
    ev()
    assert list(ev.args[0]) == [3.0, 5.0]


def test_a_commit_that_does_not_fit_is_refused():
    x = ca.SX.sym("x", 2)
    fn = ca.Function("commit_bad", [x], [ca.vertcat(x, x), ca.sum1(x)])
    with pytest.raises(ValueError, match=r"commit_bad: output 0 \(4x1\) cannot be written over "
                                         r"input 0 \(2x1\)"):
        committing_source(fn, Commit(writes=((0, 0),), check=1))
