"""The plugins manta reads, each parsed with its own parameters and defaults (those of the
plugin's source), into a spec that `build` maps onto parts.

- motor model: gazebo-classic `libgazebo_motor_model.so`, gz-sim
  `gz-sim-multicopter-motor-model-system` (`gz::sim::systems::MulticopterMotorModel`);
- lift/drag: `libLiftDragPlugin.so`, `gz-sim-lift-drag-system` (`gz::sim::systems::LiftDrag`);
- `libgazebo_mavlink_interface.so`'s `<control_channels>` (the PX4 actuator map);
- sensors: `libgazebo_imu_plugin.so`, `libgazebo_magnetometer_plugin.so`,
  `libgazebo_gps_plugin.so`, `libgazebo_airspeed_plugin.so`, `libgazebo_barometer_plugin.so`,
  and gz `<sensor type="imu|magnetometer|navsat|air_pressure">` with their `<noise>`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import Collector
from .tree import PluginRef
from .xml import Node

MOTOR_PLUGINS = ("libgazebo_motor_model.so", "gz-sim-multicopter-motor-model-system",
                 "gz::sim::systems::MulticopterMotorModel",
                 "ignition-gazebo-multicopter-motor-model-system")
LIFTDRAG_PLUGINS = ("libLiftDragPlugin.so", "gz-sim-lift-drag-system", "gz::sim::systems::LiftDrag",
                    "ignition-gazebo-lift-drag-system", "libgazebo_liftdrag_plugin.so")
MAVLINK_PLUGINS = ("libgazebo_mavlink_interface.so",)
ARDUPILOT_PLUGINS = ("ArduPilotPlugin", "libArduPilotPlugin.so")
JOINT_POSITION_PLUGINS = ("gz-sim-joint-position-controller-system",
                          "gz::sim::systems::JointPositionController",
                          "ignition-gazebo-joint-position-controller-system")
IMU_PLUGINS = ("libgazebo_imu_plugin.so",)
MAG_PLUGINS = ("libgazebo_magnetometer_plugin.so",)
GPS_PLUGINS = ("libgazebo_gps_plugin.so",)
AIRSPEED_PLUGINS = ("libgazebo_airspeed_plugin.so",)
BARO_PLUGINS = ("libgazebo_barometer_plugin.so",)
LIDAR_PLUGINS = ("libgazebo_lidar_plugin.so",)
UUV_PLUGINS = ("libgazebo_uuv_plugin.so",)
#: a gimbal's own controller (gazebo_gimbal_controller_plugin): it holds its joints
GIMBAL_PLUGINS = ("libgazebo_gimbal_controller_plugin.so",)
#: plugins that only publish or visualise (ground truth, force arrows): nothing to model
PASSIVE_PLUGINS = ("libgazebo_groundtruth_plugin.so", "libForceVisual.so",
                   "libgazebo_multirotor_base_plugin.so")


def plugin_kind(filename: str) -> str:
    for kind, names in (("motor", MOTOR_PLUGINS), ("liftdrag", LIFTDRAG_PLUGINS),
                        ("joint_position", JOINT_POSITION_PLUGINS),
                        ("mavlink", MAVLINK_PLUGINS), ("ardupilot", ARDUPILOT_PLUGINS),
                        ("imu", IMU_PLUGINS), ("mag", MAG_PLUGINS),
                        ("gps", GPS_PLUGINS), ("airspeed", AIRSPEED_PLUGINS),
                        ("baro", BARO_PLUGINS), ("lidar", LIDAR_PLUGINS),
                        ("uuv", UUV_PLUGINS), ("gimbal", GIMBAL_PLUGINS),
                        ("passive", PASSIVE_PLUGINS)):
        if filename in names:
            return kind
    return ""


class _Params:
    """A plugin's parameters: numbers with defaults, required ones collected as problems."""

    def __init__(self, ref: PluginRef, problems: Collector) -> None:
        self.node = ref.node
        self.problems = problems
        self.ok = True

    def text(self, tag: str, default: str | None = None, *, required: bool = False) -> str:
        v = self.node.get(tag)
        if v is None or v == "":
            if required:
                self.problems.add(self.node.where, "plugin", f"{self.node.attrib.get('filename')}"
                                  f" {self.node.attrib.get('name', '')!r} is missing its "
                                  f"required <{tag}>; add it")
                self.ok = False
            return default or ""
        return v

    def num(self, tag: str, default: float, *, required: bool = False) -> float:
        v = self.text(tag, None, required=required)
        if not v:
            return default
        try:
            x = float(v)
        except ValueError:
            x = math.nan
        if not math.isfinite(x):
            # Gazebo logs the parse error and keeps the plugin's default: so does manta
            c = self.node.find(tag)
            self.problems.notes.append((c or self.node, f"{v!r} is not a number: Gazebo keeps "
                                        f"the plugin's default {default:g}, and so does manta"))
            return default
        return x

    def vec(self, tag: str, default: tuple[float, float, float]) -> np.ndarray:
        v = self.text(tag)
        if not v:
            return np.array(default, float)
        try:
            t = [float(x) for x in v.split()]
        except ValueError:
            t = []
        if len(t) != 3:
            c = self.node.find(tag)
            self.problems.add((c or self.node).where, tag, f"must be 3 numbers, got {v!r}")
            self.ok = False
            return np.array(default, float)
        return np.array(t)


