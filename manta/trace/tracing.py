"""Tracing a world: slot collection, binding parts to graph symbols, and one evaluation of every
part's update(ctx) into the continuous dynamics, discrete updates and outputs.
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Iterator, Mapping

import casadi as ca
import numpy as np

from ..craft import Craft
from ..dynamics.articulated import Articulation, has_joints
from ..dynamics.rigid_body import MassProperties, check_mass_properties, rigid_body_system
from ..ir.errors import tracing_part
from ..ir.frames import CraftFrame, WorldFrame, frame_name
from ..ir.values import Scalar, Vec3, quat_mul
from ..ir.wrench import Wrench
from ..ir.manifold import Manifold, R1Manifold, R3Manifold, manifold_for
from .layout import Layout, Slot, SlotRole
from ..parts._declarations import PartUpdate, SynthesizedNoise
from ..parts.articulation.joint import ArticulatedJoint
from ..parts.base import Part
from ..parts.tree import mount_offset
from .context import CraftKinematics, PosedTickContext, TickContext

if TYPE_CHECKING:
    from ..fields.base import Field
    from ..world import World

RIGID = ("position", "velocity", "attitude", "angular_velocity")
_RIGID_META = {
    "position": ("R3", "m", "craft origin position, world ENU", "WorldFrame"),
    "velocity": ("R3", "m/s", "craft origin velocity, world ENU", "WorldFrame"),
    "attitude": ("SO3", "1", "attitude quaternion (w, x, y, z), craft FLU -> world ENU", None),
    "angular_velocity": ("R3", "rad/s", "body angular velocity, craft FLU", "CraftFrame"),
}


#: the state whose value is each rigid-body slot's rate of change (Slot.velocity)
_RIGID_VELOCITY = {"position": "velocity", "attitude": "angular_velocity"}


def _kind_of(manifold: Any, size: int) -> Manifold:
    """A slot's manifold: the declared one (frames kept) where it is R1, R3 or SO3 of the
    slot's size, else Rn of the size."""
    return manifold_for(manifold if isinstance(manifold, Manifold) else None, size)


def _frame_label(manifold: Any) -> str | None:
    frame = getattr(manifold, "frame", None)
    return frame.__name__ if frame is not None else None


@dataclass
class PartEntry:
    craft: Craft
    part: Part
    qname: str
    noise: dict[str, SynthesizedNoise] = field(default_factory=dict)
    promoted: list[str] = field(default_factory=list)


@dataclass
class TickSpec:
    """Everything known before tracing: slots of the state, inputs, noise and parameters."""

    dt: float
    crafts: list[Craft]
    entries: list[PartEntry]
    state: Layout
    inputs: Layout
    noise: Layout
    params: Layout
    #: World couplings (`manta.dynamics.coupling.Coupling`, e.g. Tether), see `evaluate`.
    couplings: list = field(default_factory=list)


def collect(world: World, dt: float, parameters: Any) -> TickSpec:
    """Build the pre-trace layouts of a finalized world. Every state and input slot's default
    is its seed from `Craft.initial_state()`."""
    entries: list[PartEntry] = []
    state: list[Slot] = []
    inputs: list[Slot] = []
    noise: list[Slot] = []
    params: list[Slot] = []
    wanted = _promotion_request(world, parameters)
    for craft in world.crafts:
        seed = craft.initial_state()
        first_state, first_input = len(state), len(inputs)
        for slot in RIGID:
            k, v = f"{craft.name}.{slot}", seed[f"{craft.name}.{slot}"]
            kind, unit, desc, frame = _RIGID_META[slot]
            vel = _RIGID_VELOCITY.get(slot)
            state.append(Slot(k, v.size, kind, default=v, unit=unit, description=desc,
                              frame=frame, part=craft.name, role=f"rigid.{slot}",
                              velocity=f"{craft.name}.{vel}" if vel else None))
        for part in craft.parts():
            entry = PartEntry(craft, part, craft.qualified(part))
            _part_slots(entry, seed, dt, wanted, state, inputs, noise, params)
            entries.append(entry)
        _check_seeds(craft, seed, state[first_state:] + inputs[first_input:])
    if wanted is not True:
        _check_promotions(world, wanted, {s.name for s in params})
    return TickSpec(dt, list(world.crafts), entries, Layout(state, what="state"),
                    Layout(inputs, what="inputs"), Layout(noise, what="noise"),
                    Layout(params, what="parameters"), list(world.couplings))


