"""Per-vehicle sessions against real ArduPilot-protocol peer processes (ap_peer.py): three fly
three quadrotors of one world (examples/swarm.py) at 400 Hz; one is killed with SIGKILL, the
others fly on after at most the watchdog's window, a new process flies its craft again; and
many kill / restart cycles leak nothing."""
from __future__ import annotations

import re

import pytest
from ardupilot_testkit import RATE, TICK_US
from fleet_peers import (AP_PEER, Cycler, Script, kill9, serve_and_collect, serve_cycles, spawn,
                         strictly_increasing)

from bridge.ardupilot.assemble import ardupilot_lockstep
from bridge.ardupilot.codec import ArduPilotOptions
from bridge.core.report import Collect
from bridge.core.scheduler import LockstepOptions

DT = TICK_US / 1e6
G = 9.81
CYCLES = 50


def swarm_stepper(n: int):
    import swarm
    from bridge.steppers import SimStepper
    return SimStepper.from_world(swarm.build(n=n), dt_us=TICK_US, seed=1)


def hover_pwm() -> str:
    import quadrotor
    return repr(1000 + 1000 * quadrotor.hover_throttle())


def pid(port: int, frames: int) -> list[str]:
    return ["--port", str(port), "--frames", str(frames), "--rate", str(RATE), "--control",
            "pid", "--hover-pwm", hover_pwm(), "--target-up", "1.0", "--up-every", "50"]


def test_kill_9_one_of_three_ardupilots_the_others_fly_on_and_it_rejoins():
    rep, script = Collect(), Script(trace=("quad1.velocity",))
    ls = ardupilot_lockstep(swarm_stepper(3), port=0, frame_rate=RATE, reporter=rep,
                            observers=[script], options=ArduPilotOptions(peer_timeout_s=5.0),
                            lockstep=LockstepOptions(prestart_speed=None))
    ports = [link.transport.port for link in ls.links]
    procs = [spawn(AP_PEER, *pid(p, 3000)) for p in ports]
    again: list = []
    kill_at = 1200
    script.at(kill_at, lambda: kill9(procs[1]))
    script.when(lambda n: n > kill_at + 100 and not ls.links[1].joined,
                lambda: again.append(spawn(AP_PEER, *pid(ports[1], 600))))
    s, survivors, rejoined = serve_and_collect(ls, procs, again)
    for r in survivors:
        assert r["replies"] == 3000 and r["problems"] == [] and r["dts"] == [DT]
        late = r["ups"][30:]                     # from frame 1500 on: after the kill
        assert late and max(abs(u - 1.0) for u in late) < 0.35, late
    assert strictly_increasing(script.times)
    (gone, *_) = [v for v in s.vehicles if v.craft == "quad1"]
    assert "while the others fly; let go" in gone.reason, "not the 5 s peer timeout"
    left = gone.left_us // TICK_US
    # from the tick it left, motors off: free fall, dv = -g dt over 30 ticks
    v = script.trace["quad1.velocity"]
    dv = v[left + 40][2] - v[left + 10][2]
    assert dv == pytest.approx(-G * DT * 30, rel=0.05)
    joined = [m for m in rep.of("session") if "joined craft 'quad1'" in m]
    tick = int(re.search(r"\(tick (\d+)\)", joined[-1]).group(1))
    assert len(joined) == 2 and tick > left
    assert rejoined["first_timestamps"] == [pytest.approx((tick + 1) * DT)], \
        "the answer to its first frame is the world one frame after it joined"
    assert rejoined["replies"] == 600 and rejoined["problems"] == [] and rejoined["dts"] == [DT]
    assert ls.links[1].armed and ls.links[1].stats["frames"] >= 600, "it flies again"


@pytest.mark.slow
def test_50_kill_9_and_restart_cycles_of_an_ardupilot_leak_nothing():
    rep, script = Collect(), Script()
    ls = ardupilot_lockstep(swarm_stepper(2), port=0, frame_rate=RATE, reporter=rep,
                            options=ArduPilotOptions(peer_timeout_s=1.0),
                            lockstep=LockstepOptions(prestart_speed=None, leave_after_s=0.3))
    ports = [link.transport.port for link in ls.links]
    survivor = spawn(AP_PEER, *pid(ports[0], 10 ** 8), output=False)
    cycler = Cycler(ls, 1, lambda: spawn(AP_PEER, "--port", str(ports[1]), "--frames",
                                         str(10 ** 8), "--rate", str(RATE), "--control", "zero",
                                         output=False),
                    cycles=CYCLES, key="frames", finish=lambda: kill9(survivor))
    s = serve_cycles(ls, cycler, survivor, script)
    assert cycler.done == CYCLES
    quad1 = [v for v in s.vehicles if v.craft == "quad1"]
    assert len(quad1) == CYCLES and all(v.stats["frames"] >= 20 for v in quad1)
    assert len([v for v in s.vehicles if v.craft == "quad0"]) == 1, "the survivor never left"
    assert strictly_increasing(script.times)
    warm, last = cycler.samples["warm"], cycler.samples["last"]
    fds, thr, rss, socks = (b - a for a, b in zip(warm, last))
    assert (fds, thr, socks) == (0, 0, 0), (warm, last)
    assert rss < 4096, f"resident memory grew by {rss} KiB over {CYCLES - 6} cycles"
