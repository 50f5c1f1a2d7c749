"""A soak of `manta sitl` at `--speed max`: sessions in a loop until `--minutes` of simulated
time, the manta process's RSS, file descriptors and threads sampled along the way, and the
lockstep clock checked to the microsecond.

    python bench/soak.py [--autopilot px4|ardupilot] [--minutes 120 --session-minutes 10
                         --instance 40 --sample 2]

The autopilot here is its side of the simulator link in its own process, one per session:
PX4's (tests/support/px4_peer.py: the HEARTBEAT, SET_MESSAGE_INTERVAL and HIL_ACTUATOR_CONTROLS
PX4's SimulatorMavlink sends, armed, 250 Hz) or ArduCopter's (tests/support/ap_peer.py: SIM_JSON's
servo frames at 400 Hz), each holding the quadrotor 2 m up with its own PD loops. Each session
starts from the initial state (`--reset-on-reconnect`): so per-session leaks (a socket, a
thread, a log file per session) show as a step per session, and per-tick ones as a slope.
`--px4 BUILD` flies the real PX4 instead (bench/soak_px4.py: hover and mission cycles in a loop
from a ground station, in one session); `--arducopter BIN` the real ArduCopter
(bench/soak_ardupilot.py: hover and mission cycles at its `--speedup`, the lockstep in this
process, every 97th answer's timestamp checked to the microsecond). A PX4 build without its `replay` module exits after
boot at rcS's `replay trystart`: give it a copy of etc/ with `replay trystart || true`.

Prints, per session: simulated minutes so far, the manta process's RSS (MB), open file
descriptors and threads at its end, the ticks, and the clock check: every HIL_SENSOR stamped
(PX4) or servo frame answered (ArduPilot, its float seconds) exactly one tick after the last,
the last one at the first + (ticks - 1) ticks, to the microsecond. Then the growth of each over the sessions after the first (RSS in MB per simulated
hour, the fds and threads as max - min). Instance numbers 40-49 (PX4: TCP 4560 + i; ArduPilot: UDP 9002 + 10 i).

Measured (2026-12-25, the protocol peers, this 2-core machine at load 16-19):
- PX4's side, 10 sessions of 2 simulated min (20 min, 300,000 ticks), 13.5 wall min: RSS 88.5
  MB at every session's end (+0.00 MB after the first), 4 fds at every end (6 while flying:
  the peer's socket and the flight log), 3 threads throughout; clock exact in every session.
- ArduCopter's side, 3 sessions of 2 simulated min (144,000 frames), 3.3 wall min: RSS 88.0 MB
  at each end, 5 fds, 3 threads; clock exact in every session.
- The real PX4 (main of 2026-05-16, none_iris), hover / mission / hover, 2.4 PX4 min in 1.2
  wall min: RSS 89.2 MB, 6 fds, 3 threads after every cycle; 1179 HIGHRES_IMU stamps, every
  one on the 4000 us ticks and increasing, the last at 142,852,000 us. Then 11 cycles (6 hovers,
  5 missions), 10.1 PX4 min in 2.8 wall min: RSS 89.2 MB, 6 fds, 3 threads after every cycle;
  5487 IMU stamps, none off the ticks, the last at 607,948,000 us.
- The real ArduCopter (master of 2026-02-13, copter.parm, --speedup 1000, its 1200 Hz followed),
  `--arducopter`, stopped by SIGTERM after 6 cycles (3 hovers, 3 missions): 5.2 ArduCopter min in
  39.9 wall min (0.1x real time: load 13-28 with seven other engineers' work); RSS 115.1 MB after
  the first cycle, 115.3 .. 115.7 after the next five (+0.1 MB a cycle: too short to tell a
  slope from warm-up; this process holds the ground station too), 11 fds and 6 threads after
  every cycle; 3865 answers checked, none off (worst 0.000 us); manta's clock 312.485000 s after
  374,982 frames (= 374,982 / 1200 exactly); ArduCopter's time_boot_ms 312.240 s (SIM_JSON sums
  its steps in whole us, 1/3 us lost a frame at 1200 Hz: 0.125 s, plus its last message's age).
  The 2-hour soak (`--minutes 120`) is left for an idle machine.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parents[1]
PEER = ROOT / "tests" / "support" / "px4_peer.py"
MODEL = ROOT / "examples" / "quadrotor.py"
AP_PEER = PEER.with_name("ap_peer.py")
DT_US = {"px4": 4000, "ardupilot": 2500}     # PX4's IMU rate; the ArduPilot peer's 400 Hz


def port_of(autopilot: str, instance: int) -> int:
    return 4560 + instance if autopilot == "px4" else 9002 + 10 * instance


def start_sitl(autopilot: str, port: int, sessions: int, log: Path, *,
               model: Path = MODEL) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-m", "manta.cli", "sitl", str(model), "--speed",
                             "max", "--autopilot", autopilot, "--port", str(port),
                             "--sessions", str(sessions),
                             "--reset-on-reconnect", "--quiet", "--no-plot", "--log", str(log)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert proc.stdout is not None
    for line in proc.stdout:
        if re.search(r"waiting for \w+ on (?:UDP )?127\.0\.0\.1:(\d+)", line):
            # what it says later is drained (a full pipe would stop it)
            threading.Thread(target=proc.stdout.read, daemon=True).start()
            return proc
    raise SystemExit(f"manta sitl did not start (rc {proc.wait()})")


def hover_throttle() -> float:
    sys.path.insert(0, str(MODEL.parent))
    import quadrotor
    return float(quadrotor.hover_throttle())


def sample(p: psutil.Process) -> tuple[float, int, int]:
    """RSS (MB), open file descriptors, threads of `p`."""
    with p.oneshot():
        return p.memory_info().rss / 2 ** 20, p.num_fds(), p.num_threads()


def peer_command(autopilot: str, port: int, ticks: int) -> list[str]:
    if autopilot == "px4":
        return [str(PEER), "fly", "--port", str(port), "--ticks", str(ticks), "--control", "pid",
                "--armed", "--silent", "0", "--hover", repr(hover_throttle()), "--target-up",
                "2"]
    return [str(AP_PEER), "--port", str(port), "--frames", str(ticks), "--rate", "400",
            "--control", "pid", "--hover-pwm", repr(1000 + 1000 * hover_throttle()),
            "--target-up", "2"]


def session(autopilot: str, port: int, ticks: int, manta: psutil.Process,
            every: float) -> tuple[dict, list]:
    """One peer flight of `ticks`; its JSON summary and the manta samples taken meanwhile."""
    peer = subprocess.Popen([sys.executable, *peer_command(autopilot, port, ticks)],
                            stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(PEER.parent)})
    samples = []
    while peer.poll() is None:
        samples.append(sample(manta))
        time.sleep(every)
    out, err = peer.communicate()
    if peer.returncode != 0 or not out.strip():
        raise SystemExit(f"the peer failed (rc {peer.returncode}): {err[-2000:]}")
    return json.loads(out.strip().splitlines()[-1]), samples


def clock_exact(autopilot: str, r: dict, ticks: int) -> bool:
    """Every sensor message (PX4) or reply (ArduPilot) one tick after the last, and the last at
    the first + (ticks - 1) ticks, to the microsecond."""
    dt = DT_US[autopilot]
    if autopilot == "px4":
        return (r["sensor"] == ticks and r["dt_set"] == [dt] and r["first_time_us"] % dt == 0
                and round(r["time_s"] * 1e6) == r["first_time_us"] + (ticks - 1) * dt)
    first = r["first_timestamps"][0]
    return (r["replies"] == ticks and not r["problems"] and r["dts"] == [dt / 1e6]
            and round((r["last_timestamp"] - first) * 1e6) == (ticks - 1) * dt)


def climb(r: dict) -> float:
    """Metres above the start at the session's end (both peers' view of manta's truth)."""
    return r["ups"][-1] if r["ups"] else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--autopilot", choices=tuple(DT_US), default="px4")
    ap.add_argument("--minutes", type=float, default=120.0, help="simulated minutes in all")
    ap.add_argument("--session-minutes", type=float, default=10.0)
    ap.add_argument("--instance", type=int, default=40, help="PX4 instance (TCP 4560 + it)")
    ap.add_argument("--sample", type=float, default=2.0, help="wall seconds between samples")
    ap.add_argument("--px4", metavar="BUILD", default=None, help="the real PX4 (a PX4 SITL "
                    "build folder): hover and mission cycles (bench/soak_px4.py) instead of "
                    "the protocol peer")
    ap.add_argument("--arducopter", metavar="BIN", default=None, help="the real ArduCopter "
                    "(build/sitl/bin/arducopter): hover and mission cycles "
                    "(bench/soak_ardupilot.py) at --speedup")
    ap.add_argument("--speedup", type=float, default=1000.0, help="--arducopter: its --speedup "
                    "(default 1000: past what this machine reaches, so it never sleeps)")
    ap.add_argument("--defaults", default=None, metavar="A.PARM,...", help="--arducopter: its "
                    "parameter files (e.g. Tools/autotest/default_params/copter.parm)")
    ap.add_argument("--json", action="store_true", help="end with one JSON line of the figures "
                    "(tests/bridge/test_cli_soak.py reads it)")
    args = ap.parse_args()
    if args.px4:
        return real_px4(args)
    if args.arducopter:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from soak_ardupilot import main_real
        return main_real(args, sample)
    port = port_of(args.autopilot, args.instance)
    per = int(round(args.session_minutes * 60e6 / DT_US[args.autopilot]))
    sessions = max(1, int(round(args.minutes / args.session_minutes)))
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as log:
        sitl = start_sitl(args.autopilot, port, sessions + 1, Path(log))   # (+1: it still waits at the end)
        manta = psutil.Process(sitl.pid)
        rows, exact, alt = [], True, []
        try:
            print(f"{args.autopilot}: {sessions} session(s) of {args.session_minutes:g} simulated "
                  f"min on port {port}; manta sitl pid {sitl.pid}, at start: RSS %.1f MB, %d fds, %d threads"
                  % sample(manta))
            print(" sim min   RSS MB  fds  threads   ticks  clock   wall s  climb m")
            for k in range(sessions):
                r, samples = session(args.autopilot, port, per, manta, args.sample)
                time.sleep(0.5)   # the session's end (log files closed, the next one waiting)
                rss, fds, threads = sample(manta)
                ok = clock_exact(args.autopilot, r, per)
                exact &= ok
                alt.append(climb(r))
                rows.append((rss, fds, threads, samples, ok, alt[-1]))
                print(f"{(k + 1) * args.session_minutes:8.1f} {rss:8.1f} {fds:4d} {threads:8d} "
                      f"{r.get('sensor', r.get('replies', 0)):7d}  {'exact' if ok else 'OFF  '} "
                      f"{time.perf_counter() - t0:8.0f} {alt[-1]:8.2f}")
        finally:
            sitl.terminate()
            sitl.wait(30)
    rss = [r[0] for r in rows]
    later = rows[1:] or rows
    hours = max(len(later) * args.session_minutes / 60.0, 1e-9)
    fds = [r[1] for r in later]
    threads = [r[2] for r in later]
    during = [s for r in later for s in r[3]]
    print(f"after the first session: RSS {rss[-1] - (rss[1] if len(rss) > 1 else rss[0]):+.2f} "
          f"MB over {hours * 60:.1f} simulated min ({(rss[-1] - rss[min(1, len(rss) - 1)]) / hours:+.2f} "
          f"MB per simulated hour), peak {max(s[0] for s in during or [(rss[-1], 0, 0)]):.1f} MB; "
          f"fds {min(fds)}..{max(fds)} at session ends "
          f"({min(s[1] for s in during) if during else '-'}..{max(s[1] for s in during) if during else '-'} "
          f"while flying); threads {min(threads)}..{max(threads)}; clock "
          f"{'exact to the microsecond in every session' if exact else 'NOT exact'}; "
          f"{(time.perf_counter() - t0) / 60:.1f} wall min, load {os.getloadavg()[0]:.1f}")
    if args.json:
        print(json.dumps({"sessions": [{"rss_mb": r[0], "fds": r[1], "threads": r[2],
                                        "clock_exact": r[4], "climb_m": r[5],
                                        "fds_flying": sorted({x[1] for x in r[3]}),
                                        "threads_flying": sorted({x[2] for x in r[3]})}
                                       for r in rows], "ticks_per_session": per}))


