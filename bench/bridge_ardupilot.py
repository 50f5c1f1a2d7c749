"""The ArduPilot bridge's own cost per frame, against the bare `Sim.step` in the same run.

    python bench/bridge_ardupilot.py [--frames 5000] [--repeats 5]

Measured, for the example quadrotor (examples/quadrotor.py) at 400 Hz frames (dt = 2.5 ms):
  1. bare `Sim.step(inputs)` (the baseline);
  2. a full lockstep frame with an in-process endpoint that answers every reply at once with
     the next ready-made servo frame: frame decode + PWM mapping + stepper + scheduler + JSON
     encode, no sockets;
  2b. the same with the model following ArduPilot's frame rate (bridge/ardupilot/follow.py:
     the exact nanosecond clock per frame);
  3. the same over real UDP loopback sockets, the peer's socket in the same process answering
     inside the bridge's send (so the bridge never sleeps): codec + stepper + scheduler + the
     bridge's UDP system calls (the time the peer's own recv and send take is measured and
     taken out);
  4. over UDP loopback against a peer process speaking ArduPilot's side (it sends the next
     frame as soon as the reply arrives): wall time per frame, and the bridge process's CPU
     time per frame, which adds the kernel's cost of waking it up every frame.
The bridge's own cost is (3) - (1) (and (2) - (1) without sockets); the target is <= 50 us a
frame, so ArduPilot remains the limit. (1) to (3) are this process's CPU time (kernel time
included), which other load on a shared machine inflates less than wall time; minimum of the
repeats.
"""
from __future__ import annotations

import argparse
import collections
import importlib.util
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bridge.ardupilot import wire  # noqa: E402
from bridge.ardupilot.assemble import ardupilot_lockstep  # noqa: E402
from bridge.core.report import Collect  # noqa: E402
from bridge.core.scheduler import LockstepOptions, close  # noqa: E402
from bridge.steppers import SimStepper  # noqa: E402

TICK_US = 2500
RATE = 400
PEER_ADDR = ("127.0.0.1", 1)

PEER = r"""
import socket, struct, sys
port, n, pwm = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
fmt = struct.Struct("<HHI16H")
frames = [fmt.pack(18458, 400, k, pwm, pwm, pwm, pwm, *[0] * 12) for k in range(n)]
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.settimeout(30)
s.sendto(frames[0], ("127.0.0.1", port))
for k in range(1, n):
    s.recv(65536)
    s.sendto(frames[k], ("127.0.0.1", port))
"""


class InstantPeer:
    """An endpoint whose peer answers every reply at once with the next servo frame."""

    address, port = "memory", 0

    def __init__(self, frames: list[bytes]) -> None:
        self._frames = iter(frames)
        self._queue = collections.deque([next(self._frames)])

    def recv_from(self, timeout: float):
        return (self._queue.popleft(), PEER_ADDR) if self._queue else None

    def push_back(self, data: bytes, addr) -> None:
        self._queue.appendleft(data)

    def send_to(self, data: bytes, addr) -> None:
        self._queue.append(next(self._frames))

    def close(self) -> None:
        pass


class SameProcessPeer:
    """A real UdpEndpoint whose peer, a socket in this process, reads each reply and sends
    the next servo frame before the bridge looks for it."""

    def __init__(self, frames: list[bytes]) -> None:
        import socket
        from bridge.transports.udp import UdpEndpoint
        self.endpoint = UdpEndpoint("127.0.0.1", 0)
        self.address, self.port = self.endpoint.address, self.endpoint.port
        self._peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._peer.bind(("127.0.0.1", 0))
        self._to = ("127.0.0.1", self.port)
        self._frames = iter(frames)
        self._peer.sendto(next(self._frames), self._to)
        self.peer_s = 0.0           # time spent in the peer's recv + send
        self.recv_from = self.endpoint.recv_from        # the endpoint's own, no wrapper
        self.push_back = self.endpoint.push_back

    def send_to(self, data: bytes, addr) -> None:
        self.endpoint.send_to(data, addr)
        t = time.process_time()
        self._peer.recv(65536)
        self._peer.sendto(next(self._frames), self._to)
        self.peer_s += time.process_time() - t

    def close(self) -> None:
        self.endpoint.close()
        self._peer.close()


