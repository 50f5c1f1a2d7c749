"""examples/px4_plane.py with ArduPlane's default servo outputs (examples/ardupilot_plane.toml)
through the JSON backend: one aileron channel for two ailerons, reversed channels, a neutral
surface while ArduPilot sends no pulse; against the ArduPilot peer process."""
from __future__ import annotations

from pathlib import Path

import pytest

from ardupilot_testkit import EXAMPLE

from bridge.ardupilot.channels import infer_ardupilot_mappings
from bridge.ardupilot.codec import ArduPilotCodec
from bridge.ardupilot.follow import RateFollower
from bridge.maps.mapping import MappingError, load_map

EXAMPLES = EXAMPLE.parent
MAP = EXAMPLES / "ardupilot_plane.toml"


@pytest.fixture(scope="module")
def plane():
    import px4_plane
    return px4_plane


def mapping_of(world, path: Path = MAP):
    from bridge.steppers import SimStepper
    signals = SimStepper.from_world(world).signals
    return infer_ardupilot_mappings(signals, load_map(str(path)))[0]


def test_the_default_arduplane_outputs_drive_the_surfaces(plane):
    m = mapping_of(plane.build(noise=False))
    codec = ArduPilotCodec(m)
    pwm = [1600, 1600, 1600, 1600] + [0] * 12
    got = codec.inputs(pwm).inputs
    # 100 us above trim: an eighth of the 800 us travel, 0.1325 rad; a higher pulse rolls
    # right (left aileron trailing edge down), pitches up (elevator up), yaws right
    assert got == pytest.approx({"plane.left_aileron.deflection_cmd": -0.1325,
                                 "plane.right_aileron.deflection_cmd": 0.1325,
                                 "plane.elevator.deflection_cmd": 0.1325,
                                 "plane.propeller.throttle": 0.6,
                                 "plane.rudder.deflection_cmd": 0.1325})
    idle = codec.inputs([0] * 16).inputs
    assert idle == pytest.approx({k: 0.0 for k in got}), "no pulse: motor off, surfaces neutral"
    assert codec.inputs([1900, 1100, 2000, 1900] + [0] * 12).inputs == pytest.approx({
        "plane.left_aileron.deflection_cmd": -0.53, "plane.right_aileron.deflection_cmd": 0.53,
        "plane.elevator.deflection_cmd": -0.53, "plane.propeller.throttle": 1.0,
        "plane.rudder.deflection_cmd": 0.53})


def test_the_plane_flies_arduplane_frames_at_its_rate(plane, ap_flight):
    follower = RateFollower(plane.build(noise=False))
    m = infer_ardupilot_mappings(follower.signals, load_map(str(MAP)))[0]
    flight = ap_flight(follower, mappings=[m])
    r, (s,) = flight.run("--frames", "200", "--rate", "400", "--control", "hover",
                         "--hover-pwm", "1600")
    assert r["problems"] == [] and r["replies"] == 200 and s.ticks == 200
    sim = follower.inner.sim
    assert float(sim.inputs["plane.left_aileron.deflection_cmd"]) == pytest.approx(-0.1325)
    assert float(sim.inputs["plane.propeller.throttle"]) == pytest.approx(0.6)
    # half a second at 8 Hz bandwidth: the servos are there
    assert float(sim.state["plane.left_aileron.reference"]) == pytest.approx(-0.1325, rel=1e-3)
    assert float(sim.state["plane.elevator.reference"]) == pytest.approx(0.1325, rel=1e-3)
    # throttle 0.6 on the runway for 0.5 s: it rolls east (NED y), its motor counts as armed
    assert r["last_state"]["velocity"][1] > 3.0
    assert flight.lockstep.links[0].armed


def test_a_reversed_channel_needs_distinct_ends(plane, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('craft = "plane"\n[actuators]\n0 = { input = '
                   '"plane.elevator.deflection_cmd", min = 0.5, max = 0.5 }\n')
    with pytest.raises(MappingError, match="min 0.5 and max 0.5 must differ"):
        mapping_of(plane.build(noise=False), bad)


def turn_after(plane, inputs: dict, seconds: float = 0.4) -> dict[str, float]:
    """(roll, pitch, yaw) change (deg; roll right, nose up, nose right positive) of the plane
    flying level east at 15 m/s with `inputs` held, against the same flight with none."""
    import math
    from manta import Sim
    angles = []
    for held in ({}, inputs):
        sim = Sim(plane.build(noise=False), dt=0.004)
        sim.reset(plane.launch(height=100.0, speed=15.0))
        angles.append(plane.flight_angles(sim.run(seconds, inputs=held)))
    return {k: math.degrees(angles[1][k][-1] - angles[0][k][-1]) * sign
            for k, sign in (("roll", 1.0), ("pitch", 1.0), ("yaw", -1.0))}


@pytest.mark.parametrize("channel, turns", [(0, "roll"), (1, "pitch"), (3, "yaw")])
def test_a_higher_pulse_turns_the_plane_as_arduplanes_own_sitl_plane(plane, channel, turns):
    """ArduPlane's SITL plane (libraries/SITL/SIM_Plane.cpp) reads SERVO1, 2 and 4 as
    (pwm - 1500) / 500 into positive roll, pitch and yaw moments (FRD: roll right, nose up,
    nose right), so ArduPlane, unreversed, expects that of a plain plane: 200 us above trim on
    one channel turns examples/px4_plane.py that way, and that way most."""
    codec = ArduPilotCodec(mapping_of(plane.build(noise=False)))
    pwm = [1500, 1500, 1000, 1500] + [0] * 12
    pwm[channel] = 1700
    surfaces = {k: v for k, v in codec.inputs(pwm).inputs.items() if "throttle" not in k}
    turned = turn_after(plane, surfaces)
    assert turned[turns] > 1.0, turned
    assert all(abs(v) < abs(turned[turns]) for k, v in turned.items() if k != turns), turned
