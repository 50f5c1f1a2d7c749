"""The two steppers agree with what they wrap: the manta Sim and an FMU exported from it."""
from __future__ import annotations

import pytest

from bridge.steppers import FmuStepper, Role, SimStepper, Stepper, dt_to_us

from px4_testkit import _FMU_CACHE, _fmu_model, load_example


def test_dt_must_be_whole_microseconds():
    assert dt_to_us(0.004, who="x") == 4000
    with pytest.raises(ValueError, match="not a whole number of microseconds"):
        dt_to_us(1 / 3000, who="x")


def test_sim_stepper_signals_and_values():
    _, world = load_example()
    st = SimStepper.from_world(world, seed=2)
    assert isinstance(st, Stepper) and st.dt_us == 4000
    assert st.signals["quad.imu.accel"].role is Role.OUTPUT
    assert st.signals["quad.attitude"].role is Role.STATE and st.signals["quad.attitude"].size == 4
    assert st.signals["quad.m1.throttle"].role is Role.INPUT
    assert st.signals["quad.gps.position"].rate == 10.0
    assert st.signals["quad.gps.position"].sigma == pytest.approx(0.3)
    st.select(["quad.imu.accel", "quad.position"])
    st.step({"quad.m1.throttle": 0.5})
    v = st.values()
    assert set(v) == {"quad.imu.accel", "quad.position"} and st.n == 1
    assert v["quad.position"] == st.sim.state["quad.position"].tolist()
    with pytest.raises(KeyError, match="quad.nope"):
        st.select(["quad.nope"])


def test_fmu_stepper_matches_the_sim(fmu_dir):
    _fmu_model(fmu_dir)
    _, world = load_example()
    sim = SimStepper.from_world(world, seed=5)
    fmu = FmuStepper(str(_FMU_CACHE["path"]), start_values={"noise_seed": 5})
    assert fmu.dt_us == 4000
    assert fmu.signals["quad.imu.accel"].size == 3 and fmu.signals["quad.attitude"].size == 4
    assert fmu.signals["quad.position"].role is Role.STATE
    u = {f"quad.m{i}.throttle": 0.7 for i in range(1, 5)}
    for _ in range(50):
        sim.step(u)
        fmu.step(u)
    for name in ("quad.position", "quad.attitude", "quad.imu.accel", "quad.gps.position"):
        assert fmu.values()[name] == pytest.approx(sim.values()[name], abs=1e-9), name
    fmu.reset()
    assert fmu.n == 0 and fmu.values()["quad.position"] == pytest.approx([0.0, 0.0, 0.0])
    with pytest.raises(KeyError, match="no variable 'nope'"):
        FmuStepper(str(_FMU_CACHE["path"]), start_values={"nope": 1})
