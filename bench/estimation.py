"""Benchmark: the EKF and the tangent-space linearisation on the example quadrotor. Every figure
is printed next to a baseline measured in the same run, because these machines are noisy.

    python bench/estimation.py

1. EKF predict + GPS update: manta's compiled kernels against filterpy's
   ExtendedKalmanFilter fed the very same Jacobians (A, G Sigma G', H and h(x), each from a
   compiled casadi Function bound to numpy buffers), so the ratio measures the filter, not AD.
   Also `EKF(..., fused=True).step`: predict and the update in one kernel call. The floor
   printed is each kernel's one C call (manta/estimation/calls.py) with no Python around it.
2. Tangent-space A, B at hover: one compiled Jacobian call against central finite differences
   through the compiled step (2 (n + m) steps plus boxplus/boxminus in numpy).
"""
from __future__ import annotations

import sys
import time
from functools import partial
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import quadrotor as q  # noqa: E402
from _timing import best as _best  # noqa: E402
from manta.runtime.backend import Evaluator, compiled  # noqa: E402
from manta.control._model import jacobian_function  # noqa: E402
from manta.estimation import EKF  # noqa: E402
from manta.estimation import tangent as tg  # noqa: E402
from manta.estimation.measurement import output_expr  # noqa: E402

DT = 0.01
# CPU time of this thread, best of 5 runs: the machine is shared, and wall time would count the
# other processes' slices.
best = partial(_best, clock=time.thread_time)
P0 = {"quad.position": 0.25, "quad.velocity": 0.04, "quad.attitude": 1e-3,
      "quad.angular_velocity": 4e-4, "quad.imu.gyro_bias": 2.5e-5, "quad.imu.accel_bias": 2.5e-3}


def _quad():
    """The example quadrotor, 10 m up (clear of any ground the example models)."""
    world = q.build()
    world.craft("quad").position = (0.0, 0.0, 10.0)
    return world


def _filterpy_ekf(world, ekf):
    """filterpy's EKF with manta's Jacobians, compiled: F, Q, H and h(x) per step."""
    from filterpy.kalman import ExtendedKalmanFilter
    tick = ekf.tick
    s = tg.symbols(tick)
    f0, A, _, G, _ = tg.step_jacobians(tick, s)
    sigma2 = np.concatenate([sl.sigma ** 2 for sl in tick.noise.slots])
    Q = ca.mtimes([G, ca.diag(ca.DM(sigma2)), G.T])
    y = output_expr(tick, "quad.gps.position", s)
    H = tg.output_jacobian(tick, s, y)
    args = [s["t"], s["x"], s["u"], s["p"]]
    model = Evaluator(compiled(ca.Function("fp_model", args, [ca.densify(v) for v in (f0, A, Q)], {"cse": True})))
    meas = Evaluator(compiled(ca.Function("fp_meas", args, [ca.densify(v) for v in (y, H)], {"cse": True})))
    n = tick.state.tangent_size
    kf = ExtendedKalmanFilter(dim_x=n, dim_z=3)
    kf.P = ekf.covariance
    kf.R = 0.09 * np.eye(3)
    st = {"x": tick.state.defaults(), "u": np.full(4, q.hover_throttle())}
    for ev in (model, meas):
        ev.args[2][:] = st["u"]

    def predict():
        model.args[1][:] = st["x"]
        model()
        st["x"] = model.res[0].copy()
        kf.F, kf.Q = model.res[1].T, model.res[2].T
        kf.predict()  # filterpy: x <- F x (the tangent error stays 0), P <- F P F' + Q

    def update(z):
        meas.args[1][:] = st["x"]
        meas()
        h, Hm = meas.res[0].copy(), meas.res[1].T.copy()
        kf.x = np.zeros((n, 1))
        kf.update(z.reshape(3, 1), lambda x: Hm, lambda x: h.reshape(3, 1))
        st["x"] = tg.boxplus(tick.state, st["x"], kf.x.reshape(-1))

    return predict, update


