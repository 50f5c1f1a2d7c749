"""The ground station for a PX4 or ArduPlane flight of examples/px4_plane.py: a runway
takeoff, a climb, a loiter, a circuit and a landing, flown as a mission.

    manta sitl examples/px4_plane.py --map examples/px4_plane.toml \
        --home 47.397742,8.545594,0                                     # terminal 1
    PX4_SIM_MODEL=gazebo-classic_plane <px4 build>/bin/px4              # terminal 2
    python examples/px4_plane_mission.py --arm-after 30                 # terminal 3
    # ArduPlane: manta sitl ... --autopilot ardupilot --map examples/ardupilot_plane.toml,
    # arduplane --model JSON:127.0.0.1 ..., python examples/px4_plane_mission.py --autopilot ardupilot

It talks to the autopilot's ground-station link (PX4: UDP 18570 + instance; ArduPilot: its
SERIAL0, TCP 5760 + 10 instance) as QGroundControl would: a 20 Hz heartbeat (PX4 in lockstep
runs faster than real time; the airframe's NAV_DLL_ACT 2 flies home when the link goes quiet for
COM_DL_LOSS_T of PX4's time), the mission upload, the mission mode (PX4 AUTO.MISSION, ArduPlane
AUTO) and arming. It prints PX4's messages and its view of the flight (relative altitude, airspeed, mode,
landed state) and ends when PX4 has landed and disarmed and the plane has rolled to a stop
(slower than 0.3 m/s, or 30 s of PX4's time after the disarm), or at `--timeout` (wall
seconds), with one JSON summary on the last line (the test reads it).

The mission (metres north / east of where the plane stands at boot, altitudes above it; manta's
plane faces east, the runway takeoff keeps that heading):
  takeoff toward (0, 400) to 30 m; loiter 30 s around (250, 250) at 40 m; (150, -450) at 30 m;
  DO_LAND_START; (0, -300) at 15 m, the start of the final approach; land at home, eastbound
  (15 m over 300 m: a 2.9 deg glide slope, inside the airframe's FW_LND_ANG 8 deg, shallow
  enough that the plane, which flies its approach at ~11.5 m/s and cannot slow much in the
  flare, touches down at ~0.5 m/s of sink).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import threading
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

EARTH_RADIUS = 6378137.0
APPROACH_ALT = 15.0     # m over the 300 m final: a 2.9 deg glide slope
STOPPED = 0.3           # m/s: after the disarm, the flight ends when the plane rolls slower
ROLLOUT_S = 30.0        # s of the autopilot's time: or when it has rolled this long
# PX4 custom modes (px4_custom_mode.h): main mode in bits 16-23, sub mode in 24-31; AUTO = 4,
# its sub modes TAKEOFF 2, LOITER 3, MISSION 4, RTL 5, LAND 6
PX4_MODES = {(4, 2): "takeoff", (4, 3): "loiter", (4, 4): "mission", (4, 5): "rtl",
             (4, 6): "land", (3, 0): "position", (2, 0): "altitude", (1, 0): "manual"}
# ArduPlane's mode numbers (ArduPlane/mode.h)
ARDUPLANE_MODES = {0: "manual", 5: "fbwa", 10: "mission", 11: "rtl", 12: "loiter",
                   13: "takeoff", 2: "stabilize"}
LANDED_STATES = {0: "undefined", 1: "on_ground", 2: "in_air", 3: "takeoff", 4: "landing"}
M = mavutil.mavlink


def waypoint(home: tuple[float, float], north: float, east: float) -> tuple[int, int]:
    """(lat, lon) in 1e-7 deg of a point `north`, `east` metres from `home` (lat, lon in deg;
    flat Earth)."""
    lat = home[0] + math.degrees(north / EARTH_RADIUS)
    lon = home[1] + math.degrees(east / (EARTH_RADIUS * math.cos(math.radians(home[0]))))
    return round(lat * 1e7), round(lon * 1e7)


def mission_items(autopilot: str) -> list[tuple]:
    """(command, params 1-4, north, east, alt) of the flight plan (see the module docstring);
    ArduPilot's item 0 is home, and its takeoff's param 1 the least pitch (deg)."""
    home_item = [(M.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, 0), 0.0, 0.0, 0.0)] \
        if autopilot == "ardupilot" else []
    return home_item + [
        (M.MAV_CMD_NAV_TAKEOFF, (10 if home_item else 0, 0, 0, math.nan), 0.0, 400.0, 30.0),
        (M.MAV_CMD_NAV_LOITER_TIME, (30, 0, 0, 0), 250.0, 250.0, 40.0),
        (M.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, math.nan), 150.0, -450.0, 30.0),
        (M.MAV_CMD_DO_LAND_START, (0, 0, 0, 0), 0.0, 0.0, 0.0),
        (M.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, math.nan), 0.0, -300.0, APPROACH_ALT),
        (M.MAV_CMD_NAV_LAND, (0, 0, 0, math.nan), 0.0, 0.0, 0.0),
    ]


#: items without a position, sent in MAV_FRAME_MISSION (PX4 refuses a DO_LAND_START with one)
POSITIONLESS = {M.MAV_CMD_DO_LAND_START}


def link_url(autopilot: str, host: str, instance: int) -> str:
    """The autopilot's ground-station link: PX4's UDP 18570 + i (it answers whoever speaks
    first), ArduPilot's SERIAL0 on TCP 5760 + 10 i."""
    return f"udpout:{host}:{18570 + instance}" if autopilot == "px4" else \
        f"tcp:{host}:{5760 + 10 * instance}"


