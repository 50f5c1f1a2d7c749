"""The one factory of a tick's executors: a backend name of the registry
(`manta.runtime.backend.BACKENDS`) in, a `StepEngine` over the kernel that runs it out. Sim,
BatchSim (and through them the bridge and campaigns) build their engines here; the EKF's
kernels resolve their backend in the same registry (`manta.estimation.kernels`).

One copy: "c" is the tick's generated C runtime (`CEngine` over `c_step.CKernel`) where a C
compiler exists and it builds, else casadi's checked step (`StepKernel`, compiled where it can
be); "vm" is casadi's VM. N copies: "simd" is the vectorised batch kernel's C tick
(`CBatchEngine` over `batch_kernel.SimdKernel`), falling back (with a warning where it was
asked for by name) to "c", casadi's map compiled (`MapKernel`), which falls back to "vm"
without a compiler.
"""
from __future__ import annotations

import os
import warnings
from typing import TYPE_CHECKING, Callable

import numpy as np

from ..stepping.noise import noise_rates
from ..stepping.rules import StepEngine
from . import backend as backends
from . import batch_kernel, c_step
from .backend import Evaluator, checked_step, select
from .c_engine import CBatchEngine, CEngine
from .kernel import MapKernel, PlainStepKernel, StepKernel

if TYPE_CHECKING:  # pragma: no cover
    from ..trace.tick import Tick

__all__ = ["first_engine", "step_engine", "swap_in"]


def step_engine(tick: Tick, *, backend: str = "auto", who: str = "Sim",
                copies: int | None = None, seed: int = 0, noise: bool = True,
                nonfinite: str = "raise", threads: int | None = 1) -> StepEngine:
    """The engine of `tick` on `backend` (a name of `BACKENDS`; "auto" resolved), for one copy
    (`copies=None`) or N copies; `engine.backend` is the backend that runs it after the
    fallbacks. An unknown name is refused naming the known ones (`backend.resolve`)."""
    if copies is None:
        return _one_copy(tick, backends.resolve(backend, who=who), who=who, seed=seed,
                         noise=noise)
    name = backends.resolve(backend, who=who, batch=True)
    if name == "simd":
        kernel, why = (batch_kernel.build(tick, copies, threads) if backends.compiler()
                       else (None, "no C compiler"))
        if kernel is not None:
            return CBatchEngine(tick, kernel=kernel, who=who, copies=copies, seed=seed,
                                noise=noise, initial_outputs=_outputs_of(tick, copies),
                                nonfinite=nonfinite)
        if backend == "simd":
            warnings.warn(f"{who}: the vectorised kernel is unavailable ({why}); using "
                          f"casadi's map instead", RuntimeWarning, stacklevel=3)
        name = _fallback(name)
        if backends.compiler() is None:   # casadi's map, not compiled either
            name = _fallback(name)
    engine = StepEngine(tick, kernel=MapKernel(tick, copies, name), who=who, copies=copies,
                        seed=seed, noise=noise, initial_outputs=_outputs_of(tick, copies),
                        nonfinite=nonfinite)
    engine.backend = name
    return engine


def _one_copy(tick: Tick, name: str, *, who: str, seed: int, noise: bool) -> StepEngine:
    """One copy: the C runtime (one C call per step) on "c" where it builds, else the checked
    step on casadi (compiled on "c" where a compiler exists)."""
    if name == "c" and backends.compiler() is not None:
        ctick = c_step.build(tick, sigma=tick.noise.component_sigmas(), w_rate=noise_rates(tick))
        if ctick is not None:
            return CEngine(tick, kernel=c_step.CKernel(ctick, tick), who=who, seed=seed,
                           noise=noise, initial_outputs=_outputs_of(tick))
        name = _fallback(name)   # the C runtime did not build (compile_shared said why)
    engine = StepEngine(tick, kernel=StepKernel(select(checked_step(tick.step), name,
                                                       key=tick.graph_hash())),
                        who=who, seed=seed, noise=noise, initial_outputs=_outputs_of(tick))
    engine.backend = name
    return engine


def first_engine(tick: Tick, *, backend: str = "auto", who: str = "Sim", seed: int = 0,
                 noise: bool = True) -> tuple[StepEngine, c_step.PendingBuild | None]:
    """One copy's engine without waiting for a compiler: `step_engine`'s, except that on
    backend "auto" (not forced to "c" by $MANTA_BACKEND) with the tick's C runtime not yet
    cached it is casadi's VM engine, with the `c_step.PendingBuild` of the C runtime building
    in a detached process. `swap_in` moves the VM engine's state onto the C runtime once it
    is built: the two step bit for bit alike, so where the swap happens changes no number."""
    name = backends.resolve(backend, who=who)
    forced = os.environ.get("MANTA_BACKEND", "").strip()
    if backend != "auto" or name != "c" or forced:
        return _one_copy(tick, name, who=who, seed=seed, noise=noise), None
    got = c_step.start_build(tick, sigma=tick.noise.component_sigmas(), w_rate=noise_rates(tick))
    if isinstance(got, c_step.CTick):
        return CEngine(tick, kernel=c_step.CKernel(got, tick), who=who, seed=seed, noise=noise,
                       initial_outputs=_outputs_of(tick)), None
    engine = StepEngine(tick, kernel=PlainStepKernel(tick.step), who=who, seed=seed,
                        noise=noise, initial_outputs=_outputs_of(tick))
    engine.backend = "vm"
    return engine, got


def swap_in(engine: StepEngine, ctick: c_step.CTick) -> CEngine:
    """A `CEngine` of `ctick` that goes on where the one-copy `engine` is: over the same state,
    input, parameter, noise and output arrays (so the live views `sim.u`, `sim.y`,
    `sim.state_vector` a user holds stay live), with its tick counter, t0, seed, noise switch,
    applied inputs and fresh set."""
    tick, k = engine.tick, engine.kernel
    applied = k.u if k.u is not engine.u else k.u.copy()   # the C latches into its own array
    kernel = c_step.CKernel(ctick, tick, buffers={"x": k.x, "user": engine.u, "u": applied,
                                                  "w": k.w, "p": k.p, "held": engine.held})
    c = CEngine(tick, kernel=kernel, who=engine.who, seed=engine.seed,
                noise=engine.noise_enabled, initial_outputs=_outputs_of(tick))
    c.n, c.t0, c.fresh = engine.n, engine.t0, engine.fresh
    return c


def _fallback(name: str) -> str:
    """What the registry says runs in place of `name` where it cannot run."""
    fallback = backends.BACKENDS[name].fallback
    assert fallback is not None, name   # only compiling backends fall back
    return fallback


def _outputs_of(tick: Tick, copies: int | None = None) -> Callable[..., np.ndarray]:
    """outputs(t, x, u, w, p) of one copy, or of N copies as (N, ny): the initial outputs of a
    reset, evaluated on casadi's VM."""
    if copies is None:
        ev = Evaluator(tick.outputs)

        def outputs(t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray, p: np.ndarray
                    ) -> np.ndarray:
            for arg, value in zip(ev.args, (t, x, u, w, p)):
                arg[:] = value
            ev()
            return ev.res[0]
        return outputs
    evs = Evaluator(tick.outputs.map(copies))
    n = copies

    def outputs_of_copies(t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray,
                          p: np.ndarray) -> np.ndarray:
        for arg, value in zip(evs.args, (t, x, u, w, p)):
            arg.reshape(n, -1)[:] = value
        evs()
        return evs.res[0].reshape(n, -1)
    return outputs_of_copies
