"""The scenario's ground station (pymavlink): the mission uploaded with the mission protocol
(MISSION_COUNT, a MISSION_ITEM_INT for each MISSION_REQUEST_INT, MISSION_ACK), then the mode,
arming and the start, as QGroundControl or MAVProxy would; then it watches the flight (armed,
mode, current item, landed state, messages) until the vehicle has landed and disarmed.

PX4: mode AUTO.MISSION, arm. ArduCopter: GUIDED, arm, AUTO, MAV_CMD_MISSION_START. ArduPlane:
AUTO, arm. ArduPilot's mission item 0 is its home (sent as a waypoint at home).
"""
from __future__ import annotations

import math
import os
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from .spec import POSITIONLESS, MissionItem  # noqa: E402

M = mavutil.mavlink
EARTH_RADIUS = 6378137.0
COMMANDS = {"takeoff": M.MAV_CMD_NAV_TAKEOFF, "waypoint": M.MAV_CMD_NAV_WAYPOINT,
            "loiter": M.MAV_CMD_NAV_LOITER_TIME, "land_start": M.MAV_CMD_DO_LAND_START,
            "land": M.MAV_CMD_NAV_LAND, "rtl": M.MAV_CMD_NAV_RETURN_TO_LAUNCH,
            "transition_fw": M.MAV_CMD_DO_VTOL_TRANSITION,
            "transition_mc": M.MAV_CMD_DO_VTOL_TRANSITION}
FIXED_WING = (M.MAV_TYPE_FIXED_WING,)
# ArduCopter / ArduPlane mode numbers; PX4 AUTO (4) . MISSION (4)
COPTER_GUIDED, COPTER_AUTO, PLANE_AUTO = 4, 3, 10
PX4_AUTO, PX4_MISSION = 4, 4


def offset(home: tuple[float, float], north: float, east: float) -> tuple[int, int]:
    """(lat, lon) in 1e-7 deg of a point `north`, `east` metres from `home` (deg)."""
    lat = home[0] + math.degrees(north / EARTH_RADIUS)
    lon = home[1] + math.degrees(east / (EARTH_RADIUS * math.cos(math.radians(home[0]))))
    return round(lat * 1e7), round(lon * 1e7)


def mission_rows(items: Sequence[MissionItem], home: tuple[float, float], *, autopilot: str
                 ) -> list[tuple[int, int, tuple[float, float, float, float], int, int, float]]:
    """(frame, command, params 1-4, lat e7, lon e7, alt) of each MISSION_ITEM_INT, in order;
    ArduPilot's item 0 is home."""
    rows = []
    if autopilot == "ardupilot":
        lat, lon = offset(home, 0.0, 0.0)
        rows.append((M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT,
                     (0.0, 0.0, 0.0, 0.0), lat, lon, 0.0))
    for it in items:
        nan = math.nan if autopilot == "px4" else 0.0       # "keep the heading" (PX4: NaN)
        params = {"takeoff": (it.pitch, 0.0, 0.0, nan),
                  "waypoint": (it.hold, it.acceptance, 0.0, nan),
                  "loiter": (it.time, 0.0, it.radius, nan),
                  "land": (0.0, 0.0, 0.0, nan),
                  # MAV_VTOL_STATE_FW 4, MAV_VTOL_STATE_MC 3
                  "transition_fw": (float(M.MAV_VTOL_STATE_FW), 0.0, 0.0, 0.0),
                  "transition_mc": (float(M.MAV_VTOL_STATE_MC), 0.0, 0.0, 0.0),
                  }.get(it.kind, (0.0, 0.0, 0.0, 0.0))
        if it.kind in POSITIONLESS:
            rows.append((M.MAV_FRAME_MISSION, COMMANDS[it.kind], params, 0, 0, 0.0))
            continue
        lat, lon = offset(home, it.north, it.east)
        rows.append((M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, COMMANDS[it.kind], params, lat, lon,
                     it.alt if it.kind != "land" else 0.0))
    return rows


class MissionRefused(RuntimeError):
    """The autopilot refused the mission (MISSION_ACK not accepted) or never answered."""