@dataclass
class MotorSpec:
    """The motor model (gazebo_motor_model.cpp): thrust k w|w| along the rotor link's z at its
    COM, reaction torque -dir km F about it, a first-order lag on the rotor speed w."""

    ref: PluginRef
    link: str
    joint: str
    direction: int                 # +1 ccw, -1 cw (seen from above the rotor's z)
    motor_number: int
    motor_constant: float = 8.54858e-06     # N / (rad/s)^2
    moment_constant: float = 0.016          # m
    time_constant_up: float = 1.0 / 80.0    # s
    time_constant_down: float = 1.0 / 40.0  # s
    max_rot_velocity: float = 838.0         # rad/s
    rotor_drag_coefficient: float = 1.0e-4  # N s/m per rad/s
    rolling_moment_coefficient: float = 1.0e-6
    rotor_velocity_slowdown_sim: float = 10.0
    max_relative_airspeed: float = 25.0     # m/s
    reversible: bool = False

    @property
    def max_thrust(self) -> float:
        return self.motor_constant * self.max_rot_velocity ** 2


def motor(ref: PluginRef, problems: Collector) -> MotorSpec | None:
    p = _Params(ref, problems)
    link = p.text("linkName", required=True)
    joint = p.text("jointName", required=True)
    direction = p.text("turningDirection", required=True)
    number = p.text("motorNumber", required=True)
    if direction and direction not in ("cw", "ccw"):
        problems.add(ref.node.where, "turningDirection", f"must be 'cw' or 'ccw', got "
                     f"{direction!r}")
        p.ok = False
    try:
        n = int(number) if number else 0
    except ValueError:
        problems.add(ref.node.where, "motorNumber", f"must be an integer, got {number!r}")
        p.ok = False
        n = 0
    spec = MotorSpec(ref, link, joint, 1 if direction == "ccw" else -1, n)
    for tag, attr in (("motorConstant", "motor_constant"), ("momentConstant", "moment_constant"),
                      ("timeConstantUp", "time_constant_up"),
                      ("timeConstantDown", "time_constant_down"),
                      ("maxRotVelocity", "max_rot_velocity"),
                      ("rotorDragCoefficient", "rotor_drag_coefficient"),
                      ("rollingMomentCoefficient", "rolling_moment_coefficient"),
                      ("rotorVelocitySlowdownSim", "rotor_velocity_slowdown_sim"),
                      ("maxRelativeAirspeed", "max_relative_airspeed")):
        setattr(spec, attr, p.num(tag, getattr(spec, attr)))
    spec.reversible = p.text("reversible", "false").strip().lower() in ("true", "1")
    if not spec.max_rot_velocity > 0:
        problems.add(ref.node.where, "maxRotVelocity", f"must be > 0 rad/s, got "
                     f"{spec.max_rot_velocity!r}")
        p.ok = False
    if spec.motor_constant == 0:
        # negative is allowed: PX4's uuv_hippocampus pushes along -z with motorConstant -8.5
        problems.add(ref.node.where, "motorConstant", "must be non-zero")
        p.ok = False
    return spec if p.ok else None


