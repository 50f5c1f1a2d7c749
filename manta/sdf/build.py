"""A ModelTree and its plugins as a manta World: one craft, its parts, its actuator map.

The craft's body frame is the root link's (the link no joint moves: `base_link`), FLU as
Gazebo's. Links joined by fixed joints (and revolute joints locked by `lower == upper`), and the
rotor links whose spin the motor model models, roll up into the body (`rigid.combine`). A
revolute joint a `<control_channels>` channel drives by position is a Servo carrying its link's
mass and the lift its LiftDrag plugins give it; any other revolute, continuous or prismatic
joint is a passive manta joint carrying its subtree (`mapping.Placer` places the parts).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import Collector
from .mapping import (EARTH_FIELD_ENU, GRAVITY, GROUND_CLEARANCE, PASSIVE_MIN_MASS,
                      POSITION_TYPES, Actuator, Placer, part_name)
from .plugins import (ChannelSpec, LiftDragSpec, MotorSpec, SensorSpec, airspeed_plugin,
                      ardupilot_controls, channels, gimbal_joints, gps_plugin, gz_sensor,
                      imu_plugin, joint_position, liftdrag, mag_plugin, motor, plugin_kind,
                      RAY_SENSORS, UUVSpec, ray_sensor, uuv)
from .poses import Pose, matrix_quat, parse_pose
from .report import Report
from .rigid import RigidBody
from .tree import Joint, Link, ModelTree

__all__ = ["build", "SdfModel", "Actuator", "part_name", "GRAVITY", "GROUND_CLEARANCE",
           "EARTH_FIELD_ENU"]

@dataclass
class SdfModel:
    """What `load_sdf` built: the world, the craft, its body, actuator map and report."""

    world: Any
    craft: Any
    tree: ModelTree
    body: RigidBody
    actuators: list[Actuator] = field(default_factory=list)
    report: Report = field(default_factory=Report)
    motors: dict[str, MotorSpec] = field(default_factory=dict)     # part name -> spec
    servo_inputs: dict[str, str] = field(default_factory=dict)     # gz topic -> input
    dt: float = 0.004

    def actuator_map(self) -> dict[str, dict[str, Any]]:
        """`{"<index>": {input, min, max, scale, offset}}`: the bridge's `[actuators]` table."""
        return {str(a.index): a.entry() for a in sorted(self.actuators, key=lambda a: a.index)}

    def actuator_toml(self) -> str:
        lines = [f'craft = "{self.craft.name}"', "", "[actuators]"]
        for k, e in self.actuator_map().items():
            rest = ", ".join(f"{f} = {e[f]!r}" for f in ("min", "max", "scale", "offset",
                                                           "pwm_min", "pwm_max", "no_pulse")
                             if f in e)
            lines.append(f'{k} = {{ input = "{e["input"]}", {rest} }}')
        return "\n".join(lines) + "\n"

    def flight_map_toml(self) -> str:
        """`actuator_toml`, and with several IMUs the body's named first (`imu = ...`: one on
        the body, not on a joint, as a gimbal's): the map `manta sitl MODEL.sdf` and a
        scenario fly an SDF vehicle by without `--map`."""
        from ..parts import IMU
        text = self.actuator_toml()
        imus = [p.name for p in self.craft.parts() if isinstance(p, IMU)]
        if len(imus) > 1:
            on_body = [c.name for c in self.craft.root.children if isinstance(c, IMU)]
            imus = on_body + [n for n in imus if n not in on_body]
            head = f'craft = "{self.craft.name}"\n'
            text = text.replace(head, head + f'imu = "{self.craft.name}.{imus[0]}"\n', 1)
        return text


