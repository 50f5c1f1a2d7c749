"""Control on a world's tick: `trim` (equilibria), `lqr` (discrete LQR on the tangent space)
and `closed_loop` / `LQRController` (the loop closed in a Sim)."""
from .loop import LQRController, closed_loop
from .lqr import LQRResult, lqr
from .trim import TrimResult, trim

__all__ = ["trim", "TrimResult", "lqr", "LQRResult", "LQRController", "closed_loop"]
