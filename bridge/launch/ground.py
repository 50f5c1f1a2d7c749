"""The launcher's own MAVLink link to each autopilot it started: the ground-station HEARTBEAT
PX4 needs (in lockstep PX4's clock runs faster than the wall clock, so a 1 Hz ground station
would look lost to it: the launcher sends 20 Hz of wall time), and what readiness is judged on.

- PX4: UDP to its ground-station port (18570 + i) from a port of our own; PX4 answers the first
  address it hears from. What it sends back: HEARTBEAT, STATUSTEXT ("Ready for takeoff!").
- ArduPilot: TCP to SERIAL0 (5760 + 10 i), which ArduPilot waits on before it starts; the link
  asks for its streams (REQUEST_DATA_STREAM) and reads HEARTBEAT, GPS_RAW_INT and
  EKF_STATUS_REPORT.
"""
from __future__ import annotations

import collections
import os
import select
import socket
import threading
import time
from dataclasses import dataclass, field
from typing import Any

mavlink: Any      # pymavlink's ardupilotmega dialect: imported by the first GroundLink (below)


def dialect() -> Any:
    """pymavlink's ardupilotmega dialect, imported at the first need: it takes a fifth of a
    second, which every `manta` command would otherwise pay at its start (`manta --help`)."""
    g = globals()
    if "mavlink" not in g:
        os.environ.setdefault("MAVLINK20", "1")
        from pymavlink.dialects.v20 import ardupilotmega
        g["mavlink"] = ardupilotmega
    return g["mavlink"]


def __getattr__(name: str) -> Any:
    if name == "mavlink":           # `from bridge.launch.ground import mavlink`, as before
        return dialect()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


HEARTBEAT_HZ = 20.0
#: the ground link reads what came at most this often (s of wall time)
DRAIN_S = 0.01
EKF_POS_HORIZ_ABS = 16          # EKF_STATUS_FLAGS: an absolute horizontal position
GPS_FIX_3D = 3


@dataclass
class Seen:
    """What the link has heard from the autopilot (wall times from time.monotonic())."""

    heartbeat: float | None = None
    system_status: int | None = None
    gps_fix: int = 0
    ekf_flags: int = 0
    texts: collections.deque = field(default_factory=lambda: collections.deque(maxlen=200))
    messages: int = 0
    #: the autopilot's clock: the last time_boot_ms it sent, and when (wall) it came
    boot_ms: int | None = None
    boot_at: float | None = None
    armed: bool = False
    landed_state: int = 0           # EXTENDED_SYS_STATE (1 on the ground, 2 in the air)
    relative_alt_m: float | None = None
    acks: collections.deque = field(default_factory=lambda: collections.deque(maxlen=50))

    def said(self, marker: str) -> bool:
        return any(marker.lower() in t.lower() for t in self.texts)


#: the messages `_read` looks at (HEARTBEAT, GPS_RAW_INT, ATTITUDE and GLOBAL_POSITION_INT
#: for time_boot_ms, COMMAND_ACK, EKF_STATUS_REPORT, EXTENDED_SYS_STATE, STATUSTEXT)
READ_IDS = frozenset((0, 24, 30, 33, 77, 193, 245, 253))


def wanted_frames(data: bytes) -> bytes:
    """The MAVLink frames of `data` (one UDP datagram) whose message `_read` looks at; the
    rest are never decoded (PX4 streams thousands of telemetry messages a wall second in
    lockstep, and pymavlink's decode of each costs tens of microseconds of the process that
    also serves the lockstep). Anything but whole frames is passed on whole."""
    keep, i, n = [], 0, len(data)
    while i < n:
        magic = data[i]
        if magic == 0xFD and i + 10 <= n:
            end = i + 12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)
            msg_id = data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
        elif magic == 0xFE and i + 6 <= n:
            end, msg_id = i + 8 + data[i + 1], data[i + 5]
        else:
            return data
        if end > n:
            return data
        if msg_id in READ_IDS:
            keep.append(data[i:end])
        i = end
    return b"".join(keep)