@dataclass
class LiftDragSpec:
    """The LiftDrag plugin (liftdrag_plugin.cpp): cl = cla (alpha + a0) below alpha_stall,
    cd = |cda (alpha + a0)|, cm = cma (...), forces at cp (link frame), q = rho V^2 / 2 area;
    cl += control_joint_rad_to_cl * angle of control_joint_name."""

    ref: PluginRef
    link: str
    a0: float = 0.0
    cla: float = 1.0
    cda: float = 0.01
    cma: float = 0.0
    alpha_stall: float = 0.5 * math.pi
    cla_stall: float = 0.0
    cda_stall: float = 1.0
    cma_stall: float = 0.0
    cm_delta: float = 0.0
    area: float = 1.0
    air_density: float = 1.2041
    cp: np.ndarray = field(default_factory=lambda: np.zeros(3))
    forward: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    upward: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    control_joint: str = ""
    rad_to_cl: float = 4.0
    radial_symmetry: bool = False


def liftdrag(ref: PluginRef, problems: Collector) -> LiftDragSpec | None:
    p = _Params(ref, problems)
    spec = LiftDragSpec(ref, p.text("link_name", required=True))
    for tag in ("a0", "cla", "cda", "cma", "alpha_stall", "cla_stall", "cda_stall", "cma_stall",
                "cm_delta", "area", "air_density"):
        setattr(spec, tag, p.num(tag, getattr(spec, tag)))
    spec.cp = p.vec("cp", (0.0, 0.0, 0.0))
    spec.forward = p.vec("forward", (1.0, 0.0, 0.0))
    spec.upward = p.vec("upward", (0.0, 0.0, 1.0))
    spec.control_joint = p.text("control_joint_name").strip()
    spec.rad_to_cl = p.num("control_joint_rad_to_cl", 4.0)
    spec.radial_symmetry = p.text("radial_symmetry", "false").strip().lower() in ("true", "1")
    if not spec.area > 0:
        problems.add(ref.node.where, "area", f"must be > 0 m^2, got {spec.area!r}")
        p.ok = False
    for name in ("forward", "upward"):
        v = getattr(spec, name)
        if np.linalg.norm(v) < 1e-12:
            problems.add(ref.node.where, name, "must be a non-zero vector")
            p.ok = False
        else:
            setattr(spec, name, v / np.linalg.norm(v))
    if p.ok and abs(float(spec.forward @ spec.upward)) > 1e-6:
        problems.add(ref.node.where, "upward", f"forward {spec.forward.tolist()} and upward "
                     f"{spec.upward.tolist()} must be perpendicular")
        p.ok = False
    return spec if p.ok else None


@dataclass
class BuoyancySpec:
    """One `<buoyancy>` of the UUV plugin: compensation x the link's mass x g, up, at `origin`
    (the link frame), faded over +-height_scale_limit about the surface z = 0."""

    node: Node
    link: str
    origin: np.ndarray
    compensation: float = 0.0
    height_scale_limit: float = 0.1


@dataclass
class UUVSpec:
    """PX4's gazebo_uuv_plugin (gazebo_uuv_plugin.cpp): its base link, the added mass and
    damping (Fossen's diagonal terms) and the buoyancy elements."""

    ref: PluginRef
    link: str
    added_mass_linear: np.ndarray
    added_mass_angular: np.ndarray
    damping_linear: np.ndarray
    damping_angular: np.ndarray
    buoyancy: list[BuoyancySpec] = field(default_factory=list)


def uuv(ref: PluginRef, problems: Collector) -> UUVSpec | None:
    p = _Params(ref, problems)
    link = p.text("baseLinkName", required=True)
    spec = UUVSpec(ref, link, p.vec("addedMassLinear", (0.0, 0.0, 0.0)),
                   p.vec("addedMassAngular", (0.0, 0.0, 0.0)),
                   p.vec("dampingLinear", (0.0, 0.0, 0.0)),
                   p.vec("dampingAngular", (0.0, 0.0, 0.0)))
    for b in ref.node.findall("buoyancy"):
        name = (b.get("link_name") or "").strip()
        if not name:            # the plugin skips it with a warning: manta reports it
            problems.notes.append((b, "a <buoyancy> without <link_name>: the plugin skips it"))
            continue
        q = _Params(PluginRef(b, ref.scope), problems)
        h = abs(q.num("height_scale_limit", 0.1))
        spec.buoyancy.append(BuoyancySpec(b, name, q.vec("origin", (0.0, 0.0, 0.0)),
                                          q.num("compensation", 0.0), h or 0.1))
        p.ok = p.ok and q.ok
    return spec if p.ok else None


