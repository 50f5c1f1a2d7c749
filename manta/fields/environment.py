"""The uniform environment fields: gravity, magnetic, density (with a free surface), flow."""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..ir.frames import WorldFrame
from ..ir.module import finite_vec3
from ..ir.values import Scalar, Vec3
from .base import Field
from .wind import Dryden, Gust, filter_output, one_minus_cosine


def _vec(v: Any, who: str, what: str) -> tuple[float, float, float]:
    return finite_vec3(v, who=who, what=what, frame="world ENU")


class GravityField(Field):
    """Uniform gravity `g` (m/s^2, world ENU) plus every GravitySource on other crafts."""

    def __init__(self, g: Any = (0.0, 0.0, -9.81)) -> None:
        super().__init__()
        self.g = _vec(g, "GravityField", "g")

    @classmethod
    def empty(cls) -> "GravityField":
        return cls(g=(0.0, 0.0, 0.0))

    def sample(self, p: Vec3, trace: Any, exclude: str | None) -> Vec3:
        g = Vec3[WorldFrame].constant(self.g)
        for src in self.sources:
            if src.craft_name != exclude:
                g = g + src.acceleration_at(p, trace)
        return g


class MagneticField(Field):
    """Uniform magnetic flux density `B` (tesla, world ENU) plus every MagneticSource."""

    def __init__(self, B: Any = (0.0, 2.1e-5, -4.3e-5)) -> None:
        super().__init__()
        self.B = _vec(B, "MagneticField", "B")

    @classmethod
    def empty(cls) -> "MagneticField":
        return cls(B=(0.0, 0.0, 0.0))

    def sample(self, p: Vec3, trace: Any, exclude: str | None) -> Vec3:
        b = Vec3[WorldFrame].constant(self.B)
        for src in self.sources:
            b = b + src.field_at(p, trace)
        return b


class DensityField(Field):
    """Fluid density (kg/m^3). Uniform `rho`, or water below a free `surface` (world z):
    `rho` below and `rho_above` above, blended smoothly over `thickness` metres."""

    def __init__(self, rho: float = 1.225, *, surface: float | None = None,
                 rho_above: float = 1.225, thickness: float = 0.01) -> None:
        super().__init__()
        for what, v in (("rho", rho), ("rho_above", rho_above)):
            if not (np.isfinite(float(v)) and float(v) >= 0):
                raise ValueError(f"DensityField: {what} must be >= 0 kg/m^3, got {v!r}")
        if thickness <= 0:
            raise ValueError(f"DensityField: thickness must be > 0 m, got {thickness!r}")
        self.rho, self.surface = float(rho), surface
        self.rho_above, self.thickness = float(rho_above), float(thickness)

    @classmethod
    def empty(cls) -> "DensityField":
        return cls(rho=0.0)

    def sample(self, p: Vec3, trace: Any, exclude: str | None) -> Scalar:
        if self.surface is None:
            return Scalar(self.rho)
        # 0 below the surface, 1 above, smooth (tanh) in between.
        above = 0.5 * (1 + ca.tanh((p.sx[2] - self.surface) / self.thickness))
        return Scalar(self.rho + (self.rho_above - self.rho) * above)


