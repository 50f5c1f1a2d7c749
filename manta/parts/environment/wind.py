"""WindState: the part a live or turbulent FlowField mounts on each craft, named `wind`.

It holds the wind's live Parameters (promote them to set the wind during a flight: the mean,
one live 1-cosine gust and the turbulence's scale) and the Dryden forming filters' states,
advanced once a tick from two unit white-noise channels (manta's counter-based noise: a run is
reproduced by its seed). The FlowField reads both through the trace, so every aerodynamic part
and the airspeed sensor of the craft feel the same wind; the formulas are in
manta.fields.wind. It has no mass and applies no wrench.
"""
from __future__ import annotations

from typing import Any

import casadi as ca

from ...fields.environment import FlowField
from ...fields.wind import filter_step
from ...ir.frames import CraftFrame, WorldFrame
from ...ir.values import Vec3
from ...ir.wrench import Wrench
from .._declarations import Noise, Output, Parameter, PartUpdate, State, WhiteNoise
from ..base import Part

_TURBULENCE = ("turb_x1", "turb_x2", "turb_n1", "turb_n2")


class WindState(Part):
    """The wind of one craft (see the module docstring). Made by World.finalize(); a user
    does not add it. Output `velocity` (m/s, world ENU): the wind the craft feels."""

    noise_frame = WorldFrame

    mean = Parameter((0.0, 0.0, 0.0), manifold="R3", frame=WorldFrame, unit="m/s",
                     description="mean wind, world ENU (toward which it blows)")
    gust_start = Parameter(0.0, manifold="R1", unit="s", description="live gust's start")
    gust_duration = Parameter(0.0, manifold="R1", unit="s",
                              description="live gust's duration (0: none)")
    gust_amplitude = Parameter((0.0, 0.0, 0.0), manifold="R3", frame=WorldFrame, unit="m/s",
                               description="live gust's peak, world ENU")
    turbulence_scale = Parameter(1.0, manifold="R1", unit="1",
                                 description="factor on the Dryden intensities")
    velocity = Output(unit="m/s", description="the wind the craft feels, world ENU")
    turb_x1 = State((0.0, 0.0, 0.0), "R3", unit="1",
                    description="Dryden filter, first stage (u, v, w)")
    turb_x2 = State((0.0, 0.0, 0.0), "R3", unit="1",
                    description="Dryden filter, second stage (u, v, w)")
    turb_n1 = WhiteNoise("R3", sigma=1.0, unit="1", description="Dryden driving noise 1")
    turb_n2 = WhiteNoise("R3", sigma=1.0, unit="1", description="Dryden driving noise 2")

    def __init__(self, name: str = FlowField.PART_NAME, *, flow: FlowField,
                 **overrides: Any) -> None:
        overrides.setdefault("mean", flow.velocity)
        super().__init__(name, **overrides)
        self.flow = flow

    def state_declarations(self) -> dict[str, State]:
        decls = super().state_declarations()
        return decls if self.flow.turbulence is not None else {
            k: d for k, d in decls.items() if k not in _TURBULENCE}

    def noise_declarations(self) -> dict[str, Noise]:
        decls = super().noise_declarations()
        return decls if self.flow.turbulence is not None else {
            k: d for k, d in decls.items() if k not in _TURBULENCE}

    def update(self, ctx: Any) -> PartUpdate:
        wind = ctx.field(FlowField).at(ctx.part_position)
        out = PartUpdate(Wrench.zero(CraftFrame), outputs={"velocity": wind})
        dryden = self.flow.turbulence
        if dryden is None:
            return out
        # The filters' V: the craft's speed through the air, floored for a hovering craft.
        air = ctx.velocity - wind
        V = ca.fmax(air.safe_norm().sx, dryden.min_airspeed)
        _, length = dryden.intensities(ctx.position.sx[2])
        x1, x2, n1, n2 = (_sx(v) for v in (self.turb_x1, self.turb_x2, self.turb_n1,
                                            self.turb_n2))
        new1, new2 = [], []
        for k in range(3):
            a, b = filter_step(x1[k], x2[k], n1[k], n2[k], ctx.dt * V / length[k])
            new1.append(a)
            new2.append(b)
        out.new_state = {"turb_x1": ca.vertcat(*new1), "turb_x2": ca.vertcat(*new2)}
        return out


def _sx(v: Any) -> Any:
    """The casadi node of a bound 3-vector State or Noise (a Vec3 in whatever frame)."""
    return v.sx if isinstance(v, Vec3) else ca.SX(ca.DM(v))


def equip_crafts(world: Any) -> None:
    """Mount (once) a WindState on each craft of a world whose FlowField is live or turbulent,
    and tell the field which part rides which craft. Called by World.finalize()."""
    flow = world.fields.get(FlowField)
    if flow is None:
        return
    flow.riders = {}
    if not flow.rides_crafts:
        return
    for craft in world.crafts:
        found = [p for p in craft.parts() if p.name == FlowField.PART_NAME]
        if found and not isinstance(found[0], WindState):
            raise ValueError(f"Craft {craft.name!r}: {found[0].who} takes the name "
                             f"{FlowField.PART_NAME!r}, which a live or turbulent FlowField "
                             f"gives the part that carries the craft's wind; rename that part.")
        part = found[0] if found else craft.add(WindState(flow=flow))
        part.flow = flow
        flow.riders[craft.name] = part


__all__ = ["WindState", "equip_crafts"]
