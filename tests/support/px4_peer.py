#!/usr/bin/env python
"""PX4's side of the simulator link, in a separate process: a TCP client speaking exactly what
PX4's SimulatorMavlink speaks (HEARTBEAT, SET_MESSAGE_INTERVAL, HIL_ACTUATOR_CONTROLS), with
pymavlink's `common` dialect. It checks what it receives and prints one JSON summary.

    px4_peer.py fly --port P [--ticks N] [--silent 15] [--control zero|hover|pid] [--hover U] ...
    px4_peer.py reconnect --port P --cycles 100
"""
from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import select
import socket
import sys
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from peer_math import euler

GRAVITY = 9.80665
# none_iris rotors, PX4 body FRD: x, y, +1 CCW / -1 CW
ROTORS = [(0.1515, 0.245, 1), (-0.1515, -0.1875, 1), (0.1515, -0.245, -1), (-0.1515, 0.1875, -1)]


def connect(host: str, port: int, timeout: float) -> socket.socket:
    """Retry connect() until it succeeds, as PX4 does."""
    deadline = time.monotonic() + timeout
    while True:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            s.connect((host, port))
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            return s
        except OSError:
            s.close()
            if time.monotonic() > deadline:
                raise SystemExit(f"peer: no simulator on {host}:{port} after {timeout} s")
            time.sleep(0.02)


class Wire:
    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True
        self.queue: list = []
        self.closed = False

    def send(self, msg) -> None:
        self.sock.sendall(msg.pack(self.mav))

    def raw(self, data: bytes) -> None:
        self.sock.sendall(data)

    def sensors_queued(self) -> int:
        """How many HIL_SENSOR have arrived and wait to be read (read without blocking)."""
        while select.select([self.sock], [], [], 0)[0]:
            data = self.sock.recv(65536)
            if not data:
                break
            self.queue.extend(m for m in (self.mav.parse_buffer(data) or [])
                              if not isinstance(m, mavlink.MAVLink_bad_data))
        return sum(m.get_type() == "HIL_SENSOR" for m in self.queue)

    def next(self, timeout: float = 10.0):
        """The next message, or None if the simulator closed / nothing came within timeout."""
        deadline = time.monotonic() + timeout
        while not self.queue:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self.sock], [], [], left)[0]:
                return None
            data = self.sock.recv(65536)
            if not data:
                self.closed = True
                return None
            self.queue.extend(m for m in (self.mav.parse_buffer(data) or [])
                              if not isinstance(m, mavlink.MAVLink_bad_data))
        return self.queue.pop(0)


def hello(w: Wire, request_state: bool) -> None:
    w.send(mavlink.MAVLink_heartbeat_message(0, 12, 0, 0, 0, 3))
    if request_state:
        w.send(mavlink.MAVLink_command_long_message(0, 0, 511, 0, 115, 5000, 0, 0, 0, 0, 0))


def messages(w: Wire, out: dict, *, ticks: int, recv_timeout: float):
    """Every message from the simulator until `ticks` HIL_SENSOR have come (counted in
    out["sensor"]) or it goes quiet (out["closed_by_sim"]: whether it closed): a HIL_SENSOR as
    (its index, message), any other message as (None, message)."""
    while out["sensor"] < ticks:
        m = w.next(recv_timeout)
        if m is None:
            out["closed_by_sim"] = w.closed
            return
        if m.get_type() == "HIL_SENSOR":
            out["sensor"] += 1
            yield out["sensor"] - 1, m
        else:
            yield None, m


def send_controls(w: Wire, sensor, controls: list[float], *, armed: bool, out: dict) -> None:
    """Answer one HIL_SENSOR as PX4 does: HIL_ACTUATOR_CONTROLS stamped with the sensor's
    time (PX4's lockstep clock), 16 controls, mode armed | custom or 0; counted in
    out["answered"]."""
    padded = list(controls) + [0.0] * (16 - len(controls))
    w.send(mavlink.MAVLink_hil_actuator_controls_message(sensor.time_usec, padded,
                                                        128 | 1 if armed else 0, 1))
    out["answered"] += 1


