"""The bridge against a real peer process speaking ArduPilot's side of the JSON backend.

Each flight test runs for the manta Sim of examples/quadrotor.py and for the FMU exported from
it (an exporter that does not build fails the fixture, never a skip), at 400 Hz frames.
"""
from __future__ import annotations

import math
import time

import pytest

from ardupilot_testkit import RATE, TICK_US, load_example, sim_model

from bridge.core.scheduler import LockstepOptions

DT = TICK_US / 1e6
S = math.sqrt(0.5)


def isclose3(a, b, tol) -> bool:
    return all(math.isclose(x, y, abs_tol=tol) for x, y in zip(a, b))


def test_replies_carry_fields_units_frames_and_read_level_rest(ap_model, ap_flight):
    flight = ap_flight(ap_model.make())
    r, (s,) = flight.run("--frames", "300", "--control", "hover", "--hover-pwm",
                         repr(ap_model.hover_pwm), "--rest-from", "100", "--rest-frames", "200")
    assert r["problems"] == [] and r["replies"] == 300 and r["timeouts"] == 0
    assert r["first_timestamps"] == [DT], "the answer to frame 0 is the state one frame later"
    assert r["dts"] == [DT], "the timestamp advances by exactly 1/frame_rate per frame"
    # hovering, the specific force reads as at rest, level
    accel = [a / r["rest_n"] for a in r["accel_sum"]]
    assert isclose3(accel, (0.0, 0.0, -9.81), 0.1), accel
    # manta's identity attitude faces east: FRD->NED is 90 deg of yaw, w = z = sqrt(1/2)
    q = r["last_state"]["quaternion"]
    assert isclose3(q, (S, 0.0, 0.0, S), 1e-3), q
    assert isclose3(r["first_positions"][0], (0.0, 0.0, 0.0), 1e-3)
    assert isclose3(r["last_state"]["position"], (0.0, 0.0, 0.0), 0.05)
    assert isclose3(r["last_state"]["velocity"], (0.0, 0.0, 0.0), 0.05)
    assert r["gyro_max"] < 0.05
    assert s.stats[0]["frames"] == 300 and s.ticks == 300


def test_a_climb_reads_up_as_negative_down_and_more_specific_force(ap_sim, ap_flight):
    mod = load_example()
    flight = ap_flight(ap_sim.make(noise=False))
    r, _ = flight.run("--frames", "200", "--control", "hover", "--hover-pwm", "1800",
                      "--rest-from", "0", "--rest-frames", "200")
    thrust = 4 * mod.MAX_THRUST * 0.8 ** 2          # N at throttle 0.8 (quadratic)
    a = thrust / mod.MASS - mod.G                   # m/s^2 up, air drag aside
    t = r["last_timestamp"]
    down, vdown = r["last_state"]["position"][2], r["last_state"]["velocity"][2]
    assert t == pytest.approx(200 * DT)
    assert -0.5 * a * t * t - 1e-6 < down < -0.95 * 0.5 * a * t * t, "NED: up is -z"
    assert -a * t - 1e-6 < vdown < -0.95 * a * t
    accel = [x / r["rest_n"] for x in r["accel_sum"]]
    assert isclose3(accel, (0.0, 0.0, -thrust / mod.MASS), 0.05), accel


def test_resends_are_answered_without_advancing(ap_model, ap_flight):
    flight = ap_flight(ap_model.make())
    r, (s,) = flight.run("--frames", "200", "--resend-every", "7", "--hover-pwm",
                         repr(ap_model.hover_pwm))
    assert r["problems"] == [] and r["replies"] == 200
    assert r["resends"] == 28 and r["resend_same"] == 28 and r["resend_bytes_same"] == 28
    assert r["dts"] == [DT]
    assert s.stats[0]["resends"] == 28 and s.stats[0]["frames"] == 200 and s.ticks == 200


def test_both_magics_fly_the_same(ap_sim, ap_flight):
    hashes = []
    for channels in ("16", "32"):
        flight = ap_flight(ap_sim.make(seed=5))
        r, _ = flight.run("--frames", "150", "--channels", channels, "--control", "hover",
                          "--zero-until", "40", "--hover-pwm", repr(ap_sim.hover_pwm))
        assert r["problems"] == [] and r["replies"] == 150 and r["dts"] == [DT]
        hashes.append(r["hash"])
    assert hashes[0] == hashes[1]


def test_hover_pwm_holds_altitude(ap_model, ap_flight):
    flight = ap_flight(ap_model.make(noise=False))
    r, _ = flight.run("--frames", "800", "--control", "hover", "--hover-pwm",
                      repr(ap_model.hover_pwm))
    # the peer sends whole microseconds: 1724.9 -> 1725 us is 3e-4 too much thrust
    assert abs(r["last_state"]["position"][2]) < 0.02, r["last_state"]["position"]
    assert abs(r["last_state"]["velocity"][2]) < 0.02


