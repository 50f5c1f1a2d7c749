"""Per-vehicle sessions in one world, over the in-memory transport (no sockets): an autopilot
leaves, the others fly on, its craft's actuators go safe, it rejoins at the world's time."""
from __future__ import annotations

import pytest

from bridge.maps.mapping import infer_mappings
from bridge.px4.assemble import px4_links, px4_lockstep
from bridge.core.report import Collect
from bridge.core.scheduler import Lockstep, LockstepOptions
from bridge.transports.memory import MemoryTransport

from standin import StandinQuad
from .core.test_scheduler import Px4Like

DT = 4000


class AtTick:
    """An observer running `actions[n]()` after tick n is stepped."""

    def __init__(self, actions) -> None:
        self.actions = dict(actions)

    def on_session_start(self, links, dt_us) -> None: ...

    def on_tick(self, n, time_us, values, links) -> None:
        action = self.actions.pop(n, None)
        if action:
            action()

    def on_session_end(self, summary) -> None: ...


def fleet(crafts: int, actions=(), stepper=None, **options):
    peers = [Px4Like(silent=0, value=0.9) for _ in range(crafts)]
    transports = [MemoryTransport(p) for p in peers]
    rep = Collect()
    ls = px4_lockstep(stepper or StandinQuad(crafts=crafts), transports=transports, reporter=rep,
                      observers=[AtTick(actions)],
                      lockstep=LockstepOptions(**{"prestart_speed": None, **options}))
    return ls, transports, peers, rep


def test_one_autopilot_leaving_does_not_stop_the_others():
    stepper = StandinQuad(crafts=3)
    ls, ts, peers, rep = fleet(3, {50: lambda: ts[1].hangup()}, stepper, max_ticks=200)
    (s,) = ls.serve(1)
    assert s.ticks == 200 and s.reason == "reached max_ticks = 200"
    assert len(peers[0].sensors) == len(peers[2].sensors) == 200
    assert len(peers[1].sensors) == 51      # ticks 0..50: tick 51's publish finds it gone
    (left, *_) = s.vehicles
    assert left.craft == "quad1" and left.left_us == ls.time_us(51) and "hung up" in left.reason
    assert any("left craft 'quad1' at sim time 0.208000 s (tick 51)" in m and
               "motors off" in m and "flying on: quad0, quad2" in m for m in rep.of("session"))
    assert stepper.x["quad1"]["u"] == [0.0] * 4, "the left craft's motors are off"
    assert stepper.x["quad0"]["u"] == pytest.approx([0.9] * 4) and stepper.x["quad2"]["p"][2] > 1.0


def test_a_reconnecting_autopilot_rejoins_its_craft_at_the_world_time():
    ls, ts, peers, rep = fleet(2, max_ticks=300)
    rejoined = Px4Like(silent=3, value=0.9)

    def reconnect():
        ts[1].responder = rejoined
        ts[1].connect()

    ls.observers[0].actions.update({40: lambda: ts[1].hangup(), 120: reconnect})
    (s,) = ls.serve(1)
    assert s.ticks == 300
    assert rejoined.sensors[0] == ls.time_us(121), "its first HIL_SENSOR is the world's time"
    assert rejoined.sensors == [ls.time_us(n) for n in range(121, 300)]
    assert any("joined craft 'quad1' at sim time 0.488000 s (tick 121)" in m
               for m in rep.of("session"))
    assert ls.links[1].armed and ls.links[1].stats["actuator"] == 179 - 3
    assert peers[0].sensors == [ls.time_us(n) for n in range(300)], "the other never paused"


def test_with_every_autopilot_gone_the_world_waits_and_keeps_its_state():
    stepper = StandinQuad()
    ls, (t,), _, rep = fleet(1, {30: lambda: t.hangup()}, stepper)
    (first,) = ls.serve(1)
    assert first.ticks == 31 and "peer gone" in first.reason
    held = [list(v) for v in stepper.values().values()]
    later = Px4Like(silent=0)
    t.responder = later
    t.connect()
    ls.options = LockstepOptions(prestart_speed=None, max_ticks=10)
    (second,) = ls.serve(1)
    assert later.sensors[0] == ls.time_us(31), "the clock goes on from where it stopped"
    assert second.ticks == 10 and stepper.n == 41 and held != [list(v) for v in
                                                                  stepper.values().values()]


def test_reset_on_reconnect_ends_the_session_for_all_and_restarts_the_world():
    stepper = StandinQuad(crafts=2)
    ls, ts, peers, _ = fleet(2, {50: lambda: ts[1].hangup()}, stepper, reset_on_reconnect=True)
    (s,) = ls.serve(1)
    assert s.ticks == 51 and "peer gone" in s.reason
    assert len(peers[0].sensors) == 52 and not ls.links[0].joined
    ts[1].connect()
    ts[0].connect()
    ls.observers[0].actions = {}
    ls.options = LockstepOptions(prestart_speed=None, max_ticks=5, reset_on_reconnect=True)
    ls.serve(1)
    assert peers[0].sensors[52] == DT, "the next session starts from the initial state"


