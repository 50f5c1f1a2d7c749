"""Collecting a test peer process (the PX4 and ArduPilot peers print one JSON line at the end)."""
from __future__ import annotations

import json
import subprocess

import pytest


def collect(proc: subprocess.Popen, timeout: float) -> dict:
    """The peer's last stdout line as JSON; a peer that fails or says nothing fails the test."""
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    if proc.returncode != 0 or not out.strip():
        pytest.fail(f"peer process failed (rc {proc.returncode}):\n{err[-3000:]}")
    return json.loads(out.strip().splitlines()[-1])
