"""SDFormat files as trees of `Node`s that remember their file and line.

`read(path)` reads a `.sdf` / `.urdf`-free SDFormat file, a `.sdf.jinja` template (rendered
with the defaults of PX4's own generator, `scripts/jinja_gen.py`) or a model folder (its
`model.config` names the file, the newest `<sdf version>` first); `resolve_uri` finds
`model://name/...` on GZ_SIM_RESOURCE_PATH, IGN_GAZEBO_RESOURCE_PATH, GAZEBO_MODEL_PATH and
SDF_PATH. Line numbers of a template are those of its rendered text (jinja's `{%- -%}`
can shift them by the lines it swallows; the message says "rendered").
"""
from __future__ import annotations

import os
import xml.parsers.expat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from .errors import Problem, SdfError, SdfSyntaxError, SdfUriError

#: environment variables searched for `model://` URIs, in this order
MODEL_PATH_VARIABLES = ("GZ_SIM_RESOURCE_PATH", "IGN_GAZEBO_RESOURCE_PATH", "GAZEBO_MODEL_PATH",
                        "SDF_PATH")

#: the variables PX4-SITL_gazebo-classic's scripts/jinja_gen.py renders its templates with
PX4_JINJA_DEFAULTS = {
    "mavlink_tcp_port": 4560, "mavlink_udp_port": 14560, "serial_enabled": 0,
    "serial_device": "/dev/ttyACM0", "serial_baudrate": 921600, "mavlink_id": 1,
    "cam_component_id": 100, "gst_udp_host": "127.0.0.1", "gst_udp_port": 5600,
    "external_render_ip": "", "video_uri": "udp://127.0.0.1:5600", "mavlink_cam_udp_port": 14530,
    "udp_onboard_gimbal_host_ip": 13030, "udp_onboard_gimbal_port_remote": 13030, "hil_mode": 0,
    "ros_version": 0, "rospack": None,
}


@dataclass
class Node:
    """An XML element: tag, attributes, stripped text, children, and where it was read."""

    tag: str
    attrib: dict[str, str]
    file: str
    line: int
    text: str = ""
    children: list["Node"] = field(default_factory=list)

    @property
    def where(self) -> str:
        return f"{self.file}:{self.line}"

    def find(self, tag: str) -> "Node | None":
        return next((c for c in self.children if c.tag == tag), None)

    def findall(self, tag: str) -> list["Node"]:
        return [c for c in self.children if c.tag == tag]

    def get(self, tag: str, default: str | None = None) -> str | None:
        """The text of the first child `tag`, or `default` when there is none."""
        c = self.find(tag)
        return default if c is None else c.text

    def walk(self) -> Iterator["Node"]:
        yield self
        for c in self.children:
            yield from c.walk()

    def problem(self, message: str) -> Problem:
        return Problem(self.where, self.tag, message)


def parse_text(text: str, *, file: str) -> Node:
    """The root Node of `text`; malformed XML raises SdfSyntaxError naming file:line."""
    parser = xml.parsers.expat.ParserCreate()
    stack: list[Node] = []
    root: list[Node] = []
    texts: list[list[str]] = []

    def start(tag: str, attrib: dict[str, str]) -> None:
        node = Node(tag, dict(attrib), file, parser.CurrentLineNumber)
        (stack[-1].children if stack else root).append(node)
        stack.append(node)
        texts.append([])

    def end(tag: str) -> None:
        node = stack.pop()
        node.text = "".join(texts.pop()).strip()

    def chars(data: str) -> None:
        if texts:
            texts[-1].append(data)

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = chars
    try:
        parser.Parse(text, True)
    except xml.parsers.expat.ExpatError as e:
        raise SdfSyntaxError(Problem(f"{file}:{e.lineno}", "xml",
                                     f"malformed XML: {xml.parsers.expat.ErrorString(e.code)} "
                                     f"(column {e.offset + 1}); fix the file"),
                             source=file) from None
    if not root:
        raise SdfSyntaxError(Problem(f"{file}:1", "xml", "empty document"), source=file)
    return root[0]