@dataclass
class ChannelSpec:
    """One `<channel>` of the mavlink interface: the joint's reference is
    (control + input_offset) * input_scaling + zero_position_armed (disarmed: ..._disarmed)."""

    node: Node
    name: str
    index: int
    offset: float
    scaling: float
    zero_armed: float
    zero_disarmed: float
    control_type: str
    joint: str
    pwm: tuple[float, float] | None = None     # ArduPilot: the pulse band mapped onto [0, 1]


def ardupilot_controls(ref: PluginRef, problems: Collector) -> list[ChannelSpec]:
    """ArduPilotPlugin's `<control channel="i">`: cmd = multiplier (raw + offset), raw the
    servo pulse mapped from [servo_min, servo_max] onto [0, 1] (ArduPilotPlugin.cc), the
    mavlink interface's form with zero_position_armed 0."""
    out: list[ChannelSpec] = []
    for k, c in enumerate(ref.node.findall("control") + ref.node.findall("rotor")):
        try:
            index = int(c.attrib.get("channel", c.attrib.get("id", k)))
            nums = [float(c.get(tag) or default) for tag, default in (
                ("multiplier", "1"), ("offset", "0"), ("servo_min", "1000"),
                ("servo_max", "2000"))]
        except ValueError:
            problems.add(c.where, "control", "channel, multiplier, offset, servo_min and "
                         "servo_max must be numbers")
            continue
        joint = (c.get("jointName") or "").strip()
        if not joint:
            problems.add(c.where, "control", f"ArduPilot channel {index} is missing its "
                         f"required <jointName>; add it")
            continue
        out.append(ChannelSpec(c, f"channel {index}", index, nums[1], nums[0], 0.0, 0.0,
                               (c.get("type") or "VELOCITY").strip().lower(), joint,
                               (nums[2], nums[3])))
    return out


def gimbal_joints(ref: PluginRef) -> list[str]:
    """The joints gazebo_gimbal_controller_plugin holds (joint_yaw, joint_roll, joint_pitch)."""
    return [v.strip() for v in (ref.node.get(t) for t in ("joint_yaw", "joint_roll",
                                                          "joint_pitch")) if v and v.strip()]


def joint_position(ref: PluginRef, problems: Collector) -> ChannelSpec | None:
    """gz's JointPositionController: its joint follows the position on its topic (PX4's gz
    bridge publishes servo_N there); a channel without an autopilot index (-1)."""
    p = _Params(ref, problems)
    joint = p.text("joint_name", required=True)
    if not p.ok:
        return None
    topic = p.text("sub_topic") or p.text("topic")
    return ChannelSpec(ref.node, topic or joint, -1, 0.0, 1.0, 0.0, 0.0, "position", joint)


def channels(ref: PluginRef, problems: Collector) -> list[ChannelSpec]:
    cc = ref.node.find("control_channels")
    out: list[ChannelSpec] = []
    if cc is None:
        return out
    for ch in cc.findall("channel"):
        def num(tag: str, default: float | None) -> float:
            v = ch.get(tag)
            if v is None:
                if default is None:
                    problems.add(ch.where, "channel", f"channel {ch.attrib.get('name', '')!r} is "
                                 f"missing its required <{tag}>; add it")
                    return math.nan
                return default
            try:
                return float(v)
            except ValueError:
                problems.add(ch.where, tag, f"must be a number, got {v!r}")
                return math.nan
        index = num("input_index", None)
        vals = [num("input_offset", None), num("input_scaling", None),
                num("zero_position_armed", None), num("zero_position_disarmed", None)]
        if any(math.isnan(v) for v in [index] + vals):
            continue
        out.append(ChannelSpec(ch, ch.attrib.get("name", ""), int(index), vals[0], vals[1],
                               vals[2], vals[3], ch.get("joint_control_type", "velocity") or
                               "velocity", (ch.get("joint_name") or "").strip()))
    return out


