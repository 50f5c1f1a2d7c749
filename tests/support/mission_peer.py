#!/usr/bin/env python
"""A fake PX4 that flies missions, in a separate process: PX4's simulator side (TCP, HIL_SENSOR
in, HIL_ACTUATOR_CONTROLS out, lockstep, as tests/support/px4_peer.py) and its ground-station
side (UDP, MAVLink common: HEARTBEAT, HOME_POSITION, the mission protocol MISSION_COUNT ->
MISSION_REQUEST_INT -> MISSION_ITEM_INT -> MISSION_ACK, COMMAND_LONG / COMMAND_ACK for
DO_SET_MODE, COMPONENT_ARM_DISARM and MISSION_START, MISSION_CURRENT, MISSION_ITEM_REACHED,
EXTENDED_SYS_STATE, STATUSTEXT). Armed in AUTO.MISSION it flies the uploaded items with a
position + attitude PD loop through none_iris's mixer (takeoff, waypoints, loiter, land, RTL)
and disarms once landed. It prints one JSON summary (what it received) at the end.

    mission_peer.py --port P --gcs-port G --hover U [--refuse-mission] [--never-arm]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import select
import socket
import sys
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from peer_math import euler  # noqa: E402
from px4_peer import ROTORS, Wire, connect, hello, send_controls  # noqa: E402

GRAVITY = 9.80665
EARTH_RADIUS = 6378137.0
ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
CUSTOM = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
MISSION_MODE = (4 << 16) | (4 << 24)        # PX4 AUTO.MISSION as HEARTBEAT.custom_mode


class Gcs:
    """The ground-station side: one UDP socket, answering whoever spoke last."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.setblocking(False)
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True
        self.peer = None

    def poll(self) -> list:
        out = []
        while select.select([self.sock], [], [], 0)[0]:
            try:
                data, self.peer = self.sock.recvfrom(65536)
            except OSError:
                break
            out += [m for m in (self.mav.parse_buffer(data) or [])
                    if not isinstance(m, mavlink.MAVLink_bad_data)]
        return out

    def send(self, msg) -> None:
        if self.peer is not None:
            self.sock.sendto(msg.pack(self.mav), self.peer)


class Pilot:
    """The vehicle: state from HIL_STATE_QUATERNION, setpoints from the mission."""

    def __init__(self, hover: float) -> None:
        self.hover = hover
        self.home = None            # (lat, lon, alt) deg, deg, m
        self.ned = (0.0, 0.0, 0.0)  # north, east, up relative to home
        self.vel = (0.0, 0.0, 0.0)  # vn, ve, vup
        self.att = (0.0, 0.0, 0.0)
        self.yaw0 = None
        self.target = None          # (north, east, up) or None: motors off
        self.landing = False

    def observe(self, m) -> None:
        lat, lon, alt = m.lat * 1e-7, m.lon * 1e-7, m.alt * 1e-3
        if self.home is None:
            self.home = (lat, lon, alt)
        n = math.radians(lat - self.home[0]) * EARTH_RADIUS
        e = math.radians(lon - self.home[1]) * EARTH_RADIUS * math.cos(math.radians(lat))
        self.ned = (n, e, alt - self.home[2])
        self.vel = (m.vx / 100.0, m.vy / 100.0, -m.vz / 100.0)
        self.att = euler(m.attitude_quaternion)
        if self.yaw0 is None:
            self.yaw0 = self.att[2]

    def local(self, lat_e7: int, lon_e7: int) -> tuple[float, float]:
        lat, lon = lat_e7 * 1e-7, lon_e7 * 1e-7
        return (math.radians(lat - self.home[0]) * EARTH_RADIUS,
                math.radians(lon - self.home[1]) * EARTH_RADIUS * math.cos(math.radians(lat)))

    def command(self, gyro) -> list[float]:
        if self.target is None:
            return [0.0] * 4
        h = self.hover
        (n, e, up), (vn, ve, vup) = self.ned, self.vel
        tn, te, tup = self.target
        an = max(-2.0, min(2.0, 0.4 * (tn - n) - 1.0 * vn))
        ae = max(-2.0, min(2.0, 0.4 * (te - e) - 1.0 * ve))
        roll, pitch, yaw = self.att
        fwd = math.cos(yaw) * an + math.sin(yaw) * ae
        right = -math.sin(yaw) * an + math.cos(yaw) * ae
        pitch_sp, roll_sp = -fwd / GRAVITY, right / GRAVITY
        error = tup - up
        sink = -1.0 if self.landing else None
        vz_sp = max(-1.5, min(1.5, 1.5 * error)) if sink is None else max(sink, min(1.0, error))
        thrust = h * (1 + 0.35 * (vz_sp - vup)) / max(0.7, math.cos(roll) * math.cos(pitch))
        yaw_err = math.remainder(yaw - (self.yaw0 or 0.0), 2 * math.pi)
        t_roll = -h * (0.25 * (roll - roll_sp) + 0.05 * gyro[0])
        t_pitch = -h * (0.25 * (pitch - pitch_sp) + 0.05 * gyro[1])
        t_yaw = -h * (0.3 * yaw_err + 0.1 * gyro[2])
        return [min(1.0, max(0.0, thrust - y * t_roll + x * t_pitch + d * t_yaw))
                for x, y, d in ROTORS]


