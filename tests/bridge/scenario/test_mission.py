"""The mission as MAVLink items: commands, frames, places about home, ArduPilot's item 0."""
from __future__ import annotations

import math

import pytest
from pymavlink import mavutil

from bridge.scenario.mission import mission_rows, offset
from bridge.scenario.spec import MissionItem

M = mavutil.mavlink
HOME = (47.397742, 8.545594)
ITEMS = (MissionItem("takeoff", alt=10.0), MissionItem("waypoint", north=100.0, east=-50.0,
                                                       alt=12.0, hold=2.0),
         MissionItem("loiter", north=0.0, east=100.0, alt=15.0, time=30.0, radius=40.0),
         MissionItem("land_start"), MissionItem("land", at_home=True))


def test_a_place_is_metres_north_and_east_of_home():
    lat, lon = offset(HOME, 1000.0, 1000.0)
    r = 6378137.0
    assert (lat * 1e-7 - HOME[0]) == pytest.approx(math.degrees(1000.0 / r), abs=1e-7)
    assert (lon * 1e-7 - HOME[1]) == pytest.approx(
        math.degrees(1000.0 / (r * math.cos(math.radians(HOME[0])))), abs=1e-7)


def test_px4_items():
    rows = mission_rows(ITEMS, HOME, autopilot="px4")
    assert [r[1] for r in rows] == [M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_NAV_WAYPOINT,
                                    M.MAV_CMD_NAV_LOITER_TIME, M.MAV_CMD_DO_LAND_START,
                                    M.MAV_CMD_NAV_LAND]
    assert rows[3][0] == M.MAV_FRAME_MISSION and rows[3][3:5] == (0, 0)   # no place
    assert all(r[0] == M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT for i, r in enumerate(rows) if i != 3)
    assert rows[1][3:] == (*offset(HOME, 100.0, -50.0), 12.0)
    assert rows[1][2][:2] == (2.0, 0.0) and math.isnan(rows[1][2][3])   # hold; yaw kept
    assert rows[2][2][:3] == (30.0, 0.0, 40.0)                           # time, radius
    assert rows[4][3:] == (*offset(HOME, 0.0, 0.0), 0.0)                 # land at home


def test_a_vtols_transitions_are_do_vtol_transition_items_without_a_place():
    from bridge.scenario.parse import scenario_from_dict
    sc = scenario_from_dict({"model": "m.py", "mission": [
        {"kind": "takeoff", "alt": 20}, {"kind": "transition_fw"},
        {"kind": "loiter", "north": 300, "east": 400, "alt": 30, "time": 30},
        {"kind": "transition_mc"}, {"kind": "land"}]})
    rows = mission_rows(sc.mission, HOME, autopilot="px4")
    for i, state in ((1, M.MAV_VTOL_STATE_FW), (3, M.MAV_VTOL_STATE_MC)):
        assert rows[i][1] == M.MAV_CMD_DO_VTOL_TRANSITION and rows[i][2][0] == state
        assert rows[i][0] == M.MAV_FRAME_MISSION and rows[i][3:] == (0, 0, 0.0)
        assert not sc.mission[i].positioned


def test_ardupilots_item_0_is_home():
    rows = mission_rows(ITEMS, HOME, autopilot="ardupilot")
    assert len(rows) == len(ITEMS) + 1 and rows[0][1] == M.MAV_CMD_NAV_WAYPOINT
    assert rows[0][3:] == (*offset(HOME, 0.0, 0.0), 0.0)
    assert not any(math.isnan(p) for r in rows for p in r[2])          # ArduPilot: 0 not NaN