class _Builder:
    def __init__(self, tree: ModelTree, *, dt: float, report: Report, problems: Collector
                 ) -> None:
        self.tree, self.dt, self.report, self.problems = tree, dt, report, problems
        self.names: set[str] = set()
        self.motors: list[MotorSpec] = []
        self.lifts: list[LiftDragSpec] = []
        self.channels: list[tuple[ChannelSpec, str]] = []
        self.sensors: list[SensorSpec] = []
        self.servo_joints: set[str] = set()
        #: position-driven joints of links that carry contacts and no lift or rotor (the
        #: typhoon's landing gear): joined rigidly at their zero angle (`_gear`)
        self.gear_joints: set[str] = set()
        #: joints a gimbal controller plugin holds: joined rigidly at their zero angle
        self.held_joints: set[str] = set()
        #: joints a channel spins by velocity with no motor model: propellers whose thrust
        #: comes from LiftDrag on their blades (ardupilot_gazebo's iris and zephyr)
        self.spun_joints: set[str] = set()
        self.actuators: list[Actuator] = []
        self.thrusters: dict[str, Any] = {}          # motor joint -> Thruster
        self.servos: dict[str, tuple[Any, float]] = {}   # joint -> (Servo, sign)
        self.motor_parts: dict[str, MotorSpec] = {}
        self.servo_inputs: dict[str, str] = {}        # gz topic -> the Servo's input
        self.uuvs: list[UUVSpec] = []
        #: ArduPilotPlugin: manta's body axes (FLU) in the root link's frame
        self.airplane_R: np.ndarray | None = None

    # -- plugins ------------------------------------------------------------------------
    def read_plugins(self) -> None:
        for ref in self.tree.plugins:
            kind = plugin_kind(ref.filename)
            if kind == "motor":
                m = motor(ref, self.problems)
                if m is not None:
                    self.motors.append(m)
            elif kind == "liftdrag":
                spec = liftdrag(ref, self.problems)
                if spec is not None:
                    self.lifts.append(spec)
            elif kind == "mavlink":
                self.channels += [(c, ref.scope) for c in channels(ref, self.problems)]
                self.report.approximate(ref.node, "the MAVLink link itself is manta sitl's (its "
                                        "ports, lockstep and HIL settings are not read); its "
                                        "<control_channels> are the actuator map")
            elif kind == "ardupilot":
                self.channels += [(c, ref.scope) for c in ardupilot_controls(ref, self.problems)]
                self.airplane_R = self._airplane_axes(ref)
                self.report.approximate(ref.node, "the ArduPilot link itself is manta sitl's "
                                        "(its ports and lockstep settings are not read); its "
                                        "<control> channels are the actuator map")
            elif kind == "joint_position":
                ch = joint_position(ref, self.problems)
                if ch is not None:
                    self.channels.append((ch, ref.scope))
            elif kind == "imu":
                self._sensor(imu_plugin(ref, self.problems, dt=self.dt))
            elif kind == "mag":
                self._sensor(mag_plugin(ref, self.problems))
            elif kind == "gps":
                self._sensor(gps_plugin(ref, self.problems))
            elif kind == "airspeed":
                self._sensor(airspeed_plugin(ref, self.problems))
            elif kind == "baro":
                self.report.skip(ref.node, "barometer: manta has no barometer part; the SITL "
                                 "bridge computes the pressure (ISA at the truth altitude)")
            elif kind == "uuv":
                spec_u = uuv(ref, self.problems)
                if spec_u is not None:
                    self.uuvs.append(spec_u)
            elif kind == "gimbal":
                for name in gimbal_joints(ref):
                    j = self.joint_named(name, ref.scope)
                    if j is not None:
                        self.held_joints.add(j.name)
                self.report.approximate(ref.node, f"the gimbal controller holds its joints "
                                        f"{sorted(self.held_joints)} at their commanded angles: "
                                        f"they are joined rigidly at their zero angle (the "
                                        f"camera looks ahead; its stabilisation is not modelled)")
            elif kind == "passive":
                self.report.skip(ref.node, f"{ref.filename} only publishes or draws",
                                 visual=True)
            else:
                self.report.skip(ref.node, f"plugin {ref.filename!r} ({ref.name!r}) is not "
                                 f"modelled")
        for link in self.tree.links.values():
            for s in link.sensors:
                self._link_sensor(link, s)
        for node, why in self.problems.notes:
            self.report.skip(node, why)  # type: ignore[arg-type]
        motor_joints = {self.scoped_joint(m) for m in self.motors}
        for ch, scope in self.channels:
            j = self.joint_named(ch.joint, scope) if ch.joint else None
            if j is None or j.type not in ("revolute", "continuous") or j.name in self.held_joints:
                continue
            if ch.control_type in POSITION_TYPES:
                self.servo_joints.add(j.name)
            elif ch.control_type == "velocity" and j.name not in motor_joints:
                self.spun_joints.add(j.name)
        self._gear()

    def joint_named(self, name: str, scope: str) -> Joint | None:
        """The joint a plugin names, also as `<model>::<joint>` (PX4's typhoon_h480 names its
        gimbal joints so)."""
        j = self.tree.find_joint(name, scope)
        prefix = self.tree.name + "::"
        if j is None and name.startswith(prefix):
            j = self.tree.find_joint(name[len(prefix):], scope)
        return j

    def _gear(self) -> None:
        """Servo joints whose links touch the ground and carry no lift and no rotor: landing
        gear. Held by a joint loop they would carry the vehicle's weight through a servo (a
        stiff loop for the explicit tick); Gazebo starts them, and PX4 lands them, at the zero
        angle (gear down), so they are joined rigidly there and their collisions are feet."""
        lifted = {l.link for l in self.lifts} | {m.link for m in self.motors}
        below: dict[str, list[str]] = {}
        for j in self.tree.joints.values():
            below.setdefault(j.parent, []).append(j.child)
        for name in sorted(self.servo_joints):
            j = self.tree.joints[name]
            links, stack = [], [j.child]
            while stack:
                link = stack.pop()
                links.append(self.tree.links[link])
                stack += below.get(link, [])
            names = {l.name for l in links} | {l.name.split("::")[-1] for l in links}
            if any(l.collisions for l in links) and not names & lifted:
                self.servo_joints.discard(name)
                self.gear_joints.add(name)

    def _airplane_axes(self, ref: Any) -> np.ndarray:
        """The body axes ArduPilot flies by (`ardupilot.airplane_axes`), reported."""
        from .ardupilot import airplane_axes
        axes = ref.node.find("modelXYZToAirplaneXForwardZDown")
        R = airplane_axes(axes)
        if axes is not None and not np.allclose(R, np.eye(3), atol=1e-9):
            self.report.approximate(axes, f"ArduPilot's body frame (forward-right-down) is this "
                                    f"pose on the model: manta's body axes (forward-left-up) "
                                    f"are the root link's turned by it, forward = "
                                    f"{np.round(R[:, 0], 6).tolist()}, up = "
                                    f"{np.round(R[:, 2], 6).tolist()} in the model")
        imu = ref.node.get("imuName") or ""
        if imu and self.tree.links:
            link = self.tree.find_link(imu.rsplit("::", 1)[0], ref.scope)
            root = next(iter(self.tree.links.values()))
            if link is not None and not np.allclose(link.pose.R, root.pose.R, atol=1e-9):
                self.report.skip(ref.node.find("imuName"), f"the IMU link {link.name!r} is "
                                 f"turned relative to {root.name!r}: the body axes follow the "
                                 f"root link")
        return R

    def mesh_boxes(self) -> None:
        """ArduPilot's models: a link whose collision is a mesh rests on the box of its own
        inertia (`ardupilot.mesh_boxes`; the Zephyr's wing), in place of the mesh."""
        from .ardupilot import mesh_boxes
        replaced = set()
        for link, node, box in mesh_boxes(self.tree, list(self.tree.links.values())):
            link.collisions.append(box)
            replaced.add(id(node.find("geometry").find("mesh")))
            self.report.approximate(node, f"a mesh collision: {link.name!r} rests on the box of "
                                    f"its inertia, {' x '.join(f'{x:.3g}' for x in box.size)} m "
                                    f"at its centre of mass (the mesh is not read)")
        self.tree.skipped = [s for s in self.tree.skipped if id(s.node) not in replaced]

    def _sensor(self, spec: SensorSpec | None) -> None:
        if spec is not None:
            self.sensors.append(spec)

    def _link_sensor(self, link: Link, node: Any) -> None:
        plugins = node.findall("plugin")
        handled = False
        for pl in plugins:
            from .tree import PluginRef
            ref = PluginRef(pl, "")
            kind = plugin_kind(ref.filename)
            if kind == "gps":
                spec = gps_plugin(ref, self.problems, link=link.name)
                if spec is not None and node.get("update_rate") and not pl.get("update_rate"):
                    spec.rate = float(node.get("update_rate") or 5.0)
                self._sensor(spec)
                handled = True
            elif kind == "airspeed":
                spec = airspeed_plugin(ref, self.problems)
                if spec is not None:
                    spec.link = link.name
                self._sensor(spec)
                handled = True
            elif kind == "lidar" and node.attrib.get("type") in RAY_SENSORS:
                spec = ray_sensor(node, link.name, self.problems, pl)
                if spec is None:
                    self.report.skip(node, "a scanning lidar (more than one beam) is not "
                                     "modelled: a Rangefinder has one beam")
                self._sensor(spec)
                handled = True
            else:
                self.report.skip(pl, f"sensor plugin {ref.filename!r} is not modelled")
        if handled:
            return
        spec = gz_sensor(node, link.name, "")
        if spec is None and node.attrib.get("type") in RAY_SENSORS:
            spec = ray_sensor(node, link.name, self.problems)
        if spec is None:
            self.report.skip(node, f"a {node.attrib.get('type', '?')} sensor is not modelled")
        elif spec.kind == "baro":
            self.report.skip(node, "barometer: manta has no barometer part; the SITL bridge "
                             "computes the pressure (ISA at the truth altitude)")
        else:
            self._sensor(spec)

    # -- the link graph -----------------------------------------------------------------
    def clusters(self) -> tuple[Link, dict[str, list[Joint]], dict[str, str]]:
        """(root link, articulated joints by parent link, link -> the link whose body it is
        part of)."""
        tree = self.tree
        children = {j.child for j in tree.joints.values() if j.parent != "world"}
        for j in tree.joints.values():
            if j.parent == "world":
                self.report.skip(j.node, "a joint to the world is not modelled: the vehicle "
                                 "flies free")
        roots = [l for n, l in tree.links.items() if n not in children]
        if not roots:
            raise ValueError("no root link")
        root = next((l for l in roots if l.name.split("::")[-1] == "base_link"), None) or max(
            roots, key=lambda l: l.inertial.mass if l.inertial else 0.0)
        for other in roots:
            if other is not root:
                self.report.skip(other.node, f"link {other.name!r} is joined to nothing: it is "
                                 f"joined rigidly to {root.name!r}")
        rotor_joints = {self.scoped_joint(m) for m in self.motors}
        owner: dict[str, str] = {root.name: root.name}
        articulated: dict[str, list[Joint]] = {}
        by_parent: dict[str, list[Joint]] = {}
        for j in tree.joints.values():
            if j.parent != "world":
                by_parent.setdefault(j.parent, []).append(j)
        for other in roots:
            owner[other.name] = root.name
        stack = [l.name for l in roots]
        while stack:
            parent = stack.pop()
            for j in by_parent.get(parent, []):
                if j.child in owner:
                    continue
                if self._articulated(j, rotor_joints):
                    articulated.setdefault(owner[parent], []).append(j)
                    owner[j.child] = j.child
                else:
                    owner[j.child] = owner[parent]
                stack.append(j.child)
        return root, articulated, owner

    def scoped_joint(self, m: MotorSpec) -> str:
        j = self.tree.find_joint(m.joint, m.ref.scope)
        return j.name if j is not None else m.ref.scope + m.joint

    def _articulated(self, j: Joint, rotor_joints: set[str]) -> bool:
        if j.type == "fixed" or j.name in rotor_joints:
            return False
        if j.name in self.gear_joints:
            self.report.approximate(j.node, f"{j.name!r} is driven by a position channel and "
                                    f"its links touch the ground with no lift or rotor on them "
                                    f"(landing gear): joined rigidly at its zero angle (gear "
                                    f"down, where Gazebo starts it); its collisions are feet, "
                                    f"and retracting it is not modelled")
            return False
        if j.name in self.held_joints:
            return False
        if j.name in self.spun_joints:
            # a propeller whose thrust is LiftDrag on its blades: its link is joined rigidly,
            # the blades become its Thruster (Placer.blade_thruster; the channel's report says
            # when they cannot)
            self.report.approximate(j.node, f"{j.name!r} is spun by a velocity channel with no "
                                    f"motor model: its link is joined rigidly and the LiftDrag "
                                    f"of its blades is its thrust")
            return False
        if j.type not in ("revolute", "continuous", "prismatic"):
            return False
        if j.type != "continuous" and j.lower == j.upper:
            return False                      # locked (PX4's imu joints: limits 0 .. 0)
        if j.name in self.servo_joints:
            return True
        child = self.tree.links[j.child]
        mass = child.inertial.mass if child.inertial else 0.0
        if mass < PASSIVE_MIN_MASS:
            self.report.skip(j.node, f"passive {j.type} joint {j.name!r} carries {mass:g} kg "
                             f"(< {PASSIVE_MIN_MASS} kg, too light for the explicit tick): joined "
                             f"rigidly")
            return False
        return True


