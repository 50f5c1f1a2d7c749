"""Rangefinder: the beam's range to the world's planes against closed forms (h, h / cos theta,
a sloped plane, its span and its noise)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import Craft, Sim, World
from manta.fields import CollisionField, Plane, Sphere
from manta.parts import Mass, Rangefinder


def hovering(height: float, *, roll: float = 0.0, planes=(Plane(),), spheres=(), at=(0, 0, 0),
             **sensor) -> Sim:
    """A massless-looking craft `height` m over the origin, rolled `roll` rad about x, with a
    Rangefinder `lidar` at `at` (body); no gravity, so it stays where it is."""
    world = World()
    world.add(CollisionField(planes=list(planes), spheres=list(spheres)))
    q = (math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0)
    craft = world.add(Craft("c", position=(0.0, 0.0, height), attitude=q))
    craft.add(Mass("body", mass=1.0, moi=(1.0, 1.0, 1.0)))
    craft.add(Rangefinder("lidar", transform=at, **sensor))
    return Sim(world, dt=0.01, seed=5)


def reading(sim: Sim) -> float:
    return float(sim.step()["c.lidar.distance"])


def test_level_over_flat_ground_it_reads_the_height_of_the_mount_point():
    assert reading(hovering(12.5)) == pytest.approx(12.5, abs=1e-9)
    assert reading(hovering(12.5, at=(0.3, 0.1, -0.15))) == pytest.approx(12.35, abs=1e-9)
    raised = hovering(10.0, planes=[Plane(point=(0.0, 0.0, 2.0))])
    assert reading(raised) == pytest.approx(8.0, abs=1e-9)


def test_tilted_it_reads_the_slant_range_h_over_cos_theta():
    for theta in (0.2, 0.6, 1.0):
        assert reading(hovering(10.0, roll=theta)) == pytest.approx(10.0 / math.cos(theta),
                                                                    rel=1e-9)


def test_over_a_sloped_plane_the_range_follows_the_slope():
    # ground through the origin rising 0.3 rad toward +x: from (x, 0, h) the plane is
    # d = h cos(a) - x sin(a) away and a beam straight down closes on it at cos(a), so it
    # travels d / cos(a) = h - x tan(a)
    a = 0.3
    slope = Plane(point=(0.0, 0.0, 0.0), normal=(-math.sin(a), 0.0, math.cos(a)))
    assert reading(hovering(10.0, planes=[slope])) == pytest.approx(10.0, rel=1e-9)
    assert reading(hovering(10.0, planes=[slope], at=(2.0, 0.0, 0.0))) == \
        pytest.approx(10.0 - 2.0 * math.tan(a), rel=1e-9)


def test_the_nearest_plane_it_points_at_wins():
    planes = [Plane(point=(0.0, 0.0, 0.0)), Plane(point=(0.0, 0.0, 4.0)),
              Plane(point=(0.0, 0.0, 20.0), normal=(0.0, 0.0, -1.0))]     # a ceiling above
    assert reading(hovering(10.0, planes=planes)) == pytest.approx(6.0, abs=1e-9)


def test_beyond_its_reach_or_pointing_away_it_reads_max_distance_and_never_below_min():
    assert reading(hovering(50.0)) == pytest.approx(35.0)                  # Gazebo lidar's 35 m
    assert reading(hovering(10.0, max_distance=8.0)) == pytest.approx(8.0)
    assert reading(hovering(10.0, roll=math.pi)) == pytest.approx(35.0)   # upside down: sky
    assert reading(hovering(10.0, roll=math.pi / 2)) == pytest.approx(35.0)   # parallel
    assert reading(hovering(0.02)) == pytest.approx(0.06)                 # inside min_distance
    assert reading(hovering(-1.0)) == pytest.approx(0.06)                 # below the ground
    assert reading(hovering(10.0, planes=[], spheres=[Sphere((0, 0, 0), 1.0)])) == \
        pytest.approx(35.0)                                               # spheres not seen


def test_noise_is_white_with_its_sigma():
    sim = hovering(10.0, distance_noise_sigma=0.05)
    got = np.array([reading(sim) for _ in range(3000)])
    assert got.mean() == pytest.approx(10.0, abs=0.004)
    assert got.std() == pytest.approx(0.05, rel=0.06)
    assert abs(np.corrcoef(got[:-1], got[1:])[0, 1]) < 0.06


def test_bad_spans_and_axes_are_refused_naming_the_sensor():
    with pytest.raises(ValueError, match="Rangefinder 'r'.*min_distance 5.0 m must be below"):
        Rangefinder("r", min_distance=5.0, max_distance=2.0)
    with pytest.raises(ValueError, match="Rangefinder 'r'.*max_distance"):
        Rangefinder("r", max_distance=0.0)
    with pytest.raises(ValueError, match="Rangefinder 'r'.*axis"):
        Rangefinder("r", axis=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="Rangefinder 'r'.*rate"):
        Rangefinder("r", rate=-1.0)
