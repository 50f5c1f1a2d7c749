"""Helpers shared by the FMU tests (a uniquely named module: conftest names collide)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
QUAD_DT = 0.004


def run_python(code: str, *args: str, isolated: bool = False, timeout: float = 120
               ) -> subprocess.CompletedProcess:
    """Run `code` in a fresh interpreter (a crash there fails the test, not pytest)."""
    flags = ["-I", "-S"] if isolated else []
    env = dict(os.environ, PYTHONPATH=str(HERE)) if not isolated else {"PATH": os.environ["PATH"]}
    return subprocess.run([sys.executable, *flags, "-c", code, *args], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=str(HERE))


def json_result(proc: subprocess.CompletedProcess):
    assert proc.returncode == 0, f"subprocess failed ({proc.returncode}):\n{proc.stderr[-3000:]}"
    return json.loads(proc.stdout.strip().splitlines()[-1])