def _part_slots(entry: PartEntry, seed: dict[str, Any], dt: float, wanted: Any,
                state: list[Slot], inputs: list[Slot], noise: list[Slot], params: list[Slot]
                ) -> None:
    """Append one part's slots (states, inputs, noise, promoted parameters) to the lists."""
    part, q = entry.part, entry.qname
    # Joints declare their coordinates continuous ("joint.*": integrated, not latched).
    roles, rates = part.state_roles, part.state_velocities
    for k, sd in part.state_declarations().items():
        init = np.atleast_1d(seed[f"{q}.{k}"])
        state.append(Slot(f"{q}.{k}", init.size, _kind_of(sd.manifold, init.size),
                          default=init, unit=sd.unit, description=sd.description,
                          frame=_frame_label(sd.manifold), part=q,
                          role=roles.get(k, SlotRole.PART_STATE),
                          velocity=f"{q}.{rates[k]}" if k in rates else None))
    for k, idecl in part.input_declarations().items():
        val = np.atleast_1d(seed[f"{q}.{k}"])
        inputs.append(Slot(f"{q}.{k}", val.size, manifold_for(None, val.size),
                           default=val, unit=idecl.unit, description=idecl.description,
                           part=q, role=SlotRole.INPUT))
    for k, nd in part.noise_declarations().items():
        syn = nd.synthesize(base_name=q, name=k, dt=dt, default_frame=part.noise_frame,
                           owner=part)
        entry.noise[k] = syn
        for ni in syn.inputs:
            noise.append(Slot(ni.name, ni.size, manifold_for(None, ni.size),
                              sigma=ni.sigma, unit=nd.unit, frame=ni.frame,
                              description=nd.description or f"{ni.role} noise", part=q,
                              role=ni.role))
        for ns in syn.states:
            init = _noise_seed(part, k, nd, ns, seed)
            state.append(Slot(ns.name, init.size, _kind_of(ns.manifold, init.size),
                              default=init, unit=nd.unit, part=q,
                              role=SlotRole.RANDOM_WALK,
                              frame=syn.inputs[-1].frame if syn.inputs else None,
                              description=f"random-walk bias of {k}"))
    for k, pd in part.parameter_declarations().items():
        if pd.manifold is not None and (wanted is True or f"{q}.{k}" in wanted):
            val = np.atleast_1d(np.asarray(getattr(part, k), dtype=float))
            params.append(Slot(f"{q}.{k}", val.size, _kind_of(pd.manifold, val.size),
                               default=val, unit=pd.unit, description=pd.description,
                               frame=_frame_label(pd.manifold), part=q,
                               role=SlotRole.PARAMETER))
            entry.promoted.append(k)


def _noise_seed(part: Part, name: str, decl: Any, ns: Any, seed: dict[str, Any]) -> np.ndarray:
    """The seed of a state a noise channel synthesizes: what its initial_state_entries gave."""
    who = f"{part.who}: noise channel {name!r} ({type(decl).__name__})"
    if ns.name not in seed:
        raise ValueError(f"{who} synthesizes the state {ns.name!r} but its "
                         f"initial_state_entries() does not seed it; a Noise subclass seeds "
                         f"every state it synthesizes (names relative to the part).")
    init = np.atleast_1d(seed[ns.name])
    if init.size != ns.init.size:
        raise ValueError(f"{who} seeds {ns.name!r} with {init.size} number(s); the state "
                         f"takes {ns.init.size}.")
    return init


