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
                           str(ROOT / "examples" / "quadrotor.py"), "--duration", "0.5"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    z = [l for l in proc.stdout.splitlines() if l.startswith("quad.position")]
    assert z and float(z[0].split()[-1].strip("[]")) < -1.0   # throttle 0: it falls
