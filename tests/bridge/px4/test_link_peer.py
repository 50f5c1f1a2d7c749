"""The bridge against a real peer process speaking PX4's side of the simulator link.

Each test runs for the stand-in stepper, the manta Sim (examples/quadrotor.py) and the FMU
exported from it; a core or exporter that does not build fails the fixture (never a skip).
"""
from __future__ import annotations

import math
import time

import pytest

from bridge.maps import convert
from bridge.core.scheduler import LockstepOptions
from bridge.core.watchdog import LockstepStalled

from px4_testkit import expected_mag_frd_gauss, isclose3, open_fds

HOME = convert.Home()
BARO_ALL = 0x7 | 0x38 | 0x1C0 | 0x1A00
NO_BARO = 0x7 | 0x38 | 0x1C0


def test_first_sensor_gates_units_rates_and_masks(model, flight_factory):
    stepper = model.make()
    attitude = stepper.values()[f"{_craft(stepper)}.attitude"]
    flight = flight_factory(stepper)
    # hovering (the example world has no ground): specific force reads as at rest, level
    (r,), (s,) = flight.run(["fly", "--ticks", "300", "--silent", "15", "--control", "hover",
                             "--hover", repr(model.hover), "--rest-from", "100",
                             "--rest-ticks", "200"])
    assert r["first"] == "HIL_SENSOR"
    assert r["sensor"] == 300 and r["nonpositive_time"] == 0
    assert r["dt_set"] == [4000], "time must advance by exactly the 250 Hz IMU tick"
    n = r["rest_n"]
    accel = [a / n for a in r["accel_sum"]]
    assert isclose3(accel, (0.0, 0.0, -9.81), 0.1), accel
    mag = [b / n for b in r["mag_sum"]]
    assert isclose3(mag, expected_mag_frd_gauss(model.field_enu_tesla, attitude), 0.01), mag
    assert r["gps"] == 12 and set(r["gps_dt"]) == {100000}, "GPS at 10 Hz"
    lat, lon, alt, eph, epv, fix = r["gps_first"]
    assert abs(lat / 1e7 - HOME.lat) < 2e-5 and abs(lon / 1e7 - HOME.lon) < 2e-5  # ~2 m
    assert abs(alt / 1000 - HOME.alt) < 1.5 and fix == 3 and 0 < eph < 65535
    assert r["fields"].get(str(BARO_ALL)) == 60, r["fields"]      # baro at 50 Hz
    assert sum(r["fields"].values()) == 300
    assert all(int(k) & 0x3F == 0x3F for k in r["fields"]), "accel and gyro every message"
    assert r["acks"] == [[511, 0]] and r["states"] > 0
    assert s.stats[0]["actuator"] == 285


def test_at_rest_on_the_ground_then_take_off(grounded, flight_factory):
    stepper = grounded.make()
    attitude = stepper.values()["quad.attitude"]
    flight = flight_factory(stepper)
    (r,), _ = flight.run(["fly", "--ticks", "2800", "--rest-from", "100", "--rest-ticks", "200",
                          "--zero-until", "300", "--control", "pid", "--hover",
                          repr(grounded.hover), "--target-up", "1.5", "--armed"])
    n = r["rest_n"]
    accel = [a / n for a in r["accel_sum"]]
    assert isclose3(accel, (0.0, 0.0, -9.81), 0.05), accel
    mag = [b / n for b in r["mag_sum"]]
    assert isclose3(mag, expected_mag_frd_gauss(grounded.field_enu_tesla, attitude), 0.005), mag
    assert abs(r["ups"][-1] - 1.5) < 0.3, r["ups"][-10:]


def test_waits_for_every_actuator_message(model, flight_factory):
    flight = flight_factory(model.make())
    (r,), (s,) = flight.run(["fly", "--ticks", "200", "--silent", "15", "--delay-every", "5"])
    assert r["lockstep_violations"] == 0
    assert r["answered"] == 185 and s.ticks >= 199


@pytest.mark.slow
def test_hover_throttle_holds_altitude_and_controller_hovers_30s(model, flight_factory):
    flight = flight_factory(model.make())
    ticks = 15 + 30 * 250
    (r,), (s,) = flight.run(["fly", "--ticks", str(ticks), "--control", "pid", "--hover",
                             repr(model.hover), "--target-up", "2.0", "--hold-from", "5000",
                             "--armed"])
    ups = r["ups"]
    assert r["sensor"] == ticks
    assert max(abs(u - 2.0) for u in ups[-100:-60]) < 0.3, ups[-100:-60]
    assert r["max_tilt_deg"] < 15.0
    assert abs(r["hold_end_up"] - r["hold_start_up"]) < 0.5, "open-loop hover drifted"


