#!/usr/bin/env python
"""PX4's side of the simulator link for a fixed-wing, in a separate process: PX4's
SimulatorMavlink for airframe 1030_gazebo-classic_plane. It reads every HIL_SENSOR's
differential pressure as PX4's airspeed module does (true airspeed from diff_pressure and the
air density of the same message's abs_pressure and temperature), compares it with the truth
speed of HIL_STATE_QUATERNION, records every DISTANCE_SENSOR (a downward lidar, as PX4's
SimulatorMavlink publishes it) with the truth altitude and tilt of the latest
HIL_STATE_QUATERNION, and drives HIL_ACTUATOR_CONTROLS by the airframe's channels
(2 rudder, 3 left flap, 4 motor, 5 left aileron, 6 right aileron, 7 elevator, 8 right flap).
Prints one JSON summary.

    px4_plane_peer.py --port P [--ticks N] [--silent 15] [--throttle U] [--from-tick K]
                      [--set CH=VALUE ...]   # from tick K on, controls[CH] = VALUE

Deliberately independent of the bridge's code: the checks restate the protocol.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))
from px4_peer import Wire, connect, hello, messages, send_controls  # noqa: E402

DIFF_PRESSURE = 0x400
R_AIR = 287.05


def px4_true_airspeed(diff_hpa: float, abs_hpa: float, temp_c: float) -> float:
    """PX4: TAS = sqrt(2 dp / rho), rho = p / (R T), from one HIL_SENSOR's fields."""
    rho = abs_hpa * 100.0 / (R_AIR * (temp_c + 273.15))
    dp = diff_hpa * 100.0
    return math.copysign(math.sqrt(2.0 * abs(dp) / rho), dp)


def run(args) -> dict:
    w = Wire(connect(args.host, args.port, args.connect_timeout))
    hello(w, True)
    out = {"sensor": 0, "with_diff_pressure": 0, "airspeed": [], "truth_speed": [],
           "gyro": [], "answered": 0, "ranges": []}
    truth = None
    state = None
    for i, m in messages(w, out, ticks=args.ticks, recv_timeout=args.recv_timeout):
        if m.get_type() == "HIL_STATE_QUATERNION":
            truth = m.true_airspeed / 100.0
            w_, x, y, _ = m.attitude_quaternion
            state = (m.alt / 1000.0, 1.0 - 2.0 * (x * x + y * y))   # MSL m, cos(tilt)
        if m.get_type() == "DISTANCE_SENSOR":
            out["ranges"].append({"sensor": out["sensor"], "cm": m.current_distance,
                                  "min_cm": m.min_distance, "max_cm": m.max_distance,
                                  "orientation": m.orientation, "quality": m.signal_quality,
                                  "alt": state and state[0], "cos_tilt": state and state[1]})
        if i is None:
            continue
        if m.fields_updated & DIFF_PRESSURE:
            out["with_diff_pressure"] += 1
        out["airspeed"].append(px4_true_airspeed(m.diff_pressure, m.abs_pressure,
                                                 m.temperature))
        out["truth_speed"].append(truth)
        out["gyro"].append([m.xgyro, m.ygyro, m.zgyro])
        if i < args.silent:
            continue
        controls = [0.0] * 16
        controls[4] = args.throttle
        if i >= args.from_tick:
            for ch, value in args.set:
                controls[ch] = value
        send_controls(w, m, controls, armed=True, out=out)
    w.sock.close()
    return out


def channel(text: str) -> tuple[int, float]:
    ch, value = text.split("=")
    return int(ch), float(value)


def main(argv=None) -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, required=True)
    p.add_argument("--connect-timeout", type=float, default=30.0)
    p.add_argument("--recv-timeout", type=float, default=15.0)
    p.add_argument("--ticks", type=int, default=300)
    p.add_argument("--silent", type=int, default=15)
    p.add_argument("--throttle", type=float, default=0.0)
    p.add_argument("--from-tick", type=int, default=0)
    p.add_argument("--set", type=channel, action="append", default=[])
    json.dump(run(p.parse_args(argv)), sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