@dataclass
class SensorSpec:
    """A sensor, its link, its noise in manta's terms and what was left out (for the report)."""

    kind: str                      # imu, mag, gps, airspeed, baro, rangefinder
    link: str
    node: Node
    scope: str
    params: dict[str, float] = field(default_factory=dict)
    rate: float | None = None
    left_out: list[str] = field(default_factory=list)


def imu_plugin(ref: PluginRef, problems: Collector, *, dt: float) -> SensorSpec | None:
    """gazebo_imu_plugin: densities (per sqrt Hz) become per-tick sigmas at `dt` (as the plugin
    does at Gazebo's step: sigma_d = density / sqrt(dt)); random walks keep their density."""
    p = _Params(ref, problems)
    link = p.text("linkName", required=True)
    g_nd = p.num("gyroscopeNoiseDensity", 0.0008726646)
    g_rw = p.num("gyroscopeRandomWalk", 0.0)
    a_nd = p.num("accelerometerNoiseDensity", 0.00637)
    a_rw = p.num("accelerometerRandomWalk", 0.0)
    spec = SensorSpec("imu", link, ref.node, ref.scope, {
        "gyro_noise_sigma": g_nd / math.sqrt(dt), "accel_noise_sigma": a_nd / math.sqrt(dt),
        "gyro_bias_sigma": g_rw, "accel_bias_sigma": a_rw})
    for tag, default in (("gyroscopeBiasCorrelationTime", 1000.0),
                         ("accelerometerBiasCorrelationTime", 300.0)):
        spec.left_out.append(f"{tag} {p.num(tag, default):g} s (manta's bias is a pure random "
                             f"walk, no correlation time)")
    for tag in ("gyroscopeTurnOnBiasSigma", "accelerometerTurnOnBiasSigma"):
        if p.num(tag, 0.0) != 0.0:
            spec.left_out.append(f"{tag} {p.num(tag, 0.0):g} (no turn-on bias)")
    return spec if p.ok else None


def mag_plugin(ref: PluginRef, problems: Collector) -> SensorSpec | None:
    """gazebo_magnetometer_plugin: noiseDensity (gauss/sqrt Hz) at pubRate -> B_noise (T) per
    published sample: density * sqrt(rate) * 1e-4."""
    p = _Params(ref, problems)
    rate = p.num("pubRate", 100.0)
    nd = p.num("noiseDensity", 0.4e-3)
    spec = SensorSpec("mag", "", ref.node, ref.scope, {"B_noise_sigma": nd * math.sqrt(rate) * 1e-4},
                      rate=rate)
    spec.left_out.append(f"randomWalk {p.num('randomWalk', 6.4e-6):g} gauss sqrt(Hz), "
                         f"biasCorrelationTime {p.num('biasCorrelationTime', 600.0):g} s (no "
                         f"magnetometer bias)")
    return spec if p.ok else None


def gps_plugin(ref: PluginRef, problems: Collector, *, link: str = "") -> SensorSpec | None:
    """gazebo_gps_plugin: the white part of its position error (gpsXYNoiseDensity, m/sqrt Hz,
    at update_rate) -> PositionSensor position_noise; its random walk is left out."""
    p = _Params(ref, problems)
    rate = p.num("update_rate", 5.0)
    nd = p.num("gpsXYNoiseDensity", 2.0e-4)
    noise = p.text("gpsNoise", "true").strip().lower() in ("true", "1")
    spec = SensorSpec("gps", link, ref.node, ref.scope,
                      {"position_noise_sigma": nd * math.sqrt(rate) if noise else 0.0}, rate=rate)
    spec.left_out.append(f"gpsXYRandomWalk {p.num('gpsXYRandomWalk', 2.0):g}, gpsZRandomWalk "
                         f"{p.num('gpsZRandomWalk', 4.0):g} (m/s)/sqrt(Hz), gpsZNoiseDensity "
                         f"{p.num('gpsZNoiseDensity', 4.0e-4):g} and the velocity noises (one "
                         f"isotropic white position noise)")
    return spec if p.ok else None


def airspeed_plugin(ref: PluginRef, problems: Collector) -> SensorSpec | None:
    """gazebo_airspeed_plugin: DiffPressureStdev (hPa) -> pressure_noise (Pa)."""
    p = _Params(ref, problems)
    link = p.text("link_name") or p.text("linkName")
    return SensorSpec("airspeed", link, ref.node, ref.scope,
                      {"pressure_noise_sigma": 100.0 * p.num("DiffPressureStdev", 0.01)})


