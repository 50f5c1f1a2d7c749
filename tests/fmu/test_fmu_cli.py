"""`manta fmu export MODEL.py -o X.fmu --dt DT` (through fmu.cli's register/func contract)."""
from __future__ import annotations

import argparse
import textwrap

import pytest

from conftest import HERE
from fmu import cli

MODEL = textwrap.dedent(f"""
    import sys
    sys.path.insert(0, {str(HERE)!r})
    from fmu_fake_tick import make_fake_tick

    class World:
        name = "oscillator"
        def compile(self, dt, *, integrator="rk4", parameters=()):
            assert parameters == "all"
            return make_fake_tick(dt)

    def build():
        return World()
""")


def _parser():
    parser = argparse.ArgumentParser(prog="manta")
    cli.register(parser.add_subparsers(dest="command", required=True))
    return parser


def test_export_command_writes_and_describes_the_fmu(tmp_path, capsys):
    model = tmp_path / "osc_model.py"
    model.write_text(MODEL)
    out = tmp_path / "quad.fmu"
    args = _parser().parse_args(["fmu", "export", str(model), "-o", str(out), "--dt", "0.005"])
    assert args.func(args) == 0
    text = capsys.readouterr().out
    assert out.is_file()
    for fragment in ("exported", "KiB", "1 inputs", "osc.force", "osc.sensor.reading[2]",
                     "canGetAndSetFMUstate", "dt = 0.005"):
        assert fragment in text, (fragment, text)
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(out)) == []


def test_model_without_build_is_explained(tmp_path, capsys):
    model = tmp_path / "empty.py"
    model.write_text("x = 1\n")
    args = _parser().parse_args(["fmu", "export", str(model), "--dt", "0.01"])
    assert args.func(args) == 1
    assert "defines no build() function" in capsys.readouterr().err


def test_entry_point_is_declared():
    from importlib.metadata import entry_points
    eps = {ep.name: ep.value for ep in entry_points(group="manta.commands")}
    if "fmu" not in eps:
        pytest.skip("the manta package metadata is not installed (pip install -e .)")
    assert eps["fmu"] == "fmu.cli:register"
