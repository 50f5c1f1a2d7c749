"""The `manta` console script as a user runs it: help, version, one-line errors."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]


def test_manta_help_works():
    proc = subprocess.run([sys.executable, "-m", "manta.cli", "--help"], capture_output=True,
                          text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert "run" in proc.stdout


def test_manta_run_simulates_a_model_file():
    proc = subprocess.run([sys.executable, "-m", "manta.cli", "run",
                           str(ROOT / "examples" / "px4_quadrotor.py"), "--duration", "1.5"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    z = [l for l in proc.stdout.splitlines() if l.startswith("quad.position")]
    # throttle 0: it drops 5 cm onto its landing legs and rests there
    assert z and -0.06 < float(z[0].split()[-1].strip("[]")) < -0.045


def _manta(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "manta.cli", *args], capture_output=True,
                          text=True, cwd=cwd)


def test_version_prints_the_version():
    import manta
    proc = _manta("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"manta {manta.__version__}"


def test_bare_manta_prints_the_help_and_exits_2():
    proc = _manta()
    assert proc.returncode == 2
    assert proc.stderr.startswith("usage: manta") and "run" in proc.stderr and not proc.stdout


def test_a_world_error_is_one_line_naming_the_file(tmp_path):
    """A world that cannot run (no craft): one line, the file and the fix; no traceback."""
    model = tmp_path / "empty_world.py"
    model.write_text("import manta\n\n\ndef build():\n    return manta.World()\n")
    for command in ("run", "campaign"):
        proc = _manta(command, str(model), "--duration", "0.1", cwd=tmp_path)
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr == (f"manta {command}: {model}:4: the world build() returns cannot "
                               f"run: the world has no craft; add one with "
                               f"world.add(Craft('quad'))\n")
        assert not proc.stdout and not (tmp_path / "out").exists()


def test_errors_say_their_prefix_once(tmp_path, capsys):
    from manta.cli import main
    missing = tmp_path / "nope.py"
    for argv, prefix in ((["run", str(missing)], "manta run: "),
                         (["campaign", str(missing)], "manta campaign: "),
                         (["fmu", "export", str(missing)], "manta fmu export: ")):
        assert main(argv) != 0
        err = capsys.readouterr().err
        assert err == f"{prefix}model file {str(missing)!r} does not exist\n", err


def test_rrd_without_rerun_fails_before_the_run(tmp_path, capsys, monkeypatch):
    """`--rrd` without the view extra: one line naming the install, before anything runs."""
    from manta.cli import main
    from manta.view import RERUN_MISSING
    monkeypatch.setitem(sys.modules, "rerun", None)   # `import rerun` raises ImportError
    monkeypatch.chdir(tmp_path)
    quad = str(ROOT / "examples" / "quadrotor.py")
    assert main(["run", quad, "--duration", "10", "--rrd", "x.rrd"]) == 2
    out, err = capsys.readouterr()
    assert err == f"manta run: --rrd: {RERUN_MISSING}\n" and "pip install '" in err
    assert "[view]" in err
    assert not out and not list(tmp_path.iterdir())   # no states printed, no plot, no .rrd


def test_an_install_older_than_the_commands_says_reinstall(capsys, monkeypatch):
    """Metadata without manta's own `run`/`campaign` entry points (installed before they
    were registered there): one line saying to reinstall, not a parser without them."""
    from manta.cli import command, main
    monkeypatch.setattr(command, "commands", lambda: ())
    assert main(["run", "x.py"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("manta: the installed metadata") and "pip install -e ." in err


def test_an_entry_point_listed_twice_registers_once(monkeypatch):
    """The old distribution's metadata ("manta", before manta-sim) beside the new one lists
    `fmu` twice: one subcommand; two entry points that add the same command still conflict."""
    import argparse
    from importlib.metadata import EntryPoint

    import pytest

    from manta.cli import command
    group = "manta.commands"
    eps = [EntryPoint(n, v, group) for n, v in (("run", "manta.cli.run:register"),
                                                ("campaign", "manta.cli.campaign:register"),
                                                ("fmu", "fmu.cli:register"))]
    monkeypatch.setattr(command, "entry_points", lambda group: eps + eps[2:])
    command.commands.cache_clear()
    try:
        assert [ep.name for ep in command.commands()] == ["run", "campaign", "fmu"]
        assert "fmu" in command.build_parser().format_help()
        monkeypatch.setattr(command, "entry_points",
                            lambda group: eps + [EntryPoint("fmu-again", "fmu.cli:register",
                                                            group)])
        command.commands.cache_clear()
        with pytest.raises(argparse.ArgumentError, match="conflicting subparser: fmu"):
            command.build_parser()
    finally:
        command.commands.cache_clear()