@pytest.mark.slow
def test_controller_in_the_peer_hovers_30s(ap_model, ap_flight):
    flight = ap_flight(ap_model.make())
    frames = 30 * RATE
    r, (s,) = flight.run("--frames", str(frames), "--control", "pid", "--hover-pwm",
                         repr(ap_model.hover_pwm), "--target-up", "2.0", "--up-every", "100")
    assert r["problems"] == [] and r["replies"] == frames and r["dts"] == [DT]
    assert r["last_timestamp"] == pytest.approx(30.0)
    ups = r["ups"]
    assert max(abs(u - 2.0) for u in ups[-40:]) < 0.3, ups[-40:]
    assert r["max_tilt_deg"] < 15.0
    assert s.stats[0]["frames"] == frames


def test_garbage_and_out_of_range_pwm_do_not_disturb_the_sim(ap_model, ap_flight):
    runs, stats = [], []
    for extra in ([], ["--garbage-every", "5", "--bad-pwm-at", "50,51,120"]):
        stepper = ap_model.make(seed=3)
        flight = ap_flight(stepper)
        r, (s,) = flight.run("--frames", "200", "--control", "hover", "--hover-pwm",
                             repr(ap_model.hover_pwm), *extra)
        assert r["problems"] == [] and r["replies"] == 200 and r["dts"] == [DT]
        assert all(math.isfinite(v) for vals in stepper.values().values() for v in vals)
        runs.append(r["hash"])
        stats.append((s.stats[0], flight.reporter.of("warning"), r))
    assert runs[0] == runs[1], "garbage or a rejected PWM changed the flight"
    st, warnings, r = stats[1]
    assert st["rejected_commands"] == 3 and st["frames"] == 200
    assert st["rejected_datagrams"] == r["garbage_sent"] > 0
    assert any("outside 800..2200 us" in w for w in warnings), warnings
    assert any("not a servo frame" in w for w in warnings), warnings


def test_pwm_beyond_its_range_is_clamped(ap_sim, ap_flight):
    flight = ap_flight(ap_sim.make())
    r, (s,) = flight.run("--frames", "60", "--clamp-at", "30")
    assert r["replies"] == 60 and s.stats[0]["clamped"] == 2
    assert s.stats[0]["rejected_commands"] == 0


def test_a_new_process_is_a_new_session_on_a_reset_world(ap_sim, ap_flight):
    flight = ap_flight(ap_sim.make(noise=False),
                       options=LockstepOptions(reset_on_reconnect=True))
    r, summaries = flight.run("--frames", "300", "--control", "zero", "--new-port-at", "100",
                              "--restart-at", "200", sessions=3)
    assert r["problems"] == [] and r["replies"] == 300 and r["sessions"] == 3
    assert len(set(r["source_ports"])) == 2
    assert r["first_timestamps"] == [DT] * 3, "each process starts from the reset world"
    assert [p[2] for p in r["first_positions"]] == pytest.approx([0.0] * 3, abs=1e-4)
    assert r["dts"] == [DT]
    assert [s.ticks for s in summaries] == [100, 100, 100]
    assert "frames now come from" in summaries[0].reason
    assert "frame_count went back from 99 to 0" in summaries[1].reason
    assert "nothing from ArduPilot" in summaries[2].reason


def test_a_frame_rate_mismatch_is_refused_naming_both_rates(ap_sim, ap_flight):
    stepper = ap_sim.make()
    flight = ap_flight(stepper)
    r, (s,) = flight.run("--frames", "50", "--rate", "1000", "--resend-after", "0.3",
                         "--max-resends", "1")
    assert r["replies"] == 2 and r["unanswered_frame"] == 2, "frame 0 (ArduPilot's start-up "\
        "1200 Hz) and frame 1 (the rate it derived from the first answer alone) are answered, "\
        "frame 2 at the wrong rate is not"
    assert "1000 Hz" in s.reason and f"{RATE} Hz" in s.reason and "SIM_RATE_HZ" in s.reason
    assert "--frame-rate 1000 and a model tick that divides 1000 us" in s.reason
    assert stepper.n == 2


@pytest.mark.parametrize("rate", [RATE - 2, RATE - 1, RATE + 1])
def test_a_rate_within_2_hz_is_the_bridges_own(ap_sim, ap_flight, rate):
    """A real ArduPilot stepped at the bridge's rate says it, 1 more toward a higher
    SIM_RATE_HZ or 1-2 less toward a lower one (follow.RATE_SLACK_HZ): it flies."""
    r, (s,) = ap_flight(ap_sim.make()).run("--frames", "40", "--rate", str(rate))
    assert r["replies"] == 40 and r["problems"] == [] and "Hz" not in (s.reason or "")