def _check_seeds(craft: Craft, seed: dict[str, Any], slots: list[Slot]) -> None:
    """Every name Craft.initial_state() seeds is a state or input slot of the tick."""
    extra = sorted(set(seed) - {s.name for s in slots})
    if extra:
        raise ValueError(f"Craft {craft.name!r}: initial_state() seeds {extra}, which are not "
                         f"state or input slots of the tick; a Noise subclass's "
                         f"initial_state_entries() seeds only the states its synthesize() adds.")


_PROMOTE_FIX = ("name the promotable parameters to make live inputs, e.g. "
                "parameters=['quad.body.mass'] (or 'all'), and set their values with "
                "sim.set_parameters({...})")


def _promotion_request(world: World, parameters: Any) -> Any:
    """What `parameters=` promotes: True for every promotable parameter ("all" or True), else
    the set of names `<craft>.<part>.<param>` (one name, or an iterable of names)."""
    if parameters is True or (isinstance(parameters, str) and parameters == "all"):
        return True
    if isinstance(parameters, str):
        return {parameters}
    if parameters is None or parameters is False:
        return set()
    if isinstance(parameters, Mapping):
        raise TypeError(f"parameters={parameters!r}: parameters names what to promote, it "
                        f"takes no values; {_PROMOTE_FIX}.")
    try:
        names = list(parameters)
    except TypeError:
        raise TypeError(f"parameters={parameters!r} is not a list of names; "
                        f"{_PROMOTE_FIX}.") from None
    bad = [n for n in names if not isinstance(n, str)]
    if bad:
        raise TypeError(f"parameters: {bad!r} are not names '<craft>.<part>.<param>'; "
                        f"{_PROMOTE_FIX}.")
    return set(names)


def _check_promotions(world: World, wanted: set, found: set) -> None:
    problems = []
    for name in sorted(wanted - found):
        craft_name, _, rest = name.partition(".")
        part_name, _, param = rest.partition(".")
        try:
            part = world.craft(craft_name).part(part_name)
        except KeyError as e:
            problems.append(f"{name!r}: {e.args[0]}")
            continue
        decls = part.parameter_declarations()
        promotable = sorted(k for k, d in decls.items() if d.manifold is not None)
        if param not in decls:
            problems.append(f"{name!r}: {part.who} has no parameter {param!r}; promotable: "
                            f"{promotable}")
        else:
            problems.append(f"{name!r}: {part.who}.{param} is not promotable (declared without a "
                            f"manifold); promotable: {promotable}")
    if problems:
        raise ValueError("cannot promote parameters:\n  " + "\n  ".join(problems))


# -- the trace ----------------------------------------------------------------------------------
def _split(layout: Layout, vec: Any) -> dict[str, Any]:
    return {s.name: vec[s.offset:s.offset + s.size] for s in layout.slots}


class Trace:
    """Symbols of one evaluation: t, state, inputs, noise and parameters, split by slot."""

    def __init__(self, spec: TickSpec, fields: dict, t: Any, x: Any, u: Any, w: Any, p: Any
                 ) -> None:
        self.spec = spec
        self.dt = spec.dt
        self.t = Scalar(t)
        self.fields = fields
        self.state = _split(spec.state, x)
        self.inputs = _split(spec.inputs, u)
        self.noise = _split(spec.noise, w)
        self.params = _split(spec.params, p)
        self._empty: dict[type, Any] = {}
        self.kin = {c.name: CraftKinematics(c.name, *(self.state[f"{c.name}.{k}"] for k in RIGID))
                    for c in spec.crafts}

    def empty_field(self, field_type: type[Field]) -> Any:
        if field_type not in self._empty:
            self._empty[field_type] = field_type.empty()
        return self._empty[field_type]

    def craft_kinematics(self, name: str) -> CraftKinematics:
        return self.kin[name]


