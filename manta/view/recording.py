"""A run, a batch or a flight as a Rerun recording, on the sim clock (timeline `sim`).

Entities (world frame ENU, `world` carries Rerun's right-handed z-up view coordinates):

- `world/<craft>`: the craft's pose (Transform3D, translation and attitude) over time;
- `paths/<craft>`: the path flown (LineStrips3D, world frame);
- `world/<craft>/<part>`: each part's frame at its mount point (static axes, craft frame);
- `world/<craft>/<thruster>/thrust`: the thrust vector over time (Arrows3D, 0.02 m per N);
- `world/<craft>/<camera>`: a camera's frustum (Pinhole, optical axis +x, FLU), with its
  bounding-box outputs as Boxes2D in the image;
- `timeseries/<slot>`: every output (and state and input) as Scalars, one series per component.

A batch (`BatchTrajectory`) is logged copy by copy under `world/run<i>/...` (the first
`max_copies`), each with its pose, path and frames, the time series of copy 0 only.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable

import numpy as np

from .plot import craft_names

if TYPE_CHECKING:
    from ..parts.base import Part
    from ..world import World

RERUN_MISSING = ("manta's 3D view needs Rerun: pip install 'manta-sim[view]' (or pip install "
                 "rerun-sdk)")
TIMELINE = "sim"
THRUST_SCALE = 0.02      # m of arrow per N of thrust
AXIS_LENGTH = 0.08       # m: the part frames' axes


def _rerun() -> Any:
    try:
        import rerun
    except ImportError as e:
        raise ImportError(RERUN_MISSING) from e
    return rerun


def open_stream(path: str | Path | None = None, *, connect: str | None = None,
                application: str = "manta") -> Any:
    """A Rerun RecordingStream writing to `path` (.rrd) and/or streaming to a running viewer
    (`connect`: its gRPC url, or "" for the default one on this machine)."""
    rr = _rerun()
    if path is None and connect is None:
        raise ValueError("manta view: pass a .rrd path, connect=URL, or both")
    rec = rr.RecordingStream(application)
    sinks = []
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(str(path)))
    if connect is not None:
        sinks.append(rr.GrpcSink(connect) if connect else rr.GrpcSink())
    rec.set_sinks(*sinks)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    return rec


def to_rerun(traj: Any, path: str | Path | None = None, *, world: "World | None" = None,
             connect: str | None = None, max_copies: int = 16) -> Path | None:
    """Write `traj` (a Trajectory or BatchTrajectory) as a Rerun recording; with `world` (the
    world it ran) also each part's frame, thrust vectors and camera frusta. Returns `path`."""
    rec = open_stream(path, connect=connect)
    rec.send_blueprint(layout(craft_names(traj)))
    copies = range(min(traj.batch, max_copies)) if hasattr(traj, "copy") else [None]
    for i in copies:
        run = traj if i is None else traj.copy(i)
        prefix = "world" if i is None else f"world/run{i}"
        log_run(rec, run, world=world, prefix=prefix, paths="paths" if i is None
                else f"paths/run{i}", series=i in (None, 0))
    rec.flush()
    rec.disconnect()
    return None if path is None else Path(path)


def layout(crafts: list[str]) -> Any:
    """The viewer's default layout: the 3D scene beside each craft's position and attitude
    over time (every other series stays one click away in the streams panel)."""
    import rerun.blueprint as rrb
    plots = [rrb.TimeSeriesView(name=f"{c}.{what}", origin=f"/timeseries/{c}.{what}")
             for c in crafts for what in ("position", "velocity")]
    scene = rrb.Spatial3DView(name="world (ENU)", origin="/", contents=["/world/**", "/paths/**"])
    body = rrb.Horizontal(scene, rrb.Vertical(*plots), column_shares=[3, 2]) if plots else scene
    return rrb.Blueprint(body, rrb.BlueprintPanel(state="collapsed"),
                         rrb.SelectionPanel(state="collapsed"),
                         rrb.TimePanel(timeline=TIMELINE, state="collapsed"))


