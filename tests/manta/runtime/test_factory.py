"""The one factory (manta.runtime.factory.step_engine): which executor a backend name builds,
for one copy and for N copies, and what it falls back to."""
from __future__ import annotations

import warnings

import pytest

from manta import Sim
from manta.runtime import backend, batch_kernel
from manta.runtime.c_engine import CBatchEngine, CEngine
from manta.runtime.factory import step_engine
from manta.runtime.kernel import MapKernel, StepKernel
from manta.stepping.rules import StepEngine
from quadrotor import build

_NEEDS_CC = pytest.mark.skipif(backend.compiler() is None,
                               reason="no C compiler: apt-get install gcc")


@pytest.fixture(scope="module")
def tick():
    return Sim(build(), 0.004).tick


def test_vm_is_the_reference_engine_for_one_copy_and_n(tick):
    one = step_engine(tick, backend="vm")
    assert type(one) is StepEngine and isinstance(one.kernel, StepKernel)
    assert one.backend == "vm"
    many = step_engine(tick, backend="vm", who="BatchSim", copies=4)
    assert type(many) is StepEngine and isinstance(many.kernel, MapKernel)
    assert many.copies == 4 and many.kernel.x.shape == (4, tick.state.size)


@_NEEDS_CC
def test_c_and_simd_build_the_c_engines(tick):
    assert isinstance(step_engine(tick, backend="c"), CEngine)
    simd = step_engine(tick, backend="auto", who="BatchSim", copies=4)
    assert isinstance(simd, CBatchEngine) and simd.backend == "simd"
    mapped = step_engine(tick, backend="c", who="BatchSim", copies=4)
    assert isinstance(mapped.kernel, MapKernel) and mapped.backend == "c"


@_NEEDS_CC
def test_simd_by_name_falls_back_to_the_compiled_map_with_a_warning(tick, monkeypatch):
    monkeypatch.setattr(batch_kernel, "build", lambda *a: (None, "broken on purpose"))
    with pytest.warns(RuntimeWarning, match="vectorised kernel is unavailable"):
        e = step_engine(tick, backend="simd", who="BatchSim", copies=2)
    assert e.backend == "c" and isinstance(e.kernel, MapKernel)
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # "auto" falls back silently
        assert step_engine(tick, backend="auto", who="BatchSim", copies=2).backend == "c"


def test_without_a_compiler_n_copies_run_on_the_vm(tick, monkeypatch):
    monkeypatch.setattr(backend, "compiler", lambda: None)
    e = step_engine(tick, backend="auto", who="BatchSim", copies=2)
    assert e.backend == "vm" and isinstance(e.kernel, MapKernel)


def test_a_name_that_cannot_run_the_copies_asked_is_refused(tick):
    with pytest.raises(ValueError, match=r"Sim: unknown backend 'simd'; choose 'auto' .*'vm' "
                                         r".* or 'c'"):
        step_engine(tick, backend="simd")
    with pytest.raises(ValueError, match=r"BatchSim: unknown backend 'gpu'.* or 'simd'"):
        step_engine(tick, backend="gpu", who="BatchSim", copies=2)
