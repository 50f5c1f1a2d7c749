"""`Launch`: the autopilot processes of one manta session, started together, watched until
ready, stopped together (see bridge/launch/__init__.py for the whole API).

Readiness, per instance:
- PX4: its HEARTBEAT on the launcher's ground-station link and "Ready for takeoff" (commander
  says it once the preflight checks pass: sensors calibrated, the EKF aligned with GPS, home
  set), read from its STATUSTEXT or its log;
- ArduPilot: its HEARTBEAT on SERIAL0, GPS_RAW_INT with a 3D fix, and EKF_STATUS_REPORT with an
  absolute horizontal position (the EKF has its origin and uses GPS).
Both need the simulator to be stepping: serve the Lockstep while `wait_ready` waits.
"""
from __future__ import annotations

import os
import socket
import subprocess
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Sequence

from ..core.report import Reporter, default_reporter
from .ground import EKF_POS_HORIZ_ABS, GPS_FIX_3D, GroundLink
from .groups import Groups
from .spec import AutopilotSpec, Port

PX4_READY = "Ready for takeoff"
TAIL_LINES = 15
#: an autopilot that exits within this long of its start "exits at start" (start() raises)
SETTLE_S = 0.5
STOP_S = {"px4": 5.0, "ardupilot": 2.0}     # ArduPilot in lockstep may sleep through SIGTERM

_BUILD = {"px4": "in a PX4-Autopilot checkout, `make px4_sitl` (pass build/px4_sitl_default)",
          "ardupilot": "in an ardupilot checkout, `./waf configure --board sitl && ./waf "
                       "copter` (or `plane`; pass build/sitl/bin/arducopter)"}


class LaunchError(ValueError):
    """An autopilot that cannot be started or did not get ready; the message names each
    problem (the instance, the program or port, its last log lines) and the fix."""


@dataclass
class Instance:
    """One started autopilot process."""

    spec: AutopilotSpec
    work: Path
    log: Path
    proc: subprocess.Popen | None = None
    link: GroundLink | None = None
    started_at: float = 0.0
    ready: float | None = None          # wall seconds from its start to ready
    returncode: int | None = None
    _marker_at: int = field(default=0, repr=False)
    _marker: bool = field(default=False, repr=False)

    @property
    def index(self) -> int:
        return self.spec.index

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def pid(self) -> int | None:
        return None if self.proc is None else self.proc.pid

    @property
    def mavlink(self) -> str:
        return self.spec.mavlink

    def poll(self) -> int | None:
        if self.proc is not None and self.returncode is None:
            self.returncode = self.proc.poll()
        return self.returncode

    def tail(self, n: int = TAIL_LINES) -> str:
        """The last `n` lines of its log."""
        try:
            with open(self.log, "rb") as f:
                f.seek(max(0, f.seek(0, os.SEEK_END) - 16384))
                text = f.read().decode("utf-8", "replace")
        except OSError:
            return ""
        return "\n".join(text.splitlines()[-n:])

    def said(self, marker: str) -> bool:
        """Whether its log (read on from where the last call stopped) has `marker`."""
        if not self._marker:
            try:
                with open(self.log, "rb") as f:
                    f.seek(max(0, self._marker_at - len(marker)))
                    data = f.read()
                self._marker_at += max(0, len(data) - len(marker))
                self._marker = marker.encode() in data
            except OSError:
                pass
        return self._marker

    def is_ready(self) -> bool:
        seen = self.link.seen if self.link is not None else None
        if seen is None or seen.heartbeat is None:
            return False
        if self.spec.kind == "px4":
            return seen.said(PX4_READY) or self.said(PX4_READY)
        return seen.gps_fix >= GPS_FIX_3D and bool(seen.ekf_flags & EKF_POS_HORIZ_ABS)

    def waiting_for(self) -> str:
        """What it has not shown yet (for a timeout's message)."""
        seen = self.link.seen if self.link is not None else None
        if seen is None or seen.heartbeat is None:
            return f"no HEARTBEAT on {self.spec.link}"
        if self.spec.kind == "px4":
            return f"no \"{PX4_READY}\" yet"
        missing = []
        if seen.gps_fix < GPS_FIX_3D:
            missing.append(f"GPS fix {seen.gps_fix} (< 3D)")
        if not seen.ekf_flags & EKF_POS_HORIZ_ABS:
            missing.append("EKF without an absolute position")
        return ", ".join(missing)


