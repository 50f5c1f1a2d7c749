"""The physical events of a scenario (manta's truth changes): a motor's thrust fraction, the
wind, any promoted parameter. Each is a set of live parameters (`Sim(world, parameters=...)`,
`sim.set_parameters`), promoted when the flight's Sim is built and set while it flies.

- `motor` (number k, the autopilot's motor k = controls[k - 1] / SERVOk): the thruster that
  channel drives. Its `thrust_fraction` where the part has one (engineer C's live parameter),
  else its `force`, `torque`, `force_quadratic` and `torque_quadratic` scaled by the fraction
  (the thrust and the rotor's reaction torque together: the same physics for a Thruster).
- `wind`: the world's wind parameters (engineer C's manta field; see `wind_parameters`).
- `parameters`: the names and values as given.
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from .spec import Event, Scenario

THRUST_FRACTION = "thrust_fraction"
SCALED = ("force", "torque", "force_quadratic", "torque_quadratic")


class PhysicsError(ValueError):
    """A physical event the model cannot take (named with the scenario's key and the fix)."""


def thrusters(world: Any, craft: str) -> dict[str, Any]:
    """The thruster parts of `craft` (parts with a `throttle` input and a `force` parameter),
    by qualified name, in declaration order."""
    c = world.craft(craft)
    out = {}
    for part in c.parts():
        if "throttle" in part.input_declarations() and "force" in part.parameter_declarations():
            out[c.qualified(part)] = part
    return out


def promoted_names(scenario: Scenario, world: Any, craft: str) -> list[str]:
    """Every parameter the scenario's events set, to promote when the Sim is built, and the
    thrusters' (and a wind field's) always: a test may fail a motor or change the wind
    mid-flight (`Flight.apply`) without the scenario saying so."""
    names = list(scenario.parameters())
    for q, part in thrusters(world, craft).items():     # a handful of numbers
        decl = part.parameter_declarations()
        own = [THRUST_FRACTION] if THRUST_FRACTION in decl else \
            [k for k in SCALED if k in decl and decl[k].manifold is not None]
        names += [f"{q}.{k}" for k in own]
    if any(e.kind == "wind" for e in scenario.events):
        names += wind_names(world)      # a PhysicsError without a wind field
    else:
        try:
            names += wind_names(world)
        except PhysicsError:
            pass                        # no wind field: no wind event can be applied
    return list(dict.fromkeys(names))


def wind_field(world: Any) -> Any:
    """The world's FlowField (engineer C's wind), or None."""
    from manta.fields import FlowField
    f = world.fields.get(FlowField)
    return None if f is None or getattr(f, "implicit", False) else f


def prepare_wind(scenario: Scenario, world: Any) -> Any:
    """Before the Sim is built: a scenario with wind events flies in a live wind field (the
    world's own FlowField made live, or a calm one added), with Dryden turbulence of the
    strongest severity its events ask for (scaled 0 until an event turns it on). The field."""
    from manta.fields import Dryden, FlowField
    winds = [e for e in scenario.events if e.kind == "wind"]
    if not winds:
        return wind_field(world)
    field = wind_field(world)
    if field is None:
        field = world.add(FlowField(live=True))
    field.live = True
    wanted = [e.values["turbulence"] for e in winds if e.values.get("turbulence") is not None]
    if wanted and field.turbulence is None:
        strongest = max(wanted, key=_w20)
        field.turbulence = Dryden(severity=strongest) if isinstance(strongest, str) else \
            Dryden(w20=float(strongest), probability=1e-3)
    return field


KT = 1852.0 / 3600.0        # m/s per knot (Dryden's W20 is in knots)


def _w20(turbulence: Any) -> float:
    """W20 in m/s of a severity name or a number (m/s)."""
    from manta.fields.wind import SEVERITY
    return SEVERITY[turbulence][0] * KT if isinstance(turbulence, str) else float(turbulence)


def wind_names(world: Any) -> list[str]:
    """The world's live wind parameters (engineer C's FlowField, live=True), or a
    PhysicsError saying how to give the world one."""
    field = wind_field(world)
    if field is None or not field.live:
        raise PhysicsError("a wind event needs a wind the world can change in flight: a live "
                           "FlowField (manta.fields.FlowField(..., live=True); `manta docs "
                           "scenarios`, \"Wind\")")
    return list(field.live_parameters(world))


def wind_values(world: Any, values: Mapping[str, Any], now: float) -> dict[str, Any]:
    """The live wind parameters for a wind event starting at sim time `now` (s)."""
    from manta.fields import Gust
    field = wind_field(world)
    if field is None or not field.live:
        raise PhysicsError("a wind event needs a live FlowField; see wind_names")
    kw: dict[str, Any] = {}
    if values.get("mean") is not None:
        kw["mean"] = values["mean"]
    if values.get("gust") is not None:
        kw["gust"] = Gust(start=now, duration=values.get("gust_length") or 2.0,
                          amplitude=values["gust"])
    if values.get("turbulence") is not None:
        base = field.turbulence
        ratio = 1.0
        if base is not None and getattr(base, "w20", None):
            ratio = _w20(values["turbulence"]) / float(base.w20)
        kw["turbulence_scale"] = ratio * float(values.get("turbulence_scale") or 1.0)
    elif values.get("turbulence_scale") is not None:
        kw["turbulence_scale"] = float(values["turbulence_scale"])
    return dict(field.settings(world, **kw))


def calm_turbulence(world: Any) -> dict[str, Any]:
    """The turbulence off (scale 0): where a scenario's turbulence starts, before its event."""
    field = wind_field(world)
    if field is None or not field.live or field.turbulence is None:
        return {}
    return dict(field.settings(world, turbulence_scale=0.0))


class Physics:
    """Applies the physical events to a Sim as the timeline reaches them."""

    def __init__(self, events: Sequence[Event], *, world: Any, craft: str,
                 motors: Mapping[int, str]) -> None:
        """`motors`: the autopilot's motor number (1-based) -> the thruster input it drives."""
        self.events = [e for e in events if e.kind in ("motor", "wind", "parameters")]
        self.world, self.craft, self.motors = world, craft, dict(motors)
        self._kept: dict[int, dict[str, np.ndarray]] = {}     # event -> the values it changed
        parts = thrusters(world, craft)
        for e in self.events:
            if e.kind == "motor":
                self._motor_part(e, parts)      # every motor named is checked before flying

    def _motor_part(self, e: Event, parts: Mapping[str, Any]) -> tuple[str, Any]:
        k = e.values["motor"]
        name = self.motors.get(k)
        if name is None:
            raise PhysicsError(f"{e.where}.motor: motor {k} drives nothing; the craft's motors "
                               f"are {sorted(self.motors)} (controls[k - 1] -> "
                               f"{dict(sorted(self.motors.items()))})")
        q = name.rsplit(".", 1)[0]
        if q not in parts:
            raise PhysicsError(f"{e.where}.motor: motor {k} drives {name!r}, which is not a "
                               f"thruster's throttle; thrusters: {list(parts)}")
        return q, parts[q]

    def values(self, e: Event, nominal: Mapping[str, Any], now: float = 0.0
               ) -> dict[str, Any]:
        """The parameters event `e` sets when it starts; `nominal` holds the Sim's values
        before it (a thrust fraction scales the thrust the craft has, dispersed or not)."""
        if e.kind == "parameters":
            return dict(e.values["set"])
        if e.kind == "motor":
            q, part = self._motor_part(e, thrusters(self.world, self.craft))
            f = e.values["fraction"]
            decl = part.parameter_declarations()
            if THRUST_FRACTION in decl:
                return {f"{q}.{THRUST_FRACTION}": f}
            return {f"{q}.{k}": f * np.asarray(nominal[f"{q}.{k}"], dtype=float)
                    for k in SCALED if k in decl and decl[k].manifold is not None}
        return wind_values(self.world, e.values, now)

    def names(self, e: Event) -> list[str]:
        """The parameters event `e` changes (what it restores at its end)."""
        if e.kind == "parameters":
            return list(e.values["set"])
        if e.kind == "motor":
            q, part = self._motor_part(e, thrusters(self.world, self.craft))
            decl = part.parameter_declarations()
            return [f"{q}.{THRUST_FRACTION}"] if THRUST_FRACTION in decl else \
                [f"{q}.{k}" for k in SCALED if k in decl and decl[k].manifold is not None]
        return list(wind_values(self.world, e.values, 0.0))

    def update(self, t: float, set_parameters: Any, read: Any, now: float = 0.0
               ) -> list[Event]:
        """Start and end the events due at `t` (s after the mission start; -inf before it;
        `now` the sim time): at its start an event keeps the values it changes (`read()`: the
        Sim's parameters) and puts them back at its end. The events started."""
        started = []
        for i, e in enumerate(self.events):
            on = (e.at == 0 or t >= e.at) and (e.until is None or t < e.until)
            if on == (i in self._kept):
                continue
            if on:
                current = read()
                kept = {k: np.array(current[k]) for k in self.names(e)}
                set_parameters(self.values(e, kept, now))
                self._kept[i] = kept
                started.append(e)
            else:
                set_parameters(self._kept.pop(i))
        return started
