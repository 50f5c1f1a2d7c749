"""The model tree of an SDFormat file: links, inertials, collisions, joints, frames and
plugins, every pose resolved into the top model's frame.

Frame rules (SDFormat 1.7+ `relative_to`; 1.5/1.6's `<pose frame=...>` is read the same way):
a link's pose is relative to its model (`__model__`) by default, a joint's to its child link, a
`<frame>`'s to what it is `attached_to` (default `__model__`), a nested model's to its parent
model. Names are scoped by `::` (`gps0::link`); an `<include>` is a nested model named by its
`<name>` (with `merge="true"`, SDFormat 1.9, its links and joints join the including model, its
own frame kept as `_merged__<name>__model__`). A joint axis is expressed in the joint frame
(1.7+: `<xyz expressed_in=...>`; 1.5/1.6: the parent model's frame with
`use_parent_model_frame`; 1.4: always the parent model's frame).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import Collector, SdfError
from .poses import IDENTITY, Pose, parse_pose
from .xml import Node, floats, number, read, resolve_uri

SHAPES = ("box", "cylinder", "sphere")
JOINT_TYPES = ("fixed", "revolute", "continuous", "prismatic", "revolute2", "ball", "universal",
               "screw", "gearbox")
#: a model's children the tree reads (the rest go to the report)
_MODEL_READ = {"link", "joint", "frame", "model", "include", "plugin", "pose", "static",
               "self_collide", "allow_auto_disable", "enable_wind"}
_LINK_READ = {"pose", "inertial", "collision", "sensor", "visual", "gravity", "self_collide",
              "kinematic", "enable_wind", "velocity_decay", "must_be_base_link"}


@dataclass
class Inertial:
    """Mass (kg), centre of mass and inertia (kg m^2, about the COM) in the TOP MODEL frame."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray
    node: Node


@dataclass
class Collision:
    name: str
    shape: str
    size: tuple[float, ...]        # box: (x, y, z); cylinder: (radius, length); sphere: (r,)
    pose: Pose                     # in the top model frame
    node: Node


@dataclass
class Link:
    name: str
    pose: Pose                     # in the top model frame
    node: Node
    inertial: Inertial | None = None
    collisions: list[Collision] = field(default_factory=list)
    sensors: list[Node] = field(default_factory=list)


@dataclass
class Joint:
    name: str
    type: str
    parent: str
    child: str
    pose: Pose                     # the joint frame, in the top model frame
    axis: np.ndarray               # unit, in the top model frame
    node: Node
    lower: float = -np.inf
    upper: float = np.inf
    damping: float = 0.0
    friction: float = 0.0
    spring_stiffness: float = 0.0
    spring_reference: float = 0.0


@dataclass
class PluginRef:
    """A `<plugin>` with the scope its names are relative to (`gps0::` for a nested model's)."""

    node: Node
    scope: str

    @property
    def filename(self) -> str:
        return self.node.attrib.get("filename", "")

    @property
    def name(self) -> str:
        return self.node.attrib.get("name", "")


@dataclass
class Skipped:
    """An element the tree did not turn into anything, and why."""

    node: Node
    why: str


@dataclass
class ModelTree:
    name: str
    pose: Pose                     # the model in its world (the craft's initial pose)
    source: Path
    version: str
    links: dict[str, Link] = field(default_factory=dict)
    joints: dict[str, Joint] = field(default_factory=dict)
    frames: dict[str, Pose] = field(default_factory=dict)
    plugins: list[PluginRef] = field(default_factory=list)
    skipped: list[Skipped] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    texts: list[str] = field(default_factory=list)

    def find_link(self, name: str, scope: str = "") -> Link | None:
        return self.links.get(scope + name) or self.links.get(name)

    def find_joint(self, name: str, scope: str = "") -> Joint | None:
        return self.joints.get(scope + name) or self.joints.get(name)


def _version(v: str) -> tuple[int, int]:
    try:
        major, minor = v.split(".")[:2]
        return int(major), int(minor)
    except ValueError:
        return (1, 9)


@dataclass
class _Entry:
    """A frame-like element of a scope: its pose relative to `relative_to` (scope-local)."""

    pose: Pose
    relative_to: str
    node: Node
    kind: str


class _Scope:
    """One model's names: its entries, nested scopes, and the version it was written in."""

    def __init__(self, prefix: str, version: tuple[int, int], base: Path) -> None:
        self.prefix = prefix
        self.version = version
        self.base = base
        self.entries: dict[str, _Entry] = {}
        self.nested: dict[str, tuple["_Scope", _Entry]] = {}
        self.cache: dict[str, Pose] = {}


