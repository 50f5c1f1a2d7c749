"""The pytest plugin (entry point `pytest11: manta = "manta.testing.plugin"`).

    pytest --manta-px4=PX4-Autopilot/build/px4_sitl_default tests/flights/

    def test_hexa_loses_a_motor(manta_flight):
        flight = manta_flight("hexa_motor_out.toml", instance=20)
        result = flight.wait()
        assert result.passed, result.summary()
        assert flight.truth("hexa.position")[:, 2].max() > 8.0

A test that needs an autopilot which was not given skips, naming the option and the variable.
Every flight a test started is closed after it (the autopilot's processes stopped, the ports
closed), whether the test passed, failed or raised; a failed test's flights are judged before
they close, so their JUnit XML, flight CSV and plot are in the test's tmp_path.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import pytest

from .registry import flight_machinery

#: autopilot -> (its option, its variables, what the value is)
AUTOPILOT_OPTIONS = {
    "px4": ("--manta-px4", ("MANTA_PX4_BUILD",), "a PX4 SITL build folder (bin/px4, etc/)"),
    "ardupilot": ("--manta-ardupilot", ("MANTA_ARDUCOPTER", "MANTA_ARDUPLANE"),
                  "an arducopter or arduplane SITL binary"),
}


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("manta", "manta SITL flights (manta.testing)")
    group.addoption("--manta-px4", default=None, metavar="BUILD",
                    help="PX4 SITL build folder the manta_flight fixture starts "
                         "(default $MANTA_PX4_BUILD)")
    group.addoption("--manta-ardupilot", default=None, metavar="PATH",
                    help="arducopter or arduplane SITL binary the manta_flight fixture starts "
                         "(default $MANTA_ARDUCOPTER, then $MANTA_ARDUPLANE)")
    group.addoption("--manta-instance", type=int, default=None, metavar="N",
                    help="the first autopilot instance number manta_flight uses (default 0; "
                         "a test's instance= wins)")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "manta_flight: flies a real autopilot through the "
                                       "manta_flight fixture")


@dataclass(frozen=True)
class Autopilots:
    """The autopilot binaries this session was given (None: not given)."""

    px4: Path | None
    ardupilot: Path | None
    instance: int | None = None

    def binary(self, autopilot: str, *, ardupilot_kind: str | None = None) -> Path:
        """The binary for `autopilot`, or a skip naming how to give it."""
        path = getattr(self, autopilot, None) if autopilot in AUTOPILOT_OPTIONS else None
        if autopilot not in AUTOPILOT_OPTIONS:
            raise ValueError(f"autopilot {autopilot!r}: one of {', '.join(AUTOPILOT_OPTIONS)}")
        if path is None and autopilot == "ardupilot" and ardupilot_kind:
            path = _env(f"MANTA_{ardupilot_kind.upper()}")
        if path is None:
            option, variables, what = AUTOPILOT_OPTIONS[autopilot]
            pytest.skip(f"needs {what}: pass {option}=... or set {' / '.join(variables)}")
        return path


def _env(name: str) -> Path | None:
    value = os.environ.get(name, "")
    return Path(value).expanduser() if value else None


@pytest.fixture(scope="session")
def manta_autopilots(pytestconfig: pytest.Config) -> Autopilots:
    """The binaries given by `--manta-px4` / `--manta-ardupilot` or the MANTA_ variables."""
    px4 = pytestconfig.getoption("--manta-px4") or _env("MANTA_PX4_BUILD")
    ap = (pytestconfig.getoption("--manta-ardupilot") or _env("MANTA_ARDUCOPTER")
          or _env("MANTA_ARDUPLANE"))
    return Autopilots(Path(px4) if px4 else None, Path(ap) if ap else None,
                      pytestconfig.getoption("--manta-instance"))


@pytest.fixture
def manta_flight(request: pytest.FixtureRequest, manta_autopilots: Autopilots,
                 tmp_path: Path) -> Iterator[Callable[..., Any]]:
    """A factory that starts a flight for the test and closes it afterwards.

    `manta_flight(scenario=None, *, model=None, autopilot=None, instance=None, mission=True,
    launch=True, dispersion=None, record=(), ardupilot_kind=None, **options)`:
    `scenario` a Scenario, a .toml path or a dict of its keys; `model` a MODEL.py (replaces the
    scenario's); `launch=False` flies a hand-started autopilot instead of starting one;
    `px4=BUILD` / `ardupilot=PATH` pick the binary for this flight (default the session's);
    `options` as the bridge's FlightOptions (`log` defaults to the test's tmp_path). Returns
    the started Flight."""
    flights: list[Any] = []

    def start(scenario: Any = None, *, model: str | None = None, autopilot: str | None = None,
              instance: int | None = None, launch: bool = True,
              ardupilot_kind: str | None = None, **options: Any) -> Any:
        factory = flight_machinery()
        kind = autopilot or _autopilot_of(scenario)
        inst = instance if instance is not None else (manta_autopilots.instance or 0)
        if launch and options.get(kind) is None:     # px4=BUILD given: that one
            options[kind] = str(manta_autopilots.binary(kind, ardupilot_kind=ardupilot_kind))
        options.setdefault("log", str(tmp_path / f"flight_{len(flights) + 1}"))
        flight = factory(scenario, model=model, autopilot=kind, instance=inst, **options)
        flights.append(flight)
        flight.start()
        return flight

    yield start
    failed = getattr(request.node, "manta_failed", False)
    for flight in flights:
        try:
            if failed and getattr(flight, "result", None) is None:
                flight.finish()
        finally:
            flight.close()


def _autopilot_of(scenario: Any) -> str:
    """The autopilot a scenario names (a Scenario's, a dict's, a file's key), default px4."""
    if scenario is None:
        return "px4"
    if isinstance(scenario, dict):
        return str(scenario.get("autopilot", "px4"))
    if isinstance(scenario, (str, Path)):
        import tomllib
        try:
            return str(tomllib.loads(Path(scenario).read_text()).get("autopilot", "px4"))
        except (OSError, tomllib.TOMLDecodeError):
            return "px4"            # the flight factory reports the file's problem
    return str(getattr(scenario, "autopilot", "px4"))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Iterator[Any]:
    """Mark a failed test so its flights are judged (their logs kept) before they close."""
    outcome: Any = yield
    report = outcome.get_result()
    if report.when == "call" and report.failed:
        item.manta_failed = True        # type: ignore[attr-defined]