def render_template(path: Path) -> str:
    """A `.sdf.jinja` rendered as PX4's generator does, with its default variables."""
    import jinja2
    import numpy as np
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(path.parent)))
    try:
        return env.get_template(path.name).render({"np": np, **PX4_JINJA_DEFAULTS})
    except jinja2.TemplateError as e:
        line = getattr(e, "lineno", None) or 1
        raise SdfSyntaxError(Problem(f"{path}:{line}", "jinja",
                                     f"the template does not render: {e}"),
                             source=str(path)) from None


def model_file(folder: Path) -> Path:
    """The SDF file of a model folder: the one its `model.config` names (newest version
    first), its `.jinja` template when only that exists, else `model.sdf`."""
    config = folder / "model.config"
    names: list[tuple[tuple[int, ...], str]] = []
    if config.is_file():
        root = parse_text(config.read_text(encoding="utf-8"), file=str(config))
        for sdf in root.findall("sdf"):
            version = tuple(int(v) for v in sdf.attrib.get("version", "0").split(".")
                            if v.isdigit())
            names.append((version, sdf.text))
    names.sort(reverse=True)
    for _, name in names + [((), "model.sdf")]:
        for candidate in (folder / name, folder / (name + ".jinja")):
            if candidate.is_file():
                return candidate
    raise SdfUriError(Problem(f"{folder}", "model.config",
                              f"no SDF file in this model folder (looked for "
                              f"{[n for _, n in names] + ['model.sdf']}, and .jinja templates)"),
                      source=str(folder))


def read(path: str | Path) -> tuple[Node, Path, str]:
    """(root Node, the file read, its text): a file, a template or a model folder."""
    p = Path(path)
    if p.is_dir():
        p = model_file(p)
    if not p.is_file():
        raise SdfUriError(Problem(str(p), "file", "no such file; pass a .sdf, a .sdf.jinja or a "
                                  "model folder"), source=str(path))
    text = render_template(p) if p.name.endswith(".jinja") else p.read_text(encoding="utf-8")
    label = f"{p} (rendered)" if p.name.endswith(".jinja") else str(p)
    return parse_text(text, file=label), p, text


def search_paths() -> list[Path]:
    out: list[Path] = []
    for var in MODEL_PATH_VARIABLES:
        for item in os.environ.get(var, "").split(os.pathsep):
            if item and Path(item) not in out:
                out.append(Path(item))
    return out


def resolve_uri(uri: str, *, base: Path, node: Node) -> Path:
    """The file or folder a URI names: `model://name/rest` on the search paths (also each
    path's `models/` folder), `file://...`, or a path relative to `base` (the including
    file's folder). Unknown: SdfUriError listing the paths searched."""
    if uri.startswith("model://"):
        rest = uri[len("model://"):]
        tried = []
        for root in search_paths():
            for folder in (root, root / "models"):
                candidate = folder / rest
                tried.append(str(candidate))
                if candidate.exists():
                    return candidate
        env = ", ".join(f"{v}={os.environ.get(v, '')!r}" for v in MODEL_PATH_VARIABLES)
        raise SdfUriError(node.problem(
            f"unknown URI {uri!r}: not found in {tried or 'no search path'} ({env}); put the "
            f"folder holding '{rest.split('/')[0]}' on GZ_SIM_RESOURCE_PATH or "
            f"GAZEBO_MODEL_PATH"), source=node.file)
    local = uri[len("file://"):] if uri.startswith("file://") else uri
    candidate = Path(local) if Path(local).is_absolute() else base / local
    if not candidate.exists():
        raise SdfUriError(node.problem(f"unknown URI {uri!r}: {candidate} does not exist"),
                          source=node.file)
    return candidate


def floats(node: Node, count: int, *, what: str | None = None) -> tuple[float, ...]:
    """`count` numbers from the node's text; a wrong count or a non-number is an SdfError."""
    try:
        values = tuple(float(v) for v in node.text.split())
    except ValueError:
        values = ()
    if len(values) != count:
        raise SdfError(node.problem(f"{what or node.tag} must be {count} numbers, got "
                                    f"{node.text!r}"), source=node.file)
    return values


def number(node: Node, tag: str, default: float | None = None) -> float | None:
    """The child `tag` as a float (`default` when absent); not a number is an SdfError."""
    c = node.find(tag)
    if c is None:
        return default
    try:
        return float(c.text)
    except ValueError:
        raise SdfError(c.problem(f"must be a number, got {c.text!r}"), source=c.file) from None