RAY_SENSORS = ("ray", "gpu_ray", "lidar", "gpu_lidar")


def ray_sensor(node: Node, link: str, problems: Collector, plugin: Node | None = None
               ) -> SensorSpec | None:
    """A single-beam `<sensor type="ray">` (gazebo-classic's lidar model, with
    libgazebo_lidar_plugin.so) or gz `lidar` / `gpu_lidar` -> a Rangefinder along the
    sensor's x axis: its `<range>` min / max (the span PX4's DISTANCE_SENSOR gets), its
    `<noise><stddev>`, its `update_rate`. None (reported by the caller) for a scanning lidar
    (more than one sample)."""
    kind = node.attrib.get("type", "")
    found = [n for n in (node.find(kind), node.find("ray"), node.find("lidar")) if n is not None]
    if not found:
        return None
    ray = found[0]
    samples = 1
    for axis in ("horizontal", "vertical"):
        for s in _descend(ray, ["scan", axis, "samples"]):
            try:
                samples *= int(float(s.text or "1"))
            except ValueError:
                problems.add(s.where, "samples", f"must be an integer, got {s.text!r}")
                return None
    if samples != 1:
        return None

    def num(parent: Node | None, tag: str, default: float) -> float:
        v = parent.get(tag) if parent is not None else None
        if v is None or v == "":
            return default
        try:
            return float(v)
        except ValueError:
            problems.add(parent.where, tag, f"must be a number, got {v!r}")  # type: ignore
            return default

    rng = ray.find("range")
    lo, hi = num(rng, "min", 0.06), num(rng, "max", 35.0)
    noise = ray.find("noise")
    sigma = num(noise, "stddev", 0.0) if noise is not None else 0.0
    rate_text = node.get("update_rate")
    spec = SensorSpec("rangefinder", link, node, "", {
        "min_distance": lo, "max_distance": hi, "distance_noise_sigma": sigma},
        rate=float(rate_text) if rate_text else None)
    if plugin is not None and (plugin.get("min_distance") or plugin.get("max_distance")):
        spec.left_out.append(f"the lidar plugin's min_distance {num(plugin, 'min_distance', 0.2):g}"
                             f" / max_distance {num(plugin, 'max_distance', 50.0):g} m (the "
                             f"span is the ray's <range>, as the plugin's DISTANCE_SENSOR "
                             f"min/max)")
    return spec


def gz_sensor(node: Node, link: str, scope: str) -> SensorSpec | None:
    """A gz `<sensor>` (imu, magnetometer, navsat, air_pressure) with its `<noise>` stddevs
    (per published sample, so the part's rate is the sensor's update_rate)."""
    kind = node.attrib.get("type", "")
    rate_text = node.get("update_rate")
    rate = float(rate_text) if rate_text else None

    def stddev(path: list[str]) -> float:
        out = 0.0
        for axis_node in _descend(node, path):
            noise = axis_node.find("noise")
            if noise is not None and noise.get("stddev"):
                out = max(out, float(noise.get("stddev") or 0.0))
        return out

    if kind == "imu":
        return SensorSpec("imu", link, node, scope, {
            "gyro_noise_sigma": stddev(["imu", "angular_velocity", "*"]),
            "accel_noise_sigma": stddev(["imu", "linear_acceleration", "*"])}, rate=rate)
    if kind == "magnetometer":
        return SensorSpec("mag", link, node, scope,
                          {"B_noise_sigma": stddev(["magnetometer", "*"])}, rate=rate)
    if kind in ("navsat", "gps"):
        return SensorSpec("gps", link, node, scope, {"position_noise_sigma": stddev(
            ["navsat", "position_sensing", "horizontal"]) or stddev(
            ["gps", "position_sensing", "horizontal"])}, rate=rate)
    if kind == "air_pressure":
        return SensorSpec("baro", link, node, scope, {}, rate=rate)
    return None


def _descend(node: Node, path: list[str]) -> list[Node]:
    nodes = [node]
    for tag in path:
        nodes = [c for n in nodes for c in n.children if tag == "*" or c.tag == tag]
    return nodes
