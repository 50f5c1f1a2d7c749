"""Fixtures for the bridge tests: steppers (stand-in, manta Sim, exported FMU) and a runner
that serves a real peer process (tests/support/px4_peer.py) speaking PX4's side of the link;
the helpers live in tests/support/px4_testkit.py."""
from __future__ import annotations

from pathlib import Path

import pytest
from px4_testkit import Flight, Model, _fmu_model, _sim_model, _standin, grounded_world

from bridge.px4.assemble import px4_lockstep
from bridge.core.report import Collect
from bridge.core.scheduler import LockstepOptions, close


@pytest.fixture
def grounded() -> Model:
    from bridge.steppers import SimStepper
    from quad_facts import earth_field_enu, hover_throttle
    world = grounded_world()
    make = lambda seed=0, **kw: SimStepper.from_world(world, seed=seed)  # noqa: E731
    return Model("sim_grounded", make, hover_throttle(make()), earth_field_enu(world))


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("bridge_fmu")


@pytest.fixture(params=["standin", "sim", "fmu"])
def model(request, fmu_dir) -> Model:
    if request.param == "standin":
        return _standin()
    if request.param == "sim":
        return _sim_model()
    return _fmu_model(fmu_dir)


@pytest.fixture
def standin() -> Model:
    return _standin()


@pytest.fixture
def flight_factory():
    made = []

    def make(stepper, *, options: LockstepOptions = LockstepOptions(), seed: int = 0, **kw):
        rep = Collect()
        ls = px4_lockstep(stepper, port=0, seed=seed, lockstep=options, reporter=rep, **kw)
        made.append(ls)
        return Flight(ls, rep)

    yield make
    for ls in made:
        close(ls)
