"""The real ArduCopter's side of bench/soak.py (`--arducopter BIN`): ArduCopter SITL on manta's
JSON backend flies examples/px4_quadrotor.py, its rate followed (bridge/ardupilot/follow.py:
1200 Hz, ArduCopter's own), at `--speed max` and ArduCopter's `--speedup S`, and a ground
station (bench/ap_flight.py) flies cycles in a loop until `minutes` of ArduCopter's time: a
hover (GUIDED, takeoff to 5 m, 20 s held, LAND, disarm), then a mission (a 20 m square at 5 m,
LAND), and again. The lockstep runs in this process (the manta side of `manta sitl`: the
follower, the link, the scheduler), started and stopped by the launcher (bridge.launch, a fresh
work folder: ArduPilot's first boot writes eeprom.bin there). After each cycle this process's
RSS, fds and threads are sampled. The clock: every 97th answer's JSON timestamp (whole ns) is
read back and must sit at (tick + c) / rate to the microsecond, for one c over the whole soak;
ArduCopter's own clock (time_boot_ms) is printed beside manta's (SIM_JSON.cpp sums the steps in
whole microseconds: at 1200 Hz it truncates 1/3 us a frame, 1/2500 of its time).
"""
from __future__ import annotations

import re
import signal
import sys
import threading
import time
from fractions import Fraction
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

QUAD = ROOT / "examples" / "px4_quadrotor.py"
HOME = "47.397742,8.545594,488"
EVERY = 97                       # ticks between clock checks (prime: no beat with the rate)
_STAMP = re.compile(rb'"timestamp":(\d+)\.(\d{9})')


class ClockCheck:
    """An observer: every EVERY ticks, the answer just sent must be at (n + c) / rate s to the
    microsecond (c fixed at the first check; a change of rate starts a new c)."""

    def __init__(self, follower) -> None:
        self.follower = follower
        self.checks = 0
        self.off = 0
        self.worst_us = 0.0
        self.rates: list[int] = []
        self._c: tuple[int, int] | None = None     # (rate, c)
        self.last_s = 0.0

    def on_session_start(self, links, dt_us) -> None: ...

    def on_session_end(self, summary) -> None: ...

    def on_tick(self, n, time_us, values, links) -> None:
        if n % EVERY:
            return
        reply = getattr(links[0], "_reply", None)
        found = _STAMP.search(reply or b"")
        if found is None:
            return
        ts = Fraction(int(found.group(1))) + Fraction(int(found.group(2)), 10 ** 9)
        rate = self.follower.rate
        if self._c is None or self._c[0] != rate:
            self._c = (rate, round(ts * rate) - n)
            self.rates.append(rate)
        exact = Fraction(n + self._c[1], rate)
        err_us = float(abs(ts - exact)) * 1e6
        self.worst_us = max(self.worst_us, err_us)
        self.off += err_us >= 0.5
        self.checks += 1
        self.last_s = float(ts)


class Stopped(Exception):
    """SIGTERM / SIGINT: end the soak where it is and print the figures so far."""


def _stop(*_) -> None:
    raise Stopped()


