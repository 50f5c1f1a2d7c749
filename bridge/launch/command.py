"""`manta sitl MODEL --px4 BUILD` / `--ardupilot PATH`, or both (a mixed fleet: each craft flown
by the autopilot its map table names): the launcher's part of the command.

`add_arguments` declares the options; `plan(args)` turns them into the autopilots to start
(`Plan`: one `Start` per kind, with its specs and the port the bridge serves its first
instance on), and checks
before the model is even loaded that the programs are there and every port is free;
`serve_launched` starts them once the bridge listens, serves the lockstep while a thread waits
until they are ready (and ends the run when they have all exited), and stops them however the
run ends (bridge/cli/session.py calls these).
"""
from __future__ import annotations

import argparse
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .launcher import Launch, LaunchError
from .spec import AP_JSON_PORT, PX4_SIM_PORT, AutopilotSpec, ardupilot_specs, px4_specs

#: ArduPilot's --speedup for `--speed max` (its scheduler sleeps to hold SIM_SPEEDUP; the JSON
#: backend's lockstep is then paced by manta alone)
AP_MAX_SPEEDUP = 100.0
DEFAULT_HOME = "47.397742,8.545594,488"


def add_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("starting the autopilots (otherwise manta waits for one started "
                             "by hand)")
    g.add_argument("--px4", metavar="PX4_BUILD", default=None,
                   help="start PX4 SITL from this build folder (build/px4_sitl_default) with "
                        "PX4_SIM_MODEL=--airframe, one instance per craft")
    g.add_argument("--airframe", default="none_iris",
                   help="PX4_SIM_MODEL for --px4 (default none_iris; 10040_sihsim_quadx "
                        "names are taken without their number)")
    g.add_argument("--ardupilot", metavar="PATH", default=None,
                   help="start this ArduPilot SITL binary (build/sitl/bin/arducopter or "
                        "arduplane) on manta's JSON backend, one instance per craft (with "
                        "--px4 too: a mixed fleet, each craft flown by the autopilot its "
                        "[crafts.NAME] table in --map names)")
    g.add_argument("--defaults", default=None, metavar="A.PARM,...",
                   help="--ardupilot: parameter files, comma separated")
    g.add_argument("--speedup", type=float, default=None,
                   help=f"--ardupilot: its --speedup (default --speed, {AP_MAX_SPEEDUP:g} "
                        "for --speed max)")
    g.add_argument("--instances", type=int, default=None,
                   help="how many autopilots (default: one per craft of the model; a world "
                        "of N crafts flies N)")
    g.add_argument("--instance", type=int, default=None, metavar="K",
                   help="instance number of the first (PX4 -i K: port 4560 + K; ArduPilot -I K: "
                        "port 9002 + 10 K); default 0, or what --port says")
    g.add_argument("--ready-timeout", type=float, default=180.0, metavar="S",
                   help="wall seconds to wait until every autopilot is ready (default 180)")
    g.add_argument("--no-heartbeat", action="store_true",
                   help="--px4: do not send the 20 Hz ground-station HEARTBEAT (pass it when "
                        "your own ground station sends one)")
    g.add_argument("--autopilot-log", default=None, metavar="DIR",
                   help="work folders of the started autopilots (default LOG/autopilots)")


@dataclass
class Start:
    """One kind of autopilot to start: `kind` ("px4" | "ardupilot"), its first instance number,
    how many (None: one per craft it flies), the bridge's port for the first instance, and
    `make` (instance numbers -> their specs)."""

    kind: str
    first: int
    count: int | None
    port: int
    make: Callable[[list[int]], list[AutopilotSpec]]

    def specs(self, count: int | None = None) -> list[AutopilotSpec]:
        n = self.count if count is None else count
        return self.make(list(range(self.first, self.first + max(1, n or 1))))


@dataclass
class Plan:
    """What `--px4` and / or `--ardupilot` start (`starts`: one per kind; both: a mixed fleet,
    each craft flown by the autopilot the map file gives it), in one launch: one work folder,
    readiness and stop for all."""

    starts: list[Start]
    work: Path
    heartbeat: bool
    ready_timeout: float

    @property
    def kinds(self) -> list[str]:
        return [s.kind for s in self.starts]

    @property
    def ports(self) -> dict[str, int]:
        """The bridge's port for each kind's first instance (the fleet's base ports)."""
        return {s.kind: s.port for s in self.starts}

    def specs(self) -> list[AutopilotSpec]:
        """The first instance of each kind (for the checks before the model is loaded)."""
        return [spec for s in self.starts for spec in s.specs()]


