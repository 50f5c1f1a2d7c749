"""Helpers for the ArduPilot bridge tests: the example quadrotor as a Sim or an exported FMU at
ArduPilot frame rates, and a runner serving a real peer process (ap_peer.py)."""
from __future__ import annotations

import importlib.util
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from peer_process import collect  # noqa: F401 (the tests import it from here)

ROOT = Path(__file__).resolve().parents[2]
PEER = Path(__file__).with_name("ap_peer.py")
EXAMPLE = ROOT / "examples" / "quadrotor.py"
TICK_US = 2500                  # 400 Hz: ArduCopter's loop rate
RATE = 1_000_000 // TICK_US


def load_example():
    """examples/quadrotor.py as a module, built once; a failing build fails the test."""
    spec = importlib.util.spec_from_file_location("manta_example_quadrotor_ap", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.build()
    return mod


@dataclass
class Model:
    kind: str
    make: object            # (**kw) -> Stepper
    hover_pwm: float        # examples/quadrotor.hover_throttle() as 1000-2000 us


def sim_model(tick_us: int = TICK_US) -> Model:
    from bridge.steppers import SimStepper
    mod = load_example()

    def make(noise: bool = True, seed: int = 0):
        return SimStepper.from_world(mod.build(noise=noise), dt_us=tick_us, seed=seed)

    return Model("sim", make, 1000.0 + 1000.0 * mod.hover_throttle())


_FMU: dict = {}


def fmu_model(folder: Path) -> Model:
    import fmu
    from bridge.steppers import FmuStepper
    mod = load_example()
    if "path" not in _FMU:
        path = folder / "quad_ap.fmu"
        fmu.export(mod.build(), path, dt=TICK_US * 1e-6)   # a failing export fails the test
        _FMU["path"] = path

    def make(noise: bool = True, seed: int = 0):
        start = {"noise_seed": seed} if noise else {"noise_enabled": 0}
        return FmuStepper(str(_FMU["path"]), start_values=start)

    return Model("fmu", make, 1000.0 + 1000.0 * mod.hover_throttle())


def fmu_path() -> Path:
    return _FMU["path"]


class Flight:
    """Serve `sessions` sessions of `lockstep` against one peer process; both sides' results."""

    def __init__(self, lockstep, reporter) -> None:
        self.lockstep, self.reporter = lockstep, reporter

    @property
    def port(self) -> int:
        return self.lockstep.links[0].transport.port

    def run(self, *peer_args: str, sessions: int = 1, timeout: float = 60.0):
        proc = subprocess.Popen([sys.executable, str(PEER), "--port", str(self.port),
                                 *peer_args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        try:
            summaries = self.lockstep.serve(sessions, connect_timeout_s=timeout)
        finally:
            result = collect(proc, timeout)
        return result, summaries


