"""A PX4 and an ArduPilot in one world, on one clock, against real peer processes: PX4 served
every 4 ms (its IMU), ArduPilot every 1 ms (1000 Hz frames), the world at 1 ms. Each is killed
with SIGKILL in turn while the other flies on, and a new process rejoins its craft."""
from __future__ import annotations

import re
import time

import pytest
from fleet_peers import AP_PEER, PX4_PEER, Script, kill9, spawn, strictly_increasing
from peer_process import collect

from bridge.ardupilot.codec import ArduPilotOptions
from bridge.autopilots import ARDUPILOT, PX4
from bridge.fleet import Frames, Pilot, fleet_lockstep, frames_for
from bridge.core.report import Collect
from bridge.core.scheduler import LockstepOptions, close

from .test_fleet_peers import pid, swarm_stepper

TICK = 1000


def ap_pid(port: int, frames: int, rate: int = 1000) -> list[str]:
    import quadrotor
    return ["--port", str(port), "--frames", str(frames), "--rate", str(rate), "--control", "pid",
            "--hover-pwm", repr(1000 + 1000 * quadrotor.hover_throttle()), "--target-up", "1.0",
            "--up-every", "100"]


def test_the_frame_plan_of_two_protocols():
    px4, ap = Pilot("a", "px4"), Pilot("b", "ardupilot")
    assert frames_for(1000, [px4, ap], 1000) == Frames(1000, 1, {"px4": 4, "ardupilot": 1})
    assert frames_for(500, [px4, ap], 400) == Frames(500, 1, {"px4": 8, "ardupilot": 5})
    assert frames_for(500, [px4, ap], 1000) == Frames(1000, 2, {"px4": 4, "ardupilot": 1}), \
        "a 1 ms world tick: 2 model ticks"
    assert frames_for(2500, [ap], None) == Frames(2500, 1, {"ardupilot": 1})
    assert frames_for(2500, [ap], None).frame_us(ARDUPILOT) == 2500     # 400 Hz frames
    assert frames_for(500, [ap], 1000) == Frames(1000, 2, {"ardupilot": 1})
    assert frames_for(4000, [px4], None) == Frames(4000, 1, {"px4": 1})
    assert frames_for(500, [px4, ap], 400).frame_us(PX4) == 4000
    with pytest.raises(ValueError, match="PX4's 4000 us sensor step is not a whole number"):
        frames_for(1250, [px4, ap], 400)
    with pytest.raises(ValueError, match="autopilot 'inav' is not one of px4, ardupilot"):
        Pilot("a", "inav")


def test_each_ardupilot_of_a_fleet_frames_at_a_rate_of_its_own():
    px4, ap = Pilot("a", "px4"), Pilot("b", "ardupilot")
    own = [px4, Pilot("b", "ardupilot", frame_rate=1000), Pilot("c", "ardupilot", frame_rate=400)]
    plan = frames_for(500, own, None)
    assert plan == Frames(500, 1, {"px4": 8}, {"b": 2, "c": 5}), "a 500 us world"
    assert [plan.frame_us(PX4), plan.frame_us(ARDUPILOT, "b"), plan.frame_us(ARDUPILOT, "c")] \
        == [4000, 1000, 2500]
    assert frames_for(1000, [px4, ap, Pilot("c", "ardupilot", frame_rate=500)], 1000) == \
        Frames(1000, 1, {"px4": 4, "ardupilot": 1}, {"c": 2}), "the others at --frame-rate"
    assert frames_for(1000, [Pilot("b", "ardupilot", frame_rate=1000),
                             Pilot("c", "ardupilot", frame_rate=250)], None) == \
        Frames(1000, 1, {}, {"b": 1, "c": 4}), "two ArduPilots alone, each its own"
    with pytest.raises(ValueError, match=r"craft 'c' \(frame_rate 400\): ArduPilot frames at "
                                         r"400 Hz \(2500 us\) are not a whole number of the "
                                         r"model's 1000 us ticks"):
        frames_for(1000, [px4, Pilot("c", "ardupilot", frame_rate=400)], None)
    with pytest.raises(ValueError, match=r"craft 'c' \(frame_rate 1200\): .*not a whole number "
                                         "of microseconds"):
        frames_for(1000, [px4, Pilot("c", "ardupilot", frame_rate=1200)], None)
    with pytest.raises(ValueError, match="craft 'a': frame_rate is for an autopilot that frames "
                                         "at its own rate .*PX4 steps at its own 4000 us"):
        Pilot("a", "px4", frame_rate=250)
    for bad in (0, 1.5, True, "400"):
        with pytest.raises(ValueError, match=f"craft 'b': frame_rate {bad!r}: a whole number"):
            Pilot("b", "ardupilot", frame_rate=bad)