class Autopilot:
    """Modes, arming, the mission and its progress, as PX4 reports them."""

    def __init__(self, args, gcs: Gcs, pilot: Pilot, out: dict) -> None:
        self.args, self.gcs, self.pilot, self.out = args, gcs, pilot, out
        self.armed = False
        self.mode = 0
        self.items: list = []
        self.expected = 0
        self.seq = 0
        self.phase = "idle"
        self.hold_until = None
        self.landed_for = 0

    def boot_ms(self, t_us: int) -> int:
        return t_us // 1000

    def handle(self, m, t_us: int) -> None:
        kind = m.get_type()
        self.out["gcs_messages"][kind] = self.out["gcs_messages"].get(kind, 0) + 1
        if kind == "MISSION_COUNT":
            self.items, self.expected = [None] * m.count, m.count
            if self.args.refuse_mission:
                self.gcs.send(mavlink.MAVLink_mission_ack_message(
                    255, 190, mavlink.MAV_MISSION_ERROR, 0))
                return
            self.request(0)
        elif kind == "MISSION_ITEM_INT":
            if 0 <= m.seq < len(self.items):
                self.items[m.seq] = (m.command, m.frame, m.param1, m.param2, m.param3,
                                     m.param4, m.x, m.y, m.z)
                missing = [i for i, it in enumerate(self.items) if it is None]
                if missing:
                    self.request(missing[0])
                else:
                    self.out["mission"] = self.items
                    self.gcs.send(mavlink.MAVLink_mission_ack_message(
                        255, 190, mavlink.MAV_MISSION_ACCEPTED, 0))
        elif kind == "COMMAND_LONG":
            self.command(m, t_us)

    def request(self, seq: int) -> None:
        self.gcs.send(mavlink.MAVLink_mission_request_int_message(255, 190, seq, 0))

    def command(self, m, t_us: int) -> None:
        result = mavlink.MAV_RESULT_ACCEPTED
        if m.command == mavlink.MAV_CMD_DO_SET_MODE:
            self.mode = (int(m.param2) << 16) | (int(m.param3) << 24)
        elif m.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            if self.args.never_arm or not self.items or self.pilot.home is None:
                result = mavlink.MAV_RESULT_DENIED
                self.status("Arming denied: preflight checks failed")
            elif m.param1 == 1 and not self.armed:
                self.armed = True
                self.out["armed_at_us"] = t_us
                if self.mode == MISSION_MODE:
                    self.begin_mission()
        elif m.command in (mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAV_CMD_GET_HOME_POSITION):
            if self.pilot.home is not None:
                lat, lon, alt = self.pilot.home
                self.gcs.send(mavlink.MAVLink_home_position_message(
                    round(lat * 1e7), round(lon * 1e7), round(alt * 1000), 0, 0, 0,
                    [1, 0, 0, 0], 0, 0, 0))
            else:
                result = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
        self.out["commands"].append([m.command, result])
        self.gcs.send(mavlink.MAVLink_command_ack_message(m.command, result))

    def status(self, text: str) -> None:
        self.gcs.send(mavlink.MAVLink_statustext_message(6, text.encode()[:50]))

    def begin_mission(self) -> None:
        self.phase, self.seq = "flying", 0
        self.status("Mission started")
        self.next_target()

    def next_target(self) -> None:
        p = self.pilot
        if self.seq >= len(self.items):
            self.phase = "hold"
            return
        command, frame, p1, p2, p3, p4, x, y, z = self.items[self.seq]
        self.gcs.send(mavlink.MAVLink_mission_current_message(self.seq))
        n, e, up = p.ned
        if command == mavlink.MAV_CMD_NAV_TAKEOFF:
            p.target = (n, e, z)
        elif command in (mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_LOITER_TIME):
            p.target = (*p.local(x, y), z)
        elif command == mavlink.MAV_CMD_NAV_LAND:
            tn, te = p.local(x, y)
            p.target = (tn, te, up)         # over the spot first, then down
        elif command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            p.target = (0.0, 0.0, up)
        else:                               # DO_ items: nothing to fly
            self.seq += 1
            self.next_target()

    def tick(self, t_us: int, n: int) -> None:
        p = self.pilot
        if n % 50 == 0:
            base = CUSTOM | (ARMED if self.armed else 0)
            self.gcs.send(mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, base, self.mode, 4, 3))
            landed = (mavlink.MAV_LANDED_STATE_IN_AIR if self.armed and p.ned[2] > 0.3
                      else mavlink.MAV_LANDED_STATE_ON_GROUND)
            self.gcs.send(mavlink.MAVLink_extended_sys_state_message(0, landed))
            if self.phase in ("flying", "landing"):
                self.gcs.send(mavlink.MAVLink_mission_current_message(self.seq))
        if self.phase == "flying":
            self.fly(t_us)
        elif self.phase == "landing":
            self.land()

    def fly(self, t_us: int) -> None:
        p = self.pilot
        command, _, p1, *_ = self.items[self.seq]
        tn, te, tup = p.target
        n, e, up = p.ned
        horizontal = math.hypot(tn - n, te - e)
        if command in (mavlink.MAV_CMD_NAV_LAND, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH):
            if horizontal < 0.3 and math.hypot(*p.vel[:2]) < 0.3:
                p.target, p.landing, self.phase = (tn, te, -1.0), True, "landing"
                self.status("Landing")
            return
        if horizontal > 0.4 or abs(tup - up) > 0.3:
            return
        if command == mavlink.MAV_CMD_NAV_LOITER_TIME:
            if self.hold_until is None:
                self.hold_until = t_us + p1 * 1e6
            if t_us < self.hold_until:
                return
            self.hold_until = None
        self.gcs.send(mavlink.MAVLink_mission_item_reached_message(self.seq))
        self.seq += 1
        self.next_target()

    def land(self) -> None:
        p = self.pilot
        if p.ned[2] < 0.08 and abs(p.vel[2]) < 0.15:
            self.landed_for += 1
        else:
            self.landed_for = 0
        if self.landed_for > 125:           # half a second at rest
            self.armed, p.target, p.landing, self.phase = False, None, False, "done"
            self.gcs.send(mavlink.MAVLink_mission_item_reached_message(self.seq))
            self.status("Landing detected")
            self.status("Disarmed by landing")


