"""The regression test docs/testing.md shows, with the real PX4 (skips without a build:
MANTA_PX4_BUILD, see docs/sitl.md's peer table): the example hexacopter's mission loses motor
2 loses 60 % of its thrust on its first leg, and must still land at home, level enough and on its path. PX4 instance
20 (engineer S's 20-29)."""
from __future__ import annotations

from pathlib import Path

import pytest

from peers import require

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"


@pytest.mark.slow
def test_px4_lands_the_hexacopter_after_a_motor_failure(manta_flight):
    build = require("px4")
    # --- docs/testing.md: begin
    flight = manta_flight(EXAMPLES / "hexa_motor_out.toml", instance=20, px4=build)
    result = flight.wait(timeout_s=900)              # wall seconds, as a last resort
    assert result.passed, result.summary()           # every criterion of the scenario
    up = flight.truth("hexa.position")[:, 2]
    t = flight.times
    motor_out = flight.watch.armed_at + flight.scenario.events[0].at   # the motor event
    assert up[(t > motor_out) & (t < motor_out + 5)].min() > 5.0   # it did not drop
    # --- docs/testing.md: end


def test_docs_testing_shows_this_test():
    """docs/testing.md's regression test is this one, line for line between the markers."""
    root = Path(__file__).resolve().parents[3]
    src = Path(__file__).read_text()
    body = src.split("# --- docs/testing.md: begin\n")[1].split("    # --- docs/testing.md: end")[0]
    assert body in (root / "docs" / "testing.md").read_text()