def test_frames_of_a_whole_number_of_ticks(ap_flight):
    model = sim_model(tick_us=TICK_US // 2)
    stepper = model.make()
    flight = ap_flight(stepper, frame_rate=RATE)
    r, (s,) = flight.run("--frames", "100", "--hover-pwm", repr(model.hover_pwm))
    assert r["dts"] == [DT] and r["replies"] == 100
    assert stepper.n == 200, "two model ticks per ArduPilot frame"


def test_real_time_pacing(ap_sim, ap_flight):
    flight = ap_flight(ap_sim.make(), options=LockstepOptions(speed=1.0))
    t0 = time.monotonic()
    r, _ = flight.run("--frames", "200")
    assert r["replies"] == 200
    assert time.monotonic() - t0 > 200 * DT * 0.9


@pytest.mark.slow
def test_a_pause_is_reported_by_the_watchdog_and_resumed(ap_sim, ap_flight):
    flight = ap_flight(ap_sim.make(), peer_timeout_s=2.5)
    r, (s,) = flight.run("--frames", "200", "--pause-at", "100", "--pause-s", "1.9")
    assert r["replies"] == 200 and r["timeouts"] == 0
    events = flight.reporter.of("watchdog")
    assert "waiting for a servo frame from ArduPilot instance 0" in events[0]
    assert "since sim time 0.250000 s (tick 100)" in events[0], events[0]
    assert "resumed" in events[1]
    # then the peer exits: the watchdog reports again, and silence ends the session
    assert s.stalls == 2 and "nothing from ArduPilot" in s.reason


def test_the_bridge_serves_the_next_process_after_a_refusal(ap_sim, ap_flight):
    import subprocess
    import sys

    from ardupilot_testkit import PEER, collect
    flight = ap_flight(ap_sim.make())
    # the refused process stays up, resending its frame 2 every 0.3 s meanwhile (9 s)
    refused = subprocess.Popen([sys.executable, str(PEER), "--port", str(flight.port),
                                "--frames", "20", "--rate", str(RATE + 3), "--resend-after",
                                "0.3", "--max-resends", "30"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    try:
        (s,) = flight.lockstep.serve(1, connect_timeout_s=60)
        assert f"{RATE + 3} Hz" in s.reason and f"SIM_RATE_HZ {RATE}" in s.reason
        r, (s,) = flight.run("--frames", "300", "--hover-pwm", repr(ap_sim.hover_pwm))
    finally:
        first = collect(refused, 60)
    assert first["replies"] == 2 and first["unanswered_frame"] == 2
    # the world goes on from the refused session's two frames (it is not reset)
    assert r["replies"] == 300 and r["first_timestamps"] == [3 * DT] and r["dts"] == [DT]
    assert s.stats[0]["refused_frames"] > 0, "the refused process's resends were not ignored"


def test_two_crafts_two_ardupilots(ap_flight):
    import importlib.util
    import subprocess
    import sys

    from ardupilot_testkit import PEER, ROOT, collect
    path = ROOT / "tests" / "support" / "standin.py"
    spec = importlib.util.spec_from_file_location("bridge_standin_for_ardupilot", path)
    standin = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(standin)
    flight = ap_flight(standin.StandinQuad(crafts=2, dt_us=TICK_US, noise=False))
    ports = [link.transport.port for link in flight.lockstep.links]
    assert len(set(ports)) == 2
    hover = repr(1000 + 1000 * standin.HOVER)
    procs = [subprocess.Popen([sys.executable, str(PEER), "--port", str(p), "--frames", "150",
                               "--hover-pwm", hover], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for p in ports]
    try:
        (s,) = flight.lockstep.serve(1, connect_timeout_s=60)
    finally:
        a, b = (collect(p, 60) for p in procs)
    assert a["replies"] == b["replies"] == 150 and a["dts"] == b["dts"] == [DT]
    assert a["problems"] == b["problems"] == []
    assert s.stats[0]["frames"] == s.stats[1]["frames"] == 150


def test_status_line_shows_the_flight(ap_sim, ap_flight):
    import io

    from bridge.observers.log import StatusLine
    buf = io.StringIO()
    flight = ap_flight(ap_sim.make(), observers=[StatusLine(buf, every_s=0.0)])
    r, _ = flight.run("--frames", "100", "--hover-pwm", repr(ap_sim.hover_pwm))
    text = buf.getvalue()
    assert r["replies"] == 100
    assert "quad: armed alt" in text and "x real time" in text, text[-300:]


def test_copies_queued_before_the_bridge_reads_are_answered_once(ap_sim, ap_flight):
    import socket
    import threading

    from bridge.ardupilot import wire
    flight = ap_flight(ap_sim.make())
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    peer.settimeout(2.0)
    to = ("127.0.0.1", flight.port)
    pwm = [round(ap_sim.hover_pwm)] * 4
    for _ in range(3):      # ArduPilot resent frame 0 while the bridge was not yet serving
        peer.sendto(wire.pack(1200, 0, pwm), to)
    server = threading.Thread(target=flight.lockstep.serve, args=(1,), daemon=True)
    server.start()
    try:
        first = peer.recv(65536)
        peer.settimeout(0.3)
        with pytest.raises(socket.timeout):
            peer.recv(65536)
        peer.settimeout(2.0)
        peer.sendto(wire.pack(RATE, 1, pwm), to)
        second = peer.recv(65536)
    finally:
        peer.close()
        server.join(10)
    assert b'"timestamp":0.002500' in first and b'"timestamp":0.005000' in second
    assert flight.lockstep.links[0].stats["coalesced"] == 2