class _Reader:
    def __init__(self, tree: ModelTree, problems: Collector) -> None:
        self.tree = tree
        self.problems = problems
        self.pending_links: list[tuple[_Scope, Node, str]] = []
        self.pending_joints: list[tuple[_Scope, Node, str]] = []

    # -- reading --------------------------------------------------------------------------
    def model(self, node: Node, scope: _Scope) -> None:
        if (node.get("static") or "false").strip().lower() in ("true", "1"):
            self.skip(node.find("static") or node, "a static model does not move: manta flies "
                      "a vehicle, so it is read as if it were not static")
        for child in node.children:
            tag = child.tag
            if tag == "link":
                self.entry(scope, child, "link")
                self.pending_links.append((scope, child, scope.prefix + child.attrib["name"]))
            elif tag == "joint":
                self.entry(scope, child, "joint")
                self.pending_joints.append((scope, child, scope.prefix + child.attrib["name"]))
            elif tag == "frame":
                self.entry(scope, child, "frame")
            elif tag == "model":
                self.nested_model(scope, child, child, child.attrib.get("name", ""))
            elif tag == "include":
                self.include(scope, child)
            elif tag == "plugin":
                self.tree.plugins.append(PluginRef(child, scope.prefix))
            elif tag not in _MODEL_READ:
                self.skip(child, "not modelled")

    def entry(self, scope: _Scope, node: Node, kind: str, *, name: str | None = None) -> None:
        name = name if name is not None else node.attrib.get("name", "")
        if not name:
            self.problems.add(node.where, node.tag, "has no name attribute; name it")
            return
        if name in scope.entries or name in scope.nested:
            self.problems.add(node.where, node.tag, f"the name {name!r} is used twice in this "
                              f"model; names must be unique")
            return
        pose_node = node.find("pose")
        try:
            pose = parse_pose(pose_node)
        except SdfError as e:
            self.problems.problems.extend(e.problems)
            pose = IDENTITY
        rel = ""
        if pose_node is not None:
            rel = pose_node.attrib.get("relative_to") or pose_node.attrib.get("frame") or ""
        if not rel:
            rel = {"joint": node.get("child", "") or "__model__",
                   "frame": node.attrib.get("attached_to", "") or "__model__"}.get(kind,
                                                                                 "__model__")
        scope.entries[name] = _Entry(pose, rel, node, kind)

    def nested_model(self, scope: _Scope, node: Node, at: Node, name: str, *,
                     pose_node: Node | None = None, version: tuple[int, int] | None = None,
                     base: Path | None = None, merge: bool = False) -> None:
        if not name:
            self.problems.add(node.where, node.tag, "a nested model needs a name")
            return
        pn = pose_node if pose_node is not None else node.find("pose")
        try:
            pose = parse_pose(pn)
        except SdfError as e:
            self.problems.problems.extend(e.problems)
            pose = IDENTITY
        rel = (pn.attrib.get("relative_to") or pn.attrib.get("frame") or "") if pn is not None \
            else ""
        if merge:
            # its frame stays as a frame of the including model; its names join that model
            proxy = f"_merged__{name}__model__"
            scope.entries[proxy] = _Entry(pose, rel or "__model__", at, "frame")
            self.merged(scope, node, proxy, version or scope.version, base or scope.base)
            return
        child = _Scope(scope.prefix + name + "::", version or scope.version, base or scope.base)
        scope.nested[name] = (child, _Entry(pose, rel or "__model__", at, "model"))
        self.model(node, child)

    def merged(self, scope: _Scope, node: Node, proxy: str, version: tuple[int, int],
               base: Path) -> None:
        """The included model's elements in the including scope, `__model__` -> the proxy."""
        sub = _Scope(scope.prefix, version, base)
        sub.entries = scope.entries
        sub.nested = scope.nested
        sub.cache = scope.cache
        before = set(scope.entries) | set(scope.nested)
        self.model(node, sub)
        for name, e in scope.entries.items():
            if name not in before and e.relative_to == "__model__":
                e.relative_to = proxy
        for name, (_, e) in scope.nested.items():
            if name not in before and e.relative_to == "__model__":
                e.relative_to = proxy

    def include(self, scope: _Scope, node: Node) -> None:
        uri = node.get("uri")
        if not uri:
            self.problems.add(node.where, "include", "has no <uri>; name the model to include")
            return
        try:
            target = resolve_uri(uri, base=scope.base, node=node.find("uri") or node)
            root, path, text = read(target)
        except SdfError as e:
            self.problems.problems.extend(e.problems)
            return
        self.tree.files.append(path)
        self.tree.texts.append(text)
        model = root.find("model") if root.tag == "sdf" else None
        if model is None:
            self.problems.add(node.where, "include", f"{path} holds no <model>")
            return
        name = node.get("name") or model.attrib.get("name", "")
        merge = node.attrib.get("merge", "false").strip().lower() in ("true", "1")
        pose_node = node.find("pose") if node.find("pose") is not None else model.find("pose")
        for extra in node.findall("plugin"):
            self.tree.plugins.append(PluginRef(extra, scope.prefix + ("" if merge else
                                                                      name + "::")))
        for extra in node.children:
            if extra.tag not in ("uri", "name", "pose", "plugin", "static"):
                self.skip(extra, "not modelled in an <include>")
        self.nested_model(scope, model, node, name, pose_node=pose_node,
                          version=_version(root.attrib.get("version", "1.9")),
                          base=path.parent, merge=merge)

    def skip(self, node: Node, why: str) -> None:
        self.tree.skipped.append(Skipped(node, why))

    # -- frames ---------------------------------------------------------------------------
    def resolve(self, scope: _Scope, name: str, node: Node, seen: tuple[str, ...] = ()) -> Pose:
        """The pose of frame `name` of `scope` in that scope's model frame."""
        if name in ("__model__", ""):
            return IDENTITY
        if name in scope.cache:
            return scope.cache[name]
        if "::" in name:
            head, rest = name.split("::", 1)
            if head in scope.nested:
                sub, entry = scope.nested[head]
                return self.resolve(scope, head, node, seen) @ self.resolve(sub, rest, node)
        key = scope.prefix + name
        if key in seen:
            raise SdfError(node.problem(f"the frames {' -> '.join(seen + (key,))} form a "
                                        f"cycle; one of them must be relative to another frame"),
                           source=node.file)
        if name in scope.nested:
            _, entry = scope.nested[name]
        elif name in scope.entries:
            entry = scope.entries[name]
        else:
            raise SdfError(node.problem(f"names the frame {name!r}, which is not a link, joint, "
                                        f"frame or model of model {scope.prefix or 'top'!r}"),
                           source=node.file)
        parent = self.resolve(scope, entry.relative_to, entry.node, seen + (key,))
        pose = parent @ entry.pose
        scope.cache[name] = pose
        return pose


