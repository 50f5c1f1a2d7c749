"""The example quadrotor plus a part with rated inputs and outputs (windows that do not divide
dt evenly) and an output that goes non-finite from a finite state: the world the C runtimes are
checked on against the reference StepEngine (tests/manta/runtime/test_c_engine*.py)."""
from __future__ import annotations

import casadi as ca

from manta import World
from manta.ir import CraftFrame, Scalar, Wrench
from manta.parts import Input, Output, Part, PartUpdate
from quadrotor import add_quadrotor, environment

DT = 0.004


class Sampled(Part):
    """A rated input (latched at 30 Hz) echoed by a rated output (held at 7 Hz) and an
    unrated one: windows that do not divide dt evenly. `root` = sqrt(scale) goes non-finite
    from a finite state (scale < 0)."""

    cmd = Input(0.0)
    scale = Input(1.0)
    echo = Output()
    live = Output()
    root = Output()

    def update(self, ctx):
        c = Scalar.coerce(self.cmd)
        root = Scalar(ca.sqrt(Scalar.coerce(self.scale).sx))
        return PartUpdate(Wrench.zero(CraftFrame),
                          outputs={"echo": c * 2.0, "live": c + 1.0, "root": root},
                          rates={"cmd": 30.0, "echo": 7.0})


def sampled_world() -> World:
    """Gravity, air, Earth's field and the quadrotor `quad` carrying a `Sampled` part `s`."""
    world = environment(ground=False)
    quad = add_quadrotor(world, "quad")
    quad.add(Sampled("s"))
    return world
