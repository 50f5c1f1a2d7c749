#!/usr/bin/env python
"""ArduPilot's side of the JSON physics backend, in a separate process, as SIM_JSON.cpp speaks
it: binary servo frames (struct '<HHI16H', or '<HHI32H' with magic 29569) to the physics port
from an unbound UDP socket, one frame at a time, the next only after the answer; on no answer
for `--resend-after` s the same frame again (same frame_count). It checks every reply and prints
one JSON summary on stdout.

    ap_peer.py --port P [--frames N] [--rate 400] [--first-rate 1200] [--channels 16|32]
               [--control zero|hover|pid] [--hover-pwm US] [--resend-every K]
               [--garbage-every K] [--bad-pwm-at i,j] [--new-port-at F] [--restart-at F] ...

Deliberately independent of the bridge's code: the checks restate the protocol.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import socket
import struct
import sys
import time

from peer_math import euler

MAGIC = {16: 18458, 32: 29569}
FORMAT = {16: struct.Struct("<HHI16H"), 32: struct.Struct("<HHI32H")}
# none_iris = ArduCopter quad-X, body FRD: x, y, +1 CCW / -1 CW (motor 1..4)
ROTORS = [(0.1515, 0.245, 1), (-0.1515, -0.1875, 1), (0.1515, -0.245, -1), (-0.1515, 0.1875, -1)]
REQUIRED = {"timestamp": None, "imu": ("gyro", "accel_body"), "position": 3, "velocity": 3,
            "quaternion": 4}


class Controller:
    """Altitude + attitude PD hold around the hover throttle, through the quad-X mixer."""

    def __init__(self, hover_pwm: float, target_up: float) -> None:
        self.hover = (hover_pwm - 1000.0) / 1000.0
        self.target_up = target_up
        self.yaw0: float | None = None

    def pwm(self, state: dict) -> list[float]:
        roll, pitch, yaw = euler(state["quaternion"])
        self.yaw0 = yaw if self.yaw0 is None else self.yaw0
        up, vup = -state["position"][2], -state["velocity"][2]
        gyro = state["imu"]["gyro"]
        h = self.hover
        yaw_err = math.remainder(yaw - self.yaw0, 2 * math.pi)
        thrust = h * (1 + 0.3 * max(-1.0, min(1.0, self.target_up - up)) - 0.4 * vup)
        t_roll = -h * (0.25 * roll + 0.05 * gyro[0])
        t_pitch = -h * (0.25 * pitch + 0.05 * gyro[1])
        t_yaw = -h * (0.3 * yaw_err + 0.1 * gyro[2])
        return [1000.0 + 1000.0 * min(1.0, max(0.0, thrust - y * t_roll + x * t_pitch + d * t_yaw))
                for x, y, d in ROTORS]


def next_rate(rate_hz: float, deltat: float, sim_rate_hz: float) -> float:
    """A real ArduPilot's rate_hz after an answer (SIM_JSON.cpp, SIM_Aircraft.cpp, in float):
    1 / the physics' step where 0 < step < 0.1 s (`adjust_frame_time(1.0 / deltat)`), then at
    most 1 Hz toward SIM_RATE_HZ (`adjust_frame_time(constrain_float(loop_rate_hz, rate_hz-1,
    rate_hz+1))`). Each frame sends the rate_hz of the frame before, truncated to uint16."""
    r = _f32(1.0 / deltat) if 0 < deltat < 0.1 else _f32(rate_hz)
    return _f32(min(max(_f32(sim_rate_hz), _f32(r - 1.0)), _f32(r + 1.0)))


def _f32(x: float) -> float:
    """x rounded to a C float (no numpy: its import stalls a peer past the bridge's timeout)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def check_reply(data: bytes, problems: list[str]) -> dict | None:
    """One reply: "\\n" + one JSON object + "\\n" with the fields, shapes and finite numbers."""
    if not (data.startswith(b"\n") and data.endswith(b"\n")):
        problems.append(f"reply not framed by newlines: {data[:40]!r}")
    lines = [line for line in data.split(b"\n") if line.strip()]
    if len(lines) != 1:
        problems.append(f"{len(lines)} JSON lines in one reply")
        return None
    if b": " in lines[0] or b", " in lines[0]:
        problems.append("spaces after separators (ArduPilot's parser reads right after ':')")
    try:
        obj = json.loads(lines[0])
    except ValueError as e:
        problems.append(f"not JSON: {e}")
        return None
    for key, shape in REQUIRED.items():
        if key not in obj:
            problems.append(f"missing {key}")
            return None
        if isinstance(shape, int) and not (isinstance(obj[key], list) and len(obj[key]) == shape):
            problems.append(f"{key} is not a list of {shape}")
    for key in REQUIRED["imu"]:
        if len(obj["imu"].get(key, ())) != 3:
            problems.append(f"imu.{key} is not a list of 3")
    flat = [obj["timestamp"], *obj["imu"]["gyro"], *obj["imu"]["accel_body"], *obj["position"],
            *obj["velocity"], *obj["quaternion"]]
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in flat):
        problems.append("non-finite or non-numeric value")
    if abs(math.fsum(c * c for c in obj["quaternion"]) - 1.0) > 1e-6:
        problems.append("quaternion not unit")
    return obj