class Controller:
    """Altitude + attitude PD hold around a hover throttle, through none_iris's mixer."""

    def __init__(self, hover: float, target_up: float) -> None:
        self.hover, self.target_up = hover, target_up
        self.att = (0.0, 0.0, 0.0)
        self.up = self.vup = 0.0
        self.yaw0: float | None = None
        self.up0: float | None = None

    def observe_state(self, m) -> None:
        self.att = euler(m.attitude_quaternion)
        if self.yaw0 is None:
            self.yaw0 = self.att[2]
        self.up, self.vup = m.alt / 1000.0, -m.vz / 100.0
        if self.up0 is None:
            self.up0 = self.up

    def command(self, gyro) -> list[float]:
        h = self.hover
        roll, pitch, yaw = self.att
        yaw_err = math.remainder(yaw - (self.yaw0 or 0.0), 2 * math.pi)
        error = self.target_up - (self.up - (self.up0 or 0.0))
        thrust = h * (1 + 0.3 * max(-1.0, min(1.0, error)) - 0.4 * self.vup)
        t_roll = -h * (0.25 * roll + 0.05 * gyro[0])
        t_pitch = -h * (0.25 * pitch + 0.05 * gyro[1])
        t_yaw = -h * (0.3 * yaw_err + 0.1 * gyro[2])
        return [min(1.0, max(0.0, thrust - y * t_roll + x * t_pitch + d * t_yaw))
                for x, y, d in ROTORS]


#: --dump PATH: every message of these kinds, decoded, as [kind, field, ...] rows in a JSON file
DUMPED = {
    "HIL_SENSOR": ("time_usec", "xacc", "yacc", "zacc", "xgyro", "ygyro", "zgyro", "xmag", "ymag",
                   "zmag", "abs_pressure", "pressure_alt", "temperature", "fields_updated"),
    "HIL_GPS": ("time_usec", "lat", "lon", "alt", "vel", "vn", "ve", "vd", "cog"),
    "HIL_STATE_QUATERNION": ("time_usec", "attitude_quaternion", "rollspeed", "pitchspeed",
                             "yawspeed", "lat", "lon", "alt", "vx", "vy", "vz", "xacc", "yacc",
                             "zacc"),
}


def fly(args) -> dict:
    w = Wire(connect(args.host, args.port, args.connect_timeout))
    hello(w, args.request_state)
    out = {"first": None, "sensor": 0, "dt_set": [], "fields": {}, "gps": 0, "gps_dt": [],
           "states": 0, "acks": [], "lockstep_violations": 0, "answered": 0, "nonpositive_time": 0,
           "accel_sum": [0.0, 0.0, 0.0], "mag_sum": [0.0, 0.0, 0.0], "rest_n": 0,
           "gps_first": None, "ups": [], "max_tilt_deg": 0.0, "closed_by_sim": False}
    stream = hashlib.sha256()
    dump: list = []
    ctl = Controller(args.hover, args.target_up)
    last_t = last_gps = None
    home_up = None
    for i, m in messages(w, out, ticks=args.ticks, recv_timeout=args.recv_timeout):
        kind = m.get_type()
        out["first"] = out["first"] or kind
        if args.dump is not None and kind in DUMPED:
            dump.append([kind, *(getattr(m, f) for f in DUMPED[kind])])
        if kind == "HIL_GPS":
            out["gps"] += 1
            stream.update(repr((m.time_usec, m.lat, m.lon, m.alt, m.vn, m.ve, m.vd)).encode())
            if last_gps is not None:
                out["gps_dt"].append(m.time_usec - last_gps)
            last_gps = m.time_usec
            out["gps_first"] = out["gps_first"] or [m.lat, m.lon, m.alt, m.eph, m.epv, m.fix_type]
        elif kind == "HIL_STATE_QUATERNION":
            out["states"] += 1
            ctl.observe_state(m)
            home_up = ctl.up if home_up is None else home_up
            r, p, _ = ctl.att
            out["max_tilt_deg"] = max(out["max_tilt_deg"], math.degrees(max(abs(r), abs(p))))
        elif kind == "COMMAND_ACK":
            out["acks"].append([m.command, m.result])
        elif i is not None:
            stream.update(repr((m.time_usec, m.xacc, m.yacc, m.zacc, m.xgyro, m.ygyro, m.zgyro,
                                m.xmag, m.ymag, m.zmag, m.abs_pressure, m.temperature,
                                m.fields_updated)).encode())
            if m.time_usec <= 0:
                out["nonpositive_time"] += 1
            out.setdefault("first_time_us", m.time_usec)
            if last_t is not None:
                d = m.time_usec - last_t
                if d not in out["dt_set"]:
                    out["dt_set"].append(d)
            last_t = m.time_usec
            if args.gap_every and i and (i - 1) % args.gap_every == 0 and "_answered_at" in out:
                gap = time.monotonic() - out["_answered_at"]
                out["min_gap"] = min(out.get("min_gap", 1e9), gap)
            key = str(m.fields_updated)
            out["fields"][key] = out["fields"].get(key, 0) + 1
            if args.rest_from <= i < args.rest_from + args.rest_ticks:
                out["rest_n"] += 1
                for k, v in enumerate((m.xacc, m.yacc, m.zacc)):
                    out["accel_sum"][k] += v
                for k, v in enumerate((m.xmag, m.ymag, m.zmag)):
                    out["mag_sum"][k] += v
            if i % 25 == 0 and home_up is not None:
                out["ups"].append(ctl.up - home_up)
            if i < args.silent:
                continue
            answer(w, args, i, m, ctl, out)
    out.pop("_answered_at", None)
    out.pop("_backlog", None)
    out["hash"] = stream.hexdigest()
    out["time_s"] = (last_t or 0) / 1e6
    if args.dump is not None:
        with open(args.dump, "w") as f:
            json.dump(dump, f)
    w.sock.close()
    return out


