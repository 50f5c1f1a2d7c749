"""The parts of one SDF craft, placed in its body frame: masses, colliders, thrusters, lift
panels, servos and passive joints, sensors, and the actuator map (`Placer`, driven by
`build`); the constants of the mapping and `part_name`."""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from .plugins import ChannelSpec, LiftDragSpec, MotorSpec, UUVSpec
from .poses import Pose, parse_pose
from .rigid import RigidBody, as_masses, combine, largest_product
from .tree import Joint, Link

GRAVITY = 9.8066                 # m/s^2, PX4's Gazebo worlds (empty.world <gravity>)
EARTH_FIELD_ENU = (0.008e-4, 0.215e-4, -0.427e-4)   # T, PX4's default home (as the examples)
GROUND_CLEARANCE = 0.02          # m: the ground plane this far below the lowest collider
#: a Servo's loop, as examples/px4_plane.py (Gazebo's joint PID has no manta counterpart)
SERVO = dict(bandwidth=8.0, rate_limit=math.radians(60) / 0.1, stiffness=2.0, damping=0.02,
             stall_torque=1.0)
SURFACE_MASS, SURFACE_MOI = 0.005, 1e-4      # kg, kg m^2: the least a Servo's surface carries
PASSIVE_MIN_MASS = 1e-3                      # kg: lighter passive joints are joined rigidly
DEFAULT_TRAVEL = math.radians(30.0)          # rad, a servo joint without limits
UNLIMITED = 1e15                             # a joint limit this large means none (PX4: 1e16)
#: joint_control_type values that set a joint's angle (manta: a Servo)
POSITION_TYPES = ("position", "position_kinematic", "position_gztopic")
#: the LiftDrag coefficients a propeller's blades must share to be a BladeThruster
BLADE_KEYS = ("a0", "cla", "cda", "alpha_stall", "cla_stall", "cda_stall")


@dataclass
class Actuator:
    """One autopilot output: input `input` = offset + scale * u, u clamped to [min, max]
    (the bridge's `[actuators]` entry; `manta sitl --map`)."""

    index: int
    input: str
    min: float
    max: float
    scale: float
    offset: float
    where: str
    source: str
    pwm: tuple[float, float] | None = None

    def entry(self) -> dict[str, Any]:
        if self.pwm is not None:
            # ArduPilot's pulse: the input is linear in it, offset + scale * u over u in
            # [min, max] is the band [offset + scale min, offset + scale max] (reversed where
            # the scale is negative) over pwm_min..pwm_max; no pulse (0 us) sets the
            # command to 0, as ArduPilotPlugin does
            return {"input": self.input, "min": self.offset + self.scale * self.min,
                    "max": self.offset + self.scale * self.max, "pwm_min": self.pwm[0],
                    "pwm_max": self.pwm[1], "no_pulse": 0.0}
        return {"input": self.input, "min": self.min, "max": self.max, "scale": self.scale,
                "offset": self.offset}


def _coefficients(spec: LiftDragSpec, alpha: float) -> tuple[float, float]:
    """(cl, cd) of a LiftDrag plugin at angle of attack alpha (liftdrag_plugin.cpp: linear in
    alpha up to alpha_stall, the stall slopes beyond; cd is |cd|)."""
    stall = spec.alpha_stall
    if alpha > stall:
        cl = spec.cla * stall + spec.cla_stall * (alpha - stall)
        cd = spec.cda * stall + spec.cda_stall * (alpha - stall)
    elif alpha < -stall:
        cl = -spec.cla * stall + spec.cla_stall * (alpha + stall)
        cd = -spec.cda * stall + spec.cda_stall * (alpha + stall)
    else:
        cl, cd = spec.cla * alpha, spec.cda * alpha
    return cl, abs(cd)


def part_name(name: str, taken: set[str]) -> str:
    """An identifier from an SDF name (`/imu_link` -> `imu_link`, `gps0::link` -> `gps0_link`),
    unique in `taken`."""
    s = re.sub(r"[^A-Za-z0-9_]", "_", name).strip("_") or "part"
    s = re.sub(r"_+", "_", s)
    if s[0].isdigit():
        s = "_" + s
    base, k = s, 2
    while s in taken:
        s, k = f"{base}_{k}", k + 1
    taken.add(s)
    return s