class FlowField(Field):
    """Velocity of the surrounding air or water (m/s, world ENU): wind or current.

    `velocity` is the mean. Optional, keyword-only (manta.fields.wind has the formulas):
    - `gusts`: 1-cosine `Gust`s (start, duration, amplitude), added to the mean;
    - `turbulence`: a `Dryden` (MIL-F-8785C / MIL-HDBK-1797), its forming filters riding
      each craft;
    - `live=True`: the mean, one more gust and the turbulence's scale are live Parameters,
      settable during a flight without a retrace (`live_parameters`, `settings`).
    With `live` or `turbulence`, `World.finalize()` mounts on each craft a massless part
    named `wind` (`manta.parts.environment.WindState`) that holds those parameters and the
    filter states, and outputs `<craft>.wind.velocity`, the wind it feels. Without either,
    the field is the constant it always was (plus its gusts). The field is uniform in space:
    every part of a craft feels the same wind (the turbulence's gradients, p, q and r, are
    not modelled).
    """

    #: The name of the part World.finalize() mounts on each craft of a live or turbulent field.
    PART_NAME = "wind"

    def __init__(self, velocity: Any = (0.0, 0.0, 0.0), *, gusts: Any = (),
                 turbulence: Dryden | None = None, live: bool = False) -> None:
        super().__init__()
        self.velocity = _vec(velocity, "FlowField", "velocity")
        self.gusts = tuple(gusts)
        bad = [g for g in self.gusts if not isinstance(g, Gust)]
        if bad:
            raise TypeError(f"FlowField: gusts takes manta.fields.Gust(start=, duration=, "
                            f"amplitude=) items, got {bad!r}.")
        if turbulence is not None and not isinstance(turbulence, Dryden):
            raise TypeError(f"FlowField: turbulence takes a manta.fields.Dryden(...), got "
                            f"{turbulence!r}.")
        self.turbulence = turbulence
        self.live = bool(live)
        #: craft name -> its WindState part, set by World.finalize() (manta.parts.environment)
        self.riders: dict[str, Any] = {}

    @classmethod
    def empty(cls) -> "FlowField":
        return cls()

    @property
    def rides_crafts(self) -> bool:
        """Whether each craft carries a `wind` part (live parameters or turbulence states)."""
        return self.live or self.turbulence is not None

    # -- the user's side ----------------------------------------------------------------
    def live_parameters(self, world: Any) -> list[str]:
        """The parameter names to promote (`Sim(world, dt, parameters=...)`) for every craft
        of `world`: `<craft>.wind.mean`, `gust_start`, `gust_duration`, `gust_amplitude` and
        `turbulence_scale`."""
        if not self.live:
            raise ValueError("FlowField.live_parameters: this field was made without "
                             "live=True; make it FlowField(..., live=True) to set the wind "
                             "during a flight.")
        return [f"{c.name}.{self.PART_NAME}.{k}" for c in world.crafts for k in LIVE]

    def settings(self, world: Any, *, mean: Any = None, gust: Gust | None = None,
                 turbulence_scale: float | None = None) -> dict[str, Any]:
        """The `sim.set_parameters` values that set the wind of every craft of `world`: a
        new `mean` (m/s, world ENU), a live `gust` (replacing the previous live one; a Gust
        whose start lies in the past has passed) and the `turbulence_scale` (1 = as
        specified, 0 = calm)."""
        values: dict[str, Any] = {}
        if mean is not None:
            values["mean"] = _vec(mean, "FlowField.settings", "mean")
        if gust is not None:
            if not isinstance(gust, Gust):
                raise TypeError(f"FlowField.settings: gust takes a Gust, got {gust!r}.")
            values.update(gust_start=gust.start, gust_duration=gust.duration,
                          gust_amplitude=gust.amplitude)
        if turbulence_scale is not None:
            s = float(turbulence_scale)
            if not (np.isfinite(s) and s >= 0):
                raise ValueError(f"FlowField.settings: turbulence_scale must be >= 0, got "
                                 f"{turbulence_scale!r}.")
            values["turbulence_scale"] = s
        names = set(self.live_parameters(world))
        return {n: v for c in world.crafts for k, v in values.items()
                if (n := f"{c.name}.{self.PART_NAME}.{k}") in names}

    # -- the trace's side ---------------------------------------------------------------
    def sample(self, p: Vec3, trace: Any, exclude: str | None) -> Vec3:
        rider = self.riders.get(exclude) if exclude is not None else None
        if rider is None or exclude is None:
            return self._static(trace)
        t = trace.t.sx
        v = self._live(trace, exclude, "mean") + self._gusts(t)
        shape = one_minus_cosine(t, self._live(trace, exclude, "gust_start"),
                                 self._live(trace, exclude, "gust_duration"))
        v = v + self._live(trace, exclude, "gust_amplitude") * shape
        if self.turbulence is not None:
            v = v + self.turbulence_velocity(trace, exclude)
        return Vec3[WorldFrame](v)

    def _static(self, trace: Any) -> Vec3:
        """The wind of a craft without a wind part: the mean and the static gusts."""
        if not self.gusts:
            return Vec3[WorldFrame].constant(self.velocity)
        return Vec3[WorldFrame](ca.DM(self.velocity) + self._gusts(trace.t.sx))

    def _gusts(self, t: Any) -> Any:
        out: Any = ca.DM.zeros(3, 1)
        for g in self.gusts:
            out = out + ca.DM(g.amplitude) * one_minus_cosine(t, g.start, g.duration)
        return out

    def _live(self, trace: Any, craft: str, name: str) -> Any:
        """A live parameter of the craft's wind part: its graph input where promoted, else
        its value."""
        key = f"{craft}.{self.PART_NAME}.{name}"
        if key in trace.params:
            return trace.params[key]
        return ca.DM(np.atleast_1d(np.asarray(getattr(self.riders[craft], name), dtype=float)))

    def turbulence_velocity(self, trace: Any, craft: str) -> Any:
        """The Dryden velocity (3x1, world ENU) the craft's filter states give this tick."""
        assert self.turbulence is not None
        q = f"{craft}.{self.PART_NAME}"
        x1, x2 = trace.state[f"{q}.turb_x1"], trace.state[f"{q}.turb_x2"]
        altitude = trace.craft_kinematics(craft).position.sx[2]
        sigma, _ = self.turbulence.intensities(altitude)
        scale = self._live(trace, craft, "turbulence_scale")
        axes = ca.DM(self.turbulence.axes(self.velocity))
        uvw = ca.vertcat(*(sigma[k] * filter_output(x1[k], x2[k], k) for k in range(3)))
        return ca.mtimes(axes.T, uvw) * scale


#: The live parameters of a craft's wind part (manta.parts.environment.WindState).
LIVE = ("mean", "gust_start", "gust_duration", "gust_amplitude", "turbulence_scale")
