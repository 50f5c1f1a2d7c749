"""The real PX4's side of bench/soak.py (`--px4 BUILD`): PX4 SITL (none_iris) flies
examples/px4_quadrotor.py through `manta sitl --speed max`, and a ground station
(examples/px4_plane_mission.py's GroundStation: 20 Hz heartbeat, commands, mission upload)
flies cycles in a loop until `minutes` of PX4's time: a hover (arm, takeoff to
MIS_TAKEOFF_ALT, 20 s held, land, auto-disarm), then a mission (a 20 m square at 5 m, land),
and again. After each cycle the manta process's RSS, fds and threads are sampled. The clock:
PX4's HIGHRES_IMU stamps (its hrt, which in lockstep is the HIL_SENSOR time manta sends) are
every one a whole number of 4000 us ticks and strictly increasing."""
from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))

from px4_plane_mission import M, GroundStation  # noqa: E402

QUAD = ROOT / "examples" / "px4_quadrotor.py"
HOVER_S = 20.0
SQUARE = ((20.0, 0.0), (20.0, 20.0), (0.0, 20.0), (0.0, 0.0))
ALT = 5.0


class Watch:
    """What the ground station knows of PX4: its time, armed, landed state, altitude, home,
    and the clock check of its IMU stamps."""

    def __init__(self) -> None:
        self.boot_s = 0.0
        self.armed = False
        self.landed = None
        self.alt = 0.0
        self.home: tuple[float, float] | None = None
        self.ready = False
        self.stamps = 0
        self.off_tick = 0
        self.backwards = 0
        self.last_us = -1
        self.text: list[str] = []

    def fold(self, m) -> None:
        kind = m.get_type()
        if kind == "HEARTBEAT" and m.get_srcComponent() == 1 and m.type != M.MAV_TYPE_GCS:
            self.armed = bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        elif kind == "GLOBAL_POSITION_INT":
            self.boot_s = m.time_boot_ms / 1000.0
            self.alt = m.relative_alt / 1000.0
            if self.home is None and m.lat != 0:
                self.home = (m.lat * 1e-7, m.lon * 1e-7)
        elif kind == "EXTENDED_SYS_STATE":
            self.landed = m.landed_state
        elif kind == "HIGHRES_IMU":
            self.stamps += 1
            self.off_tick += m.time_usec % 4000 != 0
            self.backwards += m.time_usec <= self.last_us
            self.last_us = m.time_usec
        elif kind == "STATUSTEXT":
            self.text.append(m.text)
            self.ready = self.ready or "Ready for takeoff" in m.text


def _until(gcs: GroundStation, w: Watch, cond, timeout_wall: float, what: str) -> None:
    end = time.monotonic() + timeout_wall
    while not cond():
        if time.monotonic() > end:
            raise SystemExit(f"PX4 soak: {what} did not happen in {timeout_wall} s of wall time; "
                             f"PX4 said: {w.text[-8:]}")
        m = gcs.mav.recv_match(blocking=True, timeout=0.5)
        if m is not None:
            w.fold(m)


def _retry(gcs: GroundStation, w: Watch, send, cond, what: str, timeout: float = 120.0) -> None:
    """`send()` every 2 s of wall time until `cond()`."""
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise SystemExit(f"PX4 soak: {what} refused for {timeout} s; PX4 said: {w.text[-8:]}")
        send()
        again = time.monotonic() + 2.0
        _until(gcs, w, lambda: cond() or time.monotonic() > again, 60.0, what)


def hover(gcs: GroundStation, w: Watch) -> None:
    gcs.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 3)   # AUTO.LOITER
    _retry(gcs, w, lambda: gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1), lambda: w.armed, "arm")
    gcs.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
    _until(gcs, w, lambda: w.alt > 2.0, 300, "the takeoff")
    t0 = w.boot_s
    _until(gcs, w, lambda: w.boot_s > t0 + HOVER_S, 300, "the hover")
    gcs.command(M.MAV_CMD_NAV_LAND)
    _until(gcs, w, lambda: not w.armed, 300, "the landing and disarm")


def mission(gcs: GroundStation, w: Watch) -> None:
    assert w.home is not None
    items = [(M.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, math.nan), 0.0, 0.0, ALT)]
    items += [(M.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, math.nan), n, e, ALT) for n, e in SQUARE]
    items += [(M.MAV_CMD_NAV_LAND, (0, 0, 0, math.nan), 0.0, 0.0, 0.0)]
    gcs.upload(items, w.home)
    gcs.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 4)
    _retry(gcs, w, lambda: gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1), lambda: w.armed, "arm")
    _until(gcs, w, lambda: w.alt > 2.0, 300, "the mission's takeoff")
    _until(gcs, w, lambda: not w.armed, 600, "the mission's landing and disarm")


def soak(build: Path, *, instance: int, minutes: float, start_sitl, sample, log: Path,
         report) -> dict:
    """Cycles until `minutes` of PX4's time; `report(cycle, kind, boot_s, rss, fds, threads)`
    after each."""
    import psutil
    sitl = start_sitl("px4", 4560 + instance, 2, log, model=QUAD)
    work = log / "px4"
    work.mkdir()
    with open(log / "px4.log", "wb") as out:
        px4 = subprocess.Popen([str(build / "bin" / "px4"), "-d", "-i", str(instance), "-w",
                                str(work), str(build / "etc")], cwd=work, stdout=out,
                               stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                               env={**os.environ, "PX4_SIM_MODEL": "none_iris"})
    gcs = GroundStation(f"udpout:127.0.0.1:{18570 + instance}", 20.0)
    gcs.target = 1 + instance
    w = Watch()
    manta = psutil.Process(sitl.pid)
    cycles = []
    try:
        # ("Ready for takeoff" is said on the console, before a ground station may listen)
        _until(gcs, w, lambda: w.home is not None and w.boot_s > 20.0, 300, "PX4's position")
        gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 105, 100_000)   # HIGHRES_IMU at 10 Hz
        k = 0
        while w.boot_s < minutes * 60.0:
            kind = "hover" if k % 2 == 0 else "mission"
            (hover if kind == "hover" else mission)(gcs, w)
            time.sleep(0.5)
            figures = sample(manta)
            cycles.append((kind, w.boot_s, *figures))
            report(k, kind, w.boot_s, *figures)
            k += 1
    finally:
        gcs.close()
        px4.terminate()
        try:
            px4.wait(10)
        except subprocess.TimeoutExpired:
            px4.kill()
        sitl.terminate()
        sitl.wait(30)
    return {"cycles": cycles, "stamps": w.stamps, "off_tick": w.off_tick,
            "backwards": w.backwards, "last_us": w.last_us}