def read_tree(path: str | Path) -> ModelTree:
    """The ModelTree of a `.sdf`, `.sdf.jinja` or model folder; every problem at once."""
    root, file, text = read(path)
    if root.tag != "sdf":
        raise SdfError(root.problem("the root element must be <sdf>"), source=str(file))
    models = root.findall("model")
    if not models:
        held = [m.attrib.get("name", "?") for w in root.findall("world") for m in
                w.findall("model")] + [i.get("uri", "?") or "?" for w in root.findall("world")
                                       for i in w.findall("include")]
        raise SdfError(root.problem(
            "holds no <model>" + (f" (a world holding {held}: pass the vehicle's own model)"
                                  if held else "")), source=str(file))
    model = models[0]
    version = root.attrib.get("version", "1.9")
    tree = ModelTree(model.attrib.get("name", file.stem), parse_pose(model.find("pose")), file,
                     version, files=[file], texts=[text])
    problems = Collector()
    reader = _Reader(tree, problems)
    top = _Scope("", _version(version), file.parent)
    reader.model(model, top)
    _finish(reader, top, tree, problems)
    problems.check(source=str(file))
    return tree


def _finish(reader: _Reader, top: _Scope, tree: ModelTree, problems: Collector) -> None:
    scopes = {"": (top, IDENTITY)}
    _collect(reader, top, IDENTITY, scopes, problems)
    for scope, node, name in reader.pending_links:
        try:
            local = name[len(scope.prefix):]
            tree.links[name] = _link(reader, scope, scopes[scope.prefix][1], node, local, name,
                                     problems)
        except SdfError as e:
            problems.problems.extend(e.problems)
    for scope, node, name in reader.pending_joints:
        try:
            joint = _joint(reader, scope, scopes[scope.prefix][1], node, name, tree, problems)
        except SdfError as e:
            problems.problems.extend(e.problems)
            continue
        if joint is not None:
            tree.joints[name] = joint
    for scope, at in scopes.values():
        for name, entry in scope.entries.items():
            if entry.kind == "frame":
                try:
                    tree.frames[scope.prefix + name] = at @ reader.resolve(scope, name,
                                                                           entry.node)
                except SdfError as err:
                    problems.problems.extend(err.problems)


