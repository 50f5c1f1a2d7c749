"""Fixtures for the ArduPilot bridge tests (helpers live in ardupilot_testkit.py)."""
from __future__ import annotations

from pathlib import Path

import pytest

from ardupilot_testkit import Flight, Model, fmu_model, sim_model

from bridge.ardupilot.assemble import ardupilot_lockstep
from bridge.ardupilot.codec import ArduPilotOptions
from bridge.core.report import Collect
from bridge.core.scheduler import LockstepOptions, close


@pytest.fixture(scope="session")
def ap_fmu_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("bridge_ardupilot_fmu")


@pytest.fixture(params=["sim", "fmu"])
def ap_model(request, ap_fmu_dir) -> Model:
    return sim_model() if request.param == "sim" else fmu_model(ap_fmu_dir)


@pytest.fixture
def ap_sim() -> Model:
    return sim_model()


@pytest.fixture
def ap_flight():
    """make(stepper, peer_timeout_s=1.0, options=LockstepOptions(), **kw) -> Flight."""
    made = []

    def make(stepper, *, peer_timeout_s: float = 1.0,
             options: LockstepOptions = LockstepOptions(), **kw) -> Flight:
        rep = Collect()
        ls = ardupilot_lockstep(stepper, port=0, reporter=rep, lockstep=options,
                                options=ArduPilotOptions(peer_timeout_s=peer_timeout_s), **kw)
        made.append(ls)
        return Flight(ls, rep)

    yield make
    for ls in made:
        close(ls)
