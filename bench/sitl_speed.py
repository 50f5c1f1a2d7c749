"""How fast a real autopilot flies with manta, against the autopilots' own simulators, side by
side in one run (docs/sitl.md "Cost"):

  1. PX4 + manta: the example quadrotor (examples/px4_quadrotor.py) at --speed max, flown by a
     real PX4 (none_iris): ready, arm, takeoff, hover, land; wall time and real-time factor
     (sim s / wall s from ready to the end), and the bridge's own share of the loop's CPU:
     (this process's CPU - the model's `step` - the ground station's thread) / (that + PX4's),
     with each part's CPU per lockstep step and the load the run started under (the model's
     `step` is timed on one step in 16: timing every one would charge the bridge for the
     clock reads);
  2. PX4 SIH: the same flight flown by PX4's in-process simulator (PX4_SIM_MODEL=sihsim_quadx,
     airframe 10040) at each PX4_SIM_SPEED_FACTOR of --sih-speed (SIH sleeps to hold that
     factor, so its largest is the one past which it no longer keeps up); its factor read from
     PX4's clock;
  3. ArduCopter + manta (the JSON backend, following its frame rate, 1200 Hz) against
     ArduCopter's own physics (--model quad), both at each --speedup of --ap-speedup (its
     largest: the one past which it gets no faster): ready, then hover cycles (GUIDED, takeoff
     to 5 m, --ap-hover s held, LAND, disarm; bench/ap_flight.py) for --ap-duration s of
     ArduPilot's time, its factor read from its clock, and the best of each side;
  4. decay: a PX4 + manta hover of --long s, the factor over its first and last --window s,
     and the RSS of this process and of PX4 at both ends;
  5. fleets: N = --fleet (1,2,4,8) PX4s in one world (examples/swarm.py), disarmed on the ground
     for --fleet-duration s after all are ready: simulated seconds per wall second in total.

    python bench/sitl_speed.py --px4 BUILD --arducopter PATH [--ap-defaults copter.parm]
        [--duration 60] [--long 600]
        [--window 120] [--fleet 1,2,4] [--skip sih,ardupilot,long,fleet]

The issue's figures are a 5-minute mission, an hour-long flight and 5-minute windows
(--duration 300 --long 3600 --window 300); the defaults are shorter for a 2-core machine.
PX4 instances 10 + k, ArduPilot instance 10 (ports 4570 + k, 9102). Ratios are within one run;
nothing here is asserted.
"""
from __future__ import annotations

import argparse
import importlib.util
import math
import os
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "support"))

import peers  # noqa: E402   (MANTA_PX4_BUILD, MANTA_ARDUCOPTER, then PATH)

from bridge.ardupilot.assemble import ARDUPILOT, ardupilot_lockstep  # noqa: E402
from bridge.ardupilot.follow import FollowOptions  # noqa: E402
from bridge.core.scheduler import LockstepOptions, close  # noqa: E402
from bridge.launch import Launch, ardupilot_specs, px4_specs  # noqa: E402
from bridge.launch.ground import mavlink  # noqa: E402
from bridge.px4.assemble import px4_lockstep  # noqa: E402
from bridge.steppers import SimStepper  # noqa: E402

TICK_US = 4000
HOME = "47.397742,8.545594,488"
CLK = os.sysconf("SC_CLK_TCK")


