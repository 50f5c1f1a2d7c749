"""The real zoo (PX4-SITL_gazebo-classic, PX4-gazebo-models, ardupilot_gazebo), wherever it has
been fetched (MANTA_SDF_ZOO, or GAZEBO_MODEL_PATH): each model loads, the iris agrees with
examples/px4_quadrotor.py where both follow the same Gazebo model, x500 imports fast."""
from __future__ import annotations

import math
import os
import time

import pytest

from manta import sdf
from manta.sdf import import_sdf

from .conftest import ZOO_HINT, zoo_models

ZOO = zoo_models()
pytestmark = pytest.mark.skipif(ZOO is None, reason=f"the SDF zoo is not here: {ZOO_HINT}")

#: model -> the autopilot outputs its actuator map must hold
MODELS = {"iris": [0, 1, 2, 3], "plane": [2, 3, 4, 5, 6, 7, 8],
          "standard_vtol": [0, 1, 2, 3, 4, 5, 6, 7], "typhoon_h480": [0, 1, 2, 3, 4, 5],
          "uuv_hippocampus": [0, 1, 2, 3], "x500": [0, 1, 2, 3], "rc_cessna": [0],
          "iris_with_ardupilot": [0, 1, 2, 3], "zephyr_with_ardupilot": []}


@pytest.fixture(autouse=True)
def _zoo_path(monkeypatch):
    assert ZOO is not None
    paths = [str(p) for p in (ZOO / "PX4-SITL_gazebo-classic" / "models",
                              ZOO / "PX4-gazebo-models" / "models",
                              ZOO / "ardupilot_gazebo" / "models") if p.is_dir()]
    extra = os.environ.get("GAZEBO_MODEL_PATH", "")
    monkeypatch.setenv("GAZEBO_MODEL_PATH", os.pathsep.join(paths + ([extra] if extra else [])))


def present(name: str) -> None:
    """Skip unless model://name is on the search path (a zoo may hold only some repos)."""
    from manta.sdf.xml import search_paths
    if not any((p / name).is_dir() or (p / "models" / name).is_dir() for p in search_paths()):
        pytest.skip(f"model://{name} is not in the zoo: {ZOO_HINT}")


@pytest.mark.parametrize("name", sorted(MODELS))
def test_zoo_model_loads(name):
    present(name)
    m = import_sdf(f"model://{name}")
    indices = sorted(a.index for a in m.actuators)
    assert set(MODELS[name]) <= set(indices), (name, indices)
    assert m.body.mass > 0 and sum(1 for _ in m.craft.parts()) > 0


def test_iris_against_examples_px4_quadrotor():
    """Both follow PX4-SITL_gazebo-classic's iris: the base link's mass and inertia agree
    exactly and the rotors' full thrust within 1 %; the imported iris is 3.3 % heavier (the
    example leaves out the rotors, the IMU link and the GPS puck: 4 x 5 g + 15 g + 15 g) and
    hovers at PX4 throttle 0.707 against the example's 0.725, as its thrust is Gazebo's
    k (1000 u + 100)^2 (zero_position_armed 100 rad/s), not 7 u^2."""
    import quadrotor
    present("iris")
    m = import_sdf("model://iris")
    base = m.tree.links["base_link"].inertial
    assert base.mass == quadrotor.MASS
    assert [base.inertia[i, i] for i in range(3)] == pytest.approx(list(quadrotor.INERTIA))
    motors = list(m.motors.values())
    assert all(mm.max_thrust == pytest.approx(quadrotor.MAX_THRUST, rel=0.01) for mm in motors)
    assert m.body.mass == pytest.approx(quadrotor.MASS + 4 * 0.005 + 0.015 + 0.015)
    assert m.body.mass == pytest.approx(quadrotor.MASS, rel=0.04)
    # the rotors (each 2.7e-4 kg m^2 about its own y and z, 5 g at 0.26 m) add 3.3, 5.2 and
    # 4.3 % about x, y and z
    for i, more in enumerate((0.0325, 0.0524, 0.0430)):
        assert m.body.inertia[i, i] == pytest.approx(quadrotor.INERTIA[i] * (1 + more), rel=2e-3)
    # the hover command: throttle (rotor speed / max) = offset + scale u
    from manta.sdf.build import GRAVITY
    throttle = math.sqrt(m.body.mass * GRAVITY / sum(mm.max_thrust for mm in motors))
    a = m.actuators[0]
    u = (throttle - a.offset) / a.scale
    assert u == pytest.approx(0.7067, abs=5e-4)
    assert quadrotor.hover_throttle() == pytest.approx(0.7249, abs=5e-4)
    assert u == pytest.approx(quadrotor.hover_throttle(), rel=0.03)


