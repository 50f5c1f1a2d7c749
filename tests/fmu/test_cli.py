"""`manta fmu export MODEL.py -o X.fmu --dt DT` (through fmu.cli's register/func contract)."""
from __future__ import annotations

import argparse

import pytest

from fmu import cli

def _parser():
    parser = argparse.ArgumentParser(prog="manta")
    cli.register(parser.add_subparsers(dest="command", required=True))
    return parser


def test_export_command_writes_and_describes_the_fmu(quad_module, tmp_path, capsys):
    from manta.cli import main
    out = tmp_path / "quad.fmu"
    assert main(["fmu", "export", quad_module.__file__, "-o", str(out), "--dt", "0.004"]) == 0
    text = capsys.readouterr().out
    assert out.is_file()
    for fragment in ("exported", "KiB", "4 inputs", "quad.m1.throttle", "quad.imu.gyro[3]",
                     "tunable parameters", "canGetAndSetFMUstate", "dt = 0.004"):
        assert fragment in text, (fragment, text)
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(out)) == []


def test_model_without_build_is_explained(tmp_path, capsys):
    model = tmp_path / "empty.py"
    model.write_text("x = 1\n")
    args = _parser().parse_args(["fmu", "export", str(model), "--dt", "0.01"])
    assert args.func(args) == 1
    assert "must define build()" in capsys.readouterr().err


def test_entry_point_is_declared():
    from importlib.metadata import entry_points
    eps = {ep.name: ep.value for ep in entry_points(group="manta.commands")}
    if "fmu" not in eps:
        pytest.skip("the manta package metadata is not installed (pip install -e .)")
    assert eps["fmu"] == "fmu.cli:register"


def test_bad_dt_is_a_usage_error_not_a_traceback(quad_module, tmp_path, capsys):
    from manta.cli import main
    for dt in ("-1", "nan", "0"):
        assert main(["fmu", "export", quad_module.__file__, "-o", str(tmp_path / "x.fmu"),
                     f"--dt={dt}"]) == 2
        assert "--dt must be a positive number of seconds" in capsys.readouterr().err