def _collect(reader: _Reader, scope: _Scope, pose: Pose, out: dict[str, tuple[_Scope, Pose]],
             problems: Collector) -> None:
    for name, (sub, entry) in scope.nested.items():
        try:
            sub_pose = pose @ reader.resolve(scope, name, entry.node)
        except SdfError as e:
            problems.problems.extend(e.problems)
            sub_pose = pose
        out[sub.prefix] = (sub, sub_pose)
        _collect(reader, sub, sub_pose, out, problems)


def _link(reader: _Reader, scope: _Scope, model_pose: Pose, node: Node, local: str, name: str,
          problems: Collector) -> Link:
    pose = model_pose @ reader.resolve(scope, local, node)
    link = Link(name, pose, node)
    for child in node.children:
        if child.tag == "inertial":
            link.inertial = _inertial(child, pose, problems)
        elif child.tag == "collision":
            c = _collision(child, pose, reader, problems)
            if c is not None:
                link.collisions.append(c)
        elif child.tag == "sensor":
            link.sensors.append(child)
        elif child.tag == "visual":
            reader.skip(child, "visual only (the 3D view does not draw model meshes yet)")
        elif child.tag in ("gravity", "kinematic", "velocity_decay", "self_collide",
                           "enable_wind", "must_be_base_link"):
            if child.tag == "gravity" and child.text.strip().lower() in ("false", "0"):
                reader.skip(child, "a link without gravity is not modelled: gravity acts on it")
            elif child.tag == "kinematic" and child.text.strip().lower() in ("true", "1"):
                reader.skip(child, "a kinematic link is not modelled: it is read as dynamic")
            elif child.tag == "velocity_decay" and child.children:
                reader.skip(child, "velocity decay (a damping of the link) is not modelled")
        elif child.tag != "pose":
            reader.skip(child, "not modelled")
    return link


def _inertial(node: Node, link_pose: Pose, problems: Collector) -> Inertial | None:
    mass_node = node.find("mass")
    mass = 1.0 if mass_node is None else number(node, "mass")
    assert mass is not None
    if not mass > 0.0:
        problems.add((mass_node or node).where, "mass",
                     f"mass must be > 0 kg, got {mass!r}; give the link its mass (a massless "
                     f"link: remove its <inertial> and join it with a fixed joint)")
        return None
    frame = link_pose @ parse_pose(node.find("pose"))
    I_node = node.find("inertia")
    vals = {k: 0.0 for k in ("ixy", "ixz", "iyz")}
    vals.update({"ixx": 1.0, "iyy": 1.0, "izz": 1.0})
    if I_node is not None:
        for k in vals:
            v = number(I_node, k)
            if v is not None:
                vals[k] = v
    Il = np.array([[vals["ixx"], vals["ixy"], vals["ixz"]],
                   [vals["ixy"], vals["iyy"], vals["iyz"]],
                   [vals["ixz"], vals["iyz"], vals["izz"]]])
    eig = np.linalg.eigvalsh(Il)
    where = (I_node or node).where
    if eig[0] <= 0.0:
        problems.add(where, "inertia", f"the inertia is not positive definite (eigenvalues "
                     f"{np.round(eig, 12).tolist()} kg m^2); give ixx, iyy, izz > 0 and small "
                     f"enough products")
        return None
    if eig[2] > eig[0] + eig[1] + 1e-9 * eig[2]:
        problems.add(where, "inertia", f"the principal moments {np.round(eig, 12).tolist()} "
                     f"violate the triangle inequality (no rigid body has them); check the "
                     f"values")
        return None
    return Inertial(float(mass), frame.p.copy(), frame.R @ Il @ frame.R.T, node)


