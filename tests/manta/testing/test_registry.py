"""manta finds the flight machinery through the `manta.flights` entry points, never by name."""
from __future__ import annotations

import pytest

from manta.testing import FlightMachineryMissing, flight_machinery


def test_the_bridge_registers_the_flight_machinery():
    from bridge.scenario.flight import open_flight
    assert flight_machinery() is open_flight


def test_an_unregistered_name_says_how_to_get_it():
    with pytest.raises(FlightMachineryMissing, match="pip install -e ."):
        flight_machinery("no-such-flight")
