"""EKF: an error-state extended Kalman filter built from a world's tick.

The mean is the tick's state vector; the covariance lives on its tangent space (an SO3 slot
contributes 3 dimensions, boxplus/boxminus from the manifolds). Predict runs the tick with the
noise at zero and propagates `P = A P A' + G Sigma G'` with the exact tangent-space Jacobians
(casadi AD); `Sigma` holds the active noise channels' per-tick variances, so only channels that
reach the state (random-walk bias drivers, process noise of actuators) enter Q. An update folds
in one measurement with the Joseph form (then transports the covariance to the moved mean,
`J_r(dx) P J_r(dx)'` on SO3 slots) and records the innovation and its NIS. Both are
single casadi Functions, compiled to C when a compiler exists; each is then one C call
(calls.py: the measurement checked and loaded, the kernel run and its result committed, the
innovation copied out), so the Python around a kernel is a few attribute reads.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Mapping

import casadi as ca
import numpy as np

from ..runtime.backend import Evaluator
from ..stepping.noise import NoiseDriver
from ..stepping.rates import due
from ..trace.layout import UnknownNameError
from ..runtime.kernel import Buffers
from ..stepping.rules import StepEngine
from . import measurement as meas
from .calls import Group, KernelCall, Outcome, kernel_call
from .kernels import Commit, kernel_library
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
        self.fused = bool(fused)
        self._raw_updates: dict[str, ca.Function] = {}
        # the fused kernels by the names they fold in (`slots`: (name, size) of each)
        self._fused: dict[tuple[str, ...], _Kernel] = {}
        # the update kernels by h (an Output name or a function)
        self._updates: dict[Any, _Kernel] = {}
        self._R_override: dict[str, np.ndarray] = {}
        self._out_rate = {s.name: s.rate for s in tick.output.slots}
        # The step rules (inputs, latching, start values) are the runtime's, on the filter's
        # own buffers; those are bound as every kernel's arguments (no copies in a step).
        # (the filter evaluates its own kernels: the engine only reads and writes these
        # buffers by its rules, it never calls or commits them)
        self._buffers = Buffers(tick, who="EKF")
        self.runtime = StepEngine(tick, kernel=self._buffers, who="EKF", noise=False)
        n = self.layout.size
        self._t, self._x, self._u, self._params = (self._buffers.t, self._buffers.x,
                                                   self._buffers.u, self._buffers.p)
        self._P = np.zeros((n, n))
        # rated inputs latch at each predict (the runtime's schedule); without any, the
        # runtime's inputs are the kernels' own buffer
        self._latches = bool(self.runtime.schedule.rated_inputs)
        # the predict call also writes dicts of scalar float inputs (the hot path of a loop)
        self._predict = self._kernel(self._predict_raw, _PREDICT, inputs=self.runtime.u)
        self._P0 = meas.tangent_covariance(self.layout, P0)
        self.reset()

    def _kernel(self, fn: ca.Function, commit: Commit, *, z_args: tuple[int, ...] = (),
                groups: tuple[Group, ...] = (), inputs: np.ndarray | None = None) -> _Kernel:
        """`fn` compiled (or the VM) with t, x, u, p and P shared as its first five argument
        buffers, and its one call (calls.py); with `inputs` (the runtime's user inputs) the
        call's `set_inputs` writes them."""
        library = kernel_library(fn, self.backend, commit)
        ev = Evaluator(fn if library is None else ca.external(fn.name(), str(library)))
        for i, arr in enumerate((self._t, self._x, self._u, self._params, self._P)):
            ev.bind_arg(i, arr)
        scalars = None if inputs is None else {
            s.name: s.offset for s in self.tick.inputs.slots if s.size == 1}
        return _Kernel(ev, library is not None,
                       kernel_call(ev, fn, library, commit=commit, z_args=z_args, groups=groups,
                                   inputs=inputs, scalar_inputs=scalars))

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
        if inputs and not self._predict.set_inputs(inputs):   # not scalar floats: the rule's
            rt.set_inputs(inputs)
        if self._latches:
            rt.schedule.latch(rt.n, rt.u, self._u)
        if self._predict.call(rt.t0 + rt.n * self.dt, ()) is False:   # refused: nothing changed
            raise FloatingPointError(f"EKF.predict: the mean or covariance became non-finite at "
                                     f"t={self.t:.6g} s; check the inputs {self._u} and P0.")
        rt.count_tick()

    # -- update ---------------------------------------------------------------------------
    def update(self, h: str | Callable, z: Any, *, R: Any = None) -> Innovation:
        """Fold in measurement `z` of `h`: an Output name (R from its sensor's Noise
        declaration unless given) or a function of the state traced like a part (`h(view)`
        with `view[slot name]` casadi nodes; R required). Returns the Innovation."""
        k = self._updates.get(h)
        if k is None:
            k = self._update_kernel(h)
        if R is not None or not k.owned_R:
            self._load_R(k, h, R)
        t = self.runtime.t
        got = k.call(t, (z,))
        if got is None:   # not a float64 (m,) array: checked and converted, then folded in
            z = _measurement(z, k.m, who=f"EKF.update({k.name})")
            got = k.call(t, (z,))
        if got is False or got is None:   # refused, nothing changed
            _measurement(z, k.m, who=f"EKF.update({k.name})")   # a non-finite z: its ValueError
            raise FloatingPointError(f"EKF.update({k.name}): the update became non-finite at "
                                     f"t={self.t:.6g} s (a non-finite measurement {z}?)")
        (residual, S, nis), = got
        inn = self.innovation = self.innovations[k.name] = Innovation(k.name, t, residual, S, nis)
        return inn

    def _load_R(self, k: _Kernel, h: Any, R: Any) -> None:
        """Load the update kernel `k`'s R: a caller's `R`, or (None) the filter's own (set_R
        or the Noise declaration), which then stays loaded until set_R or an explicit R."""
        who, explicit = f"EKF.update({k.name})", R is not None
        if explicit:
            R = meas.check_R(R, k.m, who=who)
        else:
            R = self._R_override.get(h) if isinstance(h, str) else None
            if R is None:
                R = self._R_for(h, k.m, who)
        k.ev.args[6][:] = R.T if k.m > 1 else R.reshape(-1)
        k.owned_R = not explicit

    def set_R(self, name: str, R: Any) -> None:
        """Use `R` for Output `name` wherever it is folded in without an explicit R."""
        m = self.tick.output[name].size
        self._R_override[name] = meas.check_R(R, m, who=f"EKF.set_R({name!r})").copy()
        for k in self._updates.values():   # loaded again at their next update
            if k.name == name:
                k.owned_R = False
        self._fused.clear()  # fused kernels hold their R: rebuild (cheap: the VM/C cache)

    def _R_for(self, h: Any, m: int, who: str) -> np.ndarray:
        if not isinstance(h, str):
            raise ValueError(f"{who}: a measurement function has no Noise declaration to take R "
                             f"from; pass R=... (a {m}x{m} covariance).")
        if h not in self._R_override:
            self._R_override[h] = meas.check_R(meas.noise_R(self.world, self.tick, h), m, who=who)
        return self._R_override[h]

    def _update_kernel(self, h: Any) -> _Kernel:
        k = self._updates.get(h)
        if k is None:
            fn, m = self._raw_update(h)
            k = self._kernel(fn, _UPDATE, z_args=(5,), groups=((2, 3, 4),))
            k.m, k.name = m, h if isinstance(h, str) else meas.function_name(h)
            self._updates[h] = k
        return k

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
        n1, rates, names = self.runtime.n + 1, self._out_rate, []
        for name in outputs:
            rate = rates.get(name, _UNKNOWN)
            if rate is None:
                names.append(name)
            elif rate is _UNKNOWN:
                raise UnknownNameError(f"EKF.step: {self.tick.output.describe_unknown(name)}")
            elif due(n1, self.dt, rate):
                names.append(name)
        if self.fused:
            return self._fused_step(inputs, outputs, tuple(names))
        # Check every due measurement before anything changes: a bad one refuses the whole step.
        zs = {}
        for name in names:
            k = self._updates.get(name)
            m = (k if k is not None else self._update_kernel(name)).m
            zs[name] = _measurement(outputs[name], m, who=f"EKF.step({name})")
        self.predict(inputs)
        return {name: self.update(name, zs[name]) for name in names}

    def _fused_step(self, inputs: Mapping[str, Any] | None, outputs: Mapping[str, Any],
                    names: tuple[str, ...]) -> dict[str, Innovation]:
        rt = self.runtime
        if inputs and not self._predict.set_inputs(inputs):
            rt.set_inputs(inputs)
        k = self._fused.get(names)
        if k is None:
            k = self._build_fused(names)
        if self._latches:
            rt.schedule.latch(rt.n, rt.u, self._u)
        t = rt.t0 + rt.n * self.dt
        got = k.call(t, tuple(map(outputs.__getitem__, names)))
        if got is None:   # some are not float64 (m,) arrays: all checked and converted first
            got = k.call(t, tuple([_measurement(outputs[name], m, who=f"EKF.step({name})")
                                        for name, m in k.slots]))
        if got is False or got is None:
            # refused, nothing changed: a non-finite fix (which the check catches) or divergence
            for name, m in k.slots:
                _measurement(outputs[name], m, who=f"EKF.step({name})")
            raise FloatingPointError(f"EKF.step: the mean or covariance became non-finite at "
                                     f"t={self.t:.6g} s; check the inputs {self._u}, P0 and the "
                                     f"measurements {list(names)}.")
        rt.count_tick()
        out, t = {}, self.t
        for name, (residual, S, nis) in zip(names, got):
            out[name] = self.innovations[name] = self.innovation = Innovation(
                name, t, residual, S, nis)
        return out

    def _build_fused(self, names: tuple[str, ...]) -> _Kernel:
        """One kernel: predict, then the updates of `names` in order, at t + dt."""
        s = self._sym
        P = ca.SX.sym("P", self.layout.size, self.layout.size)
        args = [s["t"], s["x"], s["u"], s["p"], P]
        x1, P1, _ = self._predict_raw(*args)
        outs, slots, Rs_loaded = [], [], []
        for i, name in enumerate(names):
            fn_u, m = self._raw_update(name)
            R = self._R_override.get(name)
            if R is None:
                R = self._R_for(name, m, f"EKF.step({name})")
            z, Rs = ca.SX.sym(f"z{i}", m), ca.SX.sym(f"R{i}", m, m)
            x1, P1, nu, S, nis = fn_u(s["t"] + self.dt, x1, s["u"], s["p"], P1, z, Rs)
            args += [z, Rs]
            outs += [nu, S, nis]
            slots.append((name, m))
            Rs_loaded.append(R.T if m > 1 else R.reshape(-1))
        check = ca.sum1(x1) + ca.sum1(ca.sum2(P1))
        fn = ca.Function("ekf_step", args, [ca.densify(v) for v in (x1, P1, check, *outs)],
                         {"cse": True})
        k = self._kernel(fn, _PREDICT, z_args=tuple(5 + 2 * i for i in range(len(names))),
                         groups=tuple((3 + 3 * i, 4 + 3 * i, 5 + 3 * i)
                                      for i in range(len(names))))
        for i, R in enumerate(Rs_loaded):
            k.ev.args[6 + 2 * i][:] = R
        k.slots = slots
        self._fused[names] = k
        return k


# What the compiled kernels commit (kernels.py): predict and the fused step write (x_next,
# P_next) over (x, P) when their sum check is finite, an update when its NIS is.
_PREDICT = Commit(writes=((0, 1), (1, 4)), check=2)
_UPDATE = Commit(writes=((0, 1), (1, 4)), check=4)


class _Kernel:
    """One kernel of the filter: its Evaluator `ev` (the bound buffers), whether it commits x
    and P itself (`commits`: compiled), its `call(t, zs)` and `set_inputs(d)` (calls.py, the
    bound methods: one lookup less per step). An update's also has its
    measurement size `m`, its `name` and whether the filter's own R is loaded (`owned_R`);
    a fused step's the (name, size) of each update (`slots`)."""

    __slots__ = ("ev", "commits", "call", "set_inputs", "m", "name", "owned_R", "slots")

    def __init__(self, ev: Evaluator, commits: bool, call: KernelCall) -> None:
        self.ev, self.commits = ev, commits
        self.call: Callable[[float, tuple[Any, ...]], Outcome] = call.call
        self.set_inputs: Callable[[Any], bool] = call.set_inputs
        self.m, self.name, self.owned_R = 0, "", False
        self.slots: list[tuple[str, int]] = []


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
    Pn = _symmetric(Pn)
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
    S = _symmetric(ca.mtimes([H, P, H.T]) + R)
    PHt = ca.mtimes(P, H.T)
    K = ca.solve(S, PHt.T).T
    dx = ca.mtimes(K, nu)
    IKH = ca.DM.eye(n) - ca.mtimes(K, H)
    Pn = _symmetric(ca.mtimes([IKH, P, IKH.T]) + ca.mtimes([K, R, K.T]))
    J = _reset_jacobian(tick.state, dx)
    if J is not None:
        Pn = _symmetric(ca.mtimes([J, Pn, J.T]))
    nis = ca.dot(nu, ca.solve(S, nu))
    x_new = _plus_exact(tick.state, s["x"], dx)
    return ca.Function("ekf_update", [s["t"], s["x"], s["u"], s["p"], P, z, R],
                       [ca.densify(v) for v in (x_new, Pn, nu, S, nis)],
                       ["t", "x", "u", "p", "P", "z", "R"],
                       ["x_new", "P_new", "residual", "S", "nis"], {"cse": True})


def _symmetric(M: Any) -> Any:
    """M's upper triangle mirrored into the lower: exactly symmetric, and the lower triangle's
    arithmetic (half of a sandwich product A P A') drops out of the generated kernel."""
    return ca.triu(M) + ca.triu(M, False).T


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


_F64 = np.dtype(np.float64)
_UNKNOWN = object()   # `step`: an output name the tick does not have


def _measurement(z: Any, m: int, *, who: str) -> np.ndarray:
    """z as m finite numbers in a C-contiguous float64 (m,) array (a kernel call's input), or
    `_checked_z`'s errors (also for a float32 or int array, which check_z passes as it is)."""
    z = np.ascontiguousarray(_checked_z(z, m, who=who), dtype=np.float64)
    return _checked_z(z, m, who=who)   # float64 now: its finiteness check


def _checked_z(z: Any, m: int, *, who: str) -> np.ndarray:
    """z as m finite floats: the fast path for a float64 (m,) array still checks finiteness;
    anything else (lists, other shapes or dtypes, complex numbers) goes through check_z."""
    if type(z) is np.ndarray and z.dtype is _F64 and z.shape == (m,):
        if not all(map(math.isfinite, z.tolist())):   # 6x np.isfinite(z).all() for a fix
            raise ValueError(f"{who}: the measurement must be finite, got {z}.")
        return z
    if np.iscomplexobj(z):
        raise ValueError(f"{who}: the measurement must be real, got {z!r}.")
    return meas.check_z(z, m, who=who)
