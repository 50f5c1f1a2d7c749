"""The real ArduCopter's flights for bench/sitl_speed.py (its ArduCopter rows) and bench/soak.py
(`--arducopter BIN`): a ground station on ArduCopter's SERIAL1 (TCP 5762 + 10 i; the launcher
holds SERIAL0) that flies a hover (GUIDED, arm, takeoff to ALT, HOVER_S s of ArduPilot's time
held, LAND, ArduCopter's own disarm on touchdown) or a mission (a SQUARE of waypoints at ALT,
uploaded over the mission protocol, AUTO, LAND at the end). ArduCopter's clock is the
time_boot_ms it sends (SYSTEM_TIME / GLOBAL_POSITION_INT), which in lockstep is the physics'
timestamps summed (SIM_JSON.cpp: time_now_us += deltat * 1e6, truncated to whole us each frame).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))

from px4_plane_mission import M, GroundStation  # noqa: E402

GUIDED, AUTO, LAND = 4, 3, 9            # ArduCopter's mode numbers (ArduCopter/mode.h)
ALT = 5.0
HOVER_S = 20.0
SQUARE = ((20.0, 0.0), (20.0, 20.0), (0.0, 20.0), (0.0, 0.0))
STREAM_HZ = 10


class Watch:
    """What the ground station knows of ArduCopter: its clock, armed, altitude, home, texts."""

    def __init__(self) -> None:
        self.boot_s = 0.0
        self.armed = False
        self.alt = 0.0
        self.home: tuple[float, float] | None = None
        self.text: list[str] = []
        self.gps_fix = 0

    def fold(self, m) -> None:
        kind = m.get_type()
        boot = getattr(m, "time_boot_ms", None)
        if boot is not None:
            self.boot_s = max(self.boot_s, boot / 1000.0)
        if kind == "HEARTBEAT" and m.get_srcComponent() == 1 and m.type != M.MAV_TYPE_GCS:
            self.armed = bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        elif kind == "GLOBAL_POSITION_INT":
            self.alt = m.relative_alt / 1000.0
            if self.home is None and m.lat != 0:
                self.home = (m.lat * 1e-7, m.lon * 1e-7)
        elif kind == "GPS_RAW_INT":
            self.gps_fix = m.fix_type
        elif kind == "STATUSTEXT":
            self.text.append(m.text)


class Copter:
    """One ArduCopter's ground station (`url`: "tcp:127.0.0.1:5772" for instance 1)."""

    def __init__(self, url: str) -> None:
        self.gcs = GroundStation(url, 2.0)
        self.w = Watch()
        self.streams = 0.0

    def close(self) -> None:
        self.gcs.close()

    def pump(self, timeout: float = 0.5) -> None:
        m = self.gcs.mav.recv_match(blocking=True, timeout=timeout)
        while m is not None:
            self.w.fold(m)
            m = self.gcs.mav.recv_match(blocking=False)
        if time.monotonic() > self.streams:         # (again now and then: a restarted link)
            self.gcs.send("request_data_stream", 1, 0, M.MAV_DATA_STREAM_ALL, STREAM_HZ, 1)
            self.streams = time.monotonic() + 5.0

    def until(self, cond, timeout_wall: float, what: str) -> None:
        end = time.monotonic() + timeout_wall
        while not cond():
            if time.monotonic() > end:
                raise RuntimeError(f"ArduCopter: {what} did not happen in {timeout_wall:g} wall "
                                   f"s; it said: {self.w.text[-8:]}")
            self.pump()

    def wait_sim(self, seconds: float, timeout_wall: float = 600.0) -> None:
        t0 = self.w.boot_s
        self.until(lambda: self.w.boot_s >= t0 + seconds, timeout_wall,
                   f"{seconds:g} s of its time")

    def retry(self, send, cond, what: str, timeout: float = 180.0) -> None:
        """`send()` every 2 s of wall time until `cond()`."""
        end = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > end:
                raise RuntimeError(f"ArduCopter: {what} refused for {timeout:g} s; it said: "
                                   f"{self.w.text[-8:]}")
            send()
            again = time.monotonic() + 2.0
            self.until(lambda: cond() or time.monotonic() > again, 60.0, what)

    def mode(self, number: int) -> None:
        self.gcs.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)

    def arm(self) -> None:
        self.retry(lambda: self.gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1),
                   lambda: self.w.armed, "arming")

    def ready(self, timeout_wall: float = 300.0) -> None:
        """Its position known (home) and its clock past the EKF's settling."""
        self.until(lambda: self.w.home is not None and self.w.boot_s > 15.0, timeout_wall,
                   "a position")

    def hover(self, hover_s: float = HOVER_S, notes: list | None = None) -> None:
        w = self.w
        self.mode(GUIDED)
        self.arm()
        self.retry(lambda: self.gcs.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, ALT),
                   lambda: w.alt > 1.0 or not w.armed, "the takeoff")
        self.until(lambda: w.alt > ALT - 1.0 or not w.armed, 300, "the climb")
        if notes is not None:
            notes.append(f"took off to {w.alt:.1f} m at {w.boot_s:.1f} s of its time")
        self.wait_sim(hover_s)
        if notes is not None:
            notes.append(f"hovered at {w.alt:.1f} m")
        self.mode(LAND)
        self.until(lambda: not w.armed, 600, "the landing and disarm")
        if notes is not None:
            notes.append("landed and disarmed")

    def mission(self) -> None:
        w = self.w
        assert w.home is not None
        items = [(M.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, 0), 0.0, 0.0, 0.0),       # item 0: home
                 (M.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, 0), 0.0, 0.0, ALT)]
        items += [(M.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, 0), n, e, ALT) for n, e in SQUARE]
        items += [(M.MAV_CMD_NAV_LAND, (0, 0, 0, 0), 0.0, 0.0, 0.0)]
        self.gcs.upload(items, w.home)
        self.mode(GUIDED)
        self.arm()
        self.mode(AUTO)
        # AUTO starts the mission once armed; MISSION_START if it waits for a throttle raise
        self.gcs.command(M.MAV_CMD_MISSION_START, 0, 0)
        self.until(lambda: w.alt > 2.0 or not w.armed, 300, "the mission's takeoff")
        self.until(lambda: not w.armed, 900, "the mission's landing and disarm")


def boot_clock(copter: Copter):
    """ArduCopter's time in s (pumping its link)."""
    def clock() -> float:
        copter.pump(0.05)
        return copter.w.boot_s
    return clock