def _as_value(sx: Any, manifold: Manifold | None, frame: type) -> Any:
    """What a part reads for a slot's node: a Scalar on R1 (or of one component), a Vec3 in
    `frame` on R3 (or of three), the node itself otherwise. The manifold is asked by its type,
    never by its kind string (docs/interfaces.md)."""
    if isinstance(manifold, R1Manifold) or sx.numel() == 1:
        return Scalar(sx)
    if isinstance(manifold, R3Manifold) or sx.numel() == 3:
        return Vec3[frame](sx)
    return sx


@contextlib.contextmanager
def bound(entry: PartEntry, trace: Trace) -> Iterator[None]:
    """Rebind the part's State, Input, Noise and promoted Parameter attributes to graph nodes."""
    part, q = entry.part, entry.qname
    saved: dict[str, Any] = {}

    def bind(attr: str, value: Any) -> None:
        saved[attr] = getattr(part, attr)
        setattr(part, attr, value)

    d: Any      # a State, Noise and Parameter declaration in turn below

    for k, d in part.state_declarations().items():
        sx = trace.state[f"{q}.{k}"]
        bind(k, sx if d.manifold.is_rotation else _as_value(sx, d.manifold,
                                                              d.frame or CraftFrame))
    for k in part.input_declarations():
        bind(k, _as_value(trace.inputs[f"{q}.{k}"], None, CraftFrame))
    for k, d in part.noise_declarations().items():
        bind(k, _noise_signal(entry, trace, k, d))
    for k in entry.promoted:
        d = part.parameter_declarations()[k]
        bind(k, _as_value(trace.params[f"{q}.{k}"], d.manifold,
                          getattr(d.manifold, "frame", None) or CraftFrame))
    token = tracing_part.set(q)
    try:
        yield
    finally:
        tracing_part.reset(token)
        for attr, v in saved.items():
            setattr(part, attr, v)


def _noise_signal(entry: PartEntry, trace: Trace, name: str, decl: Any) -> Any:
    syn = entry.noise[name]
    mfd = decl.resolved_signal_manifold(default_frame=entry.part.noise_frame)
    if not syn.inputs:
        return Scalar(0.0) if mfd.ambient_dim == 1 else Vec3[mfd.frame or CraftFrame].zero()
    signal, _ = syn.build(trace.noise, trace.state)
    return _as_value(signal, mfd.kind, getattr(mfd, "frame", None) or CraftFrame)


# -- one evaluation -----------------------------------------------------------------------------
@dataclass
class Evaluation:
    """The result of tracing every part once at (t, x, u, w, p)."""

    xdot: dict[str, Any]
    discrete: dict[str, Any]
    outputs: dict[str, Any]
    output_meta: dict[str, dict]
    input_rates: dict[str, float | None]
    mass: dict[str, MassProperties]
    #: Articulated crafts: their generalized mass matrix M (6 + n joints square).
    joint_mass_matrix: dict[str, Any] = field(default_factory=dict)


