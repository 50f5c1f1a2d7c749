"""Watching a SITL flight in 3D: an observer that logs it to Rerun (`manta sitl --rrd FILE`,
live to a running viewer with `--rerun-connect`). The entities are manta.view's: each craft's
pose under `world/<craft>`, its path under `paths/<craft>`, part frames and camera frusta (a
MODEL.py's world), thrust vectors from the autopilot's motor commands, and every signal the
bridge reads as a time series under `timeseries/`, on the sim clock (timeline `sim`). The
command line's options for it are bridge/cli/observers.py's.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .log import craft_view

if TYPE_CHECKING:
    from manta.world import World

PATH_EVERY_S = 1.0   # the path so far is re-logged once per simulated second


class RerunFlight:
    """Observer: the flight as a Rerun recording at `rate` Hz of sim time."""

    def __init__(self, path: str | Path | None = None, *, connect: str | None = None,
                 world: World | None = None, rate: float = 50.0) -> None:
        from manta.view import open_stream
        import rerun as rr
        self.rr, self.world, self.rate = rr, world, rate
        self.rec = open_stream(path, connect=connect, application="manta_sitl")
        self.path = None if path is None else Path(path)
        self.sessions = 0
        self._tracks: dict[str, list] = {}

    def on_session_start(self, links: Any, dt_us: int) -> None:
        from manta.view.recording import log_parts
        self.sessions += 1
        self._every = max(1, round(1e6 / (self.rate * dt_us)))
        self._path_every = max(1, round(PATH_EVERY_S * 1e6 / dt_us))
        self._tracks = {link.mapping.craft: [] for link in links}
        if self.sessions == 1:
            from manta.view.recording import layout
            self.rec.send_blueprint(layout(list(self._tracks)))
        if self.world is not None:
            for link in links:
                log_parts(self.rec, self.world, link.mapping.craft)
        self.rec.log("sessions", self.rr.TextLog(f"session {self.sessions} started"))

    def on_tick(self, n: int, time_us: int, values: Any, links: Any) -> None:
        if n % self._every:
            return
        rr, rec = self.rr, self.rec
        rec.set_time("sim", duration=time_us * 1e-6)
        for link in links:
            craft = link.mapping.craft
            pos, _, att = craft_view(link, values)
            quat = None if att is None else [att[1], att[2], att[3], att[0]]
            rec.log(f"world/{craft}", rr.Transform3D(translation=pos, quaternion=quat))
            track = self._tracks.setdefault(craft, [])
            track.append(list(pos))
            if n % self._path_every == 0:
                rec.log(f"paths/{craft}", rr.LineStrips3D([track]))
            self._log_commands(link, craft)
        for name, v in values.items():  # an FMU's names may carry [i]: escaped
            rec.log(f"timeseries/{rr.escape_entity_path_part(name)}",
                    rr.Scalars(np.asarray(v, float)))

    def _log_commands(self, link: Any, craft: str) -> None:
        """The autopilot's motor commands, and with a world their thrust vectors."""
        from manta.view.recording import THRUST_SCALE, thrust_vector, thrusters
        rr = self.rr
        parts = {f"{craft}.{p.name}.throttle": p for p in thrusters(self.world, craft)} \
            if self.world is not None else {}
        controls: Any = getattr(link, "controls", None)   # a link's command vector, if any
        for a in getattr(link.mapping, "actuators", ()) if controls is not None else ():
            u = float(controls[a.index])
            self.rec.log(f"timeseries/{rr.escape_entity_path_part(a.name)}", rr.Scalars(u))
            part = parts.get(a.name)
            if part is not None:
                f = thrust_vector(part, np.array([u]))[0] * THRUST_SCALE
                self.rec.log(f"world/{craft}/{part.name}/thrust", rr.Arrows3D(vectors=[f]))

    def on_session_end(self, summary: Any) -> None:
        for craft, track in self._tracks.items():
            if track:
                self.rec.log(f"paths/{craft}", self.rr.LineStrips3D([track]))
        self.rec.flush()

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
