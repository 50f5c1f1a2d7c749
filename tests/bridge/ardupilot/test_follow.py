"""The bridge following ArduPilot's own frame rate (bridge/ardupilot/follow.py) against the
ArduPilot peer process: its start-up 1200 Hz frame, then the rate of its SIM_RATE_HZ."""
from __future__ import annotations

import math
import subprocess
import sys

import pytest

from ardupilot_testkit import EXAMPLE, PEER, collect, load_example
from peer_process import start_sitl

from bridge.ardupilot.follow import RateFollower

START = 1200                    # ArduPilot's rate_hz before it has seen a physics step


@pytest.fixture(scope="module")
def example():
    return load_example()


def follower(example, **kw) -> RateFollower:
    return RateFollower(example.build(noise=False), **kw)


def hover_pwm(example) -> str:
    return repr(1000.0 + 1000.0 * example.hover_throttle())


@pytest.mark.parametrize("rate", [1200, 400, 1000, 2000])
def test_the_model_steps_at_the_rate_ardupilot_announces(example, ap_flight, rate):
    stepper = follower(example)
    flight = ap_flight(stepper)
    frames = 300
    r, (s,) = flight.run("--frames", str(frames), "--rate", str(rate), "--first-rate",
                         str(START), "--hover-pwm", hover_pwm(example))
    assert r["problems"] == [] and r["replies"] == frames and r["timeouts"] == 0
    # frame 0 asked for 1/1200 s, every later one for 1/rate: the exact clock, to the ns
    assert r["first_timestamps"] == [pytest.approx(1 / START, abs=1e-9)]
    assert r["last_timestamp"] == pytest.approx(1 / START + (frames - 1) / rate, abs=1e-9)
    assert all(abs(d - 1 / rate) <= 1.01e-9 for d in r["dts"]), r["dts"]
    assert stepper.rate == rate and stepper.inner.sim.dt == pytest.approx(1 / rate, rel=1e-15)
    assert stepper.n == frames and s.ticks == frames
    # hovering at the hover throttle in the air: the physics at 1/rate s holds it there
    assert abs(r["last_state"]["velocity"][2]) < 0.05
    # the scheduler's clock (flight log, pacing) counts whole-us frames: within 0.5 us a frame
    exact_us = (1 / START + (frames - 1) / rate) * 1e6
    assert abs(flight.lockstep.time_us(frames) - exact_us) <= 0.5 * frames


def test_rates_within_a_hertz_are_ardupilots_rounding_not_a_new_rate(example, ap_flight):
    stepper = follower(example)
    flight = ap_flight(stepper)
    r, _ = flight.run("--frames", "100", "--rate", str(START - 1), "--hover-pwm",
                      hover_pwm(example))
    assert r["replies"] == 100 and r["problems"] == []
    assert stepper.rate == START and list(stepper._cache) == [START]
    assert r["last_timestamp"] == pytest.approx(100 / START, abs=1e-9)


def test_a_new_process_at_another_rate_is_followed_and_ticks_are_cached(example, ap_flight):
    stepper = follower(example)
    flight = ap_flight(stepper)
    port = str(flight.port)
    results = []
    for rate in ("400", "2000", "400"):
        proc = subprocess.Popen([sys.executable, str(PEER), "--port", port, "--frames", "80",
                                 "--rate", rate, "--hover-pwm", hover_pwm(example)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        (s,) = flight.lockstep.serve(1, connect_timeout_s=60)
        results.append((collect(proc, 60), s, stepper.rate, stepper.inner))
    for (r, s, followed, _), rate in zip(results, (400, 2000, 400)):
        assert r["replies"] == 80 and followed == rate
        # (a process that rejoins goes on from the world's sim time: see bridge/fleet.py)
        assert all(abs(d - 1 / rate) <= 1.01e-9 for d in r["dts"]), r["dts"]
    assert sorted(stepper._cache) == [400, START, 2000], "one compiled tick per rate"
    assert results[0][3] is results[2][3], "a rate seen before reuses its compiled tick"


def test_the_followed_sim_clock_and_state_carry_over_a_switch(example):
    stepper = follower(example)
    stepper.reset()
    stepper.step({})
    t_before = stepper.inner.sim.t
    z_before = stepper.values()["quad.position"][2]
    assert stepper.follow(500) and stepper.inner.sim.t == pytest.approx(t_before)
    assert stepper.values()["quad.position"][2] == pytest.approx(z_before, abs=0)
    stepper.step({})
    assert stepper.inner.sim.t == pytest.approx(1 / START + 1 / 500)
    assert float(stepper.clock) == pytest.approx(1 / START + 1 / 500, abs=0)
    assert stepper.clock_ns() == round(stepper.clock * 10**9) == 1_000_000_000 * 17 // 6000


@pytest.mark.parametrize("bad", [0, 70000, 12.5])
def test_a_rate_ardupilot_cannot_announce_is_refused(example, bad):
    with pytest.raises(ValueError, match="whole number of Hz in 1..65535"):
        follower(example, rate=bad)


def test_sitl_follows_ardupilot_at_its_defaults(tmp_path):
    """`manta sitl examples/px4_quadrotor.py --autopilot ardupilot` with no rate options, as
    a new user runs it against `arducopter --defaults copter.parm` (SIM_RATE_HZ 1200)."""
    model = EXAMPLE.parent / "px4_quadrotor.py"
    proc, port, lines = start_sitl(str(model), "--autopilot", "ardupilot", "--port", "0",
                                   "--speed", "max", "--sessions", "1", "--log", str(tmp_path),
                                   "--quiet", "--no-plot")
    peer = subprocess.Popen([sys.executable, str(PEER), "--port", str(port), "--frames", "600",
                             "--rate", str(START), "--control", "zero"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    r = collect(peer, 120)
    proc.terminate()
    out, err = proc.communicate(timeout=60)
    assert "following ArduPilot's frame_rate" in "".join(lines)
    assert r["replies"] == 600 and r["problems"] == [] and "refused" not in err
    assert r["last_timestamp"] == pytest.approx(600 / START, abs=1e-9)
    assert all(math.isclose(d, 1 / START, abs_tol=1.01e-9) for d in r["dts"])