def real_px4(args: argparse.Namespace) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from soak_px4 import soak
    t0 = time.perf_counter()
    print(" cycle  kind      PX4 min   RSS MB  fds  threads  wall s")

    def report(k, kind, boot_s, rss, fds, threads):
        print(f"{k:6d}  {kind:8s} {boot_s / 60:8.2f} {rss:8.1f} {fds:4d} {threads:8d} "
              f"{time.perf_counter() - t0:7.0f}", flush=True)

    with tempfile.TemporaryDirectory() as log:
        r = soak(Path(args.px4), instance=args.instance, minutes=args.minutes,
                 start_sitl=start_sitl, sample=sample, log=Path(log), report=report)
    cycles = r["cycles"]
    later = cycles[1:] or cycles
    print(f"{len(cycles)} cycles, {cycles[-1][1] / 60:.1f} PX4 min; after the first: RSS "
          f"{later[0][2]:.1f} -> {later[-1][2]:.1f} MB, fds {min(c[3] for c in later)}.."
          f"{max(c[3] for c in later)}, threads {min(c[4] for c in later)}.."
          f"{max(c[4] for c in later)}; PX4's IMU stamps: {r['stamps']}, "
          f"{r['off_tick']} off the 4000 us ticks, {r['backwards']} not increasing, last "
          f"{r['last_us']} us; {(time.perf_counter() - t0) / 60:.1f} wall min")


if __name__ == "__main__":
    main()
