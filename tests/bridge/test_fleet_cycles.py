"""Many kill -9 / reconnect cycles of one PX4 peer process while another flies on: no leaked
sockets, file descriptors or threads, no growth in memory, and the survivor never leaves."""
from __future__ import annotations

import pytest
from fleet_peers import PX4_PEER, Cycler, Script, kill9, serve_cycles, spawn, strictly_increasing

from bridge.core.report import Collect
from bridge.core.scheduler import LockstepOptions
from bridge.px4.assemble import px4_lockstep

from .test_fleet_peers import pid, swarm_stepper

CYCLES = 50


@pytest.mark.slow
def test_50_kill_9_and_reconnect_cycles_leak_nothing():
    stepper = swarm_stepper(2)
    rep = Collect()
    ls = px4_lockstep(stepper, port=0, reporter=rep,
                      lockstep=LockstepOptions(prestart_speed=None))
    ports = [link.transport.port for link in ls.links]
    survivor = spawn(PX4_PEER, *pid(ports[0], 10 ** 8), output=False)
    cycler = Cycler(ls, 1, lambda: spawn(PX4_PEER, "fly", "--port", str(ports[1]), "--ticks",
                                         str(10 ** 8), output=False),
                    cycles=CYCLES, key="actuator", finish=lambda: kill9(survivor))
    script = Script()
    s = serve_cycles(ls, cycler, survivor, script)
    assert cycler.done == CYCLES
    quad1 = [v for v in s.vehicles if v.craft == "quad1"]
    quad0 = [v for v in s.vehicles if v.craft == "quad0"]
    assert len(quad1) == CYCLES and all(v.stats["actuator"] >= 20 for v in quad1)
    assert len(quad0) == 1, "the survivor flew through every cycle without leaving"
    assert strictly_increasing(script.times)
    warm, last = cycler.samples["warm"], cycler.samples["last"]
    fds, thr, rss, socks = (b - a for a, b in zip(warm, last))
    assert (fds, thr, socks) == (0, 0, 0), (warm, last)
    assert rss < 4096, f"resident memory grew by {rss} KiB over {CYCLES - 6} cycles"

