"""LiftDrag (Gazebo's lift/drag panel) against liftdrag_plugin.cpp's closed form."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import DensityField, FlowField
from manta.parts import LiftDrag

from parts_probe import MOI, accelerations, body, world_with

RHO = 1.2041
PANEL = dict(area=0.6, a0=0.06, cla=4.75, cda=0.64, cma=-0.2, alpha_stall=0.34,
             cla_stall=-3.85, cda_stall=-0.92, cma_stall=0.1)


def plugin(wind: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """liftdrag_plugin.cpp's OnUpdate for forward (1, 0, 0), upward (0, 0, 1), written from
    the link's velocity vel = -wind, as the plugin does."""
    vel = -wind
    fwd, up = np.array([1.0, 0, 0]), np.array([0, 0, 1.0])
    if fwd @ vel <= 0 or np.linalg.norm(vel) <= 0.01:
        return np.zeros(3), np.zeros(3)
    span = np.cross(fwd, up)
    sweep = math.asin(np.clip(span @ vel / np.linalg.norm(vel), -1, 1))
    cs = math.cos(sweep)
    v_in = vel - (vel @ span) * span
    drag_dir, lift_dir = -v_in / np.linalg.norm(v_in), np.cross(span, v_in)
    lift_dir /= np.linalg.norm(lift_dir)
    cos_a = np.clip(lift_dir @ up, -1, 1)
    alpha = PANEL["a0"] + (math.acos(cos_a) if lift_dir @ fwd >= 0 else -math.acos(cos_a))
    q = 0.5 * RHO * (v_in @ v_in)
    s = PANEL["alpha_stall"]

    def piece(slope, stall, clamp):
        if alpha > s:
            v = (slope * s + stall * (alpha - s)) * cs
            return max(0.0, v) if clamp else v
        if alpha < -s:
            v = (-slope * s + stall * (alpha + s)) * cs
            return min(0.0, v) if clamp else v
        return slope * alpha * cs
    cl = piece(PANEL["cla"], PANEL["cla_stall"], True)
    cd = abs(piece(PANEL["cda"], PANEL["cda_stall"], False))
    cm = piece(PANEL["cma"], PANEL["cma_stall"], True)
    A = PANEL["area"]
    return cl * q * A * lift_dir + cd * q * A * drag_dir, cm * q * A * span


@pytest.mark.parametrize("alpha_deg", [-60, -25, -10, -3, 0, 2, 8, 15, 19.4, 30, 70])
@pytest.mark.parametrize("side", [0.0, 3.0])
def test_lift_drag_matches_the_plugin(alpha_deg, side):
    a = math.radians(alpha_deg)
    V = 14.0
    # air from ahead, from below at positive alpha, and a sideslip component
    wind = np.array([-V * math.cos(a), side, V * math.sin(a)])
    w = world_with(DensityField(rho=RHO), FlowField(velocity=tuple(wind)))
    body(w, parts=[LiftDrag("wing", **PANEL)])
    acc, alpha = accelerations(w)
    force, torque = plugin(wind)
    np.testing.assert_allclose(acc, force, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(alpha * np.array(MOI), torque, rtol=1e-6, atol=1e-6)


def test_nothing_from_behind_or_in_still_air():
    for wind in ((5.0, 0.0, 0.3), (0.0, 0.0, 0.0)):
        w = world_with(DensityField(rho=RHO), FlowField(velocity=wind))
        body(w, parts=[LiftDrag("wing", **PANEL)])
        acc, alpha = accelerations(w)
        np.testing.assert_allclose(acc, 0.0, atol=1e-12)


def test_coefficients_and_validation():
    wing = LiftDrag("wing", **PANEL)
    cl, cd, cm = wing.coefficients(0.1)
    assert (cl, cd, cm) == pytest.approx((0.475, 0.064, -0.02))
    cl, _, _ = wing.coefficients(0.5)            # past the stall: the post-stall slope
    assert cl == pytest.approx(4.75 * 0.34 - 3.85 * 0.16)
    with pytest.raises(ValueError, match="area must be > 0.*perpendicular"):
        LiftDrag("bad", area=0.0, forward=(1, 0, 0), upward=(1, 0, 0))
