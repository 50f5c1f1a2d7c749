"""Facts about a model that the peer needs, measured through the Stepper protocol only."""
from __future__ import annotations

from bridge.maps.mapping import infer_mapping

PX4_FIELD_ENU_T = (0.008e-4, 0.215e-4, -0.427e-4)   # PX4 home: (0.215, 0.008, 0.427) G NED


def hover_throttle(stepper, *, seconds: float = 0.4, iterations: int = 18) -> float:
    """The uniform throttle at which the craft neither climbs nor sinks, by bisection on the
    height gained in `seconds` from the initial state (on the ground or in the air)."""
    m = infer_mapping(stepper.signals)
    up = m.truth["position"] if m.truth else m.gps
    ticks = round(seconds * 1e6 / stepper.dt_us)
    lo, hi = 0.0, 1.0
    for _ in range(iterations):
        u = 0.5 * (lo + hi)
        stepper.reset()
        z0 = stepper.values()[up][2]
        cmd = {a.name: u for a in m.actuators}
        for _ in range(ticks):
            stepper.step(cmd)
        if stepper.values()[up][2] > z0:
            hi = u
        else:
            lo = u
    stepper.reset()
    return 0.5 * (lo + hi)


def earth_field_enu(world) -> tuple:
    """The world's uniform magnetic field (ENU tesla), else PX4's home field."""
    for f in getattr(world, "fields", ()) or ():
        value = getattr(f, "field", None) or getattr(f, "B", None)
        if type(f).__name__ == "MagneticField" and value is not None:
            return tuple(float(c) for c in value)
    return PX4_FIELD_ENU_T