def _collision(node: Node, link_pose: Pose, reader: _Reader, problems: Collector
               ) -> Collision | None:
    geometry = node.find("geometry")
    shape = next((c for c in geometry.children), None) if geometry is not None else None
    if shape is None:
        problems.add(node.where, "collision", "has no <geometry>; give it a box, cylinder or "
                     "sphere")
        return None
    pose = link_pose @ parse_pose(node.find("pose"))
    if node.find("surface") is not None:
        reader.skip(node.find("surface"), "contact surface parameters (friction mu, bounce, "  # type: ignore[arg-type]
                    "ode/bullet) are not read: the Colliders take manta's default contact")
    try:
        if shape.tag == "box":
            size = floats(shape.find("size") or shape, 3, what="box size")
        elif shape.tag == "cylinder":
            size = (number(shape, "radius", 1.0), number(shape, "length", 1.0))  # type: ignore
        elif shape.tag == "sphere":
            size = (number(shape, "radius", 1.0),)  # type: ignore[assignment]
        else:
            reader.skip(shape, f"a {shape.tag} collision is not modelled (only box, cylinder and "
                        f"sphere become Colliders)")
            return None
    except SdfError as e:
        problems.problems.extend(e.problems)
        return None
    if any(not s > 0 for s in size):
        problems.add(shape.where, shape.tag, f"its size must be > 0, got {size}")
        return None
    return Collision(node.attrib.get("name", ""), shape.tag, tuple(float(s) for s in size), pose,
                     node)


def _joint(reader: _Reader, scope: _Scope, model_pose: Pose, node: Node, name: str,
           tree: ModelTree, problems: Collector) -> Joint | None:
    jtype = node.attrib.get("type", "")
    if jtype not in JOINT_TYPES:
        problems.add(node.where, "joint", f"type {jtype!r} is not an SDFormat joint type "
                     f"({', '.join(JOINT_TYPES)})")
        return None
    parent, child = node.get("parent"), node.get("child")
    bad = False
    for what, ref in (("parent", parent), ("child", child)):
        if not ref:
            problems.add(node.where, "joint", f"joint {name!r} has no <{what}>")
            bad = True
        elif ref != "world" and not (ref == "__model__" and what == "parent") and \
                (scope.prefix + ref) not in _link_names(reader):
            problems.add((node.find(what) or node).where, what,
                         f"joint {name!r}: its {what} {ref!r} is not a link of the model "
                         f"(links: {sorted(_link_names(reader))})")
            bad = True
    if bad:
        return None
    assert parent is not None and child is not None
    local = name[len(scope.prefix):]
    pose = model_pose @ reader.resolve(scope, local, node)
    axis_node = node.find("axis")
    axis = np.array([0.0, 0.0, 1.0])
    j = Joint(name, jtype, "world" if parent == "world" else scope.prefix + parent,
              scope.prefix + child, pose, axis, node)
    if axis_node is not None:
        xyz = axis_node.find("xyz")
        local_axis = np.array(floats(xyz, 3, what="axis xyz")) if xyz is not None else axis
        if np.linalg.norm(local_axis) < 1e-12:
            problems.add((xyz or axis_node).where, "xyz", "the joint axis is zero")
            return None
        local_axis = local_axis / np.linalg.norm(local_axis)
        j.axis = _axis_frame(reader, scope, model_pose, node, axis_node, xyz, pose) @ local_axis
        limit = axis_node.find("limit")
        if limit is not None:
            j.lower = number(limit, "lower", -np.inf)  # type: ignore[assignment]
            j.upper = number(limit, "upper", np.inf)  # type: ignore[assignment]
        dyn = axis_node.find("dynamics")
        if dyn is not None:
            j.damping = number(dyn, "damping", 0.0)  # type: ignore[assignment]
            j.friction = number(dyn, "friction", 0.0)  # type: ignore[assignment]
            j.spring_stiffness = number(dyn, "spring_stiffness", 0.0)  # type: ignore[assignment]
            j.spring_reference = number(dyn, "spring_reference", 0.0)  # type: ignore
    if jtype in ("revolute2", "ball", "universal", "screw", "gearbox"):
        reader.skip(node, f"a {jtype} joint is not modelled: its child is joined rigidly")
    return j


def _axis_frame(reader: _Reader, scope: _Scope, model_pose: Pose, joint: Node, axis_node: Node,
                xyz: Node | None, joint_pose: Pose) -> np.ndarray:
    """The rotation from the frame the axis is expressed in to the top model frame."""
    if scope.version < (1, 5):
        return model_pose.R
    if scope.version < (1, 7):
        upmf = axis_node.get("use_parent_model_frame", "false") or "false"
        return model_pose.R if upmf.strip().lower() in ("true", "1") else joint_pose.R
    expressed = xyz.attrib.get("expressed_in", "") if xyz is not None else ""
    if not expressed:
        return joint_pose.R
    return (model_pose @ reader.resolve(scope, expressed, xyz or joint)).R


def _link_names(reader: _Reader) -> set[str]:
    return {name for _, _, name in reader.pending_links}