def bench_ekf() -> None:
    world = _quad()
    ekf = EKF(world, DT, P0=P0, backend="c")
    u = q.throttles(q.hover_throttle())
    z = np.array([0.01, -0.02, 0.03])
    ekf.predict(u)
    ekf.update("quad.gps.position", z)  # builds (or loads) the compiled kernels

    def manta_step():
        ekf.predict()
        ekf.update("quad.gps.position", z)

    predict, update = _filterpy_ekf(world, ekf)

    def filterpy_step():
        predict()
        update(z)

    ekf.reset(u, P0=P0)
    t_m = best(manta_step, 2000)
    t_p = best(ekf.predict, 2000)
    t_u = best(lambda: ekf.update("quad.gps.position", z), 2000)
    # the floor: each kernel's one C call alone (it checks and loads z, evaluates, commits its
    # result and copies the innovation out), and the same kernels through casadi's call
    gps = ekf._updates["quad.gps.position"]
    k_p = best(partial(ekf._predict.call, ekf.t, ()), 5000)
    k_u = best(partial(gps.call, ekf.t, (z,)), 5000)
    c_p, c_u = best(ekf._predict.ev, 5000), best(gps.ev, 5000)
    ekf.reset(u, P0=P0)
    t_f = best(filterpy_step, 500)
    # the fused step: one kernel for predict + the GPS update (a fix every tick here)
    world_1 = _quad()
    world_1.craft("quad").part("gps").rate = None
    fused = EKF(world_1, DT, P0=P0, backend="c", fused=True)
    fused.reset(u)
    outputs = {"quad.gps.position": z}
    fused.step(None, outputs)
    t_s = best(lambda: fused.step(None, outputs), 2000)
    kernel = next(iter(fused._fused.values()))
    t_k = best(partial(kernel.call, fused.t, (z,)), 5000)  # its C call, no Python around it
    us = 1e6
    print("EKF on the quadrotor (18-dim tangent state), predict + GPS update (CPU time):")
    print(f"  manta compiled          {t_m * us:8.2f} us   target <= 10 us   (predict alone "
          f"{t_p * us:.2f} us, update alone {t_u * us:.2f} us)")
    print(f"    floor: the kernels' C calls alone {(k_p + k_u) * us:.2f} us (predict "
          f"{k_p * us:.2f} + update {k_u * us:.2f}); Python around them "
          f"{(t_m - k_p - k_u) * us:.2f} us")
    print(f"    the same kernels through casadi's call {(c_p + c_u) * us:.2f} us (predict "
          f"{c_p * us:.2f} + update {c_u * us:.2f})")
    print(f"  manta fused ekf.step    {t_s * us:8.2f} us   (its kernel's C call alone "
          f"{t_k * us:.2f} us)")
    print(f"  filterpy, same Jacobians{t_f * 1e6:8.2f} us   ratio filterpy / manta = "
          f"{t_f / t_m:.1f}x")


def bench_linearisation() -> None:
    world = _quad()
    tick = world.compile(DT)
    jac = Evaluator(compiled(jacobian_function(tick)))
    step = Evaluator(compiled(tick.step))
    x0, u0 = tick.state.defaults(), np.full(4, q.hover_throttle())
    for ev in (jac,):
        ev.args[1][:], ev.args[2][:] = x0, u0
    n, m = tick.state.tangent_size, tick.inputs.size

    def f(x, u):
        step.args[1][:], step.args[2][:] = x, u
        step()
        return step.res[0].copy()

    def finite_differences(eps=1e-6):
        ref = f(x0, u0)
        A, B = np.zeros((n, n)), np.zeros((n, m))
        for i in range(n):
            d = np.zeros(n)
            d[i] = eps
            A[:, i] = (tg.boxminus(tick.state, f(tg.boxplus(tick.state, x0, d), u0), ref)
                       - tg.boxminus(tick.state, f(tg.boxplus(tick.state, x0, -d), u0), ref)
                       ) / (2 * eps)
        for j in range(m):
            du = np.zeros(m)
            du[j] = eps
            B[:, j] = (tg.boxminus(tick.state, f(x0, u0 + du), ref)
                       - tg.boxminus(tick.state, f(x0, u0 - du), ref)) / (2 * eps)
        return A, B

    t_j = best(jac, 20000)
    t_fd = best(finite_differences, 200)
    A_fd, B_fd = finite_differences()
    jac()
    A, B = jac.res[1].T, jac.res[2].T
    err = max(np.max(np.abs(A - A_fd)), np.max(np.abs(B - B_fd)))
    print("Tangent-space A (18x18), B (18x4) at hover:")
    print(f"  compiled AD             {t_j * 1e6:8.2f} us   target <= 1 us")
    print(f"  finite differences      {t_fd * 1e6:8.2f} us   ratio FD / AD = {t_fd / t_j:.0f}x;"
          f" max |AD - FD| = {err:.1e}")


def main() -> None:
    bench_ekf()
    bench_linearisation()


if __name__ == "__main__":
    main()