def log_run(rec: Any, traj: Any, *, world: "World | None", prefix: str = "world",
            paths: str = "paths", series: bool = True) -> None:
    """One unbatched trajectory into `rec` (see the module docstring for the entities)."""
    rr = _rerun()
    time = [rr.TimeColumn(TIMELINE, duration=np.asarray(traj.t, float))]
    for craft in craft_names(traj):
        pos = np.asarray(traj.states[f"{craft}.position"], float)
        quat = traj.states.get(f"{craft}.attitude")
        xyzw = (np.tile([0.0, 0.0, 0.0, 1.0], (len(pos), 1)) if quat is None
                else np.asarray(quat, float)[:, [1, 2, 3, 0]])
        rec.send_columns(f"{prefix}/{craft}", indexes=time,
                         columns=rr.Transform3D.columns(translation=pos, quaternion=xyzw))
        rec.log(f"{paths}/{craft}", rr.LineStrips3D([pos]), static=True)
        if world is not None:
            log_parts(rec, world, craft, prefix=prefix)
            _log_thrust(rec, traj, world, craft, prefix, time)
            _log_boxes(rec, traj, world, craft, prefix, time)
    if series:
        for kind in (traj.outputs, traj.states, traj.inputs):
            for name, values in kind.items():
                v = np.asarray(values, float).reshape(len(traj.t), -1)
                rec.send_columns(f"timeseries/{name}", indexes=time,
                                 columns=rr.Scalars.columns(scalars=v))


def mount(part: Part) -> tuple[float, float, float]:
    from ..parts.tree import mount_offset
    return mount_offset(part)


def log_parts(rec: Any, world: "World", craft: str, *, prefix: str = "world") -> None:
    """Static: every part's frame at its mount point; cameras as frusta (Pinhole)."""
    rr = _rerun()
    from ..parts.sensor.camera import ProjectiveCamera
    for part in world.craft(craft).parts():
        entity = f"{prefix}/{craft}/{part.name}"
        rec.log(entity, rr.Transform3D(translation=mount(part)),
                rr.TransformAxes3D(AXIS_LENGTH), static=True)
        if isinstance(part, ProjectiveCamera):
            rec.log(entity, rr.Pinhole(resolution=[float(part.width), float(part.height)],
                                       focal_length=[float(part.fx), float(part.fy)],
                                       principal_point=[float(part.cx), float(part.cy)],
                                       camera_xyz=rr.ViewCoordinates.FLU, image_plane_distance=0.3),
                    static=True)


def thrusters(world: "World", craft: str) -> Iterable[Any]:
    from ..parts.actuation.thruster import Thruster
    return [p for p in world.craft(craft).parts() if isinstance(p, Thruster)]


def thrust_vector(part: Any, throttle: np.ndarray) -> np.ndarray:
    """(K, 3) force of a Thruster (its frame) at these throttles, noise aside."""
    u = np.asarray(throttle, float).reshape(-1, 1)
    return (np.asarray(part.force, float) * u + np.asarray(part.force_quadratic, float) * u * u)


def _log_thrust(rec: Any, traj: Any, world: "World", craft: str, prefix: str,
                time: list) -> None:
    rr = _rerun()
    for part in thrusters(world, craft):
        name = f"{craft}.{part.name}.throttle"
        if name in traj.inputs:
            f = thrust_vector(part, traj.inputs[name]) * THRUST_SCALE
            rec.send_columns(f"{prefix}/{craft}/{part.name}/thrust", indexes=time,
                             columns=rr.Arrows3D.columns(vectors=f))


def _log_boxes(rec: Any, traj: Any, world: "World", craft: str, prefix: str,
               time: list) -> None:
    """Each BBoxCamera's boxes (one per target) in its image, where the target is visible."""
    rr = _rerun()
    from ..parts.sensor.camera import BBoxCamera
    for cam in (p for p in world.craft(craft).parts() if isinstance(p, BBoxCamera)):
        base = f"{craft}.{cam.name}."
        targets = sorted({k[len(base):-len("_xmin")] for k in traj.outputs
                          if k.startswith(base) and k.endswith("_xmin")})
        for target in targets:
            get = lambda c: np.asarray(traj.outputs[f"{base}{target}_{c}"], float)  # noqa: E731
            vis = get("vis") > 0.5
            lo = np.stack([get("xmin"), get("ymin")], axis=-1)
            hi = np.stack([get("xmax"), get("ymax")], axis=-1)
            half = (hi - lo) / 2
            half[~vis] = 0.0  # not seen: an empty box
            rec.send_columns(f"{prefix}/{craft}/{cam.name}/{target}", indexes=time,
                             columns=rr.Boxes2D.columns(centers=(lo + hi) / 2, half_sizes=half))