def test_a_silent_autopilot_is_let_go_so_the_others_fly_on():
    ls, ts, peers, rep = fleet(2, max_ticks=120, watchdog_s=0.05, leave_after_s=0.2)
    ts[1].responder = Px4Like(silent=0, stop_after=30)
    (s,) = ls.serve(1)
    assert s.ticks == 120 and len(peers[0].sensors) == 120
    (gone,) = s.vehicles[:1]
    assert gone.craft == "quad1" and "while the others fly; let go" in gone.reason


def test_each_link_is_served_at_its_own_period():
    stepper = StandinQuad(crafts=2, dt_us=1000)
    maps = infer_mappings(stepper.signals)
    fast, slow = Px4Like(silent=0), Px4Like(silent=0)
    links = px4_links(maps, [MemoryTransport(fast), MemoryTransport(slow)], dt_us=1000)
    links[1].codec.dt_us = 4000
    ls = Lockstep(stepper, links, periods=[1, 4], reporter=Collect(),
                  options=LockstepOptions(prestart_speed=None, max_ticks=40))
    ls.serve(1)
    assert fast.sensors == [1000 * (n + 1) for n in range(40)]
    assert slow.sensors == [1000 * (n + 1) for n in range(0, 40, 4)], "every 4 ticks, in step"
    assert stepper.steps == 40, "one world step per tick, for both"


def test_the_world_steps_once_per_tick_whatever_the_fleet():
    stepper = StandinQuad(crafts=5)
    ls, *_ = fleet(5, stepper=stepper, max_ticks=77)
    ls.serve(1)
    assert stepper.steps == 77


def test_safe_inputs_are_the_idle_command_of_each_protocol():
    from bridge.ardupilot.channels import infer_ardupilot_mappings
    from bridge.ardupilot.codec import ArduPilotCodec
    from bridge.ardupilot.link import ArduPilotLink
    stepper = StandinQuad()
    acts = {0: {"input": "quad.m1.throttle", "min": 0.1, "max": 1.0},
            1: {"input": "quad.m2.throttle", "min": -1.0, "max": 1.0}}
    (m,) = infer_mappings(stepper.signals, overrides={"quad": {"actuators": acts}})
    (link,) = px4_links([m], [MemoryTransport()], dt_us=DT)
    # PX4 disarmed sends controls 0: a motor at the bottom of its range, a servo centred
    assert link.safe_inputs() == {"quad.m1.throttle": 0.1, "quad.m2.throttle": 0.0}
    (apm,) = infer_ardupilot_mappings(stepper.signals, {"quad": {"actuators": acts}})
    ap = ArduPilotLink.__new__(ArduPilotLink)
    ap.codec = ArduPilotCodec(apm)
    # ArduPilot's idle is no pulse (pwm 0): every channel's input at its pwm_min end
    assert ap.safe_inputs() == {"quad.m1.throttle": 0.1, "quad.m2.throttle": -1.0}


def test_a_swarm_of_crafts_is_stepped_by_one_call_of_the_world_tick_per_tick():
    import swarm
    from bridge.steppers import SimStepper
    stepper = SimStepper.from_world(swarm.build(n=3, ground=False), seed=0)
    sim, calls, commanded = stepper.sim, [], []
    advance, set_inputs = sim.advance, sim.set_inputs      # the stepper's one way in per tick

    def counted_advance():
        calls.append(1)
        advance()

    def noted_inputs(inputs):
        commanded.append(sorted({name.split(".")[0] for name in inputs}))
        set_inputs(inputs)

    sim.advance, sim.set_inputs = counted_advance, noted_inputs
    ls, *_ = fleet(3, stepper=stepper, max_ticks=40)
    (s,) = ls.serve(1)
    crafts = sorted(slot.name[: -len(".attitude")] for slot in sim.tick.state.slots
                    if slot.name.count(".") == 1 and slot.name.endswith(".attitude"))
    assert crafts == ["quad0", "quad1", "quad2"], "one compiled tick holds the three crafts"
    assert s.ticks == 40 and len(calls) == 40, "one world step per lockstep tick"
    assert len(commanded) == 40 and all(c == crafts for c in commanded), \
        "every craft's command goes into that one step"
    assert stepper.values()["quad2.position"][2] > 0.0, "0.9 throttle climbs"


def test_status_line_and_log_show_a_craft_without_its_autopilot(tmp_path):
    import io

    from bridge.observers.log import FlightLog, StatusLine
    stream = io.StringIO()
    ls, ts, _, _ = fleet(2, {100: lambda: ts[1].hangup()}, max_ticks=300)
    ls.observers += [StatusLine(stream, every_s=0.0), FlightLog(tmp_path, rate=250, plot=False)]
    ls.serve(1)
    lines = stream.getvalue().split("\r")
    assert "quad0: armed" in lines[-1] and "quad1: no autopilot" in lines[-1]
    assert any("quad1: armed" in line for line in lines[:100])
    rows = (tmp_path / "flight_1.csv").read_text().splitlines()
    header = rows[0].split(",")
    armed, m1 = header.index("quad1.armed"), header.index("quad1.controls[0]")
    before, after = rows[50].split(","), rows[-1].split(",")
    assert (before[armed], before[m1]) == ("1", "0.9")
    assert (after[armed], after[m1]) == ("0", "nan"), "left: disarmed, no controls"