class Placer:
    """Parts of one craft, placed in the body frame; `cluster` recurses through joints."""

    def __init__(self, b: Any, craft: Any, root_inv: Pose, owner: dict[str, str],
                 articulated: dict[str, list[Joint]]) -> None:
        self.b, self.craft, self.root_inv = b, craft, root_inv
        self.owner, self.articulated = owner, articulated
        self.lowest: float | None = None
        self.up_R = np.eye(3)             # body -> world at the start (set by `build`)
        self.noise = True                 # False: every sensor's sigma is 0
        self.mounts: dict[str, tuple[Any, np.ndarray]] = {}   # cluster link -> (parent, origin)
        self.servo_origin: dict[str, tuple[float, ...]] = {}

    def pose(self, p: Pose) -> Pose:
        return self.root_inv @ p

    def cluster(self, head: str, parent: Any, origin: np.ndarray) -> RigidBody:
        """The parts of the links `owner` maps to `head`, on `parent` (whose frame origin is
        `origin`, body frame); returns their rigid body."""
        from ..parts import Mass
        b = self.b
        self.mounts[head] = (parent, origin)
        links = [l for n, l in b.tree.links.items() if self.owner.get(n) == head]
        bodies = []
        for link in links:
            if link.inertial is not None:
                R = self.root_inv.R
                bodies.append((link.inertial.mass, self.root_inv.apply(link.inertial.com),
                               R @ link.inertial.inertia @ R.T))
        self.colliders(links, parent, origin)
        if not bodies:
            where = links[0].node if links else None
            if where is not None:
                b.problems.add(where.where, "link", f"the links {[l.name for l in links]} carry "
                               f"no <inertial>: give the body its mass")
            return RigidBody(0.0, np.zeros(3), np.zeros((3, 3)))
        body = combine(bodies)
        prefix = "body" if head == next(iter(self.mounts)) else part_name(head + "_mass", set())
        masses = as_masses(body)
        if len(masses) == 1 and largest_product(body.inertia) > 0:
            b.report.approximate(links[0].node, f"products of inertia of "
                                 f"{[l.name for l in links]} dropped: the largest is "
                                 f"{largest_product(body.inertia):.2g} of the largest moment")
        for k, (mass, p, moi) in enumerate(masses):
            name = prefix if k == 0 else f"{prefix}_inertia_{(k + 1) // 2}{'ab'[(k + 1) % 2]}"
            parent.add(Mass(part_name(name, b.names), mass=mass, moi=moi,
                            transform=tuple(float(x) for x in p - origin)))
        for m in b.motors:
            rotor = self.plugin_link(m.ref, m.link, "linkName")
            if rotor is not None and self.owner.get(rotor.name) == head:
                self.thruster(m, rotor, parent, origin)
        for j in self.articulated.get(head, []):
            self.joint(j, parent, origin)
        blades: dict[str, list[tuple[LiftDragSpec, Link]]] = {}
        for spec in b.lifts:
            wing = self.plugin_link(spec.ref, spec.link, "link_name")
            if wing is not None and self.owner.get(wing.name) == head:
                spun = [j for j in b.tree.joints.values() if j.child == wing.name and
                        j.name in b.spun_joints]
                if spun:
                    blades.setdefault(spun[0].name, []).append((spec, wing))
                    continue
                self.lift(spec, wing, parent, origin)
        for joint, specs in blades.items():
            self.blade_thruster(b.tree.joints[joint], specs, parent, origin)
        return body

    def plugin_link(self, ref: Any, name: str, tag: str) -> Link | None:
        """The link a plugin names (in its scope), or None with a problem naming the plugin."""
        link = self.b.tree.find_link(name, ref.scope)
        if link is None:
            self.b.problems.add(ref.node.where, tag, f"{ref.filename} {ref.name!r}: no link "
                                f"{name!r} (links: {sorted(self.b.tree.links)})")
        return link

    # -- parts ----------------------------------------------------------------------------
    def colliders(self, links: list[Link], parent: Any, origin: np.ndarray) -> None:
        """Colliders at the contact points of the links' box, cylinder and sphere collisions
        that lie on their convex hull: a plane touches a rigid body at a hull vertex first,
        so the points inside it never carry a contact with the ground."""
        from ..parts import Collider
        points: list[tuple[str, np.ndarray]] = []
        for link in links:
            for c in link.collisions:
                pose = self.pose(c.pose)
                for q in _contact_points(c.shape, c.size):
                    points.append((c.name or link.name, pose.apply(q)))
        if not points:
            return
        keep = _hull(np.array([p for _, p in points]))
        if len(keep) < len(points):
            self.b.report.approximate(links[0].node, f"{len(points)} contact points of the "
                                      f"collisions of {[l.name for l in links if l.collisions]}"
                                      f": the {len(keep)} on their convex hull are Colliders")
        for k in keep:
            name, p = points[k]
            parent.add(Collider(part_name(f"{name}_{k}", self.b.names),
                                transform=tuple(float(x) for x in p - origin)))
            z = float((self.up_R @ p)[2])         # the height of the point above the origin
            self.lowest = z if self.lowest is None else min(self.lowest, z)

    def thruster(self, m: MotorSpec, link: Link, parent: Any, origin: np.ndarray) -> None:
        from ..parts import Thruster
        b = self.b
        pose = self.pose(link.pose)
        at = self.root_inv.apply(link.inertial.com) if link.inertial else pose.p
        z = pose.R[:, 2]
        F = m.max_thrust
        name = part_name(link.name, b.names)
        t = parent.add(Thruster(name, transform=tuple(float(x) for x in at - origin),
                                force_quadratic=tuple(float(x) for x in F * z),
                                torque_quadratic=tuple(float(x) for x in
                                                       -m.direction * m.moment_constant * F * z),
                                spin_up_time=m.time_constant_up,
                                spin_down_time=m.time_constant_down,
                                zero_thrust_speed=m.max_relative_airspeed,
                                rotor_drag=m.rotor_drag_coefficient * m.max_rot_velocity,
                                rolling_moment=m.rolling_moment_coefficient * m.max_rot_velocity))
        b.thrusters[self.b.scoped_joint(m)] = t
        b.motor_parts[name] = m
        b.report.approximate(m.ref.node, f"{name}: throttle = rotor speed / maxRotVelocity "
                             f"({m.max_rot_velocity:g} rad/s), thrust {F:.4g} N * throttle^2; "
                             f"rotorDragCoefficient {m.rotor_drag_coefficient:g} and "
                             f"rollingMomentCoefficient {m.rolling_moment_coefficient:g} as the "
                             f"Thruster's rotor_drag {t.rotor_drag:.4g} N s/m and rolling_moment "
                             f"{t.rolling_moment:.4g} N s at full speed (x maxRotVelocity); "
                             f"rotorVelocitySlowdownSim only slows Gazebo's joint")
        if m.reversible:
            b.report.skip(m.ref.node, "a reversible motor: manta's thrust is quadratic in "
                          "throttle, so reverse thrust is not modelled")

    def blade_thruster(self, j: Joint, blades: list[tuple[LiftDragSpec, Link]], parent: Any,
                       origin: np.ndarray) -> None:
        """A propeller spun by a velocity channel (ArduPilotPlugin's VELOCITY control) whose
        thrust is LiftDrag on its blades (ardupilot_gazebo's iris and zephyr), as one Thruster.
        In still air a blade element at radius r moves at w r along its `forward`, so its angle
        of attack is a0 and the plugin's forces are, per blade, lift rho (w r)^2 / 2 area cl(a0)
        along `upward` and drag rho (w r)^2 / 2 area cd(a0) against the motion: at the channel's
        top speed w_max that is the Thruster's full-throttle force, and the drag times r its
        reaction torque (throttle = w / w_max, both quadratic in it in still air). Blades of one
        shape at one radius make a `BladeThruster`, whose inflow along the axis turns their
        angle of attack as the plugin's does (a climb or forward flight lowers the thrust)."""
        from ..parts import Thruster
        b = self.b
        ch = next((c for c, scope in b.channels if c.control_type == "velocity" and
                   (f := b.tree.find_joint(c.joint, scope)) is not None and f.name == j.name),
                  None)
        if ch is None or ch.scaling == 0.0:
            b.report.skip(j.node, f"{j.name!r}: no velocity channel with a multiplier spins it")
            return
        w_max, spin = abs(ch.scaling), math.copysign(1.0, ch.scaling)
        joint = self.pose(j.pose)
        axis = self.root_inv.R @ j.axis
        axis = axis / np.linalg.norm(axis)
        force, torque, lifts, shapes = 0.0, 0.0, [], set()
        for spec, link in blades:
            pose = self.pose(link.pose)
            arm = pose.apply(spec.cp) - joint.p
            arm = arm - (arm @ axis) * axis
            r = float(np.linalg.norm(arm))
            forward, upward = pose.R @ spec.forward, pose.R @ spec.upward
            moving = np.cross(spin * axis, arm / r) if r > 0 else np.zeros(3)
            if r == 0.0 or float(moving @ forward) < 0.99 * np.linalg.norm(forward):
                b.report.skip(spec.ref.node, f"LiftDrag on a blade of {j.name!r} whose cp does "
                              f"not move along its forward as the channel spins it: not "
                              f"modelled")
                continue
            cl, cd = _coefficients(spec, spec.a0)
            q = 0.5 * spec.air_density * (w_max * r) ** 2 * spec.area
            force += q * cl
            torque += q * cd * r
            lifts.append(upward / np.linalg.norm(upward))
            shapes.add((round(r, 9),) + tuple(round(getattr(spec, k), 12) for k in BLADE_KEYS))
        if not lifts:
            return
        up = np.mean(lifts, axis=0)
        up = up / np.linalg.norm(up)
        rotor = b.tree.links[j.child]
        at = self.root_inv.apply(rotor.inertial.com) if rotor.inertial else joint.p
        name = part_name(j.child, b.names)
        common = dict(transform=tuple(float(x) for x in at - origin),
                      force_quadratic=tuple(float(x) for x in force * up),
                      torque_quadratic=tuple(float(x) for x in -spin * torque * axis))
        inflow = len(shapes) == 1 and force > 0 and torque > 0
        if inflow:
            from .ardupilot import BladeThruster, blade_fractions
            (r, *coefficients), = shapes
            c = dict(zip(BLADE_KEYS, coefficients))
            t = parent.add(BladeThruster(name, tip_speed=w_max * r, coefficients=c, **common))
            figures = ", ".join(f"{f * force:.3g} N at {V:g} m/s" for V in (5.0, 15.0) for f in
                                [blade_fractions(c, w_max * r, 1.0, V)[0]])
            how = (f"the blades' angle of attack a0 - atan(V / U) with the inflow V along the "
                   f"axis (U = throttle x {w_max * r:.4g} m/s at their cp, r = {r:.4g} m), as "
                   f"the plugin's: at full throttle {figures}; the blades' edgewise flow in "
                   f"forward flight is not modelled")
        else:
            t = parent.add(Thruster(name, **common))
            how = ("the blades' angle of attack in still air (a0; the blades differ in shape or "
                   "radius, so inflow (climb, forward flight) does not change it)")
        b.thrusters[j.name] = t
        b.report.approximate(j.node, f"{name}: {len(lifts)} LiftDrag blade(s) spun at up to "
                             f"{w_max:g} rad/s (the channel's multiplier) as a Thruster: "
                             f"{force:.4g} N and {torque:.3g} N m at full speed in still air, "
                             f"throttle = speed / {w_max:g}, at air_density "
                             f"{blades[0][0].air_density:g}; {how}; the velocity loop's lag is "
                             f"taken as none")

    def lift(self, spec: LiftDragSpec, link: Link, parent: Any, origin: np.ndarray) -> None:
        """The plugin as a LiftDrag part at its cp (the same formulas); its control joint's
        term as a pair of panels, one on the joint's Servo (`control_panel`)."""
        from ..parts import LiftDrag
        b = self.b
        pose = self.pose(link.pose)
        f, u = pose.R @ spec.forward, pose.R @ spec.upward
        cp = pose.apply(spec.cp)
        common = dict(forward=tuple(float(x) for x in f), upward=tuple(float(x) for x in u),
                      a0=spec.a0, cla=spec.cla, cda=spec.cda, cma=spec.cma,
                      alpha_stall=spec.alpha_stall, cla_stall=spec.cla_stall,
                      cda_stall=spec.cda_stall, cma_stall=spec.cma_stall)
        area = spec.area
        notes = [f"LiftDrag part (liftdrag_plugin.cpp's formulas); air_density "
                 f"{spec.air_density:g}: the world's DensityField is used"]
        if spec.cm_delta:
            b.report.skip(spec.ref.node, f"cm_delta {spec.cm_delta:g} (the control joint's "
                          f"pitching moment) is not modelled")
        if spec.radial_symmetry:
            b.report.skip(spec.ref.node, "radial_symmetry is not modelled (the panel keeps "
                          "its upward)")
        name = part_name(spec.ref.name or link.name, b.names)
        if spec.control_joint:
            j = b.tree.find_joint(spec.control_joint, spec.ref.scope)
            if j is None:
                b.problems.add(spec.ref.node.where, "control_joint_name", f"LiftDrag "
                               f"{spec.ref.name!r}: no joint {spec.control_joint!r}")
                return
            if j.name in b.servos:
                area = self.control_panel(spec, j, name, area, cp, common, notes, parent,
                                          origin)
            else:
                b.report.skip(spec.ref.node, f"control joint {j.name!r} is driven by no "
                              f"channel: its control_joint_rad_to_cl term is not modelled")
        if area > 0:
            parent.add(LiftDrag(name, area=area, transform=tuple(float(x) for x in cp - origin),
                                **common))
        b.report.approximate(spec.ref.node, "; ".join(notes))

    def control_panel(self, spec: LiftDragSpec, j: Joint, name: str, area: float,
                      cp: np.ndarray, common: dict[str, Any], notes: list[str], parent: Any,
                      origin: np.ndarray) -> float:
        """The plugin's control term, cl += rad_to_cl * angle, as two panels of the plugin's
        area at its cp, linear and without drag, moment or stall: one on the control joint's
        Servo (turning by d changes its alpha by s d, s = axis.(forward x upward)) with
        cla_c = rad_to_cl / s, one fixed with -cla_c. Their sum is cla_c (alpha + s d) -
        cla_c alpha = rad_to_cl d per unit area, at any deflection and whatever the main
        panel's alpha (the plugin adds the term after its stall logic, to cl alone); the main
        panel keeps all its area (returned)."""
        from ..parts import LiftDrag
        b = self.b
        servo, sign = self.servo_for(j, cp)
        axis = np.array(servo.axis) * sign
        s = float(axis @ np.cross(np.array(common["forward"]), np.array(common["upward"])))
        if abs(s) < 0.1:
            b.report.skip(spec.ref.node, f"control joint {j.name!r} turns about an axis "
                          f"{axis.tolist()} that does not pitch this panel: its rad_to_cl term "
                          f"is not modelled")
            return area
        cla_c = spec.rad_to_cl / s
        term = dict(forward=common["forward"], upward=common["upward"], a0=0.0, cda=0.0,
                    cma=0.0, alpha_stall=0.5 * math.pi, cla_stall=0.0, cda_stall=0.0,
                    cma_stall=0.0)
        servo_origin = np.array(self.servo_origin[j.name])
        servo.add(LiftDrag(part_name(name + "_surface", b.names), area=spec.area, cla=cla_c,
                           transform=tuple(float(x) for x in cp - servo_origin), **term))
        parent.add(LiftDrag(part_name(name + "_surface_base", b.names), area=spec.area,
                            cla=-cla_c, transform=tuple(float(x) for x in cp - origin), **term))
        notes.append(f"its control term rad_to_cl {spec.rad_to_cl:g} x {j.name!r}'s angle: a "
                     f"panel turning with the joint (cla {cla_c:.4g}, no drag, no stall) and a "
                     f"fixed one (cla {-cla_c:.4g}) cancelling its alpha part, as the plugin "
                     f"adds the term to cl alone")
        return area

    def servo_for(self, j: Joint, at: np.ndarray) -> tuple[Any, float]:
        return self.b.servos[j.name]

    def joint(self, j: Joint, parent: Any, origin: np.ndarray) -> None:
        from ..parts import Mass, PrismaticJoint, RevoluteJoint, Servo
        b = self.b
        pose = self.pose(j.pose)
        axis = self.root_inv.R @ j.axis
        name = part_name(j.name, b.names)
        child = b.tree.links[j.child]
        if j.name in b.servo_joints:
            # the servo turns about the joint's axis through the lift's centre of pressure, so
            # the lift acts where the LiftDrag plugin applies it (no hinge moment)
            cps = [self.pose(b.tree.find_link(s.link, s.ref.scope).pose).apply(s.cp)
                   for s in b.lifts if s.control_joint and b.tree.find_joint(
                       s.control_joint, s.ref.scope) is j]
            hinge = cps[0] if cps else pose.p
            travel = min(abs(j.lower), abs(j.upper))
            if not (travel < UNLIMITED and travel > 0):
                travel = DEFAULT_TRAVEL
                b.report.approximate(j.node, f"no joint limits: servo travel +-{travel:.3g} rad")
            servo = parent.add(Servo(name, transform=tuple(float(x) for x in hinge - origin),
                                     axis=tuple(float(x) for x in axis), max_deflection=travel,
                                     **SERVO))
            b.servos[j.name] = (servo, 1.0)
            self.servo_origin[j.name] = tuple(hinge)
            m = child.inertial.mass if child.inertial else 0.0
            moi = float(np.max(np.diag(child.inertial.inertia))) if child.inertial else 0.0
            mass, moi2 = max(m, SURFACE_MASS), max(moi, SURFACE_MOI)
            com = self.root_inv.apply(child.inertial.com) if child.inertial else hinge
            servo.add(Mass(part_name(name + "_mass", b.names), mass=mass, moi=(moi2,) * 3,
                           transform=tuple(float(x) for x in com - hinge)))
            notes = [f"Servo (bandwidth {SERVO['bandwidth']:g} Hz, rate limit "
                     f"{SERVO['rate_limit']:.3g} rad/s, stiffness {SERVO['stiffness']:g} N m/rad:"
                     f" the PX4 plane example's, `manta docs sitl` \"Fixed-wing\") for Gazebo's"
                     f" joint position PID; its axis "
                     f"through the lift's centre of pressure"]
            if mass > m or moi2 > moi:
                notes.append(f"the surface carries {mass:g} kg, {moi2:g} kg m^2 (the link's "
                             f"{m:g} kg, {moi:g} kg m^2 is too light for the explicit tick)")
            if j.damping:
                notes.append(f"joint damping {j.damping:g} replaced by the servo loop's")
            b.report.approximate(j.node, "; ".join(notes))
            self._joint_extras(j)
            return
        cls = PrismaticJoint if j.type == "prismatic" else RevoluteJoint
        part = parent.add(cls(name, transform=tuple(float(x) for x in pose.p - origin),
                              axis=tuple(float(x) for x in axis), mode="passive",
                              damping=j.damping))
        self._joint_extras(j)
        self.cluster(j.child, part, pose.p)

    def _joint_extras(self, j: Joint) -> None:
        b = self.b
        if j.spring_stiffness:
            b.report.skip(j.node, f"joint spring (stiffness {j.spring_stiffness:g}, reference "
                          f"{j.spring_reference:g}) is not modelled")
        if j.friction:
            b.report.skip(j.node, f"joint friction {j.friction:g} is not modelled")
        if j.name not in b.servo_joints and j.type != "continuous" and (
                abs(j.lower) < UNLIMITED or abs(j.upper) < UNLIMITED):
            b.report.skip(j.node, f"joint limits [{j.lower:g}, {j.upper:g}] are not modelled "
                          f"(manta's passive joints turn freely)")

    # -- sensors and actuators ----------------------------------------------------------
    def sensors(self) -> None:
        from ..parts import IMU, AirspeedSensor, Magnetometer, PositionSensor, Rangefinder
        b = self.b
        classes = {"imu": IMU, "mag": Magnetometer, "gps": PositionSensor,
                   "airspeed": AirspeedSensor, "rangefinder": Rangefinder}
        for s in b.sensors:
            link = b.tree.find_link(s.link, s.scope) if s.link else None
            if s.link and link is None:
                b.problems.add(s.node.where, "linkName", f"{s.kind} sensor: no link {s.link!r}")
                continue
            head = self.owner.get(link.name, "") if link is not None else next(iter(self.mounts))
            parent, origin = self.mounts.get(head, (self.craft.root, np.zeros(3)))
            at = self.pose(link.pose) if link is not None else None
            if at is not None and s.node.tag == "sensor":
                at = at @ parse_pose(s.node.find("pose"))    # a <sensor>'s pose on its link
            p = at.p if at is not None else np.zeros(3)
            kwargs: dict[str, Any] = {k: (v if self.noise or not k.endswith("_sigma")
                                          else 0.0) for k, v in s.params.items()}
            if s.kind == "rangefinder":
                # the beam is the ray sensor's x axis, in the body axes
                beam = (at.R if at is not None else np.eye(3)) @ np.array([1.0, 0.0, 0.0])
                kwargs["axis"] = tuple(float(round(x, 12)) for x in beam)
            elif at is not None and b.airplane_R is not None and s.kind == "imu" and \
                    np.allclose(at.R, np.diag([1.0, -1.0, -1.0]), atol=1e-6):
                # ArduPilotPlugin reads its IMU as forward-right-down: manta's reads the body's
                # forward-left-up, which the bridge turns to forward-right-down, the same
                b.report.approximate(s.node, "the imu reads forward-right-down, as "
                                     "ArduPilotPlugin takes it: manta's IMU reads the body "
                                     "axes and the bridge sends them forward-right-down")
            elif at is not None and not np.allclose(at.R, np.eye(3), atol=1e-6):
                b.report.skip(s.node, f"the {s.kind} is rotated relative to the body: manta's "
                              f"sensors read in the body axes")
            if s.rate:
                kwargs["rate"] = s.rate
            parent.add(classes[s.kind](part_name(s.kind, b.names),
                                       transform=tuple(float(x) for x in p - origin), **kwargs))
            summary = ", ".join(f"{k} {v:.4g}" for k, v in s.params.items())
            note = f"{s.kind}: {summary}" + (f" at {s.rate:g} Hz" if s.rate else "")
            if s.kind == "imu" and "gyro_bias_sigma" in s.params:
                note += f" (densities at dt = {b.dt:g} s)"
            if s.left_out:
                note += "; not modelled: " + "; ".join(s.left_out)
            b.report.approximate(s.node, note)

    def uuv(self, spec: UUVSpec) -> None:
        """The UUV plugin as one UUVHydrodynamics part at the base link's centre of mass
        (the plugin adds its forces there, in the link's axes), each buoyancy element's force
        (compensation x that link's mass x g) at its centre of buoyancy."""
        from ..parts import UUVHydrodynamics
        b = self.b
        link = b.tree.find_link(spec.link, spec.ref.scope)
        if link is None:
            b.problems.add(spec.ref.node.where, "baseLinkName", f"UUV plugin: no link "
                           f"{spec.link!r}")
            return
        parent, origin = self.mounts.get(self.owner.get(link.name, ""),
                                         (self.craft.root, np.zeros(3)))
        pose = self.pose(link.pose)
        at = self.root_inv.apply(link.inertial.com) if link.inertial else pose.p
        if not np.allclose(pose.R, np.eye(3), atol=1e-6):
            b.report.skip(spec.ref.node, "the UUV plugin's base link is rotated relative to "
                          "the body: its forces are taken in the body axes")
        force, cob = 0.0, np.zeros(3)
        h = 0.1
        for bu in spec.buoyancy:
            bl = b.tree.find_link(bu.link, spec.ref.scope)
            if bl is None or bl.inertial is None:
                b.report.skip(bu.node, f"buoyancy on link {bu.link!r}, which the model does "
                              f"not have (or has no mass): the plugin skips it")
                continue
            if bl.name != link.name or force:
                b.report.skip(bu.node, "only one buoyancy element, on the base link, is "
                              "modelled")
                continue
            force = bu.compensation * bl.inertial.mass * GRAVITY
            cob = self.pose(bl.pose).apply(bu.origin) - at
            h = bu.height_scale_limit
        parent.add(UUVHydrodynamics(
            part_name("uuv", b.names), transform=tuple(float(x) for x in at - origin),
            added_mass_linear=tuple(float(x) for x in spec.added_mass_linear),
            added_mass_angular=tuple(float(x) for x in spec.added_mass_angular),
            damping_linear=tuple(float(x) for x in spec.damping_linear),
            damping_angular=tuple(float(x) for x in spec.damping_angular),
            buoyancy=float(force), cob=tuple(float(x) for x in cob), height_scale_limit=h))
        b.report.approximate(spec.ref.node, f"UUVHydrodynamics (gazebo_uuv_plugin.cpp's "
                             f"damping, added-mass Coriolis terms and buoyancy {force:.4g} N, "
                             f"faded over +-{h:g} m about the surface z = 0); the water is "
                             f"still; the world's density stays air's")

    def actuators(self) -> None:
        b = self.b
        q = self.craft.name
        used: set[int] = set()
        for ch, scope in b.channels:
            target = b.joint_named(ch.joint, scope) if ch.joint else None
            if target is not None and (target.name in b.gear_joints or
                                       target.name in b.held_joints):
                what = "the landing gear" if target.name in b.gear_joints else \
                    "a joint the gimbal controller holds"
                b.report.skip(ch.node, f"channel {ch.name!r} (output {ch.index}) drives "
                              f"{target.name!r}, {what}, joined rigidly (see that joint): "
                              f"the output drives nothing")
                continue
            if ch.joint and target is None and ch.control_type != "velocity":
                b.report.skip(ch.node, f"channel {ch.name!r} drives joint {ch.joint!r}, which "
                              f"the model does not have")
                continue
            if ch.control_type == "velocity" and target is not None and \
                    target.name in b.spun_joints:
                blade = b.thrusters.get(target.name)
                if blade is None:
                    b.report.skip(ch.node, f"{ch.name!r} spins {target.name!r}, whose thrust "
                                  f"is not modelled (see that joint)")
                    continue
                # speed = multiplier (raw + offset), raw the pulse on [0, 1]; throttle =
                # speed / |multiplier| (blade_thruster)
                b.actuators.append(Actuator(ch.index, f"{q}.{blade.name}.throttle", 0.0, 1.0,
                                            1.0, ch.offset, ch.node.where, _source(ch), ch.pwm))
                used.add(ch.index)
                continue
            if ch.control_type == "velocity":
                # the interface sends every channel's reference as the motor speed of that
                # index, which the motor model reads by its motorNumber (a channel's
                # joint_name only matters to a joint it controls itself)
                m = next((m for m in b.motors if target is not None and
                          b.scoped_joint(m) == target.name), None) or next(
                    (m for m in b.motors if m.motor_number == ch.index), None)
                if m is None:
                    b.report.skip(ch.node, f"channel {ch.name!r} (input {ch.index}) commands a "
                                  f"rotor speed no motor model reads")
                    continue
                t = b.thrusters.get(b.scoped_joint(m))
                if t is None:
                    continue
                w = m.max_rot_velocity
                b.actuators.append(Actuator(ch.index, f"{q}.{t.name}.throttle", 0.0, 1.0,
                                            ch.scaling / w, (ch.offset * ch.scaling +
                                                             ch.zero_armed) / w, ch.node.where,
                                            _source(ch), ch.pwm))
                if ch.zero_disarmed != 0.0:
                    b.report.approximate(ch.node, f"zero_position_disarmed {ch.zero_disarmed:g}: "
                                         f"the bridge holds 0 while disarmed")
                used.add(ch.index)
            elif ch.control_type in POSITION_TYPES and target is not None and \
                    target.name in b.servos:
                servo, sign = b.servos[target.name]
                if ch.control_type != "position":
                    b.report.approximate(ch.node, f"joint_control_type {ch.control_type!r}: "
                                         f"the Servo's loop follows the target (Gazebo sets it)")
                if ch.index < 0:
                    b.report.approximate(ch.node, f"{ch.name!r} -> {q}.{servo.name}."
                                         f"deflection_cmd (rad): the autopilot output that "
                                         f"drives it is the airframe's (PX4: SIM_GZ_SV_FUNC)")
                    b.servo_inputs[ch.name] = f"{q}.{servo.name}.deflection_cmd"
                    continue
                lo = 0.0 if ch.pwm is not None else -1.0      # ArduPilot: raw in [0, 1]
                b.actuators.append(Actuator(ch.index, f"{q}.{servo.name}.deflection_cmd", lo,
                                            1.0, sign * ch.scaling, sign * (ch.offset * ch.scaling
                                                                            + ch.zero_armed),
                                            ch.node.where, _source(ch), ch.pwm))
                used.add(ch.index)
            else:
                b.report.skip(ch.node, f"channel {ch.name!r}: joint_control_type "
                              f"{ch.control_type!r} on {ch.joint or 'no joint'!r} is not modelled")
        for m in b.motors:
            t = b.thrusters.get(b.scoped_joint(m))
            if t is None or m.motor_number in used or any(c.index >= 0 for c, _ in b.channels):
                continue
            # gz models: PX4's gz bridge sends the rotor speed u * maxRotVelocity (its
            # SIM_GZ_EC_MIN/MAX set the real map: see docs/models.md)
            b.actuators.append(Actuator(m.motor_number, f"{q}.{t.name}.throttle", 0.0, 1.0, 1.0,
                                        0.0, m.ref.node.where, "motorNumber"))