def plan(args: argparse.Namespace, speed: float | None) -> Plan | None:
    """The autopilots to start, or None (none asked for); ValueError for options that do not
    fit together, LaunchError for a missing program or a port in use. Both `--px4` and
    `--ardupilot`: a mixed fleet, each kind's instances numbered from `--instance` (their ports
    differ), each craft flown by the autopilot its map table names (else `--autopilot`)."""
    px4, ap = getattr(args, "px4", None), getattr(args, "ardupilot", None)
    if px4 is None and ap is None:
        for flag in ("defaults", "speedup", "instances", "instance"):
            if getattr(args, flag, None) is not None:
                raise ValueError(f"--{flag} is an option of --px4 / --ardupilot: pass one of "
                                 "them to start the autopilots, or leave it out")
        return None
    kinds = [k for k, given in (("px4", px4), ("ardupilot", ap)) if given is not None]
    given = getattr(args, "autopilot", None)
    if len(kinds) == 1 and given is not None and given != kinds[0]:
        raise ValueError(f"--autopilot {given} with --{kinds[0]}: leave --autopilot out")
    if len(kinds) == 2:
        if args.instances is not None:
            raise ValueError("--instances with both --px4 and --ardupilot: leave it out (one "
                             "autopilot flies each craft, of the kind its [crafts.NAME] table "
                             "in the map file names)")
        if args.port is not None:
            raise ValueError("--port with both --px4 and --ardupilot: pass --instance K "
                             "instead (PX4 K on port 4560 + K, ArduPilot K on 9002 + 10 K)")
    if args.instances is not None and args.instances < 1:
        raise ValueError(f"--instances {args.instances}: pass 1 or more")
    if ap is None and (args.defaults is not None or args.speedup is not None):
        raise ValueError("--defaults and --speedup are ArduPilot's: with --px4 leave them out")
    args.autopilot = kinds[0] if len(kinds) == 1 else (given or "px4")
    starts: list[Start] = []
    for kind in kinds:
        base, step = (PX4_SIM_PORT, 1) if kind == "px4" else (AP_JSON_PORT, 10)
        first = _first_instance(args, base, step)
        starts.append(Start(kind, first, args.instances, base + step * first,
                            _maker(args, kind, speed)))
    if len(kinds) == 1:
        args.port = starts[0].port
    else:                               # session.build serves each kind from its first port
        args.autopilot_ports = {s.kind: s.port for s in starts}
    work = Path(args.autopilot_log or Path(args.log) / "autopilots")
    p = Plan(starts, work, not args.no_heartbeat, args.ready_timeout)
    Launch(p.specs(), work=work).check(sim_ports=True)   # before the model is loaded
    return p


def _maker(args: argparse.Namespace, kind: str, speed: float | None
           ) -> Callable[[list[int]], list[AutopilotSpec]]:
    """Instance numbers -> the specs of `kind` from the command line's options."""
    if kind == "px4":
        build: str = args.px4
        return lambda idx: px4_specs(build, airframe=args.airframe, instances=idx,
                                     host=args.host)
    binary: str = args.ardupilot
    home = args.home or DEFAULT_HOME
    speedup = args.speedup if args.speedup is not None else (
        AP_MAX_SPEEDUP if speed is None else speed)
    parms = [p for p in (args.defaults or "").split(",") if p.strip()]
    missing = [p for p in parms if not Path(p).expanduser().is_file()]
    if missing:
        raise LaunchError(f"--defaults: no parameter file {', '.join(missing)}: pass "
                          "existing .parm files, comma separated")
    return lambda idx: ardupilot_specs(binary, instances=idx, defaults=parms, speedup=speedup,
                                       home=home)