def test_garbage_and_bad_controls_are_rejected(model, flight_factory):
    stepper = model.make()
    flight = flight_factory(stepper)
    (r,), (s,) = flight.run(["fly", "--ticks", "200", "--garbage-every", "9", "--nan-at",
                             "40,41", "--big-at", "60", "--inf", "--control", "hover",
                             "--hover", repr(model.hover)])
    stats = s.stats[0]
    assert r["sensor"] == 200 and r["dt_set"] == [4000]
    assert stats["rejected_commands"] == 3              # two NaN, one inf
    assert flight.lockstep.links[0].rejected_bytes > 0
    assert all(math.isfinite(v) for vals in stepper.values().values() for v in vals)
    warnings = flight.reporter.of("warning")
    assert any("non-finite" in w for w in warnings)


def test_out_of_range_controls_are_clamped(standin, flight_factory):
    flight = flight_factory(standin.make())
    (r,), (s,) = flight.run(["fly", "--ticks", "80", "--big-at", "50"])
    assert s.stats[0]["clamped"] == 4 and s.stats[0]["rejected_commands"] == 0


def test_garbage_does_not_change_the_flight(standin, flight_factory):
    runs = []
    for extra in ([], ["--garbage-every", "3"]):
        flight = flight_factory(standin.make())
        (r,), _ = flight.run(["fly", "--ticks", "150", "--control", "hover", "--zero-until",
                              "40", "--hover", "0.6", *extra])
        runs.append(r["hash"])
    assert runs[0] == runs[1]


def test_same_seed_same_stream_at_any_pacing(model, flight_factory):
    hashes = []
    for seed, speed in ((3, None), (3, 4.0), (4, None)):
        flight = flight_factory(model.make(seed=seed), seed=seed,
                                options=LockstepOptions(speed=speed))
        (r,), _ = flight.run(["fly", "--ticks", "150", "--control", "hover", "--zero-until",
                              "40", "--hover", "0.6", "--no-state"])
        hashes.append(r["hash"])
    assert hashes[0] == hashes[1], "pacing changed the sensor stream"
    assert hashes[0] != hashes[2], "the seed did not change the sensor stream"


class _TickTimes:
    """An observer noting the wall time at which each tick was stepped."""

    def __init__(self) -> None:
        self.at: dict[int, float] = {}

    def on_session_start(self, links, dt_us) -> None: ...

    def on_tick(self, n, time_us, values, links) -> None:
        self.at[n] = time.monotonic()

    def on_session_end(self, summary) -> None: ...


@pytest.mark.slow
def test_peer_pause_is_reported_and_resumed(standin, flight_factory):
    ticks = _TickTimes()
    flight = flight_factory(standin.make(), observers=[ticks])
    (r,), (s,) = flight.run(["fly", "--ticks", "200", "--pause-at", "100", "--pause-s", "2.6"])
    assert r["sensor"] == 200 and s.ticks >= 199 and s.stalls == 1
    events = flight.reporter.of("watchdog")
    assert "waiting for HIL_ACTUATOR_CONTROLS from PX4 instance 0" in events[0]
    assert "since sim time 0.404000 s (tick 100)" in events[0]
    assert "resumed" in events[-1]
    reported = flight.reporter.times[[k for k, _ in flight.reporter.events].index("watchdog")]
    waited = reported - ticks.at[99]          # tick 100 was published right after tick 99
    # not before the watchdog's 1 s threshold; how much after depends on the machine's load
    assert waited > 1.0, f"the stall was reported after {waited:.2f} s"


@pytest.mark.slow
def test_abort_on_stall_when_asked(standin, flight_factory):
    flight = flight_factory(standin.make(), options=LockstepOptions(abort_after_s=0.8))
    with pytest.raises(LockstepStalled, match="tick 50"):
        flight.run(["fly", "--ticks", "120", "--pause-at", "50", "--pause-s", "2.0"])


@pytest.mark.slow
def test_reconnect_100_times_without_leaking(standin, flight_factory):
    # each connection a session of its own on a reset world (per-vehicle sessions: test_fleet*)
    flight = flight_factory(standin.make(), options=LockstepOptions(reset_on_reconnect=True))
    before = open_fds()
    (r,), summaries = flight.run(["reconnect", "--cycles", "100"], sessions=100)
    assert r["ok"] == 100 and len(summaries) == 100
    assert all("peer gone" in s.reason for s in summaries)
    assert open_fds() == before


def test_two_crafts_two_peers(flight_factory):
    from standin import HOVER, StandinQuad
    flight = flight_factory(StandinQuad(crafts=2))
    ports = flight.ports
    assert len(ports) == 2 and ports[0] != ports[1]
    common = ["fly", "--ticks", "150", "--control", "hover", "--hover", repr(HOVER)]
    # a holds its answer 60 ms every 7th tick; b then waits for the world at least 10 ms (the
    # margin covers b itself answering late on a loaded machine)
    (a, b), (s,) = flight.run(common + ["--delay-every", "7", "--delay-s", "0.06"],
                              common + ["--gap-every", "7"])
    assert a["lockstep_violations"] == 0
    assert b["min_gap"] > 0.010, "the world stepped before every instance had answered"
    assert a["dt_set"] == b["dt_set"] == [4000]
    assert s.stats[0]["actuator"] > 100 and s.stats[1]["actuator"] > 100


def _craft(stepper) -> str:
    from bridge.maps.mapping import crafts_of
    return crafts_of(stepper.signals)[0]
