"""The bridge's own cost per tick against the size of the fleet, N = 1, 2, 4, 8, 16 quadrotors
(examples/swarm.py) in one world, each with a stand-in PX4 in this process (the in-memory
transport, answering every HIL_SENSOR at once with a ready-made HIL_ACTUATOR_CONTROLS).

    python bench/bridge_fleet.py [--ticks 200] [--chunks 10] [--sizes 1,2,4,8,16]

Per N, in alternating chunks (load on a shared machine hits both alike), CPU time per tick:
  1. the bare world step, `Sim.step(inputs)` for all N crafts (the baseline);
  2. a full lockstep tick: N links publish, are answered, their commands gathered, the world
     stepped once.
The bridge's own cost is (2) - (1); per vehicle it is that over N, and the ratio of the
per-vehicle cost at N = 16 to N = 1 must stay <= 1.2 (flat). It also counts the bridge's calls
of the world's step per lockstep tick (1 for any N) and checks that the Sim's one compiled tick
holds all N crafts: one call of the world's tick steps the whole fleet.
Minimum over the chunks (these machines are noisy).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "examples"))

from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

import quadrotor  # noqa: E402
import swarm  # noqa: E402
from bridge.px4.assemble import px4_lockstep  # noqa: E402
from bridge.core.report import Collect  # noqa: E402
from bridge.core.scheduler import LockstepOptions  # noqa: E402
from bridge.steppers import SimStepper  # noqa: E402
from bridge.transports.memory import MemoryTransport  # noqa: E402
from _timing import best  # noqa: E402

HOVER = quadrotor.hover_throttle()
REPLY = mavlink.MAVLink_hil_actuator_controls_message(
    0, [HOVER] * 4 + [0.0] * 12, 129, 1).pack(mavlink.MAVLink(None, 1, 1))
STATE_REQUEST = mavlink.MAVLink_command_long_message(
    0, 0, 511, 0, 115, 5000, 0, 0, 0, 0, 0).pack(mavlink.MAVLink(None, 1, 1))


class CountedSteps:
    """The Sim's one-tick advance, counted (the bridge's one call into the world per tick)."""

    def __init__(self, sim) -> None:
        self.inner, self.calls = sim.advance, 0
        sim.advance = self

    def __call__(self) -> None:
        self.calls += 1
        self.inner()


def crafts_in_tick(sim) -> int:
    """How many crafts the Sim's one compiled tick holds (one `<craft>.attitude` each)."""
    return sum(s.name.count(".") == 1 and s.name.endswith(".attitude")
               for s in sim.tick.state.slots)


def fleet(n: int, ticks: int):
    """A Lockstep over an N-craft swarm with N in-memory stand-in PX4s, and its Sim."""
    stepper = SimStepper.from_world(swarm.build(n=n, ground=False), seed=0)
    transports = [MemoryTransport(lambda _sent: REPLY) for _ in range(n)]
    ls = px4_lockstep(stepper, transports=transports, reporter=Collect(),
                      lockstep=LockstepOptions(prestart_speed=None, max_ticks=ticks))
    return ls, transports, stepper.sim


def measure(n: int, ticks: int, chunks: int) -> tuple[float, float, float]:
    """(bare step, lockstep tick) in s of CPU time per tick, and world steps per tick."""
    from manta import Sim
    bare_sim = Sim(swarm.build(n=n, ground=False), 0.004, seed=0)
    u = {f"quad{k}.{r}.throttle": HOVER for k in range(n) for r, *_ in quadrotor.ROTORS}
    ls, transports, sim = fleet(n, ticks)
    counted = CountedSteps(sim)
    assert crafts_in_tick(sim) == n, "one compiled tick for the whole swarm"
    bare = best(lambda: bare_sim.step(u), ticks, chunks, setup=bare_sim.reset,
                clock=time.process_time)

    def new_peers() -> None:                # new "PX4s" each chunk, asking for ground truth
        for tr in transports:
            tr.connect()
            tr.feed(STATE_REQUEST)
        ls.options = LockstepOptions(prestart_speed=None, max_ticks=ticks,
                                     reset_on_reconnect=True)
        counted.calls = 0

    def session() -> None:
        summary = ls.run_session()
        assert summary.ticks == ticks, summary.reason

    tick = best(session, 1, chunks, setup=new_peers, clock=time.process_time) / ticks
    return bare, tick, counted.calls / ticks


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=200, help="ticks per timed chunk")
    ap.add_argument("--chunks", type=int, default=10)
    ap.add_argument("--sizes", default="1,2,4,8,16")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    print(f"bridge fleet bench: N quadrotors in one world, N in-memory PX4s; min of "
          f"{args.chunks} chunks of {args.ticks} ticks, CPU time, {os.cpu_count()} CPUs")
    print(f"  {'N':>3} {'bare step':>11} {'lockstep tick':>14} {'bridge own':>11} "
          f"{'own / vehicle':>14} {'vs N=1':>7} {'steps/tick':>10}")
    per_vehicle: dict[int, float] = {}
    for n in sizes:
        bare, tick, calls = measure(n, args.ticks, args.chunks)
        own = tick - bare
        per_vehicle[n] = own / n
        first = per_vehicle[sizes[0]]
        print(f"  {n:>3} {bare * 1e6:8.1f} us {tick * 1e6:11.1f} us {own * 1e6:8.1f} us "
              f"{own / n * 1e6:11.1f} us {per_vehicle[n] / first:6.2f}x {calls:10.2f}")
    lo, hi = sizes[0], sizes[-1]
    ratio = per_vehicle[hi] / per_vehicle[lo]
    verdict = "flat: meets" if ratio <= 1.2 else "MISSES"
    print(f"  bridge's own cost per vehicle, N={hi} / N={lo}: {ratio:.2f}x ({verdict} the "
          f"<= 1.2x target)")


if __name__ == "__main__":
    main()
