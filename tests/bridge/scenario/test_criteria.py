"""The pass criteria on recorded truth: the path, the tilt, the landing, ground contact, time."""
from __future__ import annotations

import math

import numpy as np
import pytest

from bridge.scenario.criteria import (TruthRecorder, distance_to_path, judge, planned_path,
                                      tilt_deg)
from bridge.scenario.spec import Criteria, MissionItem

BOX = (MissionItem("takeoff", alt=10.0), MissionItem("waypoint", north=20.0, alt=10.0),
       MissionItem("land", at_home=True))


def test_the_planned_path_and_the_distance_to_it():
    path = planned_path(BOX, (1.0, 2.0, -0.05))
    assert path.tolist() == [[1, 2, -0.05], [1, 2, 9.95], [1, 22, 9.95], [1, 2, 9.95],
                             [1, 2, -0.05]]
    glide = planned_path(BOX, (0.0, 0.0, 0.0), vertical_landing=False)
    assert glide[-1].tolist() == [0, 0, 0] and len(glide) == 4
    # a point 3 m east of the second leg's middle, and one beyond the end of a segment
    d = distance_to_path(np.array([[4.0, 12.0, 9.95], [1.0, 2.0, 12.95]]), path)
    assert d == pytest.approx([3.0, 3.0])
    # the glide: (0,20,10) -> (0,0,0); a point on the perpendicular at distance 2
    n = np.array([0.0, 10.0, -20.0]) / math.sqrt(500.0)
    p = np.array([0.0, 10.0, 5.0]) + 2.0 * n
    assert distance_to_path(p[None], glide)[0] == pytest.approx(2.0)


def test_tilt_is_the_angle_of_the_body_up_axis():
    a = math.radians(30.0)
    rolled = [math.cos(a / 2), math.sin(a / 2), 0.0, 0.0]            # about x
    yawed = [math.cos(1.0), 0.0, 0.0, math.sin(1.0)]                 # yaw only: level
    both = [math.cos(a / 2) * math.cos(0.5), math.sin(a / 2) * math.cos(0.5),
            -math.sin(a / 2) * math.sin(0.5), math.cos(a / 2) * math.sin(0.5)]
    assert tilt_deg(np.array([rolled, yawed, both])) == pytest.approx([30.0, 0.0, 30.0])


def flight(*, dip_at: float | None = None, end_offset: float = 0.0, tilt: float = 5.0,
           moving_at_end: bool = False):
    """A box flown exactly: climb 10 m (t 5-10), north 20 m (10-20), back (20-30), down
    (30-40), at rest after; a dip to the ground at `dip_at`."""
    t = np.arange(0.0, 45.0, 0.1)
    up = np.interp(t, [0, 5, 10, 30, 40, 45], [0, 0, 10, 10, 0, 0])
    north = np.interp(t, [0, 10, 20, 30, 45], [0, 0, 20, 0, 0])
    east = np.interp(t, [0, 30, 40, 45], [0, 0, end_offset, end_offset])
    if dip_at is not None:
        up = np.where(np.abs(t - dip_at) < 0.3, 0.0, up)
    pos = np.stack([east, north, up], axis=1)
    vel = np.gradient(pos, t, axis=0)
    if moving_at_end:
        vel[-1] = (1.0, 0.0, 0.0)
    a = math.radians(tilt)
    att = np.tile([math.cos(a / 2), math.sin(a / 2), 0.0, 0.0], (len(t), 1))
    return dict(times=t, position=pos, velocity=vel, attitude=att)


ALL = Criteria(max_path_deviation=1.0, landed_within=1.0, max_tilt=10.0,
               no_ground_contact_before_landing=True, max_time=40.0)


def verdict(checks):
    return {c.name: c.passed for c in checks}


def test_an_exact_flight_passes_everything():
    checks = judge(ALL, BOX, **flight(), armed_at=5.0, disarmed_at=41.0, landing_from=30.0,
                   end_reason="landed")
    assert verdict(checks) == {"mission_completed": True, "max_path_deviation": True,
                               "max_tilt": True, "landed_within": True,
                               "no_ground_contact_before_landing": True, "max_time": True}
    tilt = next(c for c in checks if c.name == "max_tilt")
    assert tilt.value == pytest.approx(5.0)


def test_each_criterion_fails_on_its_own_fault():
    off = judge(ALL, BOX, **flight(end_offset=3.0), armed_at=5.0, disarmed_at=41.0,
                landing_from=30.0, end_reason="")
    v = verdict(off)
    assert not v["landed_within"] and not v["max_path_deviation"] and v["max_tilt"]
    landed = next(c for c in off if c.name == "landed_within")
    assert landed.value == pytest.approx(3.0) and "3.00 m from the landing target" in landed.detail
    tilted = verdict(judge(ALL, BOX, **flight(tilt=20.0), armed_at=5.0, disarmed_at=41.0,
                           landing_from=30.0, end_reason=""))
    assert not tilted["max_tilt"] and tilted["landed_within"]
    dip = judge(ALL, BOX, **flight(dip_at=15.0), armed_at=5.0, disarmed_at=41.0,
                landing_from=30.0, end_reason="")
    contact = next(c for c in dip if c.name == "no_ground_contact_before_landing")
    assert not contact.passed and "touched the ground at 14.7 s" in contact.detail
    late = verdict(judge(ALL, BOX, **flight(), armed_at=5.0, disarmed_at=46.0,
                         landing_from=30.0, end_reason=""))
    assert not late["max_time"] and late["landed_within"]
    moving = verdict(judge(ALL, BOX, **flight(moving_at_end=True), armed_at=5.0,
                           disarmed_at=41.0, landing_from=30.0, end_reason=""))
    assert not moving["landed_within"]


def test_a_flight_that_never_ends_fails_with_its_reason():
    checks = judge(ALL, BOX, **flight(), armed_at=5.0, disarmed_at=None, landing_from=None,
                   end_reason="timeout: 45 s of sim time")
    v = verdict(checks)
    assert not v["mission_completed"] and not v["max_time"]
    assert "timeout: 45 s" in checks[0].detail
    never = judge(ALL, BOX, **flight(), armed_at=None, disarmed_at=None, landing_from=None,
                  end_reason="stopped")
    assert never[0].name == "mission_completed" and "never armed" in never[0].detail
    assert not any(c.passed for c in never) and len(never) == 6     # none passes unflown
    assert "not judged: the mission never started (stopped)" in never[1].detail
    empty = judge(ALL, BOX, times=np.zeros(0), position=np.zeros((0, 3)),
                  velocity=np.zeros((0, 3)), attitude=np.zeros((0, 4)), armed_at=None,
                  disarmed_at=None, landing_from=None, end_reason="no autopilot")
    assert [c.passed for c in empty] == [False] and "no autopilot" in empty[0].detail


def test_the_recorder_keeps_every_nth_tick():
    r = TruthRecorder(["c.position"], rate=50.0)
    r.on_session_start([], 4000)            # 250 Hz ticks: every 5th
    for n in range(20):
        r.on_tick(n, (n + 1) * 4000, {"c.position": [n, 0.0, 1.0]}, [])
    assert r.times == pytest.approx([0.004, 0.024, 0.044, 0.064])
    assert r.truth("c.position")[:, 0].tolist() == [0, 5, 10, 15]
    with pytest.raises(KeyError, match="record=\\['c.velocity'\\]"):
        r.truth("c.velocity")