def _source(ch: ChannelSpec) -> str:
    return "ArduPilotPlugin <control>" if ch.pwm is not None else "control_channels"


def _contact_points(shape: str, size: tuple[float, ...]) -> list[np.ndarray]:
    """Contact points of a shape in its own frame: a box's 8 corners, a cylinder's rims (4
    points on each end), a sphere's 6 poles."""
    if shape == "box":
        x, y, z = (s / 2 for s in size)
        return [np.array([sx * x, sy * y, sz * z]) for sx in (1, -1) for sy in (1, -1)
                for sz in (1, -1)]
    if shape == "cylinder":
        r, h = size[0], size[1] / 2
        return [np.array([c * r, s * r, sz * h]) for sz in (-1, 1)
                for c, s in ((1, 0), (0, 1), (-1, 0), (0, -1))]
    r = size[0]
    return [np.array(v) * r for v in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1),
                                      (0, 0, -1))]


def _hull(points: np.ndarray) -> list[int]:
    """Indices of the distinct points on the convex hull (all distinct points when they are
    too few or flat for a 3-D hull)."""
    from scipy.spatial import ConvexHull, QhullError
    distinct: list[int] = []
    for i, p in enumerate(points):
        if all(np.linalg.norm(p - points[j]) > 1e-9 for j in distinct):
            distinct.append(i)
    if len(distinct) < 5:
        return distinct
    try:
        hull = ConvexHull(points[distinct])
    except QhullError:
        return distinct
    return sorted(distinct[i] for i in hull.vertices)
