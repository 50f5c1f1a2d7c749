"""Control on a world's tick: `trim` (equilibria), `lqr` (discrete LQR on the tangent space),
`closed_loop` / `LQRController` (the loop closed in a Sim from Python), and controllers in the
tick: `ControlPart` (a part whose `control(ctx)` is traced into the step), `FunctionController`
and `plan` (a controller function traced where it can be, `manta.control.traced`), `start`, the
stock controllers `MulticopterCascade`, `FixedWingTECS` and `StateFeedback` (an LQR gain), and
`ops` (operations that run on numbers and trace on symbols)."""
from ..parts.control import ControlContext, ControlPart, ControlUpdate
from . import ops
from .feedback import StateFeedback
from .fixed_wing import FixedWingTECS
from .loop import LQRController, closed_loop
from .lqr import LQRResult, lqr
from .multicopter import MulticopterCascade
from .traced import (ControllerPlan, FunctionController, attach, plan, prepare, python_inputs,
                     run_in_tick, start)
from .trim import TrimResult, trim

__all__ = ["trim", "TrimResult", "lqr", "LQRResult", "LQRController", "closed_loop",
           "ControlPart", "ControlContext", "ControlUpdate", "FunctionController",
           "ControllerPlan", "plan", "prepare", "attach", "python_inputs", "run_in_tick", "start", "ops",
           "MulticopterCascade", "FixedWingTECS", "StateFeedback"]
