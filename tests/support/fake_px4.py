"""A fake PX4 SITL executable for the launcher's tests: started as the launcher starts PX4
(`px4 -i N -d -w FOLDER ETC` with PX4_SIM_MODEL set), it behaves like PX4 at start without
being it. What it does is chosen by MANTA_FAKE_MODE:

- `fly` (default): makes FOLDER and works in it, prints PX4's banner, forks a helper process
  (as PX4's shell commands are; the launcher must stop the whole group), connects to the
  simulator on TCP 4560 + N and answers every HIL_SENSOR with HIL_ACTUATOR_CONTROLS stamped with
  its time, in lockstep; binds its ground-station port UDP 18570 + N and answers a ground
  station's HEARTBEAT with its own (and sends SYSTEM_TIME every 50 ms of sim time); after MANTA_FAKE_READY_S (default 1) s of sim time prints
  "Ready for takeoff!" (log and STATUSTEXT); after MANTA_FAKE_EXIT_S s of sim time (if set)
  it exits 0;
- `exit`: prints a few log lines ending in an error, exits 3 (an autopilot that exits at start);
- `hang`: prints its banner and never connects;
- `stubborn`: as `hang`, ignoring SIGTERM (the launcher must SIGKILL it).

It writes FOLDER/fake.json: its argv, instance, PX4_SIM_MODEL, cwd, pid, process group and the
helper's pid.

    python fake_px4.py -i 10 -d -w px4_10 /path/to/etc
"""
from __future__ import annotations

import os
import select
import socket
import sys
import time

import fake_start


def say(line: str) -> None:
    print(line, flush=True)


def parse(argv: list[str]) -> tuple[int, str, str]:
    instance, folder, etc = 0, ".", ""
    it = iter(argv)
    for a in it:
        if a == "-i":
            instance = int(next(it))
        elif a == "-w":
            folder = next(it)
        elif a == "-d":
            pass
        else:
            etc = a
    return instance, folder, etc


def connect(port: int, timeout: float) -> socket.socket | None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            s.connect(("127.0.0.1", port))
            return s
        except OSError:
            s.close()
            time.sleep(0.05)
    return None


def fly(instance: int) -> int:
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink.dialects.v20 import common as mavlink  # here: "exit", "hang" start fast
    ready_s = float(os.environ.get("MANTA_FAKE_READY_S", "1"))
    exit_s = float(os.environ.get("MANTA_FAKE_EXIT_S", "inf"))
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("0.0.0.0", 18570 + instance))
    say(f"INFO  [simulator_mavlink] Waiting for simulator to accept connection on TCP port "
        f"{4560 + instance}")
    sim = connect(4560 + instance, 60.0)
    if sim is None:
        say("ERROR [simulator_mavlink] no simulator")
        return 1
    say("INFO  [simulator_mavlink] Simulator connected on TCP port "
        f"{4560 + instance}.")
    mav = mavlink.MAVLink(None, srcSystem=1 + instance, srcComponent=1)
    mav.robust_parsing = True
    out = mavlink.MAVLink(None, srcSystem=1 + instance, srcComponent=1)
    sim.sendall(mavlink.MAVLink_heartbeat_message(0, 12, 0, 0, 0, 3).pack(mav))
    peer = None
    announced = False
    while True:
        ready, _, _ = select.select([sim, gcs], [], [], 1.0)
        if gcs in ready:
            data, addr = gcs.recvfrom(65536)
            for m in out.parse_buffer(data) or []:
                if m.get_type() == "HEARTBEAT":
                    peer = addr
                    gcs.sendto(mavlink.MAVLink_heartbeat_message(
                        2, 12, 0, 0, 3, 3).pack(out), peer)
        if sim in ready:
            data = sim.recv(65536)
            if not data:
                say("INFO  [simulator_mavlink] simulator closed the connection")
                return 0
            for m in mav.parse_buffer(data) or []:
                if m.get_type() != "HIL_SENSOR":
                    continue
                t = m.time_usec
                sim.sendall(mavlink.MAVLink_hil_actuator_controls_message(
                    t, [0.0] * 16, 0, 1).pack(mav))
                if peer is not None and t % 50_000 < 4000:       # every 50 ms (4 ms steps)
                    gcs.sendto(mavlink.MAVLink_system_time_message(0, t // 1000).pack(out), peer)
                if not announced and t >= ready_s * 1e6:
                    announced = True
                    say("INFO  [commander] Ready for takeoff!")
                    if peer is not None:
                        gcs.sendto(mavlink.MAVLink_statustext_message(
                            6, b"Ready for takeoff!").pack(out), peer)
                if t >= exit_s * 1e6:
                    say("INFO  [px4] exiting: the fake's flight is over")
                    return 0


def main() -> int:
    instance, folder, etc = parse(sys.argv[1:])
    mode = os.environ.get("MANTA_FAKE_MODE", "fly")
    model = os.environ.get("PX4_SIM_MODEL")
    os.makedirs(folder, exist_ok=True)
    os.chdir(folder)
    say("______  __   __    ___ \n| ___ \\ \\ \\ / /   /   |\n(the fake PX4)")
    say(f"INFO  [px4] instance: {instance}")
    say(f"INFO  [init] PX4_SIM_MODEL: {model}")
    if mode == "exit":
        say("INFO  [param] selected parameter default file parameters.bson")
        say("ERROR [init] unknown PX4_SIM_MODEL: no airframe file found")
        say("ERROR [px4] Startup script returned with return value: 256")
        return 3
    return fake_start.run(mode, {"argv": sys.argv[1:], "instance": instance, "model": model,
                                 "etc": etc}, lambda: fly(instance))


if __name__ == "__main__":
    sys.exit(main())