class Peer:
    def __init__(self, args) -> None:
        self.args = args
        self.addr = (args.host, args.port)
        self.sock = self._socket()
        self.out = {"replies": 0, "frames_sent": 0, "timeouts": 0, "problems": [],
                    "dts": [], "first_timestamps": [], "resends": 0, "resend_same": 0,
                    "resend_bytes_same": 0, "accel_sum": [0.0, 0.0, 0.0], "rest_n": 0,
                    "ups": [], "max_tilt_deg": 0.0, "sessions": 1, "source_ports": [],
                    "garbage_sent": 0, "extra_replies": 0, "gyro_max": 0.0}
        self.out["source_ports"].append(self.sock.getsockname()[1])
        self.stream = hashlib.sha256()
        self.dumped: list[dict] = []      # --dump: every reply, decoded
        self.ctl = Controller(args.hover_pwm, args.target_up)
        self.ap_last_t = 0.0            # SIM_JSON's last_timestamp_s

    def _socket(self) -> socket.socket:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))        # SIM_JSON sends from an ephemeral port
        return s

    def send_frame(self, count: int, rate: int, pwm) -> None:
        ch = self.args.channels
        values = [int(round(p)) for p in pwm][:ch]
        values += [0] * (ch - len(values))
        self.sock.sendto(FORMAT[ch].pack(MAGIC[ch], rate, count, *values), self.addr)
        self.out["frames_sent"] += 1

    def recv(self, timeout: float) -> bytes | None:
        self.sock.settimeout(timeout)
        try:
            return self.sock.recv(65536)
        except (socket.timeout, ConnectionRefusedError):
            return None

    def exchange(self, count: int, rate: int, pwm) -> bytes | None:
        """Send a frame; on no answer within resend_after, send the same frame again."""
        for attempt in range(self.args.max_resends + 1):
            self.send_frame(count, rate, pwm)
            data = self.recv(self.args.resend_after)
            if data is not None:
                return data
            self.out["timeouts"] += 1
        return None

    def garbage(self) -> None:
        junk = [os.urandom(7), b"\0\0" + os.urandom(38),          # 40 bytes, magic 0
                struct.pack("<HHI16H", 1234, 400, 5, *[1500] * 16),
                struct.pack("<HHI32H", 18458, 400, 5, *[1500] * 32),  # magic/size swapped
                b"{\"hello\": 1}\n", b"\0\0" + os.urandom(70), os.urandom(300)]
        for j in junk:
            self.sock.sendto(j, self.addr)
            self.out["garbage_sent"] += 1

    def run(self) -> dict:
        a, out = self.args, self.out
        count, last_t, state = 0, None, None
        derived = 1200.0                # SIM_JSON's rate_hz: its start-up value (SIM_Aircraft.h)
        for k in range(a.frames):
            if k in (a.new_port_at, a.restart_at):  # a new process: a new SIM_JSON
                derived, self.ap_last_t = 1200.0, 0.0
            if k == a.new_port_at:                  # a new ArduPilot process, new source port
                self.sock.close()
                self.sock = self._socket()
                out["source_ports"].append(self.sock.getsockname()[1])
                count, last_t, state = 0, None, None
                out["sessions"] += 1
            if k == a.restart_at:                   # a new process on the same port
                count, last_t, state = 0, None, None
                out["sessions"] += 1
            if a.sim_rate is not None:              # SIM_JSON.cpp: the physics' rate
                rate = int(derived)             # the frame's uint16 (truncated)
            else:
                rate = a.first_rate if count == 0 and a.first_rate else a.rate
            pwm = self.command(k, state)
            if k == a.pause_at:
                time.sleep(a.pause_s)
            if a.garbage_every and k % a.garbage_every == 0:
                self.garbage()
            data = self.exchange(count, rate, pwm)
            if data is None:
                out["unanswered_frame"] = count
                break
            self.stream.update(data)
            obj = check_reply(data, out["problems"])
            if obj is None:
                break
            out["replies"] += 1
            t = obj["timestamp"]
            # SIM_JSON.cpp recv_fdm: deltat from the last timestamp it saw (0 at start, and
            # kept across a new session of the bridge: the process is the same)
            if a.sim_rate is not None:
                derived = next_rate(derived, t - self.ap_last_t, a.sim_rate)
            self.ap_last_t = t
            out.setdefault("rates_sent", [])
            if rate not in out["rates_sent"]:
                out["rates_sent"].append(rate)
            if last_t is None:
                out["first_timestamps"].append(t)
                out.setdefault("first_positions", []).append(obj["position"])
            else:
                d = round(t - last_t, 12)
                if d not in out["dts"]:
                    out["dts"].append(d)
            last_t, state = t, obj
            self.observe(k, obj)
            if a.resend_every and k % a.resend_every == a.resend_every - 1:
                self.resend(count, rate, pwm, data)
            count += 1
        if a.final_frame:                           # one last frame, left unanswered
            self.send_frame(count, a.rate, self.command(a.frames, state))
        out["hash"] = self.stream.hexdigest()
        if a.dump is not None:
            with open(a.dump, "w") as f:
                json.dump(self.dumped, f)
        out["last_timestamp"] = last_t
        out["last_state"] = state
        self.sock.close()
        return out

    def resend(self, count: int, rate: int, pwm, data: bytes) -> None:
        """ArduPilot's resend (as after a lost answer): the answer must repeat, not advance."""
        self.out["resends"] += 1
        self.send_frame(count, rate, pwm)
        again = self.recv(2.0)
        if again is None:
            self.out["problems"].append(f"resend of frame {count} unanswered")
            return
        obj = check_reply(again, self.out["problems"])
        first = json.loads(data)
        if obj is not None and obj["timestamp"] == first["timestamp"]:
            self.out["resend_same"] += 1
        self.out["resend_bytes_same"] += again == data

    def command(self, k: int, state: dict | None) -> list[float]:
        a = self.args
        if a.control == "zero" or k < a.zero_until:
            pwm = [1000.0] * 4
        elif a.control == "hover" or state is None or (a.hold_from is not None
                                                       and k >= a.hold_from):
            pwm = [a.hover_pwm] * 4
        else:
            pwm = self.ctl.pwm(state)
        if k in a.bad_pwm_at:
            pwm = [pwm[0], 3000.0, pwm[2], 500.0]
        if k in a.clamp_at:
            pwm = [2100.0, 900.0, pwm[2], pwm[3]]
        return pwm

    def observe(self, k: int, obj: dict) -> None:
        a, out = self.args, self.out
        if a.dump is not None:
            self.dumped.append(obj)
        if a.rest_from <= k < a.rest_from + a.rest_frames:
            out["rest_n"] += 1
            for i, v in enumerate(obj["imu"]["accel_body"]):
                out["accel_sum"][i] += v
        roll, pitch, _ = euler(obj["quaternion"])
        out["max_tilt_deg"] = max(out["max_tilt_deg"], math.degrees(max(abs(roll), abs(pitch))))
        out["gyro_max"] = max(out["gyro_max"], max(abs(g) for g in obj["imu"]["gyro"]))
        if k % a.up_every == 0:
            out["ups"].append(-obj["position"][2])
        if a.hold_from is not None and k >= a.hold_from:
            out.setdefault("hold_start_up", -obj["position"][2])
            out["hold_end_up"] = -obj["position"][2]