def mode_name(autopilot: str, custom_mode: int) -> str:
    if autopilot == "px4":
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        return PX4_MODES.get((main, sub), f"{main}.{sub}")
    return ARDUPLANE_MODES.get(custom_mode, str(custom_mode))


#: DO_SET_MODE's params for the mission mode: PX4 AUTO (4) . MISSION (4); ArduPlane AUTO (10)
MISSION_MODE = {"px4": (M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 4),
                "ardupilot": (M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 10)}


class GroundStation:
    """One ground-station link: heartbeats, commands, mission upload, flight watching."""

    def __init__(self, url: str, heartbeat_hz: float) -> None:
        self.mav = mavutil.mavlink_connection(url, source_system=255, source_component=190,
                                              dialect="common")
        self.lock = threading.Lock()
        self.target = 1             # the autopilot's system id (PX4 instance i: 1 + i), heard
        self.running = True
        self.period = 1.0 / heartbeat_hz
        self.beat = threading.Thread(target=self._heartbeats, daemon=True)
        self.beat.start()

    def _heartbeats(self) -> None:
        while self.running:
            with self.lock:
                self.mav.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            time.sleep(self.period)

    def close(self) -> None:
        self.running = False
        self.beat.join(timeout=1.0)
        self.mav.close()

    def send(self, name: str, *args) -> None:
        with self.lock:
            getattr(self.mav.mav, f"{name}_send")(*args)

    def command(self, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.send("command_long", self.target, 1, command, 0, *p)

    def upload(self, items: list[tuple], home: tuple[float, float], timeout: float = 30.0
               ) -> None:
        """The mission protocol: MISSION_COUNT, one MISSION_ITEM_INT per request, the ack."""
        self.send("mission_count", self.target, 1, len(items), M.MAV_MISSION_TYPE_MISSION)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = self.mav.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST",
                                          "MISSION_ACK"], blocking=True, timeout=1.0)
            if m is None:
                continue
            if m.get_type() == "MISSION_ACK":
                if m.type != M.MAV_MISSION_ACCEPTED:
                    raise RuntimeError("the autopilot refused the mission: MISSION_ACK type "
                                       f"{m.type} (MAV_MISSION_RESULT)")
                return
            command, params, north, east, alt = items[m.seq]
            if command in POSITIONLESS:
                frame, (lat, lon) = M.MAV_FRAME_MISSION, (0, 0)
            else:
                frame, (lat, lon) = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, waypoint(home, north, east)
            self.send("mission_item_int", self.target, 1, m.seq, frame, command, 0, 1, *params,
                      lat, lon, alt, M.MAV_MISSION_TYPE_MISSION)
        raise TimeoutError(f"no MISSION_ACK from PX4 within {timeout} s")


def fly(args) -> dict:
    gcs = GroundStation(link_url(args.autopilot, args.host, args.instance), args.heartbeat_hz)
    out = {"armed": False, "took_off": False, "max_alt": 0.0, "max_airspeed": 0.0,
           "landed": False, "disarmed_after_flight": False, "modes": [], "statustext": [],
           "mission_reached": [], "final_alt": None, "ground_speed_at_end": None}
    start = time.monotonic()
    state = {"mode": None, "landed_state": None, "phase": "boot", "alt": 0.0, "next_try": 0.0,
             "autopilot": args.autopilot}
    try:
        while time.monotonic() - start < args.timeout:
            m = gcs.mav.recv_match(blocking=True, timeout=0.5)
            now = time.monotonic()
            if m is not None:
                watch(m, out, state)
                if m.get_type() == "HEARTBEAT" and out.get("heartbeat"):
                    gcs.target = m.get_srcSystem()
            if state["autopilot"] == "ardupilot" and "home" not in state and \
                    now > state["next_try"]:       # ArduPilot answers once its home is set
                state["next_try"] = now + 2.0
                gcs.command(M.MAV_CMD_GET_HOME_POSITION)
            if (state["phase"] == "boot" and state.get("home") and now > state["next_try"]
                    and state.get("boot_s", 0.0) >= args.arm_after):
                state["next_try"] = now + 2.0
                if not out.get("mission_uploaded"):
                    gcs.upload(mission_items(args.autopilot), state["home"])
                    out["mission_uploaded"] = True
                    log("mission uploaded")
                gcs.command(M.MAV_CMD_DO_SET_MODE, *MISSION_MODE[args.autopilot])
                gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            if out["armed"] and state["phase"] == "boot":
                state["phase"] = "flying"
                log("armed: flying the mission")
            if state["phase"] == "flying" and out["took_off"] and not out["armed"]:
                out["disarmed_after_flight"] = True
                state["phase"], state["disarmed_s"] = "rollout", state.get("boot_s", 0.0)
                log("disarmed: waiting for the plane to stop")
            if state["phase"] == "rollout" and (
                    (out["ground_speed_at_end"] or 0.0) < STOPPED
                    or state.get("boot_s", 0.0) > state["disarmed_s"] + ROLLOUT_S):
                break
    finally:
        gcs.close()
    out["final_alt"] = state["alt"]
    # ArduPlane reports no landed state: on the ground, slow, after a flight
    out["landed"] = out["landed"] or (out["took_off"] and abs(state["alt"]) < 2.0
                                      and (out["ground_speed_at_end"] or 0.0) < 2.0)
    out["wall_s"] = round(time.monotonic() - start, 1)
    return out


