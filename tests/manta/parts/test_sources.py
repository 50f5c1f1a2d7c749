"""Field sources: GravitySource (Kepler orbits, softened pull), OpticalSource declarations,
their registration in the world's fields, and their validation."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from manta import Craft, GravityField, Sim, World
from manta.fields import OpticalField
from manta.parts import GravitySource, Mass, OpticalSource, PrismaticJoint

from parts_probe import accelerations, body, quat_about, rotation_matrix, world_with


def orbit_world(r0, v0, *, GM=1.0, eps=0.0):
    w = world_with()                                   # free space: no GravityField added
    body(w, "sun", parts=[GravitySource("g", GM=GM, eps=eps)])
    body(w, "sat", position=tuple(r0), velocity=tuple(v0))
    return w


def one_period(world, T, n):
    """Run exactly one period in n RK4 steps; return the satellite's start and end state."""
    sim = Sim(world, T / n)
    traj = sim.run(T, record=["sat.position", "sat.velocity", "sun.position"])
    return traj


@pytest.mark.parametrize("e, n", [(0.0, 1000), (0.6, 4000)])
def test_kepler_orbit_closes_after_one_period(e, n):
    # Start at periapsis r_p = a (1 - e) with v_p = sqrt(mu (1 + e) / r_p); T = 2 pi sqrt(a^3 / mu).
    a, mu = 1.0, 1.0
    rp = a * (1 - e)
    vp = math.sqrt(mu * (1 + e) / rp)
    T = 2 * math.pi * math.sqrt(a ** 3 / mu)
    traj = one_period(orbit_world((rp, 0, 0), (0, vp, 0), GM=mu), T, n)
    p, v = traj["sat.position"], traj["sat.velocity"]
    assert np.linalg.norm(p[-1] - p[0]) / rp < 1e-4
    assert np.linalg.norm(v[-1] - v[0]) / vp < 1e-4
    # Apoapsis a (1 + e) half way round; the source craft feels nothing of its own.
    assert np.max(np.linalg.norm(p, axis=1)) == pytest.approx(a * (1 + e), rel=1e-4)
    np.testing.assert_allclose(traj["sun.position"], 0.0, atol=1e-15)
    # Energy and angular momentum of the orbit.
    energy = 0.5 * np.sum(v * v, axis=1) - mu / np.linalg.norm(p, axis=1)
    np.testing.assert_allclose(energy, -mu / (2 * a), rtol=1e-4)
    np.testing.assert_allclose(np.cross(p, v)[:, 2], rp * vp, rtol=1e-5)


def test_two_crafts_with_sources_orbit_their_common_centre():
    g1, g2 = 1.0, 0.5
    mu = g1 + g2
    v_rel = math.sqrt(mu / 1.0)
    w = world_with()
    body(w, "a", parts=[GravitySource("g", GM=g1, eps=0.0)], position=(-g2 / mu, 0, 0),
         velocity=(0, -g2 / mu * v_rel, 0))
    body(w, "b", parts=[GravitySource("g", GM=g2, eps=0.0)], position=(g1 / mu, 0, 0),
         velocity=(0, g1 / mu * v_rel, 0))
    T = 2 * math.pi * math.sqrt(1.0 / mu)
    traj = Sim(w, T / 1000).run(T)
    pa, pb = traj["a.position"], traj["b.position"]
    np.testing.assert_allclose(np.linalg.norm(pb - pa, axis=1), 1.0, rtol=1e-5)
    np.testing.assert_allclose(pa[-1], pa[0], atol=1e-4)
    np.testing.assert_allclose(pb[-1], pb[0], atol=1e-4)
    np.testing.assert_allclose(g1 * pa + g2 * pb, 0.0, atol=1e-9)   # the barycentre stays put


def test_softened_pull_of_a_source_at_an_offset_on_a_turned_craft():
    GM, eps = 2.0, 0.3
    q, s, p_src = quat_about((0, 0, 1), 0.5 * math.pi), np.array([0.5, 0, 0]), np.array([1.0, 0, 0])
    w = world_with(GravityField(g=(0, 0, -1.0)))
    body(w, "src", parts=[GravitySource("g", GM=GM, eps=eps, transform=tuple(s))],
         position=tuple(p_src), attitude=q)
    body(w, "c", position=(1.0, 2.0, 0.4))
    a, _ = accelerations(w, "c")
    d = np.array([1.0, 2.0, 0.4]) - (p_src + rotation_matrix(q) @ s)   # source at (1, 0.5, 0)
    expected = -GM * d / (d @ d + eps * eps) ** 1.5 + [0, 0, -1.0]
    np.testing.assert_allclose(a, expected, rtol=1e-12)
    a_src, _ = accelerations(w, "src")
    np.testing.assert_allclose(a_src, [0, 0, -1.0], atol=1e-15)       # not pulled by itself


