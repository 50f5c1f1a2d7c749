"""`python -m fmu.demo MODEL.py`: any model's FMU beside its Sim, as its docstring says."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_demo_writes_the_fmu_and_plot_and_they_agree(tmp_path, capsys):
    from fmu.demo import main
    assert main([str(ROOT / "examples" / "quadrotor.py"), "--out", str(tmp_path),
                 "--duration", "0.4"]) == 0
    out = capsys.readouterr().out
    worst = float(re.search(r"max \|FMU - Sim\| over all outputs = (\S+)", out).group(1))
    assert worst < 1e-9, out     # the same tick, the same seed: equal up to rounding
    assert (tmp_path / "quadrotor.fmu").is_file()
    assert (tmp_path / "quadrotor_fmu_vs_sim.png").stat().st_size > 20_000


def test_demo_of_a_missing_file_is_one_line(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "fmu.demo", str(tmp_path / "nope.py")],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 1
    assert proc.stderr == f"python -m fmu.demo: model file {str(tmp_path / 'nope.py')!r} " \
                          f"does not exist\n"
