"""Regressions from review: sources on joints are refused; Naca00xx axis message."""
from __future__ import annotations

import pytest

from manta import Craft, World
from manta.parts import Mass
from manta.parts.aero.naca_airfoil import Naca00xx
from manta.parts.articulation.joint import PrismaticJoint
from manta.parts.sources import GravitySource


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


def test_naca_axis_error_has_one_full_stop():
    with pytest.raises(ValueError) as e:
        Naca00xx("w", chord_axis=(0, 0, 0))
    assert "non-zero, got (0, 0, 0)." in str(e.value) and ".." not in str(e.value)