def soak(binary: Path, *, instance: int, minutes: float, speedup: float, defaults: list[str],
         sample, report, work: Path) -> dict:
    """Cycles until `minutes` of ArduCopter's time (or SIGTERM / Ctrl-C: the figures so far);
    `report(cycle, kind, boot_s, rss, fds, threads, clock)` after each."""
    import psutil

    from ap_flight import Copter
    from sitl_speed import load

    from bridge.ardupilot.assemble import ARDUPILOT, ardupilot_lockstep
    from bridge.ardupilot.follow import FollowOptions
    from bridge.core.scheduler import LockstepOptions, close
    from bridge.launch import Launch, ardupilot_specs

    stepper = ARDUPILOT.assembly.follower(load("px4_quadrotor"), FollowOptions(backend="c"))
    check = ClockCheck(stepper)
    ls = ardupilot_lockstep(stepper, port=9002 + 10 * instance, reporter=_quiet,
                            observers=[check],
                            lockstep=LockstepOptions(speed=None, prestart_speed=None))
    serving = threading.Thread(target=ls.serve, args=(1,), daemon=True)
    serving.start()
    me = psutil.Process()
    cycles = []
    specs = ardupilot_specs(binary, instances=(instance,), speedup=speedup, home=HOME,
                            defaults=defaults)
    copter = None
    ap_s, ended = 0.0, "done"
    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    try:
        with Launch(specs, work=work, reporter=_quiet) as launch:
            launch.wait_ready(3600)
            copter = Copter(f"tcp:127.0.0.1:{5762 + 10 * instance}")
            copter.ready(3600)
            k = 0
            try:
                while copter.w.boot_s < minutes * 60.0:
                    kind = "hover" if k % 2 == 0 else "mission"
                    copter.hover() if kind == "hover" else copter.mission()
                    copter.wait_sim(1.0)
                    figures = sample(me)
                    cycles.append((kind, copter.w.boot_s, *figures))
                    report(k, kind, copter.w.boot_s, *figures,
                           f"{check.checks} checked, {check.off} off, worst "
                           f"{check.worst_us:.3f} us")
                    k += 1
            except (Stopped, RuntimeError) as e:
                ended = f"stopped early: {type(e).__name__} {e}"
            ap_s = copter.w.boot_s
    finally:
        if copter is not None:
            copter.close()
        ls.stop.set()
        serving.join(10)
        close(ls)
    return {"cycles": cycles, "checks": check.checks, "off": check.off,
            "worst_us": check.worst_us, "rates": check.rates, "manta_s": float(stepper.clock),
            "ticks": stepper.n, "ardupilot_s": ap_s, "last_checked_s": check.last_s,
            "ended": ended}


def _quiet(kind: str, message: str) -> None:
    if kind in ("warning", "watchdog"):
        print(f"  [{kind}] {message}", flush=True)


def main_real(args, sample) -> None:
    """bench/soak.py --arducopter BIN: the figures, printed."""
    import tempfile
    t0 = time.perf_counter()
    print(" cycle  kind      AP min    RSS MB  fds  threads  wall s  clock")

    def report(k, kind, boot_s, rss, fds, threads, clock):
        print(f"{k:6d}  {kind:8s} {boot_s / 60:8.2f} {rss:8.1f} {fds:4d} {threads:8d} "
              f"{time.perf_counter() - t0:7.0f}  {clock}", flush=True)

    defaults = [p for p in (args.defaults or "").split(",") if p.strip()]
    with tempfile.TemporaryDirectory(prefix="soak_ap_") as work:
        r = soak(Path(args.arducopter), instance=args.instance, minutes=args.minutes,
                 speedup=args.speedup, defaults=defaults, sample=sample, report=report,
                 work=Path(work))
    import os
    cycles = r["cycles"]
    wall = time.perf_counter() - t0
    if not cycles:
        print(f"no cycle flown ({r['ended']}); clock: {r['checks']} answers checked, "
              f"{r['off']} off, worst {r['worst_us']:.3f} us; manta's clock "
              f"{r['manta_s']:.6f} s after {r['ticks']} frames in {wall / 60:.1f} wall min")
        return
    later = cycles[1:] or cycles
    print(f"{len(cycles)} cycles, {r['ardupilot_s'] / 60:.1f} ArduCopter min in {wall / 60:.1f} "
          f"wall min ({r['manta_s'] / wall:.1f}x real time, --speedup {args.speedup:g}, load "
          f"{os.getloadavg()[0]:.1f}); after the first: RSS {later[0][2]:.1f} -> "
          f"{later[-1][2]:.1f} MB, fds {min(c[3] for c in later)}..{max(c[3] for c in later)}, "
          f"threads {min(c[4] for c in later)}..{max(c[4] for c in later)}; clock: "
          f"{r['checks']} answers checked at rate(s) {r['rates']} Hz, {r['off']} off by 0.5 us "
          f"or more (worst {r['worst_us']:.3f} us), the last at {r['last_checked_s']:.6f} s; "
          f"manta's clock {r['manta_s']:.6f} s after {r['ticks']} frames, ArduCopter's "
          f"time_boot_ms {r['ardupilot_s']:.3f} s; {r['ended']}")