def evaluate(spec: TickSpec, fields: dict, t: Any, x: Any, u: Any, w: Any, p: Any
             ) -> Evaluation:
    """Trace every part once. Crafts with joints get a pose per part and the coupled
    (6 + n)-row system (manta.dynamics.articulated); the others the 6x6 Newton-Euler one.

    Couplings (`spec.couplings`) add forces between crafts: each one's `forces(point)` is
    called with `point(part) -> (p_world, v_world)` (Vec3[WorldFrame] position and velocity of
    a part's mount point) and returns `[(part, force Vec3[WorldFrame]), ...]`, each force
    applied at that part's mount point.
    """
    trace = Trace(spec, fields, t, x, u, w, p)
    xdot: dict[str, Any] = {}
    discrete: dict[str, Any] = {}
    outputs: dict[str, Any] = {}
    meta: dict[str, dict] = {}
    input_rates: dict[str, float | None] = {}
    masses: dict[str, MassProperties] = {}
    by_craft: dict[str, list[PartEntry]] = {}
    joint_M: dict[str, Any] = {}
    for e in spec.entries:
        by_craft.setdefault(e.craft.name, []).append(e)
    arts = {c.name: Articulation(c, trace.state, trace.kin[c.name])
            for c in spec.crafts if has_joints(c)}
    applied = _coupling_forces(spec, trace, arts)
    for craft in spec.crafts:
        kin = trace.kin[craft.name]
        art = arts.get(craft.name)
        dyn = art if art is not None else _RigidCraft(craft, kin)
        craft_outputs: dict[str, Any] = {}
        craft_discrete: dict[str, Any] = {}
        for entry in by_craft.get(craft.name, []):
            with bound(entry, trace):
                upd = _as_update(entry, entry.part.update(_context(trace, kin, entry.part, art)))
                body = entry.part.inertial()
                if body is not None:
                    m, moi = body
                    dyn.add_body(entry.part, Scalar.coerce(m).sx, Vec3[CraftFrame].coerce(moi).sx)
                if upd.effort is not None:  # a joint's generalized force on its coordinate
                    dyn.add_effort(_joint_of(entry), Scalar.coerce(upd.effort).sx)
                for k, (val, out_meta) in _outputs_of(entry, upd).items():
                    craft_outputs[k] = val
                    meta[k] = out_meta
                craft_discrete.update(_new_states(entry, upd, trace))
                input_rates.update(_input_rates(entry, upd))
            _check_no_loop(entry, upd.wrench, dyn.placeholders)
            dyn.add_wrench(entry.part, upd.wrench)
        for part, f_world in applied.get(craft.name, ()):
            dyn.add_force(part, kin.attitude.inverse().apply(f_world).sx)
        solved = dyn.solve()
        acc, alpha = solved[0], solved[1]
        masses[craft.name] = dyn.mass
        if art is not None:
            joint_M[craft.name] = art.M
            _joint_xdot(craft, art, solved[2], xdot)
        xdot[f"{craft.name}.position"] = kin.velocity.sx
        xdot[f"{craft.name}.velocity"] = ca.mtimes(kin.attitude.matrix(), acc)
        xdot[f"{craft.name}.attitude"] = 0.5 * quat_mul(kin.q, ca.vertcat(0, kin.angular_velocity.sx))
        xdot[f"{craft.name}.angular_velocity"] = alpha
        # Sensors (outputs and discrete sensor states alike) may read the accelerations: put
        # the solved dynamics in for the placeholders they saw while tracing.
        ph, sol = ca.vertcat(*dyn.placeholders), ca.vertcat(*solved)
        for k, v in craft_outputs.items():
            outputs[k] = ca.substitute(v, ph, sol)
        for k, v in craft_discrete.items():
            discrete[k] = ca.substitute(v, ph, sol)
    return Evaluation(xdot, discrete, outputs, meta, input_rates, masses, joint_M)


def _joint_of(entry: PartEntry) -> ArticulatedJoint:
    """The part whose update reported an effort; only a joint's coordinate takes one."""
    if not isinstance(entry.part, ArticulatedJoint):
        raise TypeError(f"{entry.part.who}: its update() reports a joint effort "
                        f"(PartUpdate.effort), but it is not a joint; only an ArticulatedJoint's "
                        f"coordinate takes an effort. Return the force as a Wrench instead.")
    return entry.part


def _context(trace: Trace, kin: CraftKinematics, part: Part, art: Articulation | None
             ) -> TickContext:
    """A part's TickContext: in its own (moving) frame when a joint carries it."""
    pose = art.pose(part) if art is not None else None
    if art is not None and pose is not None and pose.moving:
        return PosedTickContext(trace, kin, part, pose, art.qdd_placeholder)
    return TickContext(trace, kin, part, Vec3[CraftFrame].constant(mount_offset(part)))