def load(name: str, **env: str):
    """examples/<name>.py's world (env: MANTA_SWARM_N for the swarm)."""
    os.environ.update(env)
    spec = importlib.util.spec_from_file_location(f"bench_{name}", ROOT / "examples" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.build()


def proc_cpu(pid: int) -> float:
    """CPU seconds (user + system, with reaped children) of process `pid`."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return math.nan
    return sum(int(x) for x in fields[11:15]) / CLK


def proc_rss_mb(pid: int | str = "self") -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return math.nan


class TimedStepper:
    """A stepper whose `step` CPU time (of the thread that steps it) is estimated in `cpu_s`:
    every SAMPLE-th step is timed and counts SAMPLE times (two CPU-clock reads a step are
    themselves syscalls, which the bridge's share would otherwise be charged with)."""

    SAMPLE = 16

    def __init__(self, inner) -> None:
        self.inner, self.cpu_s, self._k = inner, 0.0, 0

    def step(self, inputs) -> None:
        self._k += 1
        if self._k % self.SAMPLE:
            self.inner.step(inputs)
            return
        t = time.thread_time()
        self.inner.step(inputs)
        self.cpu_s += (time.thread_time() - t) * self.SAMPLE

    def __getattr__(self, name):
        return getattr(self.inner, name)


@dataclass
class Run:
    label: str
    sim_s: float = math.nan
    wall_s: float = math.nan
    cpu: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    samples: list = field(default_factory=list)     # (wall, sim) along the flight
    rss: dict = field(default_factory=dict)
    steps: int = 0
    load: tuple = field(default_factory=os.getloadavg)      # at the run's start

    @property
    def rtf(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s else math.nan


# -- the ground station's flight (PX4) ------------------------------------------------------------
def px4_flight(link, clock, *, hover_s: float, done: threading.Event, notes: list) -> None:
    """Arm, take off (MIS_TAKEOFF_ALT), hover `hover_s` s of PX4's time, land, wait for the
    disarm; `clock()` is PX4's time in s. Sets `done` at the end."""
    M = mavlink
    try:
        t0 = clock()
        link.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 3)        # AUTO.LOITER (hold): no RC needed
        for _ in range(20):
            link.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            if _until(lambda: link.seen.armed, clock, 2.0):
                break
        else:
            notes.append("PX4 did not arm: " + " | ".join(list(link.seen.texts)[-3:]))
            return
        link.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
        _until(lambda: (link.seen.relative_alt_m or 0.0) > 2.0, clock, 30.0)
        top = link.seen.relative_alt_m
        notes.append(f"took off to {top:.1f} m at t = {clock() - t0:.1f} s" if top else
                     "no altitude reported")
        _until(lambda: False, clock, hover_s)
        notes.append(f"hovered at {link.seen.relative_alt_m or math.nan:.1f} m")
        link.command(M.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
        landed = _until(lambda: not link.seen.armed, clock, 60.0)
        notes.append("landed and disarmed" if landed else "not disarmed 60 s after LAND")
    finally:
        done.set()


STALL_S = 60.0          # wall s without the clock moving: the autopilot has stopped


def _until(cond, clock, span_s: float) -> bool:
    """Wait until cond() or `span_s` s of `clock` have passed (polling the wall clock); a
    clock that stands still for STALL_S wall seconds raises."""
    now = clock()
    end, moved, last = now + span_s, time.monotonic(), now
    while now < end:
        if cond():
            return True
        time.sleep(0.01)
        now = clock()
        if now != last:
            moved, last = time.monotonic(), now
        elif time.monotonic() - moved > STALL_S:
            raise RuntimeError(f"the autopilot's clock stood at {now:.1f} s for {STALL_S:g} "
                               "wall s")
    return bool(cond())


def boot_clock(link):
    """The autopilot's time in s, from the last time_boot_ms its link heard."""
    return lambda: (link.seen.boot_ms or 0) / 1000.0


# -- the runs -------------------------------------------------------------------------------------
def fly_px4_manta(a, label: str, *, hover_s: float, sample_every_s: float = 0.0,
                  crafts: int = 1, fly: bool = True, idle_s: float = 0.0) -> Run:
    """PX4 + manta (one PX4 per craft, instances a.instance + k): from all ready to the end."""
    run = Run(label)
    world = load("swarm", MANTA_SWARM_N=str(crafts)) if crafts > 1 else load("px4_quadrotor")
    stepper = TimedStepper(SimStepper.from_world(world, dt_us=TICK_US))
    ls = px4_lockstep(stepper, port=4560 + a.instance,
                      lockstep=LockstepOptions(speed=None, prestart_speed=None),
                      reporter=lambda k, m: None)
    serving = threading.Thread(target=ls.serve, args=(1,), daemon=True)
    serving.start()
    instances = tuple(range(a.instance, a.instance + crafts))
    try:
        with Launch(px4_specs(a.px4, instances=instances), work=a.work / slug(label),
                    reporter=_quiet) as launch:
            launch.wait_ready(a.ready_timeout)
            links = [i.link for i in launch.instances]
            pids = [i.pid for i in launch.instances]
            sim = lambda: ls.n * TICK_US / 1e6   # noqa: E731
            cpu0, px0, model0 = time.process_time(), [proc_cpu(p) for p in pids], stepper.cpu_s
            gcs0 = sum(ln.cpu_s for ln in links)
            run.rss["start"] = (proc_rss_mb(), sum(proc_rss_mb(p) for p in pids))
            wall0, sim0 = time.monotonic(), sim()
            done = threading.Event()
            if fly:
                threading.Thread(target=px4_flight, args=(links[0], sim), daemon=True,
                                 kwargs=dict(hover_s=hover_s, done=done, notes=run.notes)).start()
            else:
                threading.Thread(target=lambda: (_until(lambda: False, sim, idle_s),
                                                 done.set()), daemon=True).start()
            next_sample = wall0
            while not done.wait(0.05):
                if not serving.is_alive():
                    run.notes.append("the lockstep ended early")
                    break
                if sample_every_s and time.monotonic() >= next_sample:
                    run.samples.append((time.monotonic() - wall0, sim() - sim0))
                    next_sample += sample_every_s
            run.wall_s, run.sim_s = time.monotonic() - wall0, sim() - sim0
            run.samples.append((run.wall_s, run.sim_s))
            run.rss["end"] = (proc_rss_mb(), sum(proc_rss_mb(p) for p in pids))
            gcs = sum(ln.cpu_s for ln in links) - gcs0
            mine = time.process_time() - cpu0 - gcs
            model = stepper.cpu_s - model0
            px4 = sum(proc_cpu(p) - c for p, c in zip(pids, px0))
            run.cpu = {"manta": mine, "model": model, "bridge": mine - model, "px4": px4,
                       "ground station": gcs}
            run.steps = round(run.sim_s * 1e6 / TICK_US)
    finally:
        ls.stop.set()
        serving.join(10)
        close(ls)
    return run


def fly_sih(a, label: str, *, hover_s: float) -> Run:
    """The same flight, flown by PX4's SIH: its factor from PX4's own clock."""
    run = Run(label)
    specs = px4_specs(a.px4, airframe="sihsim_quadx", instances=(a.instance,),
                      extra_env={"PX4_SIM_SPEED_FACTOR": f"{a.sih_factor:g}"})
    with Launch(specs, work=a.work / slug(label), reporter=_quiet) as launch:
        launch.wait_ready(a.ready_timeout)
        (inst,) = launch.instances
        clock = boot_clock(inst.link)
        cpu0, wall0, sim0 = proc_cpu(inst.pid), time.monotonic(), clock()
        done = threading.Event()
        px4_flight(inst.link, clock, hover_s=hover_s, done=done, notes=run.notes)
        run.wall_s, run.sim_s = time.monotonic() - wall0, clock() - sim0
        run.cpu = {"px4": proc_cpu(inst.pid) - cpu0}
    return run


def fly_ardupilot(a, label: str, *, own_physics: bool, speedup: float) -> Run:
    """ArduCopter at `--speedup speedup`, from ready on: hover cycles (bench/ap_flight.py:
    GUIDED, takeoff to 5 m, --ap-hover s held, LAND, disarm) until --ap-duration s of its time,
    with manta (the JSON backend, its 1200 Hz followed, the lockstep unpaced in this process)
    or with its own physics (--model quad); its factor read from its clock (time_boot_ms)."""
    from ap_flight import Copter
    run = Run(label)
    i = a.instance
    specs = ardupilot_specs(a.arducopter, instances=(i,), speedup=speedup, home=HOME,
                            model="quad" if own_physics else "JSON:127.0.0.1",
                            defaults=a.ap_defaults)
    ls = serving = None
    stepper = None
    if not own_physics:
        stepper = TimedStepper(ARDUPILOT.assembly.follower(load("px4_quadrotor"),
                                                           FollowOptions(backend="c")))
        ls = ardupilot_lockstep(stepper.inner, port=9002 + 10 * i, reporter=lambda k, m: None,
                                lockstep=LockstepOptions(speed=None, prestart_speed=None))
        ls.stepper = stepper        # (its step timed: the model's share of manta's CPU)
        serving = threading.Thread(target=ls.serve, args=(1,), daemon=True)
        serving.start()
    copter = None
    try:
        with Launch(specs, work=a.work / slug(label), reporter=_quiet) as launch:
            launch.wait_ready(a.ready_timeout)
            (inst,) = launch.instances
            copter = Copter(f"tcp:127.0.0.1:{5762 + 10 * i}")
            copter.ready(a.ready_timeout)
            cpu0, ap0 = time.process_time(), proc_cpu(inst.pid)
            model0 = stepper.cpu_s if stepper is not None else 0.0
            wall0, sim0 = time.monotonic(), copter.w.boot_s
            try:
                while copter.w.boot_s - sim0 < a.ap_duration:
                    copter.hover(a.ap_hover, notes=run.notes if not run.notes else None)
            except RuntimeError as e:
                run.notes.append(str(e))
            run.wall_s, run.sim_s = time.monotonic() - wall0, copter.w.boot_s - sim0
            run.cpu = {"ardupilot": proc_cpu(inst.pid) - ap0}
            if stepper is not None:
                run.cpu["manta"] = time.process_time() - cpu0
                run.cpu["model"] = stepper.cpu_s - model0
    finally:
        if copter is not None:
            copter.close()
        if ls is not None:
            ls.stop.set()
            serving.join(10)
            close(ls)
    return run


def slug(label: str) -> str:
    """A folder name for a run (PX4's startup script breaks on spaces in its path)."""
    return "".join(c if c.isalnum() else "_" for c in label).strip("_")


def _quiet(kind: str, message: str) -> None:
    if kind == "warning":
        print(f"  [{kind}] {message}", flush=True)


# -- the report -----------------------------------------------------------------------------------
def show(run: Run) -> None:
    cpu = "  ".join(f"{k} {v:.2f} s" for k, v in run.cpu.items())
    print(f"{run.label:<34} {run.sim_s:7.1f} sim s in {run.wall_s:6.1f} wall s: "
          f"{run.rtf:5.2f}x real time   CPU: {cpu}   (load {run.load[0]:.1f})", flush=True)
    for note in run.notes:
        print(f"{'':<36}{note}", flush=True)


def per_step(run: Run) -> str:
    """CPU us a lockstep step of each part, and the load the run started under."""
    k = max(1, run.steps)
    parts = ", ".join(f"{name} {run.cpu[name] / k * 1e6:.0f} us" for name in
                      ("bridge", "model", "px4", "ground station") if name in run.cpu)
    return f"{parts} ({run.steps} steps; load {run.load[0]:.1f} at the start)"


def decay(run: Run, window_s: float) -> tuple[float, float]:
    """The factor over the first and the last `window_s` of sim time (interpolated samples)."""
    walls, sims = zip(*run.samples)

    def wall_at(s: float) -> float:
        for k in range(1, len(sims)):
            if sims[k] >= s:
                f = (s - sims[k - 1]) / max(1e-9, sims[k] - sims[k - 1])
                return walls[k - 1] + f * (walls[k] - walls[k - 1])
        return walls[-1]

    end = sims[-1]
    first = window_s / (wall_at(window_s) - wall_at(0.0))
    last = window_s / (wall_at(end) - wall_at(end - window_s))
    return first, last


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog=__doc__.split("\n\n", 1)[1])
    p.add_argument("--px4", default=None, help="PX4 SITL build folder (default: "
                   "tests/support/peers.py finds it: $MANTA_PX4_BUILD, then px4 on PATH)")
    p.add_argument("--arducopter", default=None, help="ArduCopter SITL binary (default: "
                   "$MANTA_ARDUCOPTER, then arducopter on PATH)")
    p.add_argument("--duration", type=float, default=60.0, help="hover s of the PX4 flight")
    p.add_argument("--sih-speed", default="4,16", help="SIH's PX4_SIM_SPEED_FACTOR, one flight "
                   "each (SIH paces itself: it never runs faster than this)")
    p.add_argument("--ap-speedup", default="100,1000", help="ArduCopter's --speedup, one "
                   "flight of each kind per value (it sleeps to hold it: its largest is the one "
                   "past which it no longer gets faster)")
    p.add_argument("--ap-duration", type=float, default=60.0, help="s of ArduCopter's time "
                   "flown (hover cycles)")
    p.add_argument("--ap-hover", type=float, default=20.0, help="s held at 5 m per cycle")
    p.add_argument("--ap-defaults", default="", help="ArduCopter's parameter files, comma "
                   "separated (e.g. Tools/autotest/default_params/copter.parm)")
    p.add_argument("--long", type=float, default=600.0, help="hover s of the decay flight")
    p.add_argument("--window", type=float, default=120.0)
    p.add_argument("--fleet", default="1,2,4,8")
    p.add_argument("--fleet-duration", type=float, default=30.0)
    p.add_argument("--instance", type=int, default=10)
    p.add_argument("--ready-timeout", type=float, default=300.0)
    p.add_argument("--skip", default="", help="comma separated: px4,sih,ardupilot,long,fleet")
    p.add_argument("--work", default=None, help="the autopilots' folders (default a temp dir)")
    a = p.parse_args(argv)
    a.px4 = a.px4 or peers.find("px4")
    a.arducopter = a.arducopter or peers.find("arducopter")
    skip = {s.strip() for s in a.skip.split(",") if s.strip()}
    if a.px4 is None:
        skip |= {"px4", "sih", "long", "fleet"}
        print(f"no PX4: its rows are skipped ({peers.peer('px4').hint()})")
    if a.arducopter is None:
        skip.add("ardupilot")
        print(f"no ArduCopter: its rows are skipped ({peers.peer('arducopter').hint()})")
    a.work = Path(a.work or tempfile.mkdtemp(prefix="sitl_speed_"))
    print(f"autopilot folders in {a.work}; {os.cpu_count()} CPUs", flush=True)
    runs: dict[str, Run] = {}
    if "px4" not in skip:
        runs["px4"] = fly_px4_manta(a, "PX4 + manta (--speed max)", hover_s=a.duration)
        show(runs["px4"])
        c = runs["px4"].cpu
        print(f"{'':<36}bridge's share of the loop's CPU: "
              f"{c['bridge'] / (c['manta'] + c['px4']):.1%} (model {c['model']:.1f} s, "
              f"bridge {c['bridge']:.1f} s, PX4 {c['px4']:.1f} s)", flush=True)
        print(f"{'':<36}per step: " + per_step(runs["px4"]), flush=True)
    if "sih" not in skip:
        for factor in (float(x) for x in a.sih_speed.split(",") if x.strip()):
            a.sih_factor = factor
            sih = fly_sih(a, f"PX4 SIH (speed factor {factor:g})", hover_s=a.duration)
            show(sih)
            if "px4" in runs:
                print(f"{'':<36}manta / SIH real-time factor: {runs['px4'].rtf / sih.rtf:.2f}",
                      flush=True)
    if "ardupilot" not in skip:
        a.ap_defaults = [x for x in a.ap_defaults.split(",") if x.strip()]
        best: dict[str, Run] = {}
        for speedup in (float(x) for x in a.ap_speedup.split(",") if x.strip()):
            pair = {}
            for key, own, name in (("ap", False, "ArduCopter + manta (JSON)"),
                                   ("ap_own", True, "ArduCopter --model quad")):
                pair[key] = fly_ardupilot(a, f"{name} --speedup {speedup:g}", own_physics=own,
                                          speedup=speedup)
                show(pair[key])
                if key not in best or pair[key].rtf > best[key].rtf:
                    best[key] = pair[key]
            c = pair["ap"].cpu
            print(f"{'':<36}manta / ArduCopter's physics real-time factor: "
                  f"{pair['ap'].rtf / pair['ap_own'].rtf:.2f} (both --speedup {speedup:g}); "
                  f"manta's share of the loop's CPU {c['manta'] / (c['manta'] + c['ardupilot']):.1%}"
                  f" (model {c['model']:.1f} s)", flush=True)
        runs.update(best)
        print(f"{'':<36}at the largest speedups: manta {best['ap'].rtf:.2f}x real time "
              f"({best['ap'].label}), ArduCopter's physics {best['ap_own'].rtf:.2f}x "
              f"({best['ap_own'].label}): {best['ap'].rtf / best['ap_own'].rtf:.2f}", flush=True)
    if "long" not in skip:
        run = fly_px4_manta(a, f"PX4 + manta, {a.long:g} s hover", hover_s=a.long,
                            sample_every_s=1.0)
        show(run)
        first, last = decay(run, min(a.window, run.sim_s / 2))
        (m0, p0), (m1, p1) = run.rss["start"], run.rss["end"]
        print(f"{'':<36}first / last {a.window:g} s: {first:.2f}x / {last:.2f}x real time "
              f"(last/first {last / first:.2f}); RSS manta {m0:.0f} -> {m1:.0f} MB, PX4 "
              f"{p0:.0f} -> {p1:.0f} MB", flush=True)
    if "fleet" not in skip:
        base = None
        for n in (int(x) for x in a.fleet.split(",") if x.strip()):
            run = fly_px4_manta(a, f"{n} PX4 in one world", crafts=n, fly=False,
                                hover_s=0.0, idle_s=a.fleet_duration)
            total = n * run.rtf
            base = base or total
            show(run)
            print(f"{'':<36}{total:.2f} sim s per wall s in total ({total / base:.2f}x N = 1)",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