class Launch:
    """The autopilot processes of `specs`, one work folder each under `work`."""

    def __init__(self, specs: Sequence[AutopilotSpec], *, work: str | os.PathLike,
                 heartbeat: bool = True, reporter: Reporter | None = None) -> None:
        if not specs:
            raise LaunchError("Launch: no autopilots. Pass px4_specs(...) or "
                              "ardupilot_specs(...).")
        self.specs = list(specs)
        self.work = Path(work).absolute()
        self.heartbeat = heartbeat
        self.report = reporter or default_reporter
        self.instances: list[Instance] = []
        self._groups: Groups | None = None
        self._logs: list[IO[bytes]] = []

    # -- before anything starts ---------------------------------------------------------------
    def problems(self, *, sim_ports: bool = False) -> list[str]:
        """Every reason these autopilots cannot start: a program missing or not executable, a
        port in use (with `sim_ports`, manta's own end too: check before the bridge binds)."""
        out: list[str] = []
        for program in dict.fromkeys(s.program for s in self.specs):
            kind = next(s.kind for s in self.specs if s.program == program)
            out += _program_problems(kind, Path(program), self.specs)
        if any(s.kind == "px4" for s in self.specs) and any(c.isspace() for c in str(self.work)):
            out.append(f"PX4: its startup script (rcS) breaks in a folder whose path has a space"
                       f" ({self.work}): pick a work folder without spaces (--autopilot-log)")
        for s in self.specs:
            ports = list(s.binds)
            if sim_ports and s.sim_port:
                proto = "tcp" if s.kind == "px4" else "udp"
                ports.insert(0, Port(proto, s.sim_port, "manta's simulator port for it"))
            for p in ports:
                if not port_free(p.proto, p.port):
                    out.append(f"{s.name}: {p.proto.upper()} port {p.port} ({p.what}) is in use:"
                               f" another {s.kind} instance {s.index}, or another program"
                               f" (`ss -lpn 'sport = :{p.port}'` names it); stop it or pick"
                               f" other instance numbers")
        return out

    def check(self, *, sim_ports: bool = False) -> None:
        """Raise LaunchError listing every problem (see `problems`)."""
        found = self.problems(sim_ports=sim_ports)
        if found:
            raise LaunchError("cannot start the autopilots:\n  " + "\n  ".join(found))

    # -- start, ready, stop -------------------------------------------------------------------
    def start(self) -> Launch:
        """check(), then start every instance; LaunchError (everything stopped) when one cannot
        be executed or exits at once, with its last log lines."""
        self.check()
        self._groups = Groups()
        try:
            for spec in self.specs:
                self.instances.append(self._start(spec))
            time.sleep(SETTLE_S)
            self._raise_if_exited("exited at start")
        except BaseException:
            self.stop()
            raise
        return self

    def _start(self, spec: AutopilotSpec) -> Instance:
        assert self._groups is not None
        folder = self.work / spec.folder
        folder.mkdir(parents=True, exist_ok=True)
        inst = Instance(spec, folder, folder / "autopilot.log")
        log = open(inst.log, "wb")
        self._logs.append(log)
        cwd = self.work if spec.kind == "px4" else folder   # PX4's -w makes its own folder
        try:
            inst.proc = self._groups.start(spec.argv, cwd=cwd, env={**os.environ, **spec.env},
                                           log=log)
        except OSError as e:
            raise LaunchError(f"{spec.name}: cannot run {spec.program}: {e.strerror or e}. "
                              f"Build it: {_BUILD[spec.kind]}") from None
        inst.started_at = time.monotonic()
        inst.link = GroundLink(spec.link, heartbeat=self.heartbeat or spec.kind != "px4",
                               request_streams=spec.kind == "ardupilot")
        inst.link.start()
        self.report("launch", f"started {spec.name}: pid {inst.pid}, log {inst.log}")
        return inst

    def exited(self) -> list[Instance]:
        """The instances whose process has ended."""
        return [i for i in self.instances if i.poll() is not None]

    def _raise_if_exited(self, what: str) -> None:
        gone = self.exited()
        if gone:
            raise LaunchError("\n".join(
                f"{i.name} {what} (exit status {i.returncode}; {' '.join(i.spec.argv)}); the "
                f"last lines of {i.log}:\n{_indent(i.tail())}" for i in gone))

    def wait_ready(self, timeout_s: float = 120.0, *,
                   abandon: threading.Event | None = None) -> list[Instance]:
        """Block until every instance is ready (module docstring); LaunchError when one exits
        first or `timeout_s` (wall) passes. The simulator must be stepping meanwhile. When
        `abandon` is set, it returns at once with the instances ready so far."""
        deadline = time.monotonic() + timeout_s
        while abandon is None or not abandon.is_set():
            self._raise_if_exited("exited before it was ready")
            for inst in self.instances:
                if inst.ready is None and inst.is_ready():
                    inst.ready = time.monotonic() - inst.started_at
                    self.report("launch", f"{inst.name} ready after {inst.ready:.1f} s")
            if all(i.ready is not None for i in self.instances):
                return list(self.instances)
            if time.monotonic() > deadline:
                late = [i for i in self.instances if i.ready is None]
                raise LaunchError("\n".join(
                    f"{i.name} was not ready after {timeout_s:g} s ({i.waiting_for()}); the "
                    f"last lines of {i.log}:\n{_indent(i.tail())}" for i in late)
                    + "\nIs manta stepping the model (the simulator port served)? Pass a longer"
                      " timeout (--ready-timeout) on a loaded machine.")
            time.sleep(0.05)
        return [i for i in self.instances if i.ready is not None]

    def stop(self, timeout_s: float | None = None) -> dict[int, int]:
        """Stop every instance (SIGTERM its group, SIGKILL after `timeout_s`, default 5 s for
        PX4 and 2 s for ArduPilot) and the sentinel; {instance: exit status}. Idempotent."""
        codes: dict[int, int] = {}
        for inst in self.instances:
            if inst.link is not None:
                inst.link.close()
            if inst.proc is None:
                continue
            if self._groups is not None and inst.proc.pid in self._groups.live:
                wait = STOP_S[inst.spec.kind] if timeout_s is None else timeout_s
                inst.returncode = self._groups.stop(inst.proc, timeout_s=wait)
            codes[inst.index] = inst.proc.returncode
        if self._groups is not None:
            self._groups.close()
            self._groups = None
        for log in self._logs:
            log.close()
        self._logs = []
        return codes

    def __enter__(self) -> Launch:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def _program_problems(kind: str, program: Path, specs: Sequence[AutopilotSpec]) -> list[str]:
    who = "PX4" if kind == "px4" else "ArduPilot"
    if not program.exists():
        return [f"{who}: no program {program}. Build it: {_BUILD[kind]}"]
    if not program.is_file() or not os.access(program, os.X_OK):
        return [f"{who}: {program} is not an executable file. Build it: {_BUILD[kind]}"]
    if kind == "px4":
        etc = program.parent.parent / "etc"
        if not etc.is_dir():
            return [f"PX4: {program.parent.parent} has no etc/ folder (the ROMFS PX4 boots "
                    f"from): pass the build folder itself. Build it: {_BUILD[kind]}"]
    return []


def port_free(proto: str, port: int) -> bool:
    """Whether `port` can be bound on every address (as PX4 and ArduPilot bind it)."""
    kind = socket.SOCK_STREAM if proto == "tcp" else socket.SOCK_DGRAM
    with socket.socket(socket.AF_INET, kind) as s:
        if proto == "tcp":      # as the autopilots bind it: a port in TIME_WAIT is free
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("0.0.0.0", port))
            return True
        except OSError:
            return False


def _indent(text: str) -> str:
    return "\n".join("    | " + line for line in (text or "(nothing)").splitlines())
