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


class FuzzTally:
    """The protocol fuzz's figures by (port, kind of bad input): frames tried, frames refused,
    sessions run and sessions that survived (or ended cleanly for that vehicle only); printed
    at the end of the run by `pytest_terminal_summary` below."""

    def __init__(self) -> None:
        self.rows: dict[tuple[str, str], list[int]] = {}

    def add(self, side: str, kind: str, *, tried: int, refused: int, survived: bool) -> None:
        row = self.rows.setdefault((side, kind), [0, 0, 0, 0])
        row[0] += tried
        row[1] += refused
        row[2] += 1
        row[3] += bool(survived)


FUZZ = FuzzTally()


@pytest.fixture(scope="session")
def fuzz_tally() -> FuzzTally:
    return FUZZ


def pytest_terminal_summary(terminalreporter) -> None:
    if not FUZZ.rows:
        return
    tr = terminalreporter
    tr.section("bridge protocol fuzz")
    tr.write_line(f"{'port':<14} {'kind of bad input':<31} {'tried':>8} {'refused':>8} "
                  f"{'sessions':>8} {'survived':>8}")
    total = [0, 0, 0, 0]
    for (side, kind), row in sorted(FUZZ.rows.items()):
        tr.write_line(f"{side:<14} {kind:<31} " + " ".join(f"{v:>8}" for v in row))
        total = [a + b for a, b in zip(total, row)]
    tr.write_line(f"{'all':<14} {'':<31} " + " ".join(f"{v:>8}" for v in total))