def answer(w: Wire, args, i: int, m, ctl: Controller, out: dict) -> None:
    if args.pause_at is not None and i == args.pause_at:
        time.sleep(args.pause_s)
    if args.delay_every and i % args.delay_every == 0 and i > args.silent:
        # In lockstep the bridge sends HIL_SENSOR n+1 only after the answer to n, so the
        # number of sensors received but not yet answered, once settled, never grows.
        time.sleep(args.delay_s)
        backlog = out["sensor"] + w.sensors_queued() - out["answered"]
        if backlog > out.setdefault("_backlog", backlog):
            out["lockstep_violations"] += 1
        out["_backlog"] = backlog
    if args.garbage_every and i % args.garbage_every == 0:
        w.raw(os.urandom(37) + b"\xfd\xff" + os.urandom(20) + b"\xfe\x10\x01")
    if i < args.zero_until or args.control == "zero":
        controls = [0.0] * 4
    elif args.hold_from is not None and i >= args.hold_from:
        controls = [args.hover] * 4
        out.setdefault("hold_start_up", ctl.up - (ctl.up0 or 0.0))
        out["hold_end_up"] = ctl.up - (ctl.up0 or 0.0)
    elif args.control == "hover":
        controls = [args.hover] * 4
    else:
        controls = ctl.command((m.xgyro, m.ygyro, m.zgyro))
    if i in args.nan_at:
        controls = [float("nan")] + controls[1:]
    if i in args.big_at:
        controls = [5.0, -3.0, 1e9, float("inf") if args.inf else 2.0]
    send_controls(w, m, controls, armed=args.armed, out=out)
    out["_answered_at"] = time.monotonic()


def reconnect(args) -> dict:
    ok = 0
    for _ in range(args.cycles):
        w = Wire(connect(args.host, args.port, args.connect_timeout))
        hello(w, True)
        m = w.next(args.recv_timeout)
        while m is not None and m.get_type() != "HIL_SENSOR":
            m = w.next(args.recv_timeout)
        if m is not None:
            w.send(mavlink.MAVLink_hil_actuator_controls_message(m.time_usec, [0.0] * 16, 0, 1))
            ok += 1
        w.sock.close()
    return {"cycles": args.cycles, "ok": ok}


def main(argv=None) -> None:
    p = argparse.ArgumentParser()
    p.add_argument("scenario", choices=["fly", "reconnect"])
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=4560)
    p.add_argument("--connect-timeout", type=float, default=30.0)
    p.add_argument("--recv-timeout", type=float, default=15.0)
    p.add_argument("--ticks", type=int, default=500)
    p.add_argument("--silent", type=int, default=15)
    p.add_argument("--rest-from", type=int, default=0)
    p.add_argument("--rest-ticks", type=int, default=50)
    p.add_argument("--control", choices=["zero", "hover", "pid"], default="zero")
    p.add_argument("--hover", type=float, default=0.5)
    p.add_argument("--target-up", type=float, default=2.0)
    p.add_argument("--zero-until", type=int, default=0)
    p.add_argument("--no-state", dest="request_state", action="store_false")
    p.add_argument("--armed", action="store_true")
    p.add_argument("--delay-every", type=int, default=0)
    p.add_argument("--delay-s", type=float, default=0.02, help="how long each --delay-every waits")
    p.add_argument("--gap-every", type=int, default=0)
    p.add_argument("--hold-from", type=int, default=None)
    p.add_argument("--pause-at", type=int, default=None)
    p.add_argument("--pause-s", type=float, default=2.5)
    p.add_argument("--garbage-every", type=int, default=0)
    p.add_argument("--nan-at", type=lambda s: {int(x) for x in s.split(",") if x}, default=set())
    p.add_argument("--big-at", type=lambda s: {int(x) for x in s.split(",") if x}, default=set())
    p.add_argument("--inf", action="store_true")
    p.add_argument("--cycles", type=int, default=100)
    p.add_argument("--dump", default=None, help="write the decoded messages to this JSON file")
    args = p.parse_args(argv)
    result = fly(args) if args.scenario == "fly" else reconnect(args)
    json.dump(result, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