class GroundLink(threading.Thread):
    """One autopilot's link (`address`: "udpout:HOST:PORT" or "tcp:HOST:PORT"), served in a
    daemon thread until `close()`; `heartbeat` sends the GCS heartbeat."""

    def __init__(self, address: str, *, heartbeat: bool = True,
                 request_streams: bool = False, rate_hz: float = HEARTBEAT_HZ) -> None:
        super().__init__(daemon=True, name=f"manta-ground-{address}")
        dialect()
        kind, host, port = address.split(":")
        self.kind, self.peer = kind, (host, int(port))
        self.heartbeat, self.request_streams = heartbeat, request_streams
        self.period = 1.0 / rate_hz
        self.seen = Seen()
        self._mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self._mav.robust_parsing = True
        self._closed = threading.Event()
        self._sock: socket.socket | None = None
        self._requested = False
        self.target = (1, 1)            # the autopilot's system and component, once heard
        self.cpu_s = 0.0                # this thread's CPU time so far (benchmarks subtract it)

    def command(self, command: int, *params: float) -> None:
        """Send COMMAND_LONG `command` (params 1-7, missing ones 0) to the autopilot; its
        COMMAND_ACK lands in `seen.acks`. From any thread, once the link is up."""
        p = list(params) + [0.0] * (7 - len(params))
        if self._sock is not None:
            self._send(self._sock, mavlink.MAVLink_command_long_message(
                self.target[0], self.target[1], command, 0, *p))

    def close(self) -> None:
        self._closed.set()
        if self.is_alive():
            self.join(2.0)

    # -- the thread ---------------------------------------------------------------------------
    def run(self) -> None:
        try:
            self._serve()
        finally:
            if self._sock is not None:
                self._sock.close()

    def _connect(self) -> socket.socket | None:
        if self.kind == "udpout":
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", 0))
            return s
        while not self._closed.is_set():     # ArduPilot listens a moment after it starts
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            try:
                s.connect(self.peer)
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                return s
            except OSError:
                s.close()
                self._closed.wait(0.1)
        return None

    def _serve(self) -> None:
        sock = self._sock = self._connect()
        if sock is None:
            return
        next_beat = time.monotonic()
        cpu0 = time.thread_time()
        while not self._closed.is_set():
            self.cpu_s = time.thread_time() - cpu0
            now = time.monotonic()
            if now >= next_beat:
                self._beat(sock)
                next_beat = now + self.period
            ready, _, _ = select.select([sock], [], [], max(0.0, next_beat - now))
            if ready:
                if not self._drain(sock):
                    return            # the autopilot closed the link (it exited)
                # let the next ones gather: one wake-up (and one turn at the GIL, which the
                # lockstep's thread shares) per DRAIN_S, not one per datagram
                self._closed.wait(DRAIN_S)

    def _drain(self, sock: socket.socket) -> bool:
        """Read everything the socket holds now (one datagram or chunk a recv); False when
        the TCP peer has closed."""
        while True:
            try:
                data = sock.recv(65536, socket.MSG_DONTWAIT)
            except BlockingIOError:
                return True
            except OSError:           # ECONNREFUSED on UDP while PX4 has not bound its port
                return True
            if not data:
                return self.kind != "tcp"
            self._read(data)

    def _send(self, sock: socket.socket, msg) -> None:
        buf = msg.pack(self._mav)
        self._mav.seq = (self._mav.seq + 1) % 256
        try:
            if self.kind == "udpout":
                sock.sendto(buf, self.peer)
            else:
                sock.sendall(buf)
        except OSError:
            pass

    def _beat(self, sock: socket.socket) -> None:
        if self.heartbeat or self.kind == "tcp":    # ArduPilot always (it costs nothing)
            self._send(sock, mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                mavlink.MAV_STATE_ACTIVE, 3))
        if self.request_streams and not self._requested and self.seen.heartbeat is not None:
            self._send(sock, mavlink.MAVLink_request_data_stream_message(
                1, 0, mavlink.MAV_DATA_STREAM_ALL, 4, 1))
            self._requested = True

    def _read(self, data: bytes) -> None:
        if self.kind == "udpout":       # whole frames per datagram: decode only what is read
            data = wanted_frames(data)
            if not data:
                return
        try:
            msgs = self._mav.parse_buffer(data) or []
        except mavlink.MAVError:
            return
        seen = self.seen
        for m in msgs:
            seen.messages += 1
            kind = m.get_type()
            boot = getattr(m, "time_boot_ms", None)
            if boot is not None:
                seen.boot_ms, seen.boot_at = boot, time.monotonic()
            if kind == "HEARTBEAT" and m.type != mavlink.MAV_TYPE_GCS:
                seen.heartbeat = time.monotonic()
                seen.system_status = m.system_status
                seen.armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                self.target = (m.get_srcSystem(), m.get_srcComponent())
            elif kind == "EXTENDED_SYS_STATE":
                seen.landed_state = m.landed_state
            elif kind == "GLOBAL_POSITION_INT":
                seen.relative_alt_m = m.relative_alt / 1000.0
            elif kind == "COMMAND_ACK":
                seen.acks.append((m.command, m.result))
            elif kind == "STATUSTEXT":
                seen.texts.append(m.text.rstrip("\x00"))
            elif kind == "GPS_RAW_INT":
                seen.gps_fix = m.fix_type
            elif kind == "EKF_STATUS_REPORT":
                seen.ekf_flags = m.flags