def _first_instance(args: argparse.Namespace, base: int, step: int) -> int:
    if args.instance is not None:
        if args.port is not None and args.port != base + step * args.instance:
            raise ValueError(f"--instance {args.instance} and --port {args.port} disagree "
                             f"(instance K serves port {base} + {step} K): pass one of them")
        if args.instance < 0:
            raise ValueError(f"--instance {args.instance}: pass 0 or more")
        return args.instance
    if args.port is None:
        return 0
    k, rest = divmod(args.port - base, step)
    if args.port == 0 or rest or k < 0:
        raise ValueError(f"--port {args.port}: a started autopilot finds manta on port {base}"
                         f" + {step} K (its instance K); pass --instance K instead")
    return k


def instances_of(ls, kind: str) -> list[int]:
    """The instance numbers of the lockstep's links of this kind (their ports), in order."""
    base, step = (PX4_SIM_PORT, 1) if kind == "px4" else (AP_JSON_PORT, 10)
    from ..autopilots import named
    link_type = named(kind).link
    ports = [getattr(link, "transport").port for link in ls.links
             if isinstance(link, link_type)]
    return [(port - base) // step for port in ports]


def launch_specs(ls, p: Plan) -> list[AutopilotSpec]:
    """One spec per craft of the lockstep that a planned kind flies (its instance number from
    its port); ValueError naming the fix for a count that does not fit the model, or a kind
    started for no craft."""
    specs: list[AutopilotSpec] = []
    for s in p.starts:
        instances = instances_of(ls, s.kind)
        if s.count is not None and s.count != len(instances):
            raise ValueError(f"--instances {s.count}, but the model has {len(instances)} "
                             f"craft(s) for {s.kind}: one autopilot flies each craft; pass a "
                             f"world of {s.count} crafts (the swarm example with "
                             f"MANTA_SWARM_N={s.count}) or --instances {len(instances)}")
        if not instances:
            raise ValueError(f"--{s.kind}, but no craft flies with {s.kind}: give the crafts it "
                             f"is to fly `autopilot = \"{s.kind}\"` in their [crafts.NAME] "
                             "tables of the map file (--map), or leave --"
                             f"{s.kind} out")
        specs += s.make(instances)
    return specs


def serve_launched(ls, p: Plan, serve: Callable[[], int], report) -> int:
    """Start the planned autopilots for the lockstep `ls` (its ports bound), `serve()` it while
    a thread waits for them to be ready and ends the run once they have all exited; stop them
    however it ends. 2 (and the message) when they cannot start or do not get ready."""
    try:
        specs = launch_specs(ls, p)
    except ValueError as e:
        print(f"manta sitl: {e}", file=sys.stderr)
        return 2
    launch = Launch(specs, work=p.work, heartbeat=p.heartbeat, reporter=report)
    failed: list[LaunchError] = []
    try:
        launch.start()
    except LaunchError as e:
        print(f"manta sitl: {e}", file=sys.stderr)
        return 2
    done = threading.Event()
    watcher = threading.Thread(target=_watch, args=(launch, ls, p, failed, done, report),
                               daemon=True, name="manta-launch-watch")
    try:
        watcher.start()
        code = serve()
    finally:
        done.set()
        watcher.join(5.0)
        launch.stop()       # (its codes are by instance number: PX4 K and ArduPilot K differ)
        report("launch", "stopped " + ", ".join(
            f"{i.name} (exit status {None if i.proc is None else i.proc.returncode})"
            for i in launch.instances))
    if failed:
        print(f"manta sitl: {failed[0]}", file=sys.stderr)
        return 2
    return code


def _watch(launch: Launch, ls, p: Plan, failed: list, done: threading.Event, report) -> None:
    """Ready, then the run's end when every started autopilot has exited."""
    try:
        launch.wait_ready(p.ready_timeout, abandon=done)
        if done.is_set():
            return
        report("launch", "every autopilot is ready: " + ", ".join(
            f"{i.name} ({i.ready:.1f} s)" for i in launch.instances))
    except LaunchError as e:
        failed.append(e)
        ls.stop.set()
        return
    while not done.wait(0.2) and not ls.stop.is_set():
        if len(launch.exited()) == len(launch.instances):
            report("launch", "every started autopilot has exited: "
                   + ", ".join(f"{i.name} (exit status {i.returncode})" for i in launch.instances))
            ls.stop.set()
