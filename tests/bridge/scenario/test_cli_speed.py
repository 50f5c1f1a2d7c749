"""`manta sitl MODEL --scenario s.toml --speed S`: the command line's pacing wins over the
scenario's `speed` (it used to be ignored), a bad value is exit 2 before anything starts, and
without `--speed` the scenario's own holds."""
from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from bridge.cli import add_arguments
from bridge.scenario import cli as scenario_cli
from bridge.scenario import flight

ROOT = Path(__file__).resolve().parents[3]
QUAD = ROOT / "examples" / "px4_quadrotor.py"
SCENARIO = """
name = "paced"
speed = {speed}
[[mission]]
kind = "takeoff"
alt = 2
[[mission]]
kind = "land"
"""


class Caught(ValueError):
    pass


@pytest.fixture
def flown(monkeypatch):
    """The scenario `run_scenario` would fly, caught at the flight's build."""
    got = {}

    class Flight:
        def __init__(self, scenario, options):
            got["scenario"], got["options"] = scenario, options

        def build(self):
            raise Caught("caught before anything starts")

    monkeypatch.setattr(flight, "Flight", Flight)
    return got


def run(tmp_path, speed_in_file: str, *argv: str) -> int:
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.format(speed=speed_in_file))
    p = argparse.ArgumentParser()
    add_arguments(p)
    args = p.parse_args([str(QUAD), "--scenario", str(path), "--log", str(tmp_path), *argv])
    return scenario_cli.run_scenario(args)


@pytest.mark.parametrize("given, flown_at", [("max", "max"), ("4", "4.0"), ("0.5", "0.5")])
def test_speed_on_the_command_line_wins_over_the_scenarios(tmp_path, flown, given, flown_at):
    assert run(tmp_path, "2", "--speed", given) == 2       # 2: the fake flight's Caught
    assert flown["scenario"].speed == flown_at


def test_without_speed_the_scenarios_own_holds(tmp_path, flown):
    run(tmp_path, "3")
    assert flown["scenario"].speed == "3.0"
    run(tmp_path, '"max"')
    assert flown["scenario"].speed == "max"


def test_a_bad_speed_is_refused_before_the_flight_is_built(tmp_path, flown, capsys):
    assert run(tmp_path, "2", "--speed", "fast") == 2
    assert "scenario" not in flown
    err = capsys.readouterr().err
    assert "--speed 'fast'" in err and "'max'" in err