class FakeArduCopter:
    """ArduCopter's side of a ground-station link on TCP (its SERIAL1), in a thread: HEARTBEAT
    with its mode and armed flag, HOME_POSITION on request, the mission protocol, modes,
    arming, MISSION_START and PARAM_SET / PARAM_REQUEST_READ, each recorded."""

    def __init__(self) -> None:
        import socket
        import threading
        from pymavlink.dialects.v20 import common as mavlink
        self.mavlink = mavlink
        self.server = socket.socket()
        self.server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.server.bind(("127.0.0.1", 0))
        self.server.listen(1)
        self.port = self.server.getsockname()[1]
        self.mode, self.armed, self.items, self.params = 0, False, [], {"SIM_ACC1_RND": 0.3}
        self.log: list = []
        self.running = True
        self.thread = threading.Thread(target=self.serve, daemon=True)
        self.thread.start()

    def serve(self) -> None:
        import select
        import time
        sock, _ = self.server.accept()
        mav = self.mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        mav.robust_parsing = True
        send = lambda m: sock.sendall(m.pack(mav))  # noqa: E731
        last = 0.0
        while self.running:
            if time.monotonic() - last > 0.05:
                last = time.monotonic()
                base = 1 | (128 if self.armed else 0)
                send(self.mavlink.MAVLink_heartbeat_message(
                    self.mavlink.MAV_TYPE_QUADROTOR, self.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                    base, self.mode, 3, 3))
            if not select.select([sock], [], [], 0.01)[0]:
                continue
            data = sock.recv(65536)
            if not data:
                return
            for m in mav.parse_buffer(data) or []:
                self.answer(m, send)

    def answer(self, m, send) -> None:
        kind, mv = m.get_type(), self.mavlink
        if kind == "COMMAND_LONG":
            self.log.append(("command", m.command, m.param1, m.param2))
            if m.command == mv.MAV_CMD_REQUEST_MESSAGE:
                send(mv.MAVLink_home_position_message(-353632610, 1491652300, 584000, 0, 0, 0,
                                                      [1, 0, 0, 0], 0, 0, 0))
            elif m.command == mv.MAV_CMD_DO_SET_MODE:
                self.mode = int(m.param2)
            elif m.command == mv.MAV_CMD_COMPONENT_ARM_DISARM:
                self.armed = self.mode == 4        # ArduCopter arms in GUIDED, not in AUTO
            send(mv.MAVLink_command_ack_message(m.command, 0))
        elif kind == "MISSION_COUNT":
            self.items = [None] * m.count
            send(mv.MAVLink_mission_request_int_message(255, 190, 0, 0))
        elif kind == "MISSION_ITEM_INT":
            self.items[m.seq] = (m.command, m.x, m.y, m.z)
            if None in self.items:
                send(mv.MAVLink_mission_request_int_message(255, 190, self.items.index(None), 0))
            else:
                send(mv.MAVLink_mission_ack_message(255, 190, 0, 0))
        elif kind == "PARAM_SET":
            self.params[m.param_id] = m.param_value
            self.log.append(("param", m.param_id, m.param_value))
        elif kind == "PARAM_REQUEST_READ":
            if m.param_id in self.params:
                send(mv.MAVLink_param_value_message(m.param_id.encode(), self.params[m.param_id],
                                                    9, len(self.params), 0))


def test_the_ardupilot_sequence_over_a_copters_link():
    import threading
    from bridge.scenario.mission import COPTER_AUTO, GroundStation
    fake = FakeArduCopter()
    gcs = GroundStation(f"tcp:127.0.0.1:{fake.port}", autopilot="ardupilot")
    stop = threading.Event()
    try:
        gcs.wait_heartbeat(10, stop)
        home = gcs.wait_home(10, stop)
        assert home == pytest.approx((-35.363261, 149.16523, 584.0))
        gcs.upload(ITEMS, home[:2])
        assert len(fake.items) == len(ITEMS) + 1 and fake.items[0][0] == M.MAV_CMD_NAV_WAYPOINT
        assert gcs.watch.offset == 1
        import time
        for _ in range(20):                       # start() until armed in AUTO
            gcs.start()
            until = time.monotonic() + 0.3
            while time.monotonic() < until:       # take in what it said meanwhile
                gcs.recv(0.05)
            if gcs.watch.armed and gcs.watch.mode == COPTER_AUTO:
                break
        assert gcs.watch.armed and gcs.watch.mode == COPTER_AUTO, fake.log   # GUIDED, arm, AUTO
        commands = [c[1] for c in fake.log if c[0] == "command"]
        assert commands.index(M.MAV_CMD_MISSION_START) > commands.index(
            M.MAV_CMD_COMPONENT_ARM_DISARM)
        assert gcs.read_parameters(["SIM_ACC1_RND"]) == pytest.approx({"SIM_ACC1_RND": 0.3})
        gcs.set_parameters({"SIM_GPS1_ENABLE": 0.0})
        for _ in range(20):
            gcs.recv(0.05)
        assert ("param", "SIM_GPS1_ENABLE", 0.0) in fake.log
    finally:
        fake.running = False
        gcs.close()