class _RigidCraft:
    """A craft without joints: its mass roll-up and the total wrench about its origin, solved
    by the 6x6 Newton-Euler system (the same interface as an Articulation)."""

    def __init__(self, craft: Craft, kin: CraftKinematics) -> None:
        self.craft, self.kin = craft, kin
        self.mass = MassProperties.zero()
        self.total = Wrench.zero(CraftFrame)
        self.placeholders = [kin.acc_placeholder, kin.alpha_placeholder]

    def add_body(self, part: Part, m: Any, moi: Any) -> None:
        self.mass.add_body(m, ca.DM(mount_offset(part)), moi)

    def add_wrench(self, part: Part, wrench: Wrench) -> None:
        self.total = self.total + wrench.shift(Vec3[CraftFrame].constant(mount_offset(part)))

    def add_force(self, part: Part, force: Any) -> None:
        self.add_wrench(part, Wrench(Vec3[CraftFrame](force)))

    def add_effort(self, part: Part, effort: Any) -> None:
        raise TypeError(f"{part.who} reports a joint effort, but craft {self.craft.name!r} has "
                        f"no joint for it.")

    def solve(self) -> list:
        return list(_accelerations(self.craft, self.mass, self.kin, self.total))


def _joint_xdot(craft: Craft, art: Articulation, qdd: Any, xdot: dict[str, Any]) -> None:
    for k, j in enumerate(art.joints):
        base = f"{craft.name}.{j.name}"
        xdot[f"{base}.{j.coordinate}"] = art.qd[k]
        xdot[f"{base}.rate"] = qdd[k]


def _coupling_forces(spec: TickSpec, trace: Trace, arts: dict[str, Articulation]
                     ) -> dict[str, list]:
    """Forces the world couplings apply, by craft: [(part, force Vec3[WorldFrame]), ...]."""
    if not spec.couplings:
        return {}
    owner = {id(e.part): e.craft for e in spec.entries}

    def point(part: Part) -> tuple[Vec3, Vec3]:
        craft = owner.get(id(part))
        if craft is None:
            raise ValueError(f"{part.who} is not on any craft of this world; a coupling can only "
                             f"join parts of crafts added to the world.")
        kin, art = trace.kin[craft.name], arts.get(craft.name)
        if art is not None:
            pose = art.pose(part)
            r, v_rel = pose.r, pose.v_rel
        else:
            r, v_rel = ca.SX(ca.DM(mount_offset(part))), ca.SX.zeros(3, 1)
        v = ca.cross(kin.angular_velocity.sx, r) + v_rel
        return (kin.position + kin.attitude.apply(Vec3[CraftFrame](r)),
                kin.velocity + kin.attitude.apply(Vec3[CraftFrame](v)))

    out: dict[str, list] = {}
    for coupling in spec.couplings:
        for part, f in coupling.forces(point):
            out.setdefault(owner[id(part)].name, []).append((part, Vec3[WorldFrame].coerce(f)))
    return out


def _accelerations(craft: Craft, mp: MassProperties, kin: CraftKinematics, total: Wrench
                   ) -> tuple[Any, Any]:
    if all(v.is_constant() for v in (mp.mass, mp.first_moment, mp.inertia)):
        check_mass_properties(craft.name, _numeric(mp.mass), np.array(ca.evalf(mp.about_com()))
                              if _numeric(mp.mass) > 0 else np.zeros((3, 3)))
    system = rigid_body_system(mp, kin.angular_velocity.sx, total.force.sx, total.torque.sx)
    qdd = system.solve()
    return qdd[0:3], qdd[3:6]


def _numeric(x: Any) -> float:
    try:
        return float(ca.evalf(x))
    except RuntimeError:
        return float("nan")