def main(argv=None) -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, required=True)
    p.add_argument("--frames", type=int, default=400)
    p.add_argument("--rate", type=int, default=400)
    p.add_argument("--sim-rate", type=int, default=None,
                   help="derive each frame's frame_rate as a real ArduPilot does, from the "
                   "physics' step and this SIM_RATE_HZ (--rate, --first-rate ignored)")
    p.add_argument("--first-rate", type=int, default=1200,
                   help="frame_rate of a session's first frame (ArduPilot's start-up rate_hz)")
    p.add_argument("--channels", type=int, choices=(16, 32), default=16)
    p.add_argument("--control", choices=("zero", "hover", "pid"), default="hover")
    p.add_argument("--hover-pwm", type=float, default=1500.0)
    p.add_argument("--target-up", type=float, default=2.0)
    p.add_argument("--zero-until", type=int, default=0)
    p.add_argument("--hold-from", type=int, default=None)
    p.add_argument("--resend-after", type=float, default=2.0)
    p.add_argument("--max-resends", type=int, default=2)
    p.add_argument("--resend-every", type=int, default=0)
    p.add_argument("--garbage-every", type=int, default=0)
    ints = lambda s: {int(x) for x in s.split(",") if x}  # noqa: E731
    p.add_argument("--bad-pwm-at", type=ints, default=set())
    p.add_argument("--clamp-at", type=ints, default=set())
    p.add_argument("--new-port-at", type=int, default=None)
    p.add_argument("--restart-at", type=int, default=None)
    p.add_argument("--rest-from", type=int, default=0)
    p.add_argument("--rest-frames", type=int, default=0)
    p.add_argument("--up-every", type=int, default=100)
    p.add_argument("--final-frame", action="store_true")
    p.add_argument("--pause-at", type=int, default=None)
    p.add_argument("--pause-s", type=float, default=2.0)
    p.add_argument("--dump", default=None, help="write every decoded reply to this JSON file")
    args = p.parse_args(argv)
    json.dump(Peer(args).run(), sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
