"""EKF: an error-state extended Kalman filter built from a world's tick.

The mean is the tick's state vector; the covariance lives on its tangent space (an SO3 slot
contributes 3 dimensions, boxplus/boxminus from the manifolds). Predict runs the tick with the
noise at zero and propagates `P = A P A' + G Sigma G'` with the exact tangent-space Jacobians
(casadi AD); `Sigma` holds the active noise channels' per-tick variances, so only channels that
reach the state (random-walk bias drivers, process noise of actuators) enter Q. An update folds
in one measurement with the Joseph form (then transports the covariance to the moved mean,
`J_r(dx) P J_r(dx)'` on SO3 slots) and records the innovation and its NIS. Both are
single casadi Functions, compiled to C when a compiler exists.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Mapping

import casadi as ca
import numpy as np

from ..runtime.backend import Evaluator, compile_shared, generate_c
from ..stepping.noise import NoiseDriver
from ..stepping.rates import due
from ..trace.layout import UnknownNameError
from ..stepping.rules import Runtime
from . import measurement as meas
from . import tangent as tg

if TYPE_CHECKING:
    from ..trace.layout import Layout
    from ..trace.tick import Tick
    from ..world import World


@dataclass(slots=True)
class Innovation:
    """One folded-in measurement: residual `z - h(x)`, its covariance S, and the NIS
    `residual' S^-1 residual` (chi-square with `dof` degrees of freedom when consistent)."""

    name: str
    t: float
    residual: np.ndarray
    S: np.ndarray
    nis: float

    @property
    def dof(self) -> int:
        return int(self.residual.size)


class EKF:
    """Error-state EKF on `world`'s tick at step `dt` (s).

    `EKF(world, dt, P0=...)`: the mean starts at `world.initial_state()`; `P0` (tangent space)
    is None (identity), a scalar, variances, an (n, n) matrix or a dict by state slot name.
    `ekf.predict(inputs)` advances one tick; `ekf.update("quad.gps.position", z)` folds in an
    Output (R from its part's Noise declaration) and `ekf.update(h, z, R=...)` a traced function;
    `ekf.step(inputs, outputs)` does predict and then every output that is due now, gated by
    the same rate rules as `Sim`. `backend="c"` compiles predict and update (the VM without a
    compiler). `fused=True` makes `step` one kernel per set of due outputs (predict and the
    updates in sequence, the same arithmetic): fewer calls, a longer first build.
    """

    def __init__(self, world: World, dt: float, *, P0: Any = None, backend: str = "c",
                 integrator: str = "rk4", fused: bool = False) -> None:
        self.world = world
        self.tick = tick = world.compile(dt, integrator=integrator)
        self.dt, self.backend = tick.dt, backend
        self.layout = tg.tangent_layout(tick.state, what="EKF tangent space")
        self._sym = tg.symbols(tick)
        self._predict_raw = _predict_function(tick, self._sym)
        self._predict = Evaluator(_select(self._predict_raw, backend))
        self.fused = bool(fused)
        self._raw_updates: dict[str, ca.Function] = {}
        self._fused: dict[tuple[str, ...], tuple[Evaluator, list]] = {}
        self._updates: dict[Any, tuple[Evaluator, int, str]] = {}
        self._R_override: dict[str, np.ndarray] = {}
        self._loaded_R: dict[int, np.ndarray | None] = {}
        self._out_rate = {s.name: s.rate for s in tick.output.slots}
        # The step rules (inputs, latching, start values) are the runtime's, on the filter's
        # own buffers; those are bound as every kernel's arguments (no copies in a step).
        self._buffers = _Buffers(tick)
        # (the filter evaluates its own kernels: the runtime only reads and writes these
        # buffers by its rules, it never calls or commits them)
        self.runtime = Runtime(tick, kernel=self._buffers,  # type: ignore[arg-type]
                               who="EKF", noise=False)
        n = self.layout.size
        self._t, self._x, self._u, self._params = (self._buffers.t, self._buffers.x,
                                                   self._buffers.u, self._buffers.p)
        self._P = np.zeros((n, n))
        self._bind(self._predict)
        self._P0 = meas.tangent_covariance(self.layout, P0)
        self.reset()

    def _bind(self, ev: Evaluator) -> None:
        """Share t, x, u, p and P with a kernel's first five argument buffers."""
        for i, arr in enumerate((self._t, self._x, self._u, self._params, self._P)):
            ev.bind_arg(i, arr)

    # -- state ----------------------------------------------------------------------------
    def reset(self, state: Mapping[str, Any] | None = None, *, P0: Any = None) -> None:
        """Back to tick 0: the mean from the world's initial state updated by `state` (state
        slots and inputs by name), the covariance from `P0` (see the class docstring; None:
        the one the filter was built with)."""
        P = self._P0 if P0 is None else meas.tangent_covariance(self.layout, P0)
        self.runtime.reset(state)
        self._P[:] = P
        self.innovations: dict[str, Innovation] = {}
        self.innovation: Innovation | None = None

    @property
    def n(self) -> int:
        """Ticks since reset."""
        return self.runtime.n

    @property
    def t(self) -> float:
        return self.runtime.t

    @property
    def state(self) -> dict[str, np.ndarray]:
        """The mean, a dict by state slot name (like `sim.state`)."""
        return self.tick.state.unpack(self._x)

    @property
    def covariance(self) -> np.ndarray:
        """The tangent-space covariance (a copy); `ekf.layout[name].index` slices its blocks."""
        return self._P.copy()

    @property
    def nis(self) -> float | None:
        """NIS of the last update (None before the first)."""
        return None if self.innovation is None else self.innovation.nis

    def error(self, truth: Mapping[str, Any]) -> np.ndarray:
        """`truth [-] mean` on the tangent space (truth: a state dict, e.g. `sim.state`)."""
        x = self.tick.state.pack(truth, base=self._x)
        return tg.boxminus(self.tick.state, x, self._x)

    def nees(self, truth: Mapping[str, Any]) -> float:
        """Normalised estimation error squared of `truth` (chi-square, n dof, if consistent)."""
        e = self.error(truth)
        return float(e @ np.linalg.solve(self._P, e))

    # -- predict --------------------------------------------------------------------------
    def predict(self, inputs: Mapping[str, Any] | None = None) -> None:
        """One tick: the mean through the noise-free step, P through A and Q. `inputs` merge
        into the persistent inputs (as in `Sim.step`); rated inputs latch as in `Sim`."""
        rt = self.runtime
        if inputs:
            rt.set_inputs(inputs)
        rt.begin()
        ev = self._predict
        ev()
        if not math.isfinite(ev.res[2][0]):
            raise FloatingPointError(f"EKF.predict: the mean or covariance became non-finite at "
                                     f"t={self.t:.6g} s; check the inputs {self._u} and P0.")
        self._x[:] = ev.res[0]
        self._P[:] = ev.res[1]
        rt.count_tick()

    # -- update ---------------------------------------------------------------------------
    def update(self, h: str | Callable, z: Any, *, R: Any = None) -> Innovation:
        """Fold in measurement `z` of `h`: an Output name (R from its sensor's Noise
        declaration unless given) or a function of the state traced like a part (`h(view)`
        with `view[slot name]` casadi nodes; R required). Returns the Innovation."""
        got = self._updates.get(h)
        ev, m, name = got if got is not None else self._update_evaluator(h)
        z = _checked_z(z, m, who=f"EKF.update({name})")
        explicit = R is not None
        if explicit:
            R = meas.check_R(R, m, who=f"EKF.update({name})")
        else:  # the filter's own copy (set_R or the Noise declaration)
            R = self._R_override.get(name) if isinstance(h, str) else None
            if R is None:
                R = self._R_for(h, m, f"EKF.update({name})")
        self._t[0] = self.n * self.dt
        ev.args[5][:] = z
        # the owned R rarely changes: load it only when it does; a caller's R every time
        if explicit or self._loaded_R.get(id(ev)) is not R:
            ev.args[6][:] = R.T if m > 1 else R.reshape(-1)
            self._loaded_R[id(ev)] = None if explicit else R
        ev()
        if not math.isfinite(ev.res[4][0]):
            raise FloatingPointError(f"EKF.update({name}): the update became non-finite at "
                                     f"t={self.t:.6g} s (a non-finite measurement {z}?)")
        self._x[:] = ev.res[0]
        self._P[:] = ev.res[1]
        S = ev.res[3].T.copy() if m > 1 else ev.res[3].reshape(1, 1).copy()
        inn = Innovation(name, self.t, ev.res[2].copy(), S, float(ev.res[4][0]))
        self.innovation = inn
        self.innovations[name] = inn
        return inn

    def set_R(self, name: str, R: Any) -> None:
        """Use `R` for Output `name` wherever it is folded in without an explicit R."""
        m = self.tick.output[name].size
        self._R_override[name] = meas.check_R(R, m, who=f"EKF.set_R({name!r})").copy()
        self._fused.clear()  # fused kernels hold their R: rebuild (cheap: the VM/C cache)

    def _R_for(self, h: Any, m: int, who: str) -> np.ndarray:
        if not isinstance(h, str):
            raise ValueError(f"{who}: a measurement function has no Noise declaration to take R "
                             f"from; pass R=... (a {m}x{m} covariance).")
        if h not in self._R_override:
            self._R_override[h] = meas.check_R(meas.noise_R(self.world, self.tick, h), m, who=who)
        return self._R_override[h]

    def _update_evaluator(self, h: Any) -> tuple[Evaluator, int, str]:
        got = self._updates.get(h)
        if got is None:
            fn, m = self._raw_update(h)
            ev = Evaluator(_select(fn, self.backend))
            self._bind(ev)
            got = (ev, m, h if isinstance(h, str) else meas._name(h))
            self._updates[h] = got
        return got

    def _raw_update(self, h: Any) -> tuple[ca.Function, int]:
        """The (uncompiled) update function of `h` and its measurement size."""
        if isinstance(h, str) and h in self._raw_updates:
            fn = self._raw_updates[h]
            return fn, fn.size1_in(5)
        s = self._sym
        if isinstance(h, str):
            if h not in self.tick.output:
                raise UnknownNameError(f"EKF.update: {self.tick.output.describe_unknown(h)}")
            y = meas.output_expr(self.tick, h, s)
        elif callable(h):
            y = meas.traced_expr(self.tick, h, s)
        else:
            raise TypeError(f"EKF.update: h must be an Output name or a function of the "
                            f"state, got {h!r}")
        fn = _update_function(self.tick, s, y)
        if isinstance(h, str):
            self._raw_updates[h] = fn
        return fn, y.numel()

    # -- the loop ---------------------------------------------------------------------------
    def step(self, inputs: Mapping[str, Any] | None, outputs: Mapping[str, Any]
             ) -> dict[str, Innovation]:
        """Predict with `inputs`, then fold in every output of `outputs` (the dict `Sim.step`
        returns) that is due at the new tick: a rated output once per window, exactly as `Sim`
        publishes it; held values in between are skipped. Returns the innovations by name."""
        n1, dt, rates = self.n + 1, self.dt, self._out_rate
        names = []
        for name in outputs:
            if name not in rates:
                raise UnknownNameError(f"EKF.step: {self.tick.output.describe_unknown(name)}")
            rate = rates[name]
            if rate is None or due(n1, dt, rate):
                names.append(name)
        if self.fused:
            return self._fused_step(inputs, outputs, tuple(names))
        # Check every due measurement before anything changes: a bad one refuses the whole step.
        zs = {}
        for name in names:
            got = self._updates.get(name)
            _, m, _ = got if got is not None else self._update_evaluator(name)
            zs[name] = _checked_z(outputs[name], m, who=f"EKF.step({name})")
        self.predict(inputs)
        return {name: self.update(name, zs[name]) for name in names}

    def _fused_step(self, inputs: Mapping[str, Any] | None, outputs: Mapping[str, Any],
                    names: tuple[str, ...]) -> dict[str, Innovation]:
        rt = self.runtime
        if inputs:
            rt.set_inputs(inputs)
        got = self._fused.get(names)
        ev, slots = got if got is not None else self._build_fused(names)
        zs = [(zi, _checked_z(outputs[name], m, who=f"EKF.step({name})"))
              for name, m, zi, R in slots]
        for zi, z in zs:   # all checked before any is loaded
            ev.args[zi][:] = z
        rt.begin()
        ev()
        if not math.isfinite(ev.res[2][0]):
            raise FloatingPointError(f"EKF.step: the mean or covariance became non-finite at "
                                     f"t={self.t:.6g} s; check the inputs {self._u}, P0 and the "
                                     f"measurements {list(names)}.")
        self._x[:] = ev.res[0]
        self._P[:] = ev.res[1]
        rt.count_tick()
        out, t = {}, self.t
        for k, (name, m, _, _) in enumerate(slots):
            S = ev.res[4 + 3 * k]
            inn = Innovation(name, t, ev.res[3 + 3 * k].copy(),
                             S.T.copy() if m > 1 else S.reshape(1, 1).copy(),
                             float(ev.res[5 + 3 * k][0]))
            out[name] = self.innovations[name] = self.innovation = inn
        return out

    def _build_fused(self, names: tuple[str, ...]) -> tuple[Evaluator, list]:
        """One kernel: predict, then the updates of `names` in order, at t + dt."""
        s = self._sym
        P = ca.SX.sym("P", self.layout.size, self.layout.size)
        args = [s["t"], s["x"], s["u"], s["p"], P]
        x1, P1, _ = self._predict_raw(*args)
        outs, slots = [], []
        for i, name in enumerate(names):
            fn_u, m = self._raw_update(name)
            R = self._R_override.get(name)
            if R is None:
                R = self._R_for(name, m, f"EKF.step({name})")
            z, Rs = ca.SX.sym(f"z{i}", m), ca.SX.sym(f"R{i}", m, m)
            x1, P1, nu, S, nis = fn_u(s["t"] + self.dt, x1, s["u"], s["p"], P1, z, Rs)
            args += [z, Rs]
            outs += [nu, S, nis]
            slots.append((name, m, 5 + 2 * i, R))
        check = ca.sum1(x1) + ca.sum1(ca.sum2(P1))
        fn = ca.Function("ekf_step", args, [ca.densify(v) for v in (x1, P1, check, *outs)],
                         {"cse": True})
        ev = Evaluator(_select(fn, self.backend))
        self._bind(ev)
        for name, m, zi, R in slots:
            ev.args[zi + 1][:] = R.T if m > 1 else R.reshape(-1)
        self._fused[names] = (ev, slots)
        return ev, slots


def _select(fn: ca.Function, backend: str) -> ca.Function:
    """The VM or generated C. The EKF's straight-line kernels build at -O1: half gcc's -O2
    time (seconds for a quadrotor) for the same speed."""
    if backend == "vm":
        return fn
    if backend != "c":
        raise ValueError(f"EKF: unknown backend {backend!r}; choose 'c' (generated C, falls back "
                         f"to the VM without a compiler) or 'vm' (casadi's virtual machine)")
    so = compile_shared(generate_c(fn, fn.name()), fn.name(), flags=("-O1",))
    return fn if so is None else ca.external(fn.name(), str(so))


class _Buffers:
    """The filter's t, x, u (applied), w, p arrays, the runtime's `Kernel` buffers: the
    predict and update kernels are bound to them and evaluated by the EKF itself."""

    def __init__(self, tick: Tick) -> None:
        self.t = np.zeros(1)
        self.x = tick.state.defaults()
        self.u = tick.inputs.defaults()
        self.w = np.zeros(tick.noise.size)
        self.p = tick.params.defaults()


def _predict_function(tick: Tick, s: dict[str, Any]) -> ca.Function:
    """predict(t, x, u, p, P) -> (x_next, P_next, finite check)."""
    n = tick.state.tangent_size
    f0, A, _, G, _ = tg.step_jacobians(tick, s)
    P = ca.SX.sym("P", n, n)
    sigma2 = NoiseDriver.sigmas(tick.noise) ** 2
    Pn = ca.mtimes([A, P, A.T])
    if tick.noise.size:
        Gs = G * ca.repmat(ca.DM(np.sqrt(sigma2)).T, n, 1)
        Pn = Pn + ca.mtimes(Gs, Gs.T)
    Pn = (Pn + Pn.T) / 2
    check = ca.sum1(f0) + ca.sum1(ca.sum2(Pn))
    # dense outputs: Evaluator binds dense buffers (a sparse output would write only its nnz)
    return ca.Function("ekf_predict", [s["t"], s["x"], s["u"], s["p"], P],
                       [ca.densify(v) for v in (f0, Pn, check)],
                       ["t", "x", "u", "p", "P"], ["x_next", "P_next", "check"], {"cse": True})


def _update_function(tick: Tick, s: dict[str, Any], y: Any) -> ca.Function:
    """update(t, x, u, p, P, z, R) -> (x+, P+, residual, S, NIS), Joseph form."""
    n, m = tick.state.tangent_size, y.numel()
    H = tg.output_jacobian(tick, s, y)
    P = ca.SX.sym("P", n, n)
    z, R = ca.SX.sym("z", m), ca.SX.sym("R", m, m)
    nu = z - y
    S = ca.mtimes([H, P, H.T]) + R
    S = (S + S.T) / 2
    PHt = ca.mtimes(P, H.T)
    K = ca.solve(S, PHt.T).T
    dx = ca.mtimes(K, nu)
    IKH = ca.DM.eye(n) - ca.mtimes(K, H)
    Pn = ca.mtimes([IKH, P, IKH.T]) + ca.mtimes([K, R, K.T])
    J = _reset_jacobian(tick.state, dx)
    if J is not None:
        Pn = ca.mtimes([J, Pn, J.T])
    Pn = (Pn + Pn.T) / 2
    nis = ca.dot(nu, ca.solve(S, nu))
    x_new = _plus_exact(tick.state, s["x"], dx)
    return ca.Function("ekf_update", [s["t"], s["x"], s["u"], s["p"], P, z, R],
                       [ca.densify(v) for v in (x_new, Pn, nu, S, nis)],
                       ["t", "x", "u", "p", "P", "z", "R"],
                       ["x_new", "P_new", "residual", "S", "nis"], {"cse": True})


def _reset_jacobian(layout: Layout, dx: Any) -> Any:
    """The covariance transport of moving the mean by dx: on an SO3 slot the error about the
    new mean is J_r(dx) times the old one, J_r ~ I - [dx]x / 2 (None when no slot is SO3)."""
    n = layout.tangent_size
    J, off, any_so3 = ca.SX.eye(n), 0, False
    for sl in layout.slots:
        if sl.manifold.is_rotation:
            a = dx[off:off + 3] / 2
            J[off:off + 3, off:off + 3] = ca.SX.eye(3) - ca.skew(a)
            any_so3 = True
        off += sl.tangent_size
    return J if any_so3 else None


def _plus_exact(layout: Layout, x: Any, d: Any) -> Any:
    """Symbolic `x [+] d` with the manifolds' exact boxplus (values only, never differentiated)."""
    parts, off = [], 0
    for sl in layout.slots:
        xs, ds = x[sl.offset:sl.offset + sl.size], d[off:off + sl.tangent_size]
        off += sl.tangent_size
        if sl.manifold.is_rotation:
            parts.append(sl.manifold.normalize(sl.manifold.boxplus(xs, ds)))
        else:
            parts.append(xs + ds)
    return ca.vertcat(*parts)


def _checked_z(z: Any, m: int, *, who: str) -> np.ndarray:
    """z as m finite floats: the fast path for a float64 (m,) array still checks finiteness;
    anything else (lists, other shapes or dtypes, complex numbers) goes through check_z."""
    if type(z) is np.ndarray and z.dtype == np.float64 and z.shape == (m,):
        if not np.isfinite(z).all():
            raise ValueError(f"{who}: the measurement must be finite, got {z}.")
        return z
    if np.iscomplexobj(z):
        raise ValueError(f"{who}: the measurement must be real, got {z!r}.")
    return meas.check_z(z, m, who=who)
