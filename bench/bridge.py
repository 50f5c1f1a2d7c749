"""The bridge's own cost per lockstep step, against the bare `Sim.step` in the same run.

    python bench/bridge.py [--ticks 500] [--chunks 20]

Measured, for the example quadrotor (examples/quadrotor.py) at dt = 4 ms:
  1. bare `Sim.step(inputs)` (the baseline, CPU time);
  2. a full lockstep step (CPU time) with the in-memory transport and a peer that answers at
     once with a ready-made HIL_ACTUATOR_CONTROLS frame: codec + stepper + scheduler + link;
  3. the same over TCP loopback against a peer process that answers each HIL_SENSOR at once
     (wall time per step, and the bridge process's own CPU time per step).
The bridge's own cost is (2) - (1); the target is <= 50 us a step, so PX4 remains the limit.
(2) includes HIL_STATE_QUATERNION at the 5 ms interval PX4 asks for; it is measured once more
with that ground truth switched off.
Minimum over interleaved chunks (these machines are noisy).
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from bridge.px4.assemble import px4_lockstep  # noqa: E402
from bridge.px4.codec import Px4Options  # noqa: E402
from bridge.core.report import Collect  # noqa: E402
from bridge.core.scheduler import LockstepOptions, close  # noqa: E402
from bridge.steppers import SimStepper  # noqa: E402
from bridge.transports.memory import MemoryTransport  # noqa: E402

REPLY = mavlink.MAVLink_hil_actuator_controls_message(
    0, [0.7249] * 4 + [0.0] * 12, 129, 1).pack(mavlink.MAVLink(None, 1, 1))

STATE_REQUEST = mavlink.MAVLink_command_long_message(
    0, 0, 511, 0, 115, 5000, 0, 0, 0, 0, 0).pack(mavlink.MAVLink(None, 1, 1))

PEER = r"""
import socket, sys, time
reply = bytes.fromhex(sys.argv[2])
request = bytes.fromhex(sys.argv[3])
port = int(sys.argv[1])
while True:
    s = socket.socket()
    try:
        s.connect(("127.0.0.1", port)); break
    except OSError:
        s.close(); time.sleep(0.01)
s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
s.sendall(request)
buf = b""
while True:
    try:
        data = s.recv(65536)
    except OSError:
        break
    if not data:
        break
    buf += data
    out = b""
    while len(buf) >= 12 and buf[0] == 0xFD:
        end = 12 + buf[1] + (13 if buf[2] & 1 else 0)
        if len(buf) < end:
            break
        if buf[7] == 107 and buf[8] == 0 and buf[9] == 0:
            out += reply
        buf = buf[end:]
    if out:
        s.sendall(out)
"""


def example_world():
    spec = importlib.util.spec_from_file_location("example_quadrotor",
                                                  ROOT / "examples" / "quadrotor.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def bare_and_memory(mod, ticks: int, chunks: int, *, ground_truth: bool = True
                    ) -> tuple[float, float]:
    """Bare Sim.step and the in-memory lockstep step, timed in alternating chunks (so load on
    a shared machine hits both alike); the minimum chunk of each, in s/step of CPU time
    (both are single-threaded and do no I/O, so CPU time is their cost, less the time other
    processes hold the CPU)."""
    from manta import Sim
    sim = Sim(mod.build(), 0.004, seed=0)
    u = mod.throttles(0.7249)
    stepper = SimStepper.from_world(mod.build(), seed=0)
    transport = MemoryTransport(lambda _sent: REPLY)
    ls = px4_lockstep(stepper, transports=[transport], reporter=Collect(),
                      px4=Px4Options(ground_truth=ground_truth),
                      lockstep=LockstepOptions(prestart_speed=None, max_ticks=ticks))
    bare, mem = [], []
    for _ in range(chunks):
        sim.reset()
        t = time.process_time()
        for _ in range(ticks):
            sim.step(u)
        bare.append((time.process_time() - t) / ticks)
        transport.connect()                  # a new "PX4" each chunk
        transport.feed(STATE_REQUEST)        # as PX4 asks: HIL_STATE_QUATERNION every 5 ms
        t = time.process_time()
        ls.run_session()
        mem.append((time.process_time() - t) / ticks)
    return min(bare), min(mem)


def tcp_bridge(mod, ticks: int) -> tuple[float, float]:
    stepper = SimStepper.from_world(mod.build(), seed=0)
    ls = px4_lockstep(stepper, port=0, reporter=Collect(),
                      lockstep=LockstepOptions(prestart_speed=None, max_ticks=ticks))
    port = ls.links[0].transport.port
    peer = subprocess.Popen([sys.executable, "-c", PEER, str(port), REPLY.hex(),
                             STATE_REQUEST.hex()])
    try:
        ls.wait_peers(30.0)
        cpu, wall = time.process_time(), time.perf_counter()
        ls.run_session()
        return (time.perf_counter() - wall) / ticks, (time.process_time() - cpu) / ticks
    finally:
        close(ls)
        peer.wait(10)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=500, help="ticks per timed chunk")
    ap.add_argument("--chunks", type=int, default=20)
    args = ap.parse_args()
    mod = example_world()
    us = 1e6
    base_s, mem_s = bare_and_memory(mod, args.ticks, args.chunks)
    base_us, mem_us = base_s * us, mem_s * us
    base2_s, mem2_s = bare_and_memory(mod, args.ticks, args.chunks, ground_truth=False)
    own_no_truth = (mem2_s - base2_s) * us
    tcp = [tcp_bridge(mod, args.ticks * 4) for _ in range(3)]
    tcp_wall, tcp_cpu = min(t[0] for t in tcp) * us, min(t[1] for t in tcp) * us
    own = mem_us - base_us
    print(f"bridge bench: example quadrotor, min of {args.chunks} chunks of {args.ticks} ticks, "
          f"{os.cpu_count()} CPUs")
    print(f"  bare Sim.step                          {base_us:8.1f} us/step   1.00x")
    print(f"  lockstep step, in-memory peer          {mem_us:8.1f} us/step  "
          f"{mem_us / base_us:5.2f}x")
    print(f"  lockstep step, TCP loopback, wall      {tcp_wall:8.1f} us/step  "
          f"{tcp_wall / base_us:5.2f}x")
    print(f"  lockstep step, TCP loopback, CPU       {tcp_cpu:8.1f} us/step  "
          f"{tcp_cpu / base_us:5.2f}x")
    verdict = "meets" if own <= 50.0 else "MISSES"
    print(f"  bridge's own cost (in-memory - bare)   {own:8.1f} us/step  ({verdict} the "
          f"<= 50 us target)")
    print(f"    without HIL_STATE_QUATERNION          {own_no_truth:8.1f} us/step  (ground truth "
          f"off: Px4Options(ground_truth=False))")


if __name__ == "__main__":
    main()