def watch(m, out: dict, state: dict) -> None:
    """Fold one message from PX4 into the summary, printing what a person watches."""
    kind = m.get_type()
    if kind == "HEARTBEAT" and m.get_srcComponent() == 1 and m.type != M.MAV_TYPE_GCS:
        out["heartbeat"] = True
        out["armed"] = bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        mode = mode_name(state["autopilot"], m.custom_mode)
        if mode != state["mode"]:
            state["mode"] = mode
            out["modes"].append(mode)
            log(f"mode {mode}")
    elif kind == "GLOBAL_POSITION_INT":
        state["boot_s"] = m.time_boot_ms / 1000.0             # the autopilot's (sim) time
        if "home" not in state and m.lat != 0 and out.get("heartbeat") and \
                state["autopilot"] == "px4":     # ArduPilot's is near 0, 0 before its GPS fix
            state["home"] = (m.lat * 1e-7, m.lon * 1e-7)       # where it stands at boot
        state["alt"] = m.relative_alt / 1000.0
        out["max_alt"] = max(out["max_alt"], state["alt"])
        out["ground_speed_at_end"] = math.hypot(m.vx, m.vy) / 100.0
        if state["alt"] > 5.0:
            out["took_off"] = True
    elif kind == "HOME_POSITION" and "home" not in state:
        state["home"] = (m.latitude * 1e-7, m.longitude * 1e-7)
    elif kind == "VFR_HUD":
        out["max_airspeed"] = max(out["max_airspeed"], m.airspeed)
        if int(time.monotonic() * 2) != state.get("shown"):
            state["shown"] = int(time.monotonic() * 2)
            log(f"alt {state['alt']:6.1f} m  airspeed {m.airspeed:5.1f} m/s  "
                f"heading {m.heading:3d}  throttle {m.throttle:3d} %  {state['mode']}  "
                f"{LANDED_STATES.get(state['landed_state'], '')}")
    elif kind == "EXTENDED_SYS_STATE":
        if m.landed_state != state["landed_state"]:
            state["landed_state"] = m.landed_state
            log(f"landed state {LANDED_STATES.get(m.landed_state, m.landed_state)}")
        if out["took_off"] and m.landed_state == M.MAV_LANDED_STATE_ON_GROUND:
            out["landed"] = True
    elif kind == "MISSION_ITEM_REACHED":
        if m.seq not in out["mission_reached"]:
            out["mission_reached"].append(m.seq)
            log(f"mission item {m.seq} reached")
    elif kind == "STATUSTEXT":
        out["statustext"].append(m.text)
        log(f"PX4: {m.text}")


def log(text: str) -> None:
    print(f"[gcs {time.strftime('%H:%M:%S')}] {text}", flush=True)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--instance", type=int, default=0, help="the autopilot's -i / -I")
    p.add_argument("--heartbeat-hz", type=float, default=20.0)
    p.add_argument("--timeout", type=float, default=900.0, help="wall seconds before giving up")
    p.add_argument("--arm-after", type=float, default=120.0,
                   help="arm no earlier than this many seconds of the autopilot's time: PX4's "
                        "TECS altitude reference, started before the GPS origin, slews to the "
                        "field's altitude at FW_T_CLMB_R_SP (3 m/s); armed earlier, the plane "
                        "dives back to the runway right after the takeoff (at a sea-level home, "
                        "manta sitl --home LAT,LON,0, there is nothing to wait for: 30 will do; "
                        "at PX4's default 488 m, 180)")
    args = p.parse_args(argv)
    print(json.dumps(fly(args)), flush=True)


if __name__ == "__main__":
    main()
