"""What a scenario says, as plain frozen data: the flight (model, autopilot, limits), the mission,
the events on the timeline and the pass criteria. `bridge.scenario.parse` makes one from a TOML
file (data, never executed); Python builds one directly (`Scenario(model=..., mission=(...))`).

Places are metres north / east of where the craft stands at boot (the autopilot's home) and
altitudes metres above it; times are seconds of sim time after the mission starts (the arm
command accepted), `at <= 0` meaning from the start of the session.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

#: the mission items a scenario writes, and the fields each takes (all optional except noted)
MISSION_KINDS: dict[str, tuple[str, ...]] = {
    "takeoff": ("north", "east", "alt", "pitch"),
    "waypoint": ("north", "east", "alt", "hold", "acceptance"),
    "loiter": ("north", "east", "alt", "time", "radius"),
    "land_start": (),
    # a VTOL's transitions (PX4: MAV_CMD_DO_VTOL_TRANSITION to fixed-wing / multicopter)
    "transition_fw": (),
    "transition_mc": (),
    "land": ("north", "east"),
    "rtl": (),
}

#: the faults and environment events, and the fields each takes besides `at`, `until`, `kind`
EVENT_KINDS: dict[str, tuple[str, ...]] = {
    # physics (manta's truth): engineer C's live parameters, or the thruster's force scaled
    "motor": ("motor", "fraction"),
    "wind": ("mean", "gust", "gust_length", "turbulence", "turbulence_scale"),
    "parameters": ("set",),
    # what the bridge sends the autopilot (PX4: HIL messages; ArduPilot: its SIM_ sensors)
    "dropout": ("sensor",),
    "gps_jump": ("offset",),
    "gps_bias": ("bias", "drift"),
    "mag_bias": ("bias",),
    "imu_noise": ("accel", "gyro"),
    "imu_stuck": ("sensor", "axis"),
}
SENSORS = ("gps", "mag", "baro", "airspeed")
IMU_SENSORS = ("accel", "gyro")
AXES = ("x", "y", "z")


@dataclass(frozen=True)
class MissionItem:
    """One mission item: `kind` (MISSION_KINDS), its place and its settings."""

    kind: str
    north: float = 0.0
    east: float = 0.0
    alt: float = 0.0
    time: float = 0.0           # loiter: seconds
    radius: float = 0.0         # loiter: metres (0: the autopilot's default)
    hold: float = 0.0           # waypoint: seconds
    acceptance: float = 0.0     # waypoint: metres (0: the autopilot's default)
    pitch: float = 0.0          # takeoff: the least pitch (deg, ArduPlane)
    at_home: bool = False       # land without a place: at home

    @property
    def positioned(self) -> bool:
        return self.kind not in POSITIONLESS


#: the mission kinds without a place
POSITIONLESS = ("land_start", "rtl", "transition_fw", "transition_mc")


@dataclass(frozen=True)
class Event:
    """One event on the timeline: from `at` (s after the mission start) until `until` (None:
    the end of the flight); `kind` one of EVENT_KINDS, its fields in `values`."""

    kind: str
    at: float
    until: float | None = None
    values: Mapping[str, Any] = field(default_factory=dict)
    where: str = ""             # "s.toml: events[2]" for messages

    def active(self, t: float) -> bool:
        return t >= self.at and (self.until is None or t < self.until)


@dataclass(frozen=True)
class Criteria:
    """Pass criteria, judged on manta's truth; None: not judged."""

    max_path_deviation: float | None = None      # m from the planned path
    landed_within: float | None = None           # m of the landing target
    max_tilt: float | None = None                # deg from level
    no_ground_contact_before_landing: bool = False
    max_time: float | None = None                # s from mission start to landed
    must_land: bool = True                       # the flight ends landed (and disarmed)


@dataclass(frozen=True)
class Scenario:
    """A whole scenario. `model` is a MODEL.py or .fmu path; `autopilot` "px4" or
    "ardupilot"; `timeout` ends the flight (failing) after that many seconds of sim time."""

    model: str
    name: str = "scenario"
    autopilot: str = "px4"
    craft: str | None = None
    map: str | None = None
    airframe: str | None = None
    defaults: tuple[str, ...] = ()
    home: tuple[float, float, float] | None = None
    speed: str = "max"
    seed: int = 0
    arm_after: float = 5.0      # s of sim time after the autopilot is ready (or joined)
    timeout: float = 300.0      # s of sim time from the session start
    mission: tuple[MissionItem, ...] = ()
    events: tuple[Event, ...] = ()
    criteria: Criteria = field(default_factory=Criteria)
    source: str = "<python>"    # the file it came from (messages, relative paths)

    @property
    def landing(self) -> MissionItem | None:
        """The last item that lands (land or rtl), if any."""
        for item in reversed(self.mission):
            if item.kind in ("land", "rtl"):
                return item
        return None

    def parameters(self) -> list[str]:
        """The explicit manta parameters the events set (`parameters` events)."""
        out: list[str] = []
        for e in self.events:
            if e.kind == "parameters":
                out += [k for k in e.values["set"] if k not in out]
        return out