def test_x500_imports_in_under_a_second():
    """The import (the tick's build aside) under 1 s; the parse reused while no file changed
    (the World is built afresh each time: a caller may add parts to it)."""
    from manta.sdf import read_tree_cached
    present("iris")
    present("x500")
    import_sdf("model://iris")          # the modules, scipy and jinja2 imported once
    sdf._CACHE.clear()
    t = time.perf_counter()
    import_sdf("model://x500")
    cold = time.perf_counter() - t
    assert cold < 1.0
    first = read_tree_cached("model://x500")
    t = time.perf_counter()
    assert read_tree_cached("model://x500") is first
    hit = time.perf_counter() - t
    sdf._CACHE.clear()
    t = time.perf_counter()
    read_tree_cached("model://x500")
    miss = time.perf_counter() - t
    assert hit < miss


@pytest.mark.slow
def test_imported_iris_hovers_at_its_closed_form_command():
    """PX4's iris, imported, holds its altitude for 1 s at the command that balances its
    weight (its rotors already at speed); it drifts sideways slowly, as Gazebo's does without
    a controller: its centre of mass is 0.5 mm ahead of the rotors' (the GPS puck)."""
    import manta
    from manta.sdf.build import GRAVITY
    present("iris")
    m = import_sdf("model://iris")
    motors = list(m.motors.values())
    throttle = math.sqrt(m.body.mass * GRAVITY / sum(mm.max_thrust for mm in motors))
    inputs = {a.input: throttle for a in m.actuators}
    sim = manta.Sim(m.world, dt=0.004)
    sim.reset({k.replace(".throttle", ".spin"): v for k, v in inputs.items()}
              | {"iris.position": (0.0, 0.0, 5.0)})
    traj = sim.run(1.0, inputs=inputs)
    assert traj["iris.position"][-1][2] == pytest.approx(5.0, abs=0.01)
    assert abs(traj["iris.velocity"][-1][2]) < 0.05


def test_ardupilot_iris_blades_lift_it_at_the_liftdrag_closed_form():
    """iris_with_ardupilot's rotors are links spun by ArduPilotPlugin VELOCITY channels
    (multiplier +-838 rad/s, 1100..1900 us) with two LiftDrag blades each (a0 0.3, cla 4.25,
    cda 0.1, area 0.002, cp 0.084 m, air 1.2041): per rotor rho (w r)^2 area cla a0 = 15.2 N at
    838 rad/s, so it hovers at throttle sqrt(m g / (4 x 15.2 N)), its reaction torque about the
    spin axis against the multiplier's sign."""
    from manta.parts import Thruster
    from manta.sdf.build import GRAVITY
    present("iris_with_ardupilot")
    m = import_sdf("model://iris_with_ardupilot")
    thrusters = [p for p in m.craft.parts() if isinstance(p, Thruster)]
    assert len(thrusters) == 4
    per_rotor = 1.2041 * (838 * 0.084) ** 2 * 0.002 * 4.25 * 0.3
    for t in thrusters:
        assert math.hypot(*t.force_quadratic) == pytest.approx(per_rotor, rel=1e-6)
        assert t.force_quadratic[2] == pytest.approx(per_rotor, rel=1e-3)     # up
    spins = sorted(round(t.torque_quadratic[2] / abs(t.torque_quadratic[2])) for t in thrusters)
    assert spins == [-1, -1, 1, 1], "two rotors each way"
    for k, entry in m.actuator_map().items():
        assert (entry["pwm_min"], entry["pwm_max"], entry["min"], entry["max"]) == (
            1100.0, 1900.0, 0.0, 1.0)
    hover = math.sqrt(m.body.mass * GRAVITY / (4 * per_rotor))
    assert 0.45 < hover < 0.55, hover          # about 1490 us of ArduCopter's pulse
