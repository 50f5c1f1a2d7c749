"""`manta inspect MODEL.sdf`'s text: parts tree, masses, inertia, actuator map, report."""
from __future__ import annotations

import pytest

from manta.sdf import import_sdf
from manta.sdf.inspect import describe

from . import conftest as kit


def test_describe_shows_every_section(write):
    p = write("quad.sdf", kit.quad_text(extra="<plugin name='cam' filename='libcamera.so'/>"))
    text = describe(p)
    mass = kit.BODY_MASS + 4 * kit.ROTOR_MASS + 0.015
    assert f"rigid body: mass {mass:.6g} kg" in text
    assert "rotor_0 (Thruster)" in text and "imu (IMU) at (0, 0, 0.02)" in text
    assert "0 -> quad.rotor_0.throttle  scale 0.909091 offset 0.0909091  u in [0, 1]" in text
    line = next(i for i, t in enumerate(p.read_text().splitlines(), 1) if "libcamera" in t)
    assert f"{p}:{line}: <plugin>: plugin 'libcamera.so' ('cam') is not modelled" in text
    assert "visual only (1):" in text and "modelled differently" in text
    # the same text from an SdfModel
    assert describe(import_sdf(p)) == text


def test_describe_strict_refuses(write):
    p = write("quad.sdf", kit.quad_text(extra="<plugin name='cam' filename='libcamera.so'/>"))
    with pytest.raises(ValueError, match="libcamera.so"):
        describe(p, strict=True)