@dataclass
class Watch:
    """What the ground station saw, each with the sim time it saw it at (s)."""

    armed: bool = False
    armed_at: float | None = None        # sim time the autopilot first reported armed
    disarmed_at: float | None = None     # sim time it disarmed after being armed
    mode: int | None = None
    vehicle_type: int | None = None
    current: list[tuple[float, int]] = field(default_factory=list)    # MISSION_CURRENT seq
    reached: list[tuple[float, int]] = field(default_factory=list)
    landed_state: int | None = None
    messages: list[tuple[float, str]] = field(default_factory=list)   # STATUSTEXT
    home: tuple[float, float, float] | None = None
    uploaded: bool = False
    offset: int = 0                      # mission seq of the scenario's first item (ArduPilot 1)

    @property
    def done(self) -> bool:
        """Armed, then disarmed (landed: PX4 and ArduPilot disarm after landing)."""
        return self.armed_at is not None and self.disarmed_at is not None


class GroundStation:
    """One MAVLink link to the autopilot; `fly(...)` runs the mission in a thread."""

    def __init__(self, url: str, *, autopilot: str, heartbeat_hz: float = 20.0,
                 clock: Callable[[], float] = lambda: 0.0,
                 log: Callable[[str], None] | None = None) -> None:
        self.url, self.autopilot, self.clock = url, autopilot, clock
        self.mav = mavutil.mavlink_connection(url, source_system=255, source_component=190,
                                              dialect="common", autoreconnect=True)
        self.lock = threading.Lock()
        self.target = 1
        self.watch = Watch()
        self.log = log or (lambda text: None)
        self._running = True
        self._period = 1.0 / heartbeat_hz
        self._beat = threading.Thread(target=self._heartbeats, name="gcs heartbeat", daemon=True)
        self._beat.start()
        self.params: dict[str, float] = {}
        self._listeners: list[Callable[[Any], None]] = []

    # -- the link ----------------------------------------------------------------------------
    def _heartbeats(self) -> None:
        while self._running:
            try:
                self.send("heartbeat", M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            except OSError:
                pass                  # the autopilot is not there (yet): keep beating
            time.sleep(self._period)

    def close(self) -> None:
        self._running = False
        self._beat.join(timeout=1.0)
        self.mav.close()

    def send(self, name: str, *args: Any) -> None:
        with self.lock:
            getattr(self.mav.mav, f"{name}_send")(*args)

    def command(self, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.send("command_long", self.target, 1, command, 0, *p)

    def recv(self, timeout: float = 0.2) -> Any:
        """One message from the autopilot (None on timeout), folded into `watch`."""
        m = self.mav.recv_match(blocking=True, timeout=timeout)
        if m is not None and m.get_type() != "BAD_DATA":
            self._fold(m)
            for listener in self._listeners:
                listener(m)
        return m

    def _fold(self, m: Any) -> None:
        w, kind, now = self.watch, m.get_type(), self.clock()
        if kind == "HEARTBEAT" and m.get_srcComponent() == 1 and m.type != M.MAV_TYPE_GCS:
            self.target = m.get_srcSystem()
            w.vehicle_type, w.mode = m.type, m.custom_mode
            armed = bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
            if armed and w.armed_at is None:
                w.armed_at = now
                self.log(f"armed at {now:.1f} s")
            if w.armed and not armed and w.armed_at is not None:
                w.disarmed_at = now
                self.log(f"disarmed at {now:.1f} s")
            w.armed = armed
        elif kind == "MISSION_CURRENT":
            if not w.current or w.current[-1][1] != m.seq:
                w.current.append((now, m.seq))
        elif kind == "MISSION_ITEM_REACHED":
            w.reached.append((now, m.seq))
        elif kind == "EXTENDED_SYS_STATE":
            w.landed_state = m.landed_state
        elif kind == "STATUSTEXT":
            w.messages.append((now, m.text))
            self.log(f"autopilot: {m.text}")
        elif kind == "HOME_POSITION" and w.home is None:
            w.home = (m.latitude * 1e-7, m.longitude * 1e-7, m.altitude * 1e-3)
            self.log(f"home {w.home[0]:.7f}, {w.home[1]:.7f}")
        elif kind == "PARAM_VALUE":
            self.params[m.param_id] = m.param_value

    # -- the mission -------------------------------------------------------------------------
    def wait_heartbeat(self, timeout: float, stop: threading.Event) -> None:
        deadline = time.monotonic() + timeout
        while self.watch.vehicle_type is None:
            if stop.is_set():
                return
            if time.monotonic() > deadline:
                raise MissionRefused(f"no HEARTBEAT from the autopilot on {self.url} within "
                                     f"{timeout:g} s: is it running, on that instance?")
            self.recv()
        if self.autopilot == "ardupilot" and self.watch.vehicle_type is not None:
            # ArduPilot streams on a serial port only what its SRn_ rates ask (0 on SERIAL1,
            # where the flight's link is): MISSION_CURRENT, EXTENDED_SYS_STATE at 4 Hz
            self.send("request_data_stream", self.target, 1, M.MAV_DATA_STREAM_ALL, 4, 1)

    def wait_home(self, timeout: float, stop: threading.Event) -> tuple[float, float, float]:
        deadline, ask = time.monotonic() + timeout, 0.0
        while self.watch.home is None:
            if stop.is_set():
                raise MissionRefused("stopped before the autopilot had a home")
            now = time.monotonic()
            if now > deadline:
                raise MissionRefused(f"the autopilot reported no home (HOME_POSITION) within "
                                     f"{timeout:g} s: has it a GPS fix?")
            if now > ask:
                ask = now + 1.0
                self.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION)
                self.command(M.MAV_CMD_GET_HOME_POSITION)
            self.recv()
        return self.watch.home

    def upload(self, items: Sequence[MissionItem], home: tuple[float, float], *,
               timeout: float = 30.0) -> None:
        """The mission protocol, item by item as the autopilot asks for them."""
        rows = mission_rows(items, home, autopilot=self.autopilot)
        self.watch.offset = 1 if self.autopilot == "ardupilot" else 0
        self.send("mission_count", self.target, 1, len(rows), M.MAV_MISSION_TYPE_MISSION)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = self.recv(0.5)
            if m is None:
                continue
            kind = m.get_type()
            if kind == "MISSION_ACK":
                if m.type != M.MAV_MISSION_ACCEPTED:
                    raise MissionRefused(f"the autopilot refused the mission: MISSION_ACK type "
                                         f"{m.type} (MAV_MISSION_RESULT)")
                self.watch.uploaded = True
                self.log(f"mission uploaded ({len(rows)} items)")
                return
            if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and 0 <= m.seq < len(rows):
                frame, command, params, lat, lon, alt = rows[m.seq]
                self.send("mission_item_int", self.target, 1, m.seq, frame, command, 0, 1,
                          *params, lat, lon, alt, M.MAV_MISSION_TYPE_MISSION)
        raise MissionRefused(f"no MISSION_ACK within {timeout:g} s of MISSION_COUNT")

    def start(self) -> None:
        """Mode, arm and start, as each autopilot wants them (module docstring)."""
        flag = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.autopilot == "px4":
            self.command(M.MAV_CMD_DO_SET_MODE, flag, PX4_AUTO, PX4_MISSION)
            self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        elif self.watch.vehicle_type in FIXED_WING:
            self.command(M.MAV_CMD_DO_SET_MODE, flag, PLANE_AUTO)
            self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        elif not self.watch.armed:
            self.command(M.MAV_CMD_DO_SET_MODE, flag, COPTER_GUIDED)
            self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        else:
            self.command(M.MAV_CMD_DO_SET_MODE, flag, COPTER_AUTO)
            self.command(M.MAV_CMD_MISSION_START, 0, 0)

    def set_parameters(self, values: dict[str, float]) -> None:
        for name, value in values.items():
            self.send("param_set", self.target, 1, name.encode(), float(value),
                      M.MAV_PARAM_TYPE_REAL32)
            self.log(f"set {name} = {value:g}")

    def read_parameters(self, names: Sequence[str], timeout: float = 5.0) -> dict[str, float]:
        """The autopilot's values of `names` (PARAM_REQUEST_READ; missing ones left out)."""
        for name in names:
            self.send("param_request_read", self.target, 1, name.encode(), -1)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not all(n in self.params for n in names):
            self.recv(0.2)
        return {n: self.params[n] for n in names if n in self.params}
