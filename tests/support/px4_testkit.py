"""Helpers for the PX4 bridge tests: the stand-in, the example quadrotor as a Sim or an exported
FMU (a failing build or export fails the test), a runner serving real peer processes
(tests/support/px4_peer.py) speaking PX4's side of the link, and the checks' small maths."""
from __future__ import annotations

import importlib.util
import math
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from peer_process import collect as _collect
from standin import FIELD_ENU_T, HOVER, StandinQuad

from bridge.core.report import Collect

ROOT = Path(__file__).resolve().parents[2]
PEER = Path(__file__).with_name("px4_peer.py")
EXAMPLE = ROOT / "examples" / "quadrotor.py"


@dataclass
class Model:
    """A stepper factory plus what the checks need to know about it."""

    kind: str
    make: object            # () -> Stepper
    hover: float
    field_enu_tesla: tuple  # the configured Earth field, world ENU


def _standin() -> Model:
    return Model("standin", lambda **kw: StandinQuad(**kw), HOVER, FIELD_ENU_T)


def load_example():
    """examples/quadrotor.py as a module and its built world; a failing build fails the test."""
    spec = importlib.util.spec_from_file_location("manta_example_quadrotor", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod, mod.build()


def _sim_model() -> Model:
    from bridge.steppers import SimStepper
    from quad_facts import earth_field_enu, hover_throttle
    _, world = load_example()
    make = lambda seed=0, **kw: SimStepper.from_world(world, seed=seed)  # noqa: E731
    return Model("sim", make, hover_throttle(make()), earth_field_enu(world))


def grounded_world():
    """The example quadrotor standing on the ground (a CollisionField plane and four
    Colliders under the arms), as PX4 needs it to arm: the example itself has no ground."""
    from manta.fields import CollisionField
    from manta.parts import Collider
    _, world = load_example()
    if CollisionField in world.fields:
        return world          # the example stands on its own legs already
    world.add(CollisionField())
    quad = world.craft("quad")
    for i, (x, y) in enumerate(((0.15, 0.15), (0.15, -0.15), (-0.15, 0.15), (-0.15, -0.15))):
        quad.add(Collider(f"leg{i + 1}", transform=(x, y, 0.0), friction=20.0))
    return world


_FMU_CACHE: dict = {}


def _fmu_model(tmp_dir: Path) -> Model:
    import fmu
    from bridge.steppers import FmuStepper
    from quad_facts import earth_field_enu, hover_throttle
    _, world = load_example()
    if "path" not in _FMU_CACHE:
        path = tmp_dir / "quad.fmu"
        fmu.export(world, path, dt=0.004)   # a failing export fails the test: it is the core
        _FMU_CACHE["path"] = path
    path = _FMU_CACHE["path"]

    def make(seed=0, **kw):
        return FmuStepper(str(path), start_values={"noise_seed": seed})

    return Model("fmu", make, hover_throttle(make()), earth_field_enu(world))


class Flight:
    """Serve `sessions` sessions of `lockstep` against peer processes; collect both sides."""

    def __init__(self, lockstep, reporter: Collect) -> None:
        self.lockstep, self.reporter = lockstep, reporter

    @property
    def ports(self) -> list[int]:
        return [link.transport.port for link in self.lockstep.links]

    def run(self, *peer_args_per_link, sessions: int = 1, timeout: float = 90.0):
        procs = [subprocess.Popen([sys.executable, str(PEER), *args, "--port", str(port)],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for args, port in zip(peer_args_per_link, self.ports)]
        try:
            summaries = self.lockstep.serve(sessions, connect_timeout_s=timeout)
        finally:
            results = [_collect(p, timeout) for p in procs]
        return results, summaries


def expected_mag_frd_gauss(field_enu_tesla, attitude) -> list[float]:
    """The configured field seen by a body at `attitude` (FLU->ENU), in PX4's FRD gauss."""
    from bridge.maps import convert
    w, x, y, z = attitude
    body = convert.rotate((w, -x, -y, -z), field_enu_tesla)
    return list(convert.flu_to_frd(convert.tesla_to_gauss(body)))


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def isclose3(a, b, tol) -> bool:
    return all(math.isclose(x, y, abs_tol=tol) for x, y in zip(a, b))
