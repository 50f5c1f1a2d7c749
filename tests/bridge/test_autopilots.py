"""One Autopilot object per autopilot (bridge/autopilots.py, bridge/core/autopilot.py): looked up
once by the name a user writes, with an error naming the known ones, and asked (never compared
by name) what the signal maps, the fleet and the CLI need."""
from __future__ import annotations

import subprocess
import sys

import pytest

from bridge.ardupilot.codec import ArduPilotCodec
from bridge.ardupilot.link import ArduPilotLink
from bridge.autopilots import ARDUPILOT, AUTOPILOTS, PX4, named
from bridge.core.autopilot import register
from bridge.fleet import Pilot, plan_pilots
from bridge.maps.signals import Actuation, SignalMap
from bridge.px4.codec import Px4Codec
from bridge.px4.link import Px4Link
from bridge.transports.tcp import TcpServer
from bridge.transports.udp import UdpEndpoint


def test_each_autopilot_is_one_object_found_by_its_name():
    assert list(AUTOPILOTS) == ["px4", "ardupilot"]
    assert named("px4") is PX4 and named("ardupilot") is ARDUPILOT and named(PX4) is PX4
    assert (PX4.codec, PX4.link, PX4.transport) == (Px4Codec, Px4Link, TcpServer)
    assert (ARDUPILOT.codec, ARDUPILOT.link, ARDUPILOT.transport) == (ArduPilotCodec,
                                                                      ArduPilotLink, UdpEndpoint)
    assert repr(ARDUPILOT) == "Autopilot('ardupilot')"


def test_an_unknown_name_is_an_error_naming_the_known_ones():
    with pytest.raises(ValueError, match=r"map.toml \[quad\]: autopilot 'inav' is not one of "
                                         r"px4, ardupilot"):
        named("inav", who="map.toml [quad]")
    with pytest.raises(ValueError, match="craft 'quad1': autopilot 'PX4' is not one of"):
        plan_pilots(["quad0", "quad1"], given={"quad1": {"autopilot": "PX4"}})


def test_a_second_autopilot_of_a_known_name_is_refused():
    with pytest.raises(ValueError, match="an autopilot named 'px4' is registered already"):
        register(type(PX4)(**{**PX4.__dict__}))
    assert register(PX4) is PX4         # registering the same object again changes nothing


def test_instance_ports_come_from_the_autopilots_defaults():
    assert [PX4.port(i) for i in range(3)] == [4560, 4561, 4562]            # px4 -i i
    assert [ARDUPILOT.port(i) for i in range(3)] == [9002, 9012, 9022]      # sim_vehicle.py -I i
    assert PX4.port(2, 5000) == 5002 and ARDUPILOT.port(5, 0) == 0          # 0: free ports


def test_a_pilot_holds_its_autopilot_looked_up_once():
    pilots = plan_pilots(["a", "b"], autopilot="ardupilot", given={"a": {"autopilot": "px4"}})
    assert [p.autopilot for p in pilots] == [PX4, ARDUPILOT]
    assert Pilot("c").autopilot is PX4 and Pilot("c", ARDUPILOT) == Pilot("c", "ardupilot")


def test_what_a_pwm_band_means_is_the_autopilots_rule():
    """PX4 commands u in [min, max]: a band makes the input a pulse (the view's transform);
    ArduPilot commands pulses: the band goes to its channel table, the input stays u."""
    act = Actuation("pwm[1]", min=0.0, max=1.0, pwm_min=1000.0, pwm_max=2000.0)
    assert act.affine(PX4) == (1000.0, 1000.0) and act.affine("px4") == (1000.0, 1000.0)
    assert act.affine(ARDUPILOT) == (1.0, 0.0)
    assert act.override(PX4) == {"input": "pwm[1]", "min": 0.0, "max": 1.0}
    assert act.override(ARDUPILOT) == {"input": "pwm[1]", "min": 0.0, "max": 1.0,
                                       "pwm_min": 1000.0, "pwm_max": 2000.0}
    smap = SignalMap(craft="quad", actuators={0: act})
    assert smap.overrides(ARDUPILOT)["actuators"][0]["pwm_max"] == 2000.0
    assert PX4.maps.needs == ("gps_position",) and ARDUPILOT.maps.needs == ("position",
                                                                            "velocity")


def test_the_command_line_offers_the_registered_names():
    out = subprocess.run([sys.executable, "-m", "bridge.cli", "sitl", "x.py", "--autopilot",
                          "inav"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "argument --autopilot: invalid choice: 'inav' (choose from" in out.stderr
    assert "'px4', 'ardupilot'" in out.stderr or "px4, ardupilot" in out.stderr
