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


def test_ardupilots_item_0_is_home():
    rows = mission_rows(ITEMS, HOME, autopilot="ardupilot")
    assert len(rows) == len(ITEMS) + 1 and rows[0][1] == M.MAV_CMD_NAV_WAYPOINT
    assert rows[0][3:] == (*offset(HOME, 0.0, 0.0), 0.0)
    assert not any(math.isnan(p) for r in rows for p in r[2])          # ArduPilot: 0 not NaN
