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
    # the same text from an SdfModel, or from the World load_sdf returned
    assert describe(import_sdf(p)) == text
    import manta
    assert describe(manta.load_sdf(p)) == text
    with pytest.raises(TypeError, match="not built by manta.load_sdf"):
        describe(manta.World())


def test_describe_strict_refuses(write):
    p = write("quad.sdf", kit.quad_text(extra="<plugin name='cam' filename='libcamera.so'/>"))
    with pytest.raises(ValueError, match="libcamera.so"):
        describe(p, strict=True)


def test_the_inspect_command(write, tmp_path, capsys):
    import argparse

    from manta.sdf.inspect import register
    ap = argparse.ArgumentParser()
    register(ap.add_subparsers(dest="command"))
    p = write("quad.sdf", kit.quad_text())
    out = tmp_path / "map.toml"
    args = ap.parse_args(["inspect", str(p), "--actuators", str(out)])
    assert args.func(args) == 0
    assert "actuator map" in capsys.readouterr().out
    import tomllib
    table = tomllib.loads(out.read_text())
    assert table["craft"] == "quad" and table["actuators"]["3"]["input"] == "quad.rotor_3.throttle"
    from manta.cli.errors import CommandError
    bad = write("bad.sdf", "<sdf><model name='x'>")
    args = ap.parse_args(["inspect", str(bad)])
    with pytest.raises(CommandError, match=f"{bad}:1: <xml>: malformed XML") as e:
        args.func(args)
    assert e.value.code == 2
