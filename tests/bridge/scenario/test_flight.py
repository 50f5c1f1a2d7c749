"""A Flight put together: ArduPilot's (its rate follower with the events' parameters, its
motors by servo channel), a refused mission, an event the Sim cannot take."""
from __future__ import annotations

from pathlib import Path

import pytest

import mission_peer
import quadrotor
from bridge.scenario import Flight, FlightOptions, scenario_from_dict
from peer_process import collect

ROOT = Path(__file__).resolve().parents[3]
QUAD = str(ROOT / "examples" / "px4_quadrotor.py")


def test_an_ardupilot_flight_follows_its_rate_with_the_live_parameters(tmp_path):
    sc = scenario_from_dict({"model": QUAD, "autopilot": "ardupilot", "events": [
        {"kind": "motor", "at": 3, "motor": 4, "fraction": 0.5},
        {"kind": "dropout", "at": 4, "sensor": "gps"}]})
    flight = Flight(sc, FlightOptions(instance=24, log=str(tmp_path), backend="vm")).build()
    try:
        from bridge.ardupilot.follow import RateFollower
        assert isinstance(flight.stepper, RateFollower)
        link = flight.lockstep.links[0]
        assert link.transport.port == 9002 + 10 * 24
        assert flight.physics.motors == {i: f"quad.m{i}.throttle" for i in range(1, 5)}
        live = flight.stepper.inner.sim.parameters
        assert {f"quad.m{i}.thrust_fraction" for i in range(1, 5)} <= set(live)
        assert flight.physics.names(sc.events[0]) == ["quad.m4.thrust_fraction"]
        assert "ArduPilot" not in flight._gcs_url() and flight._gcs_url() == \
            f"tcp:127.0.0.1:{5760 + 240}"
    finally:
        flight.close()


@pytest.mark.slow
def test_a_refused_mission_ends_the_flight_failed_with_the_reason(tmp_path):
    instance = 23
    sc = scenario_from_dict({"model": QUAD, "timeout": 30, "arm_after": 1,
                             "mission": [{"kind": "takeoff", "alt": 2}, {"kind": "land"}],
                             "criteria": {"landed_within": 1.0}})
    peer = mission_peer.start(4560 + instance, 18570 + instance, quadrotor.hover_throttle(),
                              "--refuse-mission")
    flight = Flight(sc, FlightOptions(instance=instance, log=str(tmp_path)))
    with flight:
        result = flight.wait(120)
        with pytest.raises(ValueError, match="not live parameters of this flight's Sim"):
            flight.apply({"kind": "parameters", "set": {"quad.body.mass": 2.0}})
    seen = collect(peer, 30)
    assert seen["gcs_messages"]["MISSION_COUNT"] == 1 and seen["mission"] is None
    assert not result.passed
    assert result.checks[0].name == "flight"
    assert "the autopilot refused the mission: MISSION_ACK type 1" in result.reason
    assert result.junit.exists()


def test_a_dispersion_is_set_at_the_sessions_start(tmp_path):
    sc = scenario_from_dict({"model": QUAD})
    flight = Flight(sc, FlightOptions(instance=25, log=str(tmp_path), backend="vm",
                                      dispersion={"quad.body.mass": 1.62,
                                                  "quad.position": [0.0, 0.0, 0.5]})).build()
    try:
        timeline = flight.lockstep.observers[-1]
        timeline.on_session_start(flight.lockstep.links, flight.lockstep.dt_us)
        sim = flight.stepper.sim
        assert float(sim.parameters["quad.body.mass"]) == 1.62     # promoted for it
        assert sim.state["quad.position"].tolist() == [0.0, 0.0, 0.5]
        assert float(sim.parameters["quad.m1.thrust_fraction"]) == 1.0
    finally:
        flight.close()


def test_the_ground_station_link_is_the_launchers_or_the_instances(tmp_path):
    class Instance:
        mavlink = "udpin:0.0.0.0:14560"

    class Launch:
        instances = [Instance()]

    sc = scenario_from_dict({"model": QUAD})
    assert Flight(sc, FlightOptions(instance=26))._gcs_url() == "udpout:127.0.0.1:18596"
    assert Flight(sc, FlightOptions(instance=26, launch=Launch()))._gcs_url() == \
        "udpout:127.0.0.1:14606"            # PX4's offboard link: the launcher holds 18596
    ap = scenario_from_dict({"model": QUAD, "autopilot": "ardupilot"})
    assert Flight(ap, FlightOptions(instance=26, launch=Launch()))._gcs_url() == \
        "udpin:0.0.0.0:14560"               # the launcher's (ArduPilot: its SERIAL1)
    fmu = scenario_from_dict({"model": str(tmp_path / "quad.fmu")})
    with pytest.raises(ValueError, match="is an FMU; a scenario flies a MODEL.py"):
        Flight(fmu, FlightOptions(instance=26)).build()


def test_an_sdf_scenario_without_a_map_flies_by_the_vehicles_own_map(tmp_path, monkeypatch):
    """`model = "model://quad"` (on GAZEBO_MODEL_PATH) and no `map`: the flight's map is the
    vehicle's own channel list, as `manta sitl model://quad` uses (also for the pytest
    fixture, which builds the Flight without the command line)."""
    import tomllib

    from bridge.scenario.flight import _sdf_map
    from bridge.scenario.spec import Scenario

    from ...manta.sdf import conftest as kit
    kit.model_folder(tmp_path)
    monkeypatch.setenv("GAZEBO_MODEL_PATH", str(tmp_path))
    path = _sdf_map(Scenario(model="model://quad"))
    assert path is not None
    with open(path, "rb") as f:
        table = tomllib.load(f)
    assert table["craft"] == "quad" and sorted(table["actuators"]) == ["0", "1", "2", "3"]
    assert table["actuators"]["2"]["input"] == "quad.rotor_2.throttle"
    assert _sdf_map(Scenario(model=str(tmp_path / "quad.py"))) is None      # not an SDF
