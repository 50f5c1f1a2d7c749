"""The example quadrotor: hover, IMU at rest, noise statistics, rates, inputs."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Sim
from quadrotor import build, hover_throttle, throttles


def test_hover_throttle_is_an_equilibrium():
    sim = Sim(build(noise=False), 0.004)
    traj = sim.run(2.0, inputs=throttles(hover_throttle()))
    assert np.abs(traj["quad.position"]).max() < 1e-9
    assert np.abs(traj["quad.angular_velocity"]).max() < 1e-9


def test_imu_at_rest_reads_plus_g_up_and_zero_rates():
    sim = Sim(build(noise=False), 0.004)
    out = sim.step(throttles(hover_throttle()))
    assert np.allclose(out["quad.imu.accel"], [0.0, 0.0, 9.81], atol=1e-9)
    assert np.allclose(out["quad.imu.gyro"], 0.0, atol=1e-12)


def test_imu_in_free_fall_reads_zero():
    sim = Sim(build(noise=False), 0.004)
    sim.step(throttles(0.0))
    out = sim.step()
    # only air drag remains: tiny at these speeds
    assert np.abs(out["quad.imu.accel"]).max() < 1e-2


def test_magnetometer_reads_rotated_world_field():
    from quadrotor import EARTH_FIELD_ENU
    q = np.array([np.cos(0.3), 0.0, 0.0, np.sin(0.3)])   # yaw 0.6 rad
    sim = Sim(build(noise=False), 0.004)
    sim.reset({"quad.attitude": q})
    B = sim.outputs["quad.mag.B"]
    c, s = np.cos(0.6), np.sin(0.6)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    assert np.allclose(B, R.T @ np.array(EARTH_FIELD_ENU), atol=1e-15)


def test_gps_is_held_between_fixes_at_10_hz():
    sim = Sim(build(), 0.004, seed=7)
    sim.set_inputs(throttles(hover_throttle()))
    fixes = []
    for n in range(1, 101):
        out = sim.step()
        fixes.append(out["quad.gps.position"].copy())
        assert ("quad.gps.position" in sim.fresh) == (n % 25 == 0)
    fixes = np.array(fixes)
    changes = np.flatnonzero(np.any(np.diff(fixes, axis=0) != 0, axis=1)) + 1
    assert list(changes) == [24, 49, 74, 99]   # new fixes at n = 25, 50, 75, 100


def test_inputs_persist_until_overridden():
    sim = Sim(build(noise=False), 0.004)
    sim.step({"quad.m1.throttle": 0.3})
    for _ in range(3):
        sim.step()
    assert sim.inputs["quad.m1.throttle"] == pytest.approx(0.3)
    assert sim.inputs["quad.m2.throttle"] == pytest.approx(0.0)
    sim.step({"quad.m1.throttle": 0.1})
    assert sim.inputs["quad.m1.throttle"] == pytest.approx(0.1)


def test_bad_inputs_are_refused_without_changing_state():
    sim = Sim(build(noise=False), 0.004)
    sim.step(throttles(0.5))
    before = sim.inputs
    with pytest.raises(ValueError, match="must be finite"):
        sim.step({"quad.m1.throttle": 0.2, "quad.m2.throttle": float("nan")})
    with pytest.raises(KeyError, match="no slot named 'quad.m9.throttle'"):
        sim.step({"quad.m9.throttle": 1.0})
    assert sim.inputs == before


def test_run_equals_repeated_steps_with_noise_and_rates():
    a = Sim(build(), 0.004, seed=11)
    b = Sim(build(), 0.004, seed=11)
    u = throttles(hover_throttle() + 0.02)
    traj = a.run(5.0, inputs=u)           # 1250 ticks: one compiled chunk + stepped rest
    b.set_inputs(u)
    rows = [b.outputs["quad.gps.position"]]
    for _ in range(1250):
        rows.append(b.step()["quad.gps.position"])
    assert np.allclose(traj["quad.gps.position"], np.array(rows), atol=1e-12, rtol=0)
    assert np.allclose(a.state["quad.position"], b.state["quad.position"], atol=1e-12)
    assert traj["quad.position"].shape == (1251, 3)


def test_same_seed_same_noise_and_different_seed_differs():
    def gyro(seed):
        sim = Sim(build(), 0.004, seed=seed)
        return np.array([sim.step()["quad.imu.gyro"] for _ in range(50)])
    assert np.array_equal(gyro(5), gyro(5))
    assert not np.allclose(gyro(5), gyro(6))


def test_noise_off_is_clean():
    sim = Sim(build(), 0.004, noise=False)
    out = sim.step(throttles(hover_throttle()))
    assert np.allclose(out["quad.imu.gyro"], 0.0, atol=1e-12)


def test_on_the_ground_it_rests_on_its_legs_and_reads_plus_g():
    sim = Sim(build(noise=False, ground=True), 0.004)
    traj = sim.run(3.0)                              # motors off: drops 5 cm onto the legs
    z = traj["quad.position"][:, 2]
    assert -0.055 < z[-1] < -0.05 and z.min() > -0.06
    assert np.allclose(traj["quad.imu.accel"][-1], [0, 0, 9.81], atol=1e-6)
    assert np.abs(sim.state["quad.velocity"]).max() < 1e-6


def test_state_vector_is_a_read_only_live_view():
    sim = Sim(build(noise=False), 0.004)
    v = sim.state_vector
    assert v.shape == (sim.tick.state.size,)
    with pytest.raises(ValueError):
        v[0] = 1.0
    sim.step(throttles(0.0))
    assert v[sim.tick.state["quad.velocity"].offset + 2] < 0      # it moved with the step


def test_main_flies_the_traced_controller_and_writes_the_plot(tmp_path, monkeypatch, capsys):
    import quadrotor
    monkeypatch.setattr("sys.argv", ["quadrotor.py", "--out", str(tmp_path)])
    quadrotor.main()
    said = capsys.readouterr().out
    z = float(said.split("final altitude ")[1].split(" m")[0])
    assert abs(z - quadrotor.TARGET_ALTITUDE) < 0.1, said
    assert (tmp_path / "quadrotor.png").stat().st_size > 5000