def example():
    spec = importlib.util.spec_from_file_location("example_quadrotor",
                                                  ROOT / "examples" / "quadrotor.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def hover_pwm(mod) -> int:
    return round(1000 + 1000 * mod.hover_throttle())


def bare_sim(mod, frames: int) -> float:
    from manta import Sim
    sim = Sim(mod.build(), TICK_US * 1e-6, seed=0)
    u = mod.throttles(mod.hover_throttle())
    t = time.process_time()
    for _ in range(frames):
        sim.step(u)
    return (time.process_time() - t) / frames


def in_process(mod, frames: int, peer_class, *, follow: bool = False) -> float:
    """CPU time per frame of a session against an endpoint answering at once (less the time
    the peer itself took, where it counts it); `follow`: a RateFollower stepper."""
    from bridge.ardupilot.follow import RateFollower
    stepper = (RateFollower(mod.build(), rate=RATE, seed=0) if follow else
               SimStepper.from_world(mod.build(), dt_us=TICK_US, seed=0))
    pwm = [hover_pwm(mod)] * 4
    peer = peer_class([wire.pack(RATE, k, pwm) for k in range(frames + 2)])
    ls = ardupilot_lockstep(stepper, endpoints=[peer], reporter=Collect(),
                            lockstep=LockstepOptions(speed=None, max_ticks=frames))
    try:
        ls.wait_peers(1.0)
        t = time.process_time()
        ls.run_session()
        return (time.process_time() - t - getattr(peer, "peer_s", 0.0)) / frames
    finally:
        close(ls)


def udp_bridge(mod, frames: int) -> tuple[float, float]:
    stepper = SimStepper.from_world(mod.build(), dt_us=TICK_US, seed=0)
    ls = ardupilot_lockstep(stepper, port=0, reporter=Collect(),
                            lockstep=LockstepOptions(speed=None, max_ticks=frames))
    port = ls.links[0].transport.port
    peer = subprocess.Popen([sys.executable, "-c", PEER, str(port), str(frames),
                             str(hover_pwm(mod))])
    try:
        if not ls.wait_peers(30.0):
            raise SystemExit("bench: the UDP peer did not start")
        cpu, wall = time.process_time(), time.perf_counter()
        ls.run_session()
        return (time.perf_counter() - wall) / frames, (time.process_time() - cpu) / frames
    finally:
        close(ls)
        peer.wait(30)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    mod = example()
    us = 1e6
    base, mem, same, udp, fol = [], [], [], [], []
    for _ in range(args.repeats):      # interleaved, so load on a shared machine hits all alike
        base.append(bare_sim(mod, args.frames) * us)
        mem.append(in_process(mod, args.frames, InstantPeer) * us)
        fol.append(in_process(mod, args.frames, InstantPeer, follow=True) * us)
        same.append(in_process(mod, args.frames, SameProcessPeer) * us)
        udp.append(tuple(x * us for x in udp_bridge(mod, args.frames)))
    base_us, mem_us, same_us, fol_us = min(base), min(mem), min(same), min(fol)
    udp_wall, udp_cpu = min(t[0] for t in udp), min(t[1] for t in udp)
    own, own_udp = mem_us - base_us, same_us - base_us
    print(f"ArduPilot bridge bench: example quadrotor, {RATE} Hz frames, {args.frames} frames, "
          f"min of {args.repeats}, {os.cpu_count()} CPUs")
    print(f"  bare Sim.step                              {base_us:8.1f} us/frame   1.00x")
    print(f"  lockstep frame, in-process peer            {mem_us:8.1f} us/frame  "
          f"{mem_us / base_us:5.2f}x")
    print(f"  lockstep frame, in-process, following rate {fol_us:8.1f} us/frame  "
          f"{fol_us / base_us:5.2f}x")
    print(f"  lockstep frame, UDP loopback (bridge side) {same_us:8.1f} us/frame  "
          f"{same_us / base_us:5.2f}x")
    print(f"  lockstep frame, UDP peer process, wall     {udp_wall:8.1f} us/frame  "
          f"{udp_wall / base_us:5.2f}x")
    print(f"  lockstep frame, UDP peer process, CPU      {udp_cpu:8.1f} us/frame  "
          f"{udp_cpu / base_us:5.2f}x")
    for label, cost in (("no sockets - bare", own), ("UDP loopback - bare", own_udp)):
        verdict = "meets" if cost <= 50.0 else "MISSES"
        print(f"  bridge's own cost ({label}){' ' * (21 - len(label))}{cost:8.1f} us/frame  "
              f"({verdict} the <= 50 us target)")


if __name__ == "__main__":
    main()
