"""The `manta` console script."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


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
