"""Per-vehicle sessions against real peer processes speaking PX4's side
(tests/support/px4_peer.py): three PX4s fly three quadrotors of one world (examples/swarm.py); one is killed with SIGKILL
mid-flight, the others fly on, a new process takes its port and flies its craft again."""
from __future__ import annotations

import re

import pytest
from fleet_peers import PX4_PEER, Script, kill9, serve_and_collect, spawn, strictly_increasing

from bridge.core.report import Collect
from bridge.core.scheduler import LockstepOptions
from bridge.px4.assemble import px4_lockstep

G = 9.81
DT_S = 0.004


def swarm_stepper(n: int, *, dt_us: int = 4000, ground: bool = True):
    import swarm
    from bridge.steppers import SimStepper
    return SimStepper.from_world(swarm.build(n=n, ground=ground), dt_us=dt_us, seed=1)


def hover() -> str:
    import quadrotor
    return repr(quadrotor.hover_throttle())


def pid(port: int, ticks: int, target_up: float = 1.0) -> list[str]:
    return ["fly", "--port", str(port), "--ticks", str(ticks), "--control", "pid", "--hover",
            hover(), "--target-up", str(target_up), "--armed"]


def test_kill_9_one_of_three_px4s_the_others_fly_on_and_it_rejoins():
    stepper = swarm_stepper(3)
    rep, script = Collect(), Script(trace=("quad1.velocity", "quad1.position"))
    ls = px4_lockstep(stepper, port=0, reporter=rep, observers=[script],
                      lockstep=LockstepOptions(prestart_speed=None))
    ports = [link.transport.port for link in ls.links]
    kill_at, restart_at = 1200, 1300
    watched = (kill_at + 10, kill_at + 40)
    procs = [spawn(PX4_PEER, *pid(p, 2500)) for p in ports]
    again: list = []
    script.at(kill_at, lambda: kill9(procs[1]))
    script.at(restart_at, lambda: again.append(spawn(PX4_PEER, *pid(ports[1], 600))))
    s, survivors, rejoined = serve_and_collect(ls, procs, again)
    for r in survivors:
        assert r["sensor"] == 2500 and r["dt_set"] == [4000] and r["nonpositive_time"] == 0
        late = r["ups"][60:]                    # from sensor 1500 on: after the kill
        assert late and max(abs(u - 1.0) for u in late) < 0.35, late
        assert r["max_tilt_deg"] < 20
    assert strictly_increasing(script.times)
    # the killed craft, motors off, falls freely: dv = -g dt over the 30 ticks watched
    (a, b) = (script.trace["quad1.velocity"][n][2] for n in watched)
    assert b - a == pytest.approx(-G * DT_S * 30, rel=0.05)
    assert script.trace["quad1.position"][watched[0]][2] > 0.3, "it was flying when killed"
    left = [v for v in s.vehicles if v.craft == "quad1"]
    assert left[0].left_us is not None and left[0].left_us <= ls.time_us(kill_at + 2)
    joined = [m for m in rep.of("session") if "joined craft 'quad1'" in m]
    assert len(joined) == 2
    tick = int(re.search(r"\(tick (\d+)\)", joined[1]).group(1))
    assert tick > restart_at
    assert rejoined["first_time_us"] == ls.time_us(tick), "its clock starts at the world's"
    assert rejoined["sensor"] == 600 and rejoined["dt_set"] == [4000]
    assert rejoined["answered"] == 600 - 15
    assert left[1].stats["actuator"] == 600 - 15 and ls.links[1].armed, "it armed again"
    assert any("left craft 'quad1'" in m and "flying on: quad0, quad2" in m
               for m in rep.of("session"))