def _as_update(entry: PartEntry, result: Any) -> PartUpdate:
    if isinstance(result, Wrench):
        result = PartUpdate(wrench=result)
    if not isinstance(result, PartUpdate):
        raise TypeError(f"{entry.part.who}: update(ctx) must return a Wrench or a PartUpdate, "
                        f"got {type(result).__name__}.")
    if not isinstance(result.wrench, Wrench):
        raise TypeError(f"{entry.part.who}: PartUpdate.wrench must be a Wrench, got "
                        f"{type(result.wrench).__name__}.")
    if result.wrench.frame is not CraftFrame:
        raise TypeError(f"{entry.part.who}: its wrench must be in CraftFrame (the part frame), "
                        f"got {frame_name(result.wrench.frame)}; rotate it with ctx.to_craft.")
    return result


def _outputs_of(entry: PartEntry, upd: PartUpdate) -> dict[str, tuple[Any, dict]]:
    declared = entry.part.output_declarations()
    out = {}
    for k, v in upd.outputs.items():
        if k not in declared:
            raise ValueError(f"{entry.part.who}: update() wrote Output {k!r}, which is not "
                             f"declared. Declared outputs: {sorted(declared)}.")
        if isinstance(v, (Scalar, Vec3)):
            sx, frame = v.sx, getattr(v, "frame", None)
        else:
            sx, frame = ca.SX(v) if not isinstance(v, ca.SX) else v, None
        sx = ca.reshape(sx, sx.numel(), 1)
        d = declared[k]
        out[f"{entry.qname}.{k}"] = (sx, {
            "rate": _rate(entry, k, upd.rates.get(k)), "unit": d.unit,
            "description": d.description, "frame": frame.__name__ if frame else None,
            "part": entry.qname})
    return out


def _rate(entry: PartEntry, name: str, rate: Any) -> float | None:
    if rate is None:
        return None
    try:
        r = float(rate)
    except (TypeError, ValueError):
        r = float("nan")
    if not np.isfinite(r) or r <= 0:
        raise ValueError(f"{entry.part.who}: rate of {name!r} must be a positive number of Hz or "
                         f"None (every tick), got {rate!r}.")
    return r


def _input_rates(entry: PartEntry, upd: PartUpdate) -> dict[str, float | None]:
    inputs = entry.part.input_declarations()
    outs = entry.part.output_declarations()
    rates = {}
    for k, r in upd.rates.items():
        if k in inputs:
            rates[f"{entry.qname}.{k}"] = _rate(entry, k, r)
        elif k not in outs:
            raise ValueError(f"{entry.part.who}: rates names {k!r}, which is neither an Output nor "
                             f"an Input of the part. Outputs: {sorted(outs)}, inputs: "
                             f"{sorted(inputs)}.")
    return rates


def _new_states(entry: PartEntry, upd: PartUpdate, trace: Trace) -> dict[str, Any]:
    declared = entry.part.state_declarations()
    out = {}
    for k, v in upd.new_state.items():
        if k not in declared:
            raise ValueError(f"{entry.part.who}: new_state names {k!r}, which is not a declared "
                             f"State. Declared states: {sorted(declared)}.")
        sx = v.sx if isinstance(v, (Scalar, Vec3)) else (v if isinstance(v, ca.SX) else ca.SX(v))
        out[f"{entry.qname}.{k}"] = ca.reshape(sx, sx.numel(), 1)
    for syn in entry.noise.values():
        if syn.states:
            _, nxt = syn.build(trace.noise, trace.state)
            out.update(nxt)
    return out


def _check_no_loop(entry: PartEntry, wrench: Wrench, placeholders: list) -> None:
    ph = ca.vertcat(*placeholders)
    w = ca.vertcat(wrench.force.sx, wrench.torque.sx)
    if ca.depends_on(w, ph):
        raise ValueError(f"{entry.part.who}: its wrench depends on the craft's acceleration "
                         f"(ctx.acceleration / ctx.specific_force), an algebraic loop. Only "
                         f"Outputs may read the acceleration.")