def test_sources_are_gathered_afresh_by_each_finalize():
    w = orbit_world((1, 0, 0), (0, 1, 0))
    w.finalize()
    w.finalize()
    assert len(w.fields[GravityField].sources) == 1
    src = w.fields[GravityField].sources[0]
    assert (src.name, src.craft_name, src.GM) == ("sun_g", "sun", 1.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"GM": -1.0}, r"GravitySource 'g': GM \(m\^3/s\^2\) must be a finite number >= 0"),
    ({"eps": -0.1}, r"GravitySource 'g': eps \(m\) must be a finite number >= 0"),
    ({"GM": "earth"}, r"GM \(m\^3/s\^2\) must be a finite number"),
])
def test_gravity_source_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GravitySource("g", **kwargs)


def test_gravity_source_defaults_follow_the_reference():
    g = GravitySource("g")
    assert (g.GM, g.eps) == (1.0e6, 1.0)


# -- OpticalSource -------------------------------------------------------------------------------
def test_optical_sources_are_gathered_into_the_optical_field():
    w = world_with()
    q = quat_about((0, 0, 1), 0.3)
    body(w, "boat", parts=[OpticalSource("hull", semi_axes=(2.0, 0.5, 0.4), label=3,
                                         transform=(0.1, 0, 0))], attitude=q)
    body(w, "drone", parts=[OpticalSource("frame")])
    w.finalize()
    field = w.fields[OpticalField]
    assert [s.name for s in field.sources] == ["boat_hull", "drone_frame"]
    assert [s.name for s in field.targets(exclude="drone")] == ["boat_hull"]
    hull = field.sources[0]
    assert (hull.label, hull.semi_axes, hull.offset) == (3, (2.0, 0.5, 0.4), (0.1, 0.0, 0.0))
    assert hull.volume == pytest.approx(4 / 3 * math.pi * 2.0 * 0.5 * 0.4)
    # The quadric rides the craft: a point on the body x semi-axis lies on the surface.
    from manta.trace.tracing import Trace, collect
    spec = collect(w, 0.01, ())
    x = ca.DM(spec.state.defaults())
    tr = Trace(spec, w.fields, 0.0, x, ca.DM.zeros(0), ca.DM.zeros(0), ca.DM.zeros(0))
    centre, R = hull.pose(tr)
    Q = np.array(ca.evalf(hull.shape_matrix(tr)))
    tip = rotation_matrix(q) @ [2.0, 0, 0]
    assert tip @ Q @ tip == pytest.approx(1.0)
    np.testing.assert_allclose(np.array(ca.evalf(centre.sx)).ravel(),
                               rotation_matrix(q) @ [0.1, 0, 0], atol=1e-15)


def test_optical_source_defaults_and_validation():
    o = OpticalSource("o")
    assert (o.semi_axes, o.label) == ((1.0, 1.0, 1.0), 0)
    with pytest.raises(ValueError, match=r"OpticalSource 'o': semi_axes must be three finite "
                                         r"lengths > 0 m, got \(1, 2\)"):
        OpticalSource("o", semi_axes=(1, 2))
    with pytest.raises(ValueError, match=r"semi_axes must be three finite lengths > 0 m"):
        OpticalSource("o", semi_axes=(1, 0, 1))
    with pytest.raises(ValueError, match=r"label must be an integer class id, got 'car'"):
        OpticalSource("o", label="car")
    with pytest.raises(ValueError) as e:
        OpticalSource("o", semi_axes=(-1, 1, 1), label=1.5)
    assert "semi_axes" in str(e.value) and "label" in str(e.value)
    assert OpticalSource("o", label=2.0).label == 2


def test_a_field_source_under_a_joint_is_refused():
    w = World()
    a = w.add(Craft("a"))
    a.add(Mass("b", mass=1.0, moi=(1, 1, 1)))
    p = a.add(PrismaticJoint("p", axis=(1, 0, 0)))
    p.add(Mass("m", mass=1.0, moi=(1, 1, 1)))
    p.add(GravitySource("g", GM=1.0))
    with pytest.raises(ValueError, match=r"GravitySource 'g': field sources ride the craft body "
                                         r"and cannot be mounted under the joint PrismaticJoint 'p'"):
        w.finalize()
