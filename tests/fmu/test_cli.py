"""`manta fmu export MODEL.py -o X.fmu [--dt DT]`, run as a user runs it (`manta.cli.main`)."""
from __future__ import annotations

import pytest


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
    from manta.cli import main
    model = tmp_path / "empty.py"
    model.write_text("x = 1\n")
    assert main(["fmu", "export", str(model), "--dt", "0.01"]) == 1
    err = capsys.readouterr().err
    assert err == f"manta fmu export: {model} must define build() -> World\n"


def test_dt_defaults_as_run_and_campaign_do():
    """`--dt` may be left out (issue 26 item 7): the default of `manta run` and `manta
    campaign`, read from their own parsers."""
    from manta.cli import build_parser
    from manta.cli.campaign import _settings
    parser = build_parser()
    dts = {cmd: parser.parse_args([*cmd.split(), "m.py"]).dt for cmd in ("run", "fmu export")}
    # the campaign's parser leaves --dt unset (so --resume can tell a given option from the
    # recorded one); its settings fill in the default
    dts["campaign"] = _settings(parser.parse_args(["campaign", "m.py"]))["dt"]
    assert dts == {"run": 0.004, "campaign": 0.004, "fmu export": 0.004}


def test_the_readme_fmi3_command_works_as_written(tmp_path, monkeypatch, capsys):
    """The README's `manta fmu export examples/quadrotor.py ... --fmi 3 --platforms ...` line,
    run as written (no --dt) in a scratch folder that sees the repository's examples/."""
    import shlex
    from pathlib import Path

    from fmu.build import PLATFORMS, compiler
    from fmu.errors import MissingCompilerError
    from manta.cli import main
    root = Path(__file__).resolve().parents[2]
    line = next(ln for ln in (root / "README.md").read_text().splitlines()
                if ln.startswith("manta fmu export") and "--fmi 3" in ln)
    argv = shlex.split(line.split("#")[0])[1:]
    for platform in argv[argv.index("--platforms") + 1].split(","):
        try:
            compiler(target=PLATFORMS[3][platform])
        except MissingCompilerError as e:
            pytest.skip(f"the README's FMI 3 command needs {e}")
    (tmp_path / "examples").symlink_to(root / "examples")
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 0, capsys.readouterr().err
    assert "dt = 0.004" in capsys.readouterr().out
    assert (tmp_path / argv[argv.index("-o") + 1]).is_file()


def test_entry_point_is_declared():
    from importlib.metadata import entry_points
    eps = {ep.name: ep.value for ep in entry_points(group="manta.commands")}
    if "fmu" not in eps:
        pytest.skip("the manta package metadata is not installed (pip install -e .)")
    assert eps["fmu"] == "fmu.cli:register"
    assert eps["run"] == "manta.cli.run:register"       # every subcommand the same way
    assert eps["campaign"] == "manta.cli.campaign:register"


def test_bad_dt_is_a_usage_error_not_a_traceback(quad_module, tmp_path, capsys):
    from manta.cli import main
    for dt in ("-1", "nan", "0"):
        assert main(["fmu", "export", quad_module.__file__, "-o", str(tmp_path / "x.fmu"),
                     f"--dt={dt}"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("manta fmu export: --dt must be a positive number of seconds")
