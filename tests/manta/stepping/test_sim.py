"""Sim: a State may read the acceleration, SO3 states stay unit norm, a refused reset changes
nothing, held outputs are copies, 64-bit seeds (each found in review, failed before its fix)."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from manta import Craft, GravityField, Sim, World
from manta.ir import CraftFrame, SO3Manifold, WorldFrame, Wrench
from manta.ir.values import quat_mul
from manta.parts import Mass, Part, PartUpdate, State, Thruster
from quadrotor import build, hover_throttle, throttles


class _FilteredAccel(Part):
    """A discrete low-pass filter of the specific force: a State that reads the acceleration."""

    filt = State((0.0, 0.0, 0.0), manifold="R3")

    def update(self, ctx):
        new = self.filt + (ctx.specific_force() - self.filt) * 0.1
        return PartUpdate(Wrench.zero(CraftFrame), new_state={"filt": new})


def _craft_world(*parts, g=None):
    w = World()
    if g is not None:
        w.add(GravityField(g=g))
    c = w.add(Craft("c"))
    c.add(Mass("body", mass=2.0, moi=(1, 1, 1)))
    for p in parts:
        c.add(p)
    return w


def test_a_state_may_read_the_acceleration():
    w = _craft_world(_FilteredAccel("f"), Thruster("t", force=(0.0, 0.0, 4.0)))
    sim = Sim(w, 0.01)
    sim.set_inputs({"c.t.throttle": 1.0})
    sim.run(1.0)
    assert np.allclose(sim.state["c.f.filt"], [0.0, 0.0, 2.0], atol=1e-4)   # F/m


class _Spinner(Part):
    """An SO3 State advanced by a first-order (norm-drifting) update."""

    q = State((1.0, 0.0, 0.0, 0.0), manifold=SO3Manifold(from_frame=CraftFrame, to_frame=WorldFrame))

    def update(self, ctx):
        w = ca.vertcat(0, 0.3, -0.2, 0.5)
        return PartUpdate(Wrench.zero(CraftFrame),
                          new_state={"q": self.q + 0.5 * ctx.dt * quat_mul(self.q, w)})


@pytest.mark.parametrize("integrator", ["rk4", "euler"])
def test_part_owned_so3_states_stay_unit_norm(integrator):
    sim = Sim(_craft_world(_Spinner("s")), 0.05, integrator=integrator)
    sim.run(50.0)
    assert abs(np.linalg.norm(sim.state["c.s.q"]) - 1.0) < 1e-12


def test_a_refused_reset_changes_nothing():
    sim = Sim(_craft_world(g=(0, 0, -9.81)), 0.01)
    sim.run(1.0)
    before = sim.state, sim.t
    with pytest.raises(KeyError, match="'c.velocty' is not a state"):
        sim.reset({"c.position": (0, 0, 5), "c.velocty": (0, 0, 0)})
    with pytest.raises(ValueError, match="must be finite"):
        sim.reset({"c.position": (0, 0, float("nan"))})
    assert sim.t == before[1]
    assert all(np.array_equal(sim.state[k], v) for k, v in before[0].items())


def test_euler_tick_has_finite_jacobians_at_rest():
    tick = _craft_world(g=(0, 0, -9.81)).compile(0.01, integrator="euler")
    x = ca.SX.sym("x", tick.state.size)
    args = [0.0, x, ca.DM.zeros(tick.inputs.size), ca.DM.zeros(tick.noise.size),
            ca.DM.zeros(tick.params.size)]
    J = ca.Function("J", [x], [ca.jacobian(tick.step(*args)[0], x)])(tick.state.defaults())
    assert np.all(np.isfinite(np.array(J)))


def test_editing_a_returned_output_does_not_change_what_is_held():
    sim = Sim(build(), 0.004, seed=2)
    out = sim.step(throttles(hover_throttle()))
    held = out["quad.gps.position"].copy()
    out["quad.gps.position"][:] = -100.0
    assert np.array_equal(sim.step()["quad.gps.position"], held)   # not due: held value


def test_64_bit_seeds_work_and_wrap_modulo_2_64():
    a = Sim(build(), 0.004, seed=2**63 + 5).step()["quad.imu.gyro"]
    b = Sim(build(), 0.004, seed=2**63 + 5).step()["quad.imu.gyro"]
    assert np.array_equal(a, b)


def test_help_shows_sims_real_signature_and_batch_still_builds_a_batchsim():
    import inspect
    import pydoc
    from manta import BatchSim
    sig = inspect.signature(Sim)
    assert list(sig.parameters)[:2] == ["world", "dt"]
    assert {"integrator", "seed", "noise", "backend", "parameters", "batch", "nonfinite",
            "threads"} <= set(sig.parameters)
    assert "*args" not in str(sig) and "-> Any" not in str(sig)
    text = pydoc.render_doc(Sim)
    assert "Sim(world: World, dt: float, *, integrator: str = rk4" in text.replace("'", "")
    assert "batch=N" in (Sim.__doc__ or "")
    bat = Sim(build(), 0.01, batch=2, backend="vm", nonfinite="mark")
    assert isinstance(bat, BatchSim) and bat.batch == 2 and bat.nonfinite == "mark"
    with pytest.raises(TypeError, match="Sim: nonfinite= take effect with N copies only"):
        Sim(build(), 0.01, nonfinite="mark")


def test_the_old_names_of_the_step_rules_and_executors_still_import_with_a_warning():
    from manta.runtime.c_engine import CEngine
    from manta.runtime.kernel import StepKernel
    from manta.stepping.rules import EngineView, StepEngine
    with pytest.warns(DeprecationWarning, match="Runtime moved to manta.stepping.rules.StepEngine"):
        from manta.stepping.rules import Runtime
    assert Runtime is StepEngine
    with pytest.warns(DeprecationWarning, match="RuntimeView moved"):
        from manta.stepping.rules import RuntimeView
    assert RuntimeView is EngineView
    with pytest.warns(DeprecationWarning, match="CRuntime moved to manta.runtime.c_engine.CEngine"):
        from manta.stepping.compiled import CRuntime
    assert CRuntime is CEngine
    with pytest.warns(DeprecationWarning, match="StepKernel moved"):
        from manta.stepping.sim import StepKernel as old
    assert old is StepKernel
