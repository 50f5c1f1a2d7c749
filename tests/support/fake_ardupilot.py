"""A fake ArduPilot SITL executable (arducopter/arduplane) for the launcher's tests: started as
the launcher starts ArduPilot (`arducopter --model JSON:127.0.0.1 -I N [--speedup S] [--home
...] [--defaults a.parm,...]` in its own folder), it behaves like ArduPilot at start. What it
does is chosen by MANTA_FAKE_MODE:

- `fly` (default): forks a helper process, listens on SERIAL0 (TCP 5760 + 10 N) and waits for a
  connection, as ArduPilot does; then sends servo frames (16 channels, 400 Hz) to the physics
  on UDP 9002 + 10 N, one at a time, the next after the answer (the same frame again after 1 s
  without one); on SERIAL0 it sends HEARTBEAT and SYSTEM_TIME
  (4 Hz of sim time), and once its streams are asked for
  (REQUEST_DATA_STREAM), GPS_RAW_INT (a 3D fix from MANTA_FAKE_READY_S, default 1, s of sim time
  on) and EKF_STATUS_REPORT (an absolute position from then on); after MANTA_FAKE_EXIT_S s of
  sim time (if set) it exits 0;
  with any other --model (ArduPilot's own physics) the frames answer themselves;
- `exit`: prints a few log lines ending in an error, exits 1;
- `hang`: prints its banner and never listens.

It writes fake.json in its folder (cwd): its argv, cwd, pid, process group and the helper's pid.
"""
from __future__ import annotations

import os
import select
import socket
import struct
import sys
import time

import fake_start

FRAME = struct.Struct("<HHI16H")
RATE = 400


def say(line: str) -> None:
    print(line, flush=True)


def option(argv: list[str], name: str, default: str | None = None) -> str | None:
    return argv[argv.index(name) + 1] if name in argv else default


def fly(instance: int, own_physics: bool) -> int:
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink.dialects.v20 import ardupilotmega as mavlink  # here: "exit", "hang" start fast
    ready_s = float(os.environ.get("MANTA_FAKE_READY_S", "1"))
    exit_s = float(os.environ.get("MANTA_FAKE_EXIT_S", "inf"))
    serial0 = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    serial0.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    serial0.bind(("0.0.0.0", 5760 + 10 * instance))
    serial0.listen(1)
    say(f"bind port {5760 + 10 * instance} for SERIAL0")
    say(f"SERIAL0 on TCP port {5760 + 10 * instance}")
    say("Waiting for connection ....")
    gcs, _ = serial0.accept()
    say("Connection on serial port 0")
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    mav.robust_parsing = True
    physics = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    physics.bind(("127.0.0.1", 0))
    # its own physics (--model quad): the frames answer themselves
    target = physics.getsockname() if own_physics else ("127.0.0.1", 9002 + 10 * instance)
    streams = False
    count, sent_at = 0, 0.0
    pwm = [1000] * 4 + [1500] * 12

    def send_frame() -> None:
        nonlocal sent_at
        physics.sendto(FRAME.pack(18458, RATE, count, *pwm), target)
        sent_at = time.monotonic()

    send_frame()
    while True:
        ready, _, _ = select.select([physics, gcs], [], [], 0.2)
        if gcs in ready:
            data = gcs.recv(65536)
            if not data:
                gcs.close()
                gcs, _ = serial0.accept()
                continue
            for m in mav.parse_buffer(data) or []:
                if m.get_type() == "REQUEST_DATA_STREAM":
                    streams = True
        if physics in ready:
            try:
                physics.recv(65536)
            except ConnectionRefusedError:
                continue
            count += 1
            t = count / RATE
            if count % (RATE // 4) == 0:          # 4 Hz of sim time
                gcs.sendall(mavlink.MAVLink_heartbeat_message(2, 3, 0, 0, 3, 3).pack(mav))
                gcs.sendall(mavlink.MAVLink_system_time_message(0, int(t * 1000)).pack(mav))
                if streams:
                    fix = 3 if t >= ready_s else 1
                    gcs.sendall(mavlink.MAVLink_gps_raw_int_message(
                        int(t * 1e6), fix, 0, 0, 0, 65535, 65535, 0, 65535, 10).pack(mav))
                    flags = 0x1F if t >= ready_s else 0x400
                    gcs.sendall(mavlink.MAVLink_ekf_status_report_message(
                        flags, 0, 0, 0, 0, 0).pack(mav))
            if t >= exit_s:
                say("fake ArduPilot: the flight is over")
                return 0
            send_frame()
        elif time.monotonic() - sent_at > 1.0:
            send_frame()                          # ArduPilot resends after 1 s


def main() -> int:
    argv = sys.argv[1:]
    mode = os.environ.get("MANTA_FAKE_MODE", "fly")
    instance = int(option(argv, "-I", "0") or 0)
    say("Starting sketch 'ArduCopter' (the fake)")
    say(f"Starting SITL input; instance {instance}; model {option(argv, '--model')}")
    if mode == "exit":
        say("Setting SIM_SPEEDUP=1.000000")
        say("Failed to load defaults file: no such file")
        say("AP_HAL::panic: PANIC: failed to set up the JSON backend")
        return 1
    return fake_start.run(mode, {"argv": argv, "instance": instance},
                          lambda: fly(instance, not str(option(argv, "--model")).startswith(
                              "JSON")))


if __name__ == "__main__":
    sys.exit(main())