def build(tree: ModelTree, *, dt: float, report: Report, problems: Collector,
          noise: bool = True) -> SdfModel:
    """The World of `tree` (problems collected; the caller raises them)."""
    from ..craft import Craft
    from ..fields import CollisionField, DensityField, GravityField, MagneticField, Plane
    from ..world import World

    b = _Builder(tree, dt=dt, report=report, problems=problems)
    b.read_plugins()
    if b.airplane_R is not None:
        b.mesh_boxes()
    for s in tree.skipped:
        report.skip(s.node, s.why, visual=s.node.tag == "visual")
    if problems.problems:
        return None  # type: ignore[return-value]
    root, articulated, owner = b.clusters()
    body_pose = root.pose if b.airplane_R is None else root.pose @ Pose(b.airplane_R)
    root_inv = body_pose.inverse()
    craft_pose = tree.pose @ body_pose
    craft = Craft(part_name(tree.name, set()), position=tuple(craft_pose.p),
                  attitude=matrix_quat(craft_pose.R))
    ctx = Placer(b, craft, root_inv, owner, articulated)
    ctx.up_R = craft_pose.R
    ctx.noise = noise
    body = ctx.cluster(root.name, craft.root, np.zeros(3))
    ctx.sensors()
    for spec_u in b.uuvs:
        ctx.uuv(spec_u)
    ctx.actuators()
    if problems.problems:
        return None  # type: ignore[return-value]
    world = World()
    world.add(GravityField(g=(0.0, 0.0, -GRAVITY)))
    rho = sorted({round(l.air_density, 6) for l in b.lifts}) or [1.225]
    if len(rho) > 1:
        report.approximate(b.lifts[0].ref.node, f"the LiftDrag plugins give air densities {rho}: "
                           f"the world has one, {rho[0]} kg/m^3")
    world.add(DensityField(rho=rho[0]))
    world.add(MagneticField(B=EARTH_FIELD_ENU))
    if ctx.lowest is not None:
        ground = craft_pose.p[2] + ctx.lowest - GROUND_CLEARANCE
        world.add(CollisionField(planes=[Plane(point=(0.0, 0.0, float(ground)),
                                               normal=(0.0, 0.0, 1.0))]))
    world.add(craft)
    model = SdfModel(world, craft, tree, body, b.actuators, report, b.motor_parts,
                     b.servo_inputs, dt)
    return model

