"""DragSurface and Naca00xx against closed forms; their validation errors."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import DensityField, FlowField, GravityField, Sim
from manta.parts import DragSurface, Naca00xx

from parts_probe import MOI, accelerations, body, quat_about, rotation_matrix, world_with

G, RHO = 9.81, 1.225


# -- DragSurface ---------------------------------------------------------------------------------
def test_terminal_velocity_under_isotropic_quadratic_drag():
    # m dv/dt = -m g + 1/2 rho A Cd v^2  =>  v(t) = -v_t tanh(g t / v_t),  v_t = sqrt(2 m g / (rho A Cd))
    m, A, Cd = 1.0, 0.1, 1.0
    w = world_with(GravityField(), DensityField(rho=RHO))
    body(w, mass=m, parts=[DragSurface.isotropic_quadratic("hull", area=A, drag_coefficient=Cd)])
    traj = Sim(w, 0.01).run(10.0)
    v_t = math.sqrt(2 * m * G / (RHO * A * Cd))
    np.testing.assert_allclose(traj["c.velocity"][:, 2], -v_t * np.tanh(G * traj.t / v_t),
                               rtol=1e-6, atol=1e-7)
    assert traj["c.velocity"][-1, 2] == pytest.approx(-v_t, rel=1e-3)


@pytest.mark.parametrize("beta", [0.2, -0.2])
def test_directional_drag_aft_of_the_centre_turns_the_nose_into_the_flow(beta):
    # Slender body along +x, drag surface 0.5 m aft; sideslip v_y gives tau_z = 0.5 * 1/2 rho A_y Cd v_y |v_y|.
    V, areas, Cd, L = 10.0, (0.01, 0.2, 0.2), 1.0, 0.5
    w = world_with(DensityField(rho=RHO))
    body(w, parts=[DragSurface.directional_quadratic("aero", areas=areas, drag_coefficient=Cd,
                                                     transform=(-L, 0, 0))],
         velocity=(V * math.cos(beta), V * math.sin(beta), 0.0))
    a, alpha = accelerations(w)
    vx, vy = V * math.cos(beta), V * math.sin(beta)
    F = -0.5 * RHO * Cd * np.array([areas[0] * vx * abs(vx), areas[1] * vy * abs(vy), 0.0])
    np.testing.assert_allclose(a, F, rtol=1e-5)
    assert alpha[2] == pytest.approx(L * -F[1] / MOI[2], rel=1e-5)
    assert np.sign(alpha[2]) == np.sign(beta)          # yaw towards the velocity: restoring


def test_any_order_tensor_polynomial_in_the_flow_relative_velocity():
    rng = np.random.default_rng(3)
    A1, A3 = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    B2 = rng.normal(size=(3, 3))
    q = quat_about((0.3, -1, 0.5), 0.7)
    v, flow = np.array([1.5, -0.5, 0.8]), np.array([0.4, 0.2, -0.3])
    w = world_with(DensityField(rho=RHO), FlowField(velocity=tuple(flow)))
    body(w, parts=[DragSurface("s", force_tensors=[A1, np.zeros((3, 3)), A3],
                               torque_tensors=[np.zeros((3, 3)), B2])],
         attitude=q, velocity=tuple(v))
    a, alpha = accelerations(w)
    R = rotation_matrix(q)
    u = R.T @ (v - flow)
    F_body = RHO * (A1 @ u + A3 @ (u * np.abs(u) ** 2))
    tau = RHO * (B2 @ (u * np.abs(u)))
    np.testing.assert_allclose(a, R @ F_body, rtol=1e-5)
    np.testing.assert_allclose(alpha, tau / np.array(MOI), rtol=1e-5)


def test_force_and_torque_shortcuts_are_first_order_diagonals():
    s = DragSurface("s", force=(-1, -2, -3), torque=(4, 5, 6))
    np.testing.assert_array_equal(s.force_tensors[0], np.diag([-1, -2, -3]))
    np.testing.assert_array_equal(s.torque_tensors[0], np.diag([4, 5, 6]))
    assert len(s.force_tensors) == len(s.torque_tensors) == 1
    d = DragSurface("d")
    assert len(d.force_tensors) == 1 and not np.any(d.force_tensors[0])


def test_no_fluid_no_drag():
    w = world_with(GravityField())
    body(w, parts=[DragSurface.isotropic_quadratic("h", area=1.0, drag_coefficient=1.0)],
         velocity=(10.0, 0, 0))
    a, _ = accelerations(w)
    np.testing.assert_allclose(a, [0, 0, -G], atol=1e-6)


def test_shortcut_and_tensor_form_are_mutually_exclusive():
    with pytest.raises(ValueError) as e:
        DragSurface("s", force=(1, 1, 1), force_tensors=[np.eye(3)],
                    torque=(1, 1, 1), torque_tensors=[np.eye(3)])
    msg = str(e.value)
    assert msg.startswith("DragSurface 's': ")
    assert "pass either force=(x, y, z) or force_tensors" in msg
    assert "pass either torque=(x, y, z) or torque_tensors" in msg
    assert "mutually exclusive" in msg


@pytest.mark.parametrize("kwargs, match", [
    ({"force": (1, 2)}, r"force must be a finite 3-vector"),
    ({"torque": "abc"}, r"torque must be a finite 3-vector"),
    ({"force_tensors": [np.eye(3), np.ones((2, 3))]}, r"force_tensors\[1\] \(order 2\) must be "
                                                      r"a finite 3x3 matrix, got shape \(2, 3\)"),
    ({"torque_tensors": []}, r"torque_tensors must hold at least one 3x3 matrix"),
    ({"force_tensors": np.eye(3)}, r"got a single matrix; wrap it"),
    ({"force_tensors": [np.full((3, 3), np.nan)]}, r"must be a finite 3x3 matrix"),
])
def test_drag_surface_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DragSurface("s", **kwargs)


# -- Naca00xx ------------------------------------------------------------------------------------
def naca_force(wind_body, chord, normal, *, S, CL_max, CD_0, k, rho=RHO):
    """Closed form, written from the angle: lift CL_max sin(2a) perpendicular to the in-plane
    wind, drag CD_0 + k sin^2(a) along it."""
    c, n = np.asarray(chord, float), np.asarray(normal, float)
    wc, wn = wind_body @ c, wind_body @ n
    a, V = math.atan2(wn, wc), math.hypot(wc, wn)
    q = 0.5 * rho * V * V
    lift_dir = -math.sin(a) * c + math.cos(a) * n
    wind_dir = math.cos(a) * c + math.sin(a) * n
    return q * S * (CL_max * math.sin(2 * a) * lift_dir + (CD_0 + k * math.sin(a) ** 2) * wind_dir)


@pytest.mark.parametrize("alpha_deg", np.linspace(-180, 180, 25))
def test_naca_lift_and_drag_curves_over_a_sweep_of_angles(alpha_deg):
    S, CL_max, CD_0, k, V = 0.3, 1.1, 0.012, 0.4, 12.0
    a = math.radians(alpha_deg)
    wind = V * np.array([math.cos(a), 0.0, math.sin(a)])     # craft at rest: wind = flow
    w = world_with(DensityField(rho=RHO), FlowField(velocity=tuple(wind)))
    body(w, parts=[Naca00xx("wing", area=S, CL_max=CL_max, CD_0=CD_0, induced_k=k)])
    acc, alpha = accelerations(w)
    q = 0.5 * RHO * V * V
    lift = q * S * CL_max * math.sin(2 * a) * np.array([-math.sin(a), 0, math.cos(a)])
    drag = q * S * (CD_0 + k * math.sin(a) ** 2) * np.array([math.cos(a), 0, math.sin(a)])
    np.testing.assert_allclose(acc, lift + drag, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(alpha, 0.0, atol=1e-7)          # at the mount point: no moment


def test_naca_lift_peaks_at_45_degrees():
    S, CL_max, V = 0.2, 1.2, 10.0
    lifts = []
    for deg in (30, 40, 45, 50, 60):
        a = math.radians(deg)
        f = naca_force(V * np.array([math.cos(a), 0, math.sin(a)]), (1, 0, 0), (0, 0, 1),
                       S=S, CL_max=CL_max, CD_0=0.0, k=0.0)
        w = world_with(DensityField(rho=RHO), FlowField(velocity=(V * math.cos(a), 0,
                                                                  V * math.sin(a))))
        body(w, parts=[Naca00xx("wing", area=S, CL_max=CL_max, CD_0=0.0, induced_k=0.0)])
        acc, _ = accelerations(w)
        np.testing.assert_allclose(acc, f, rtol=1e-6)
        lifts.append(np.linalg.norm(acc))
    assert int(np.argmax(lifts)) == 2
    assert lifts[2] == pytest.approx(0.5 * RHO * V * V * S * CL_max, rel=1e-6)


def test_naca_general_axes_attitude_offset_and_spin():
    rng = np.random.default_rng(7)
    chord = np.array([0.0, 1.0, 1.0]) / math.sqrt(2)
    normal = np.array([1.0, 0.0, 0.0])
    q = quat_about((1, 2, 3), 0.9)
    r = np.array([0.2, -0.1, 0.3])
    omega = np.array([0.5, -1.0, 2.0])
    v, flow = rng.normal(size=3) * 5, rng.normal(size=3)
    w = world_with(DensityField(rho=RHO), FlowField(velocity=tuple(flow)))
    body(w, parts=[Naca00xx("wing", area=0.25, chord_axis=tuple(2 * chord),
                            normal_axis=tuple(normal), CL_max=1.0, CD_0=0.01, induced_k=0.2,
                            transform=tuple(r))],
         attitude=q, velocity=tuple(v), angular_velocity=tuple(omega), moi=(1.0, 1.0, 1.0))
    R = rotation_matrix(q)
    v_point = v + R @ np.cross(omega, r)
    F_body = naca_force(R.T @ (flow - v_point), chord, normal, S=0.25, CL_max=1.0, CD_0=0.01,
                        k=0.2)
    acc, _ = accelerations(w)
    np.testing.assert_allclose(acc, R @ F_body, rtol=1e-9, atol=1e-12)


def test_naca_is_symmetric_in_chord_and_normal_signs_and_ignores_span_flow():
    wind = np.array([8.0, 3.0, 2.0])      # y is spanwise for the default axes
    base = naca_force(wind * [1, 0, 1], (1, 0, 0), (0, 0, 1), S=0.1, CL_max=1.2, CD_0=0.01,
                      k=0.1)
    for chord, normal in (((-1, 0, 0), (0, 0, 1)), ((1, 0, 0), (0, 0, -1))):
        w = world_with(DensityField(rho=RHO), FlowField(velocity=tuple(wind)))
        body(w, parts=[Naca00xx("wing", chord_axis=chord, normal_axis=normal)])
        acc, _ = accelerations(w)
        np.testing.assert_allclose(acc, base, rtol=1e-6)


def test_naca_in_still_air_gives_no_force():
    w = world_with(DensityField(rho=RHO))
    body(w, parts=[Naca00xx("wing")])
    acc, _ = accelerations(w)
    np.testing.assert_allclose(acc, 0.0, atol=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    ({"area": 0.0}, r"area must be > 0, got 0.0"),
    ({"area": -1.0}, r"area must be > 0"),
    ({"CD_0": -0.1}, r"CD_0 and induced_k must be >= 0"),
    ({"induced_k": -0.1}, r"CD_0 and induced_k must be >= 0"),
    ({"chord_axis": (0, 0, 0)}, r"chord_axis must be non-zero"),
    ({"normal_axis": (1, 0)}, r"normal_axis must be a 3-vector"),
    ({"normal_axis": (1, 0, 1)}, r"chord_axis and normal_axis must be perpendicular "
                                 r"\(unit-vector dot product is 7.071e-01\)"),
])
def test_naca_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Naca00xx("wing", **kwargs)


def test_naca_validation_collects_every_problem():
    with pytest.raises(ValueError) as e:
        Naca00xx("wing", area=-1.0, CD_0=-1.0, chord_axis=(0, 0, 0))
    msg = str(e.value)
    assert msg.startswith("Naca00xx 'wing': ")
    assert "area must be > 0" in msg and "CD_0 and induced_k" in msg and "chord_axis" in msg


def test_naca_axes_are_normalised():
    wing = Naca00xx("wing", chord_axis=(2, 0, 0), normal_axis=(0, 0, 5))
    assert wing.chord_axis == (1.0, 0.0, 0.0) and wing.normal_axis == (0.0, 0.0, 1.0)


def test_naca_axis_error_has_one_full_stop():
    with pytest.raises(ValueError) as e:
        Naca00xx("w", chord_axis=(0, 0, 0))
    assert "non-zero, got (0, 0, 0)." in str(e.value) and ".." not in str(e.value)