def test_the_map_file_gives_a_craft_its_frame_rate(tmp_path):
    from bridge.fleet import load_pilots, plan_pilots
    from bridge.maps.mapping import load_map
    path = tmp_path / "fleet.toml"
    path.write_text('[crafts.quad0]\nautopilot = "px4"\n[crafts.quad1]\nautopilot = '
                    '"ardupilot"\nframe_rate = 400\n')
    pilots = plan_pilots(["quad0", "quad1"], given=load_pilots(str(path)))
    assert [(p.craft, p.autopilot, p.frame_rate) for p in pilots] == \
        [("quad0", PX4, None), ("quad1", ARDUPILOT, 400)]
    load_map(str(path))         # the signal map reads the fleet's keys as not its own


@pytest.mark.slow
def test_px4_and_ardupilot_in_one_world_each_survives_the_other():
    rep = Collect()
    script = Script(trace=("quad0.position", "quad1.position"))
    ls = fleet_lockstep(swarm_stepper(2, dt_us=TICK),
                        pilots=[Pilot("quad0", "px4"), Pilot("quad1", "ardupilot")],
                        px4_port=0, ardupilot_port=0, frame_rate=1000, reporter=rep,
                        observers=[script], ardupilot_options=ArduPilotOptions(peer_timeout_s=5),
                        lockstep=LockstepOptions(prestart_speed=None))
    assert ls.dt_us == TICK and ls.periods == [4, 1]
    px4_port, ap_port = (link.transport.port for link in ls.links)
    px4_0 = spawn(PX4_PEER, *pid(px4_port, 10 ** 6), output=False)
    ap_0 = spawn(AP_PEER, *ap_pid(ap_port, 10 ** 6), output=False)
    later: dict = {}
    kill_px4, kill_ap = 4000, 12000
    script.at(kill_px4, lambda: kill9(px4_0))
    script.at(kill_px4 + 400, lambda: later.update(px4=spawn(PX4_PEER, *pid(px4_port, 3500))))
    script.at(kill_ap, lambda: kill9(ap_0))
    script.when(lambda n: n > kill_ap and not ls.links[1].joined,
                lambda: later.update(ap=spawn(AP_PEER, *ap_pid(ap_port, 2000))))
    try:
        (s,) = ls.serve(1, connect_timeout_s=90)
    finally:
        close(ls)
        px4_1 = collect(later["px4"], 120) if "px4" in later else None
        ap_1 = collect(later["ap"], 120) if "ap" in later else None
    assert strictly_increasing(script.times)
    up0, up1 = (script.trace[f"quad{k}.position"] for k in (0, 1))
    px4_gone, ap_gone = (next(v for v in s.vehicles if v.craft == c) for c in ("quad0", "quad1"))
    # while PX4 was away, ArduPilot's craft hovered on; and the other way round
    px4_away = range(px4_gone.left_us // TICK, _joined_tick(rep, "quad0")[1])
    assert up0[px4_away[-1]][2] < up0[px4_away[0]][2] - 0.5, "PX4's craft fell, motors off"
    assert max(abs(up1[n][2] - 1.0) for n in px4_away) < 0.35
    ap_away = range(ap_gone.left_us // TICK, _joined_tick(rep, "quad1")[1])
    assert max(abs(up0[n][2] - 1.0) for n in ap_away) < 0.35
    assert "while the others fly; let go" in ap_gone.reason
    # each rejoined at the world's time, in its own protocol's step
    j_px4, j_ap = _joined_tick(rep, "quad0")[1], _joined_tick(rep, "quad1")[1]
    assert j_px4 % 4 == 0 and px4_1["first_time_us"] == ls.time_us(j_px4)
    assert px4_1["sensor"] == 3500 and px4_1["dt_set"] == [4000], "PX4 stepped at 4 ms"
    assert ap_1["first_timestamps"] == [pytest.approx(ls.time_us(j_ap + 1) / 1e6)]
    assert ap_1["replies"] == 2000 and ap_1["dts"] == [0.001] and ap_1["problems"] == []


def _joined_tick(rep: Collect, craft: str) -> list[int]:
    return [int(re.search(r"\(tick (\d+)\)", m).group(1)) for m in rep.of("session")
            if f"joined craft '{craft}'" in m]


@pytest.mark.slow
def test_50_kill_9_and_restart_cycles_of_ardupilot_beside_a_px4_leak_nothing():
    from fleet_peers import Cycler, serve_cycles
    script = Script()
    ls = fleet_lockstep(swarm_stepper(2, dt_us=TICK),
                        pilots=[Pilot("quad0", "px4"), Pilot("quad1", "ardupilot")],
                        px4_port=0, ardupilot_port=0, frame_rate=1000, reporter=Collect(),
                        ardupilot_options=ArduPilotOptions(peer_timeout_s=1.0),
                        lockstep=LockstepOptions(prestart_speed=None, leave_after_s=0.3))
    px4_port, ap_port = (link.transport.port for link in ls.links)
    survivor = spawn(PX4_PEER, *pid(px4_port, 10 ** 8), output=False)
    cycler = Cycler(ls, 1, lambda: spawn(AP_PEER, "--port", str(ap_port), "--frames",
                                         str(10 ** 8), "--rate", "1000", "--control", "zero",
                                         output=False),
                    cycles=50, key="frames", finish=lambda: kill9(survivor))
    s = serve_cycles(ls, cycler, survivor, script)
    assert cycler.done == 50
    assert len([v for v in s.vehicles if v.craft == "quad1"]) == 50
    assert len([v for v in s.vehicles if v.craft == "quad0"]) == 1, "PX4 flew through them all"
    assert strictly_increasing(script.times)
    warm, last = cycler.samples["warm"], cycler.samples["last"]
    fds, thr, rss, socks = (b - a for a, b in zip(warm, last))
    assert (fds, thr, socks) == (0, 0, 0), (warm, last)
    assert rss < 4096, f"resident memory grew by {rss} KiB over 44 cycles"


def test_a_fleet_refuses_overrides_for_crafts_it_does_not_fly():
    from bridge.fleet import plan_pilots
    from bridge.maps.mapping import MappingError

    from standin import StandinQuad
    stepper = StandinQuad(crafts=2)
    pilots = [Pilot("quad0", "px4"), Pilot("quad1", "px4")]
    for overrides, says in (({"quad7": {"mag": None}}, "crafts ['quad7'] that are not flown"),
                            ({None: {"mag": None}}, "the map names no craft but 2 crafts")):
        with pytest.raises(MappingError, match=re.escape(says)):
            fleet_lockstep(stepper, pilots=pilots, overrides=overrides, px4_port=0)
    with pytest.raises(MappingError, match=r"crafts \['quad9'\] that are not flown"):
        plan_pilots(["quad0"], given={"quad9": {"autopilot": "px4"}})


@pytest.mark.slow
def test_two_ardupilots_each_at_its_own_rate_fly_beside_a_px4():
    """PX4 every 4 ms, one ArduPilot at 1000 Hz and one at 400 Hz (their crafts' frame_rate), on
    one 500 us clock: each sees exactly its own lockstep."""
    from peer_process import collect
    ticks = 1600                                  # 0.8 s
    ls = fleet_lockstep(swarm_stepper(3, dt_us=500),
                        pilots=[Pilot("quad0", "px4"),
                                Pilot("quad1", "ardupilot", frame_rate=1000),
                                Pilot("quad2", "ardupilot", frame_rate=400)],
                        px4_port=0, ardupilot_port=0, reporter=Collect(),
                        lockstep=LockstepOptions(prestart_speed=None, max_ticks=ticks))
    assert ls.dt_us == 500 and ls.periods == [8, 2, 5]
    assert [link.name.split(" (")[0] for link in ls.links] == \
        ["PX4 instance 0", "ArduPilot instance 0", "ArduPilot instance 1"]
    px4_port, fast, slow = (link.transport.port for link in ls.links)
    frames = {1000: ticks // 2 - 1, 400: ticks // 5 - 1}
    peers = [spawn(PX4_PEER, *pid(px4_port, ticks // 8 - 5)),
             spawn(AP_PEER, *ap_pid(fast, frames[1000])),
             spawn(AP_PEER, *ap_pid(slow, frames[400], rate=400))]
    try:
        (s,) = ls.serve(1, connect_timeout_s=90)
    finally:
        close(ls)
        px4, r1000, r400 = (collect(p, 60) for p in peers)
    assert px4["dt_set"] == [4000] and px4["nonpositive_time"] == 0
    for r, rate in ((r1000, 1000), (r400, 400)):
        assert r["replies"] == frames[rate] and r["problems"] == [], r
        assert r["dts"] == [pytest.approx(1 / rate)], (rate, r["dts"])
    assert not [v for v in s.vehicles if "sends frames at" in (v.reason or "")]


@pytest.mark.parametrize("sim_rate", [1200, 1000, 400])
def test_an_ardupilot_deriving_its_rate_as_the_real_one_flies_beside_a_px4(sim_rate):
    """The real ArduCopter in a mixed fleet (issue 25 item 6): its frame_rate is the rate it
    derives from the answers' timestamps (SIM_JSON.cpp), 1200 at start-up, then 1 / the first
    answer's timestamp (2 ms: the fleet's clock starts at one tick) = 500 Hz moved 1 Hz toward
    its SIM_RATE_HZ, then the bridge's 1000 Hz moved 1 Hz toward it: none of the first frames
    is judged, only those after an answer that stepped one frame. At ArduCopter's default
    SIM_RATE_HZ 1200 and at 1000 and 400 it flies every frame, none refused."""
    from peer_process import collect
    rep = Collect()
    ls = fleet_lockstep(swarm_stepper(2, dt_us=TICK),
                        pilots=[Pilot("quad0", "px4"), Pilot("quad1", "ardupilot")],
                        px4_port=0, ardupilot_port=0, reporter=rep,
                        lockstep=LockstepOptions(prestart_speed=None, max_ticks=400))
    assert ls.periods == [4, 1]
    px4_port, ap_port = (link.transport.port for link in ls.links)
    frames = 399
    px4 = spawn(PX4_PEER, *pid(px4_port, 100))
    ap = spawn(AP_PEER, *[a for a in ap_pid(ap_port, frames) if a not in ("--rate", "1000")],
               "--sim-rate", str(sim_rate))
    try:
        (s,) = ls.serve(1, connect_timeout_s=90)
    finally:
        close(ls)
        r = collect(ap, 60)
        collect(px4, 60)
    # 1200 at start-up; 500 (the first answer at 2 ms) moved 1 Hz toward SIM_RATE_HZ (twice
    # when an answer repeats, as to a resend of frame 0 while the fleet waited for PX4); then
    # 1000 moved toward it, truncated (999.9999 - 1 -> 998)
    step = 1 if sim_rate > 500 else -1
    assert r["rates_sent"][:2] == [1200, 500 + step], r["rates_sent"]
    allowed = {1200: {1000, 1001}, 1000: {999, 1000}, 400: {998, 999}}[sim_rate]
    assert set(r["rates_sent"][2:]) - {500 + 2 * step} <= allowed, r["rates_sent"]
    assert set(r["rates_sent"][2:]) & allowed, "it came to the bridge's rate"
    assert r["replies"] == frames and r["problems"] == [] and r["dts"] == [0.001]
    ap_v = next(v for v in s.vehicles if v.craft == "quad1")
    assert ap_v.stats["refused_frames"] == 0 and "sends frames at" not in (ap_v.reason or "")
    assert not [m for m in rep.of("session") if "left craft 'quad1'" in m and "Hz" in m]
    # over its judged frames the bridge learnt which way its SIM_RATE_HZ lies, and said it once
    lean = {1200: 1, 1000: 0, 400: -1}[sim_rate]
    assert ls.links[1].lean == lean
    said = [m for m in rep.of("info") if "SIM_RATE_HZ is" in m]
    assert len(said) == (lean != 0) and all(
        ("above" if lean > 0 else "below") + " the bridge's 1000 Hz" in m for m in said), said


def test_an_answer_sent_again_at_start_up_does_not_get_the_real_ardupilot_refused():
    """Seen with the real ArduCopter beside a real PX4 on a loaded machine: the bridge was slow
    to answer frame 0, ArduPilot resent it, the bridge answered the resend too, and ArduPilot
    read that second copy as the answer to frame 1: a step of 0, after which it keeps its rate
    (501) and moves 1 Hz toward SIM_RATE_HZ, so frame 2 said 502 Hz, right after an answer that
    had stepped one frame. That frame is ArduPilot keeping its rate, not another rate: it flies
    on (ap_peer reads replies one per frame, as SIM_JSON does)."""
    from peer_process import collect
    rep, script = Collect(), Script()
    ls = fleet_lockstep(swarm_stepper(2, dt_us=TICK),
                        pilots=[Pilot("quad0", "px4"), Pilot("quad1", "ardupilot")],
                        px4_port=0, ardupilot_port=0, reporter=rep, observers=[script],
                        lockstep=LockstepOptions(prestart_speed=None, max_ticks=300))
    px4_port, ap_port = (link.transport.port for link in ls.links)
    script.at(0, lambda: time.sleep(0.5))          # the answer to frame 0 is late
    px4 = spawn(PX4_PEER, *pid(px4_port, 70))
    ap = spawn(AP_PEER, *[a for a in ap_pid(ap_port, 299) if a not in ("--rate", "1000")],
               "--sim-rate", "1200", "--resend-after", "0.2", "--max-resends", "300")
    try:
        (s,) = ls.serve(1, connect_timeout_s=90)
    finally:
        close(ls)
        r = collect(ap, 60)
        collect(px4, 60)
    assert 502 in r["rates_sent"] and r["timeouts"] >= 1, r["rates_sent"]   # it happened
    ap_v = next(v for v in s.vehicles if v.craft == "quad1")
    assert "sends frames at" not in (ap_v.reason or ""), ap_v.reason
    assert ap_v.stats["resends"] >= 1 and r["replies"] == 299 and r["problems"] == []
