"""The named layouts (manta.trace.layout): slot kinds and roles, and the per-component views
that Sim's C runtime, the batch kernel and the FMU's model table all read (rates, runs of one
rate, noise sigmas), each checked against values written out by hand."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Sim
from manta.ir import SO3Manifold
from manta.ir.manifold import Manifold, R3Manifold
from manta.trace.layout import Layout, Slot, SlotRole, UnknownNameError, component_rates, \
    component_sigmas, rate_runs
from quadrotor import build


def test_slot_kinds_are_manifolds_roles_are_enums_and_velocities_declared():
    tick = Sim(build(), 0.01).tick
    att, pos = tick.state["quad.attitude"], tick.state["quad.position"]
    assert isinstance(att.kind, SO3Manifold) and att.kind.is_rotation
    assert isinstance(pos.kind, R3Manifold) and not pos.kind.is_rotation
    assert isinstance(att.kind, Manifold) and att.kind == "SO3" and str(att.kind) == "SO3"
    assert att.tangent_size == 3 and {"SO3": 1}.get(att.kind) == 1
    assert att.role is SlotRole.RIGID_ATTITUDE and att.role == "rigid.attitude"
    assert pos.velocity == "quad.velocity" and att.velocity == "quad.angular_velocity"
    assert tick.state["quad.velocity"].velocity is None
    assert tick.inputs["quad.m1.throttle"].role is SlotRole.INPUT


def _rated() -> Layout:
    return Layout([Slot("a", 1), Slot("gps", 3, rate=10.0), Slot("baro", 1, rate=10.0),
                   Slot("mag", 3, rate=50.0), Slot("b", 2)], what="outputs")


def test_component_rates_are_one_per_component_and_zero_for_every_tick():
    lay = _rated()
    assert lay.component_rates().tolist() == [0, 10, 10, 10, 10, 50, 50, 50, 0, 0]
    assert lay.component_rates().dtype == np.float64
    assert Layout([]).component_rates().shape == (0,)
    assert component_rates(lay.slots).tolist() == lay.component_rates().tolist()


def test_rate_runs_merge_adjacent_components_of_one_rate_only():
    # gps and baro share 10 Hz and sit side by side: one run of 4; the unrated ends stay apart
    assert _rated().rate_runs() == [(0, 1, 0.0), (1, 4, 10.0), (5, 3, 50.0), (8, 2, 0.0)]
    assert rate_runs([5.0, 0.0, 5.0]) == [(0, 1, 5.0), (1, 1, 0.0), (2, 1, 5.0)]
    assert rate_runs([]) == []


def test_component_sigmas_broadcast_one_value_and_read_none_as_zero():
    lay = Layout([Slot("g", 3, sigma=np.array([0.1, 0.2, 0.3])), Slot("b", 2, sigma=np.array(0.5)),
                  Slot("off", 1)], what="noise")
    assert lay.component_sigmas().tolist() == [0.1, 0.2, 0.3, 0.5, 0.5, 0.0]
    assert component_sigmas(lay.slots).tolist() == lay.component_sigmas().tolist()


def test_the_quadrotor_noise_sigmas_are_its_declared_channels():
    tick = Sim(build(), 0.004).tick
    sig = tick.noise.component_sigmas()
    assert sig.shape == (tick.noise.size,)
    for s in tick.noise.slots:
        assert np.array_equal(sig[s.index], np.broadcast_to(s.sigma, (s.size,)))


def test_an_unknown_slot_names_close_matches_and_is_one_error_type():
    with pytest.raises(UnknownNameError, match=r"no slot named 'gsp'.*Did you mean \['gps'\]"):
        _rated()["gsp"]


def test_the_fmus_old_helpers_are_the_layouts_own_with_a_warning():
    """fmu.variables.expand_rates / expand_sigma and fmu.codegen.rate_runs were twins of these."""
    import fmu.codegen
    import fmu.variables
    lay = _rated()
    with pytest.warns(DeprecationWarning, match="expand_rates moved to manta.trace.layout"):
        assert fmu.variables.expand_rates(lay.slots).tolist() == lay.component_rates().tolist()
    with pytest.warns(DeprecationWarning, match="expand_sigma moved"):
        assert fmu.variables.expand_sigma is component_sigmas
    with pytest.warns(DeprecationWarning, match="rate_runs moved"):
        assert fmu.codegen.rate_runs is rate_runs