def run(args) -> dict:
    gcs = Gcs(args.gcs_port)
    w = Wire(connect("127.0.0.1", args.port, args.connect_timeout))
    hello(w, True)
    pilot = Pilot(args.hover)
    out = {"gcs_messages": {}, "commands": [], "mission": None, "sensor": 0, "answered": 0,
           "max_up": 0.0, "landed_disarmed": False, "closed_by_sim": False}
    ap = Autopilot(args, gcs, pilot, out)
    n = 0
    while True:
        m = w.next(args.recv_timeout)
        if m is None:
            out["closed_by_sim"] = w.closed
            break
        kind = m.get_type()
        if kind == "HIL_STATE_QUATERNION":
            pilot.observe(m)
            out["max_up"] = max(out["max_up"], pilot.ned[2])
            continue
        if kind != "HIL_SENSOR":
            continue
        out["sensor"] += 1
        for g in gcs.poll():
            ap.handle(g, m.time_usec)
        ap.tick(m.time_usec, n)
        n += 1
        if n < 15:
            continue
        send_controls(w, m, pilot.command((m.xgyro, m.ygyro, m.zgyro)), armed=ap.armed, out=out)
        if ap.phase == "done":
            out["landed_disarmed"] = True
        if args.ticks and n >= args.ticks:
            break
    out["final_ned"] = list(pilot.ned)
    w.sock.close()
    return out


def main(argv=None) -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--port", type=int, required=True)
    p.add_argument("--gcs-port", type=int, required=True)
    p.add_argument("--hover", type=float, default=0.5)
    p.add_argument("--ticks", type=int, default=0, help="stop after N sensors (0: until the "
                                                        "simulator hangs up)")
    p.add_argument("--connect-timeout", type=float, default=60.0)
    p.add_argument("--recv-timeout", type=float, default=10.0)
    p.add_argument("--refuse-mission", action="store_true")
    p.add_argument("--never-arm", action="store_true")
    args = p.parse_args(argv)
    result = run(args)
    json.dump(result, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()


def start(port: int, gcs_port: int, hover: float, *extra: str):
    """This fake in a subprocess (collect its JSON with peer_process.collect)."""
    import subprocess
    return subprocess.Popen([sys.executable, __file__, "--port", str(port), "--gcs-port",
                             str(gcs_port), "--hover", str(hover), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
