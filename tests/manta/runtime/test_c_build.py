"""The first build of the C runtime (manta.runtime.c_step, c_build.py): `Sim(world)` on a cold
cache steps on casadi's VM at once while a detached process builds the C, and swaps to it bit
for bit; the cache key is everything the C is made from (a changed model never reuses a stale
build, and another process finds the same build); a foreground build that takes long says
so on stderr; a failed background build warns and stays on the VM. No wall time is asserted."""
from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from manta import Craft, GravityField, Sim, World
from manta.parts import IMU, Mass, PositionSensor
from manta.runtime import backend, c_step, rng
from manta.runtime.c_engine import CEngine
from manta.runtime.kernel import PlainStepKernel, StepKernel
from manta.stepping.noise import noise_rates
from manta.stepping.rules import StepEngine
from quadrotor import hover_throttle, throttles
from sampled_world import DT, sampled_world

pytestmark = pytest.mark.skipif(backend.compiler() is None,
                                reason="no C compiler: apt-get install gcc")


@pytest.fixture
def cold(tmp_path, monkeypatch):
    """An empty cache folder for this test, with "auto" free to pick the background build."""
    monkeypatch.setenv("MANTA_CACHE", str(tmp_path))
    monkeypatch.delenv("MANTA_BACKEND", raising=False)
    return tmp_path


def _small(mass: float = 1.0, sigma: float = 0.01, rate: float = 10.0, dt: float = 0.01):
    """A falling body with a noisy IMU and a rated position sensor: a tick that builds fast."""
    w = World()
    w.add(GravityField(g=(0.0, 0.0, -9.81)))
    c = w.add(Craft("c"))
    c.add(Mass("body", mass=mass, moi=(0.1, 0.1, 0.1)))
    c.add(IMU("imu", accel_noise_sigma=sigma))
    c.add(PositionSensor("gps", rate=rate, position_noise_sigma=0.1))
    return w, dt


def _library(world: World, dt: float) -> Path:
    tick = world.compile(dt)
    so = c_step.library(tick, sigma=tick.noise.component_sigmas(), w_rate=noise_rates(tick))
    assert so is not None
    return so


def test_a_cold_sim_steps_on_the_vm_then_on_c_bit_for_bit_and_the_next_process_loads_it(cold):
    sim = Sim(sampled_world(), DT, seed=5)
    ref = Sim(sampled_world(), DT, seed=5, backend="vm")
    assert type(sim.runtime) is StepEngine and isinstance(sim.runtime.kernel, PlainStepKernel)
    assert sim.building and sim.backend == "c"
    u, y, x = sim.u, sim.y, sim.state_vector   # live views a user holds over the swap
    k = sim.input_names.index("quad.s.cmd")
    for i in range(40):
        cmd = {**throttles(hover_throttle() * (1 + 0.05 * math.sin(0.1 * i))),
               "quad.s.cmd": math.cos(0.3 * i)}
        assert all(np.array_equal(a, b) for a, b in zip(sim.step(cmd).values(),
                                                        ref.step(cmd).values()))
    assert sim.wait_build() and not sim.building
    assert isinstance(sim.runtime, CEngine) and sim.kernel is sim.runtime.kernel
    assert sim.n == ref.n == 40 and sim.fresh == ref.fresh
    for i in range(40, 300):
        u[k] = math.cos(0.3 * i)          # through the view taken before the swap
        ref.set_inputs({"quad.s.cmd": math.cos(0.3 * i)})
        sim.advance()
        ref.advance()
        assert np.array_equal(y, ref.y) and np.array_equal(x, ref.state_vector)
        assert sim.fresh == ref.fresh
    a, b = sim.run(0.5), ref.run(0.5)
    assert all(np.array_equal(a[name], b[name]) for name in a.keys())
    assert np.array_equal(sim.u_applied, ref.u_applied) and sim.t == ref.t
    # the next process finds that build (the key is stable across processes) and loads it
    root = Path(__file__).resolve().parents[3]
    paths = [str(root / "tests" / "support"), str(root / "examples")]
    code = (f"import sys; sys.path[:0] = {paths!r}\n"
            "from sampled_world import DT, sampled_world\n"
            "from manta import Sim\n"
            "sim = Sim(sampled_world(), DT)\n"
            "print(type(sim.runtime).__name__, sim.building)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "MANTA_CACHE": str(cold)}, check=True)
    assert out.stdout.split() == ["CEngine", "False"], out.stderr
    assert not list(cold.glob("*.lock")) and not list(cold.glob("manta_job_*"))


def test_sim_run_swaps_at_a_chunk_once_the_build_is_in(cold):
    sim = Sim(*_small(), seed=2)
    assert sim.building
    so = _library(*_small())
    for _ in range(30000):        # the build is in, the sim has not looked yet
        if so.exists() and not so.with_suffix(".lock").exists():
            break
        time.sleep(0.01)
    assert so.exists() and type(sim.runtime) is StepEngine and sim.building
    traj = sim.run(0.2)
    assert isinstance(sim.runtime, CEngine) and not sim.building
    ref = Sim(*_small(), seed=2, backend="vm").run(0.2)
    assert all(np.array_equal(traj[name], ref[name]) for name in traj.keys())


def test_a_changed_model_never_reuses_a_stale_build(cold):
    base = _library(*_small())
    assert _library(*_small()) == base                       # the same model: the same build
    changed = [_library(*_small(mass=1.5)), _library(*_small(sigma=0.02)),
               _library(*_small(rate=20.0)), _library(*_small(dt=0.02))]
    assert len({base, *changed}) == 5, "mass, a noise sigma, a rate and dt each change the key"
    # built for mass 1.0, a Sim of mass 1.5 does not load it: VM first, its own build next
    first = Sim(*_small(), seed=1, backend="c")
    assert isinstance(first.runtime, CEngine) and base.exists()
    heavier = Sim(*_small(mass=1.5), seed=1)
    assert type(heavier.runtime) is StepEngine and heavier.building
    assert heavier.wait_build()
    ref = Sim(*_small(mass=1.5), seed=1, backend="vm")
    for _ in range(30):
        heavier.step()
        ref.step()
    assert np.array_equal(heavier.state_vector, ref.state_vector)
    assert heavier.runtime.kernel.ctick is not first.runtime.kernel.ctick


def test_the_key_covers_the_compiler_and_the_generator(cold, monkeypatch):
    world, dt = _small()
    base = _library(world, dt)
    monkeypatch.setattr(c_step, "tick_body", lambda src: None)   # another generator
    assert _library(world, dt) != base
    monkeypatch.undo()
    monkeypatch.setenv("MANTA_CACHE", str(cold))
    monkeypatch.setattr(c_step, "compiler_identity", lambda cc: f"{cc}\nanother gcc 99")
    assert _library(world, dt) != base


def test_a_long_foreground_build_prints_a_progress_line(cold, monkeypatch, capsys):
    monkeypatch.setattr(backend, "BUILD_NOTICE_S", 0.0)
    sim = Sim(*_small(), backend="c")
    assert isinstance(sim.runtime, CEngine)
    err = capsys.readouterr().err
    assert "manta: building the C runtime of the tick" in err and "manta: built the C runtime" in err
    assert "manta: building the tick (tracing the world) ..." in err   # a long trace says so too
    monkeypatch.setattr(backend, "BUILD_NOTICE_S", 60.0)
    Sim(*_small(mass=2.0), backend="c")
    assert "manta: build" not in capsys.readouterr().err     # quicker than the notice


@pytest.mark.filterwarnings("ignore:manta. compiling manta_rng failed")
def test_a_failed_background_build_warns_and_stays_on_the_vm(cold, monkeypatch):
    monkeypatch.setattr(rng, "_fill", None)      # module state the failing compiler touches
    monkeypatch.setattr(rng, "_building", None)
    monkeypatch.setenv("CC", "false")            # a "compiler" that fails every build
    sim = Sim(*_small(), seed=3)
    assert sim.building
    with pytest.warns(RuntimeWarning, match="background build of the C runtime failed"):
        assert not sim.wait_build()
    assert type(sim.runtime) is StepEngine and not sim.building
    ref = Sim(*_small(), seed=3, backend="vm")
    for _ in range(20):
        sim.step()
        ref.step()
    assert np.array_equal(sim.state_vector, ref.state_vector)


def test_the_vm_kernel_of_the_first_steps_is_the_checked_steps_twin():
    tick = Sim(sampled_world(), DT, backend="vm").tick
    plain, checked = PlainStepKernel(tick.step), StepKernel(backend.checked_step(tick.step))
    gen = np.random.default_rng(0)
    for k in (plain, checked):
        k.x[:] = tick.state.defaults()
        k.u[:] = 0.7
        k.w[:] = gen.normal(size=k.w.size) if k is plain else plain.w
        k.p[:] = tick.params.defaults()
    for _ in range(50):
        plain()
        checked()
        assert np.array_equal(plain.x_next, checked.x_next)
        assert np.array_equal(plain.y, checked.y) and np.isfinite(plain.check[0])
        plain.commit(None)
        checked.commit(None)
    plain.u[0] = math.inf
    plain()
    assert not math.isfinite(plain.check[0])


def test_the_numpy_noise_of_the_first_steps_is_the_c_generator_bit_for_bit():
    fill = rng._c_fill()
    assert fill is not None
    a = rng.normals_blocks(123, 7, 5000, 13)      # with ~800 draws through the slow paths
    assert np.array_equal(a, rng.normals_blocks_numpy(123, 7, 5000, 13))


def test_one_build_per_library_and_a_crashed_builders_lock_is_taken_over(cold):
    so = _library(*_small(mass=3.0))
    lock = so.with_suffix(".lock")
    lock.touch()
    os.utime(lock, (1.0, 1.0))            # a builder that died long ago left its lock
    first = Sim(*_small(mass=3.0), seed=4)
    second = Sim(*_small(mass=3.0), seed=4)   # the same tick while the first one builds
    assert first.building and second.building
    assert first._build is not None and first._build.proc is not None
    assert second._build is not None and second._build.proc is None   # it waits, no second build
    assert second.wait_build() and first.wait_build()
    assert first.runtime.kernel.ctick is second.runtime.kernel.ctick
    assert not lock.exists()


def test_only_a_body_of_moderate_size_asks_gcc_for_its_costly_scheduling():
    import casadi as ca
    from manta.runtime import c_build
    x = ca.SX.sym("x", 2)
    short = c_build.tick_body(c_build.generate_c(ca.Function("f", [x], [x * 2]), "f"))
    y = x
    for _ in range(c_build._SCHEDULE_MAX // 2 + 10):   # two lines (sin, +) a step
        y = ca.sin(y) + x
    long = c_build.tick_body(c_build.generate_c(ca.Function("g", [x], [y]), "g"))
    assert short is not None and "schedule-insns" in short
    assert long is not None and "schedule-insns" not in long and long.count("\n") > 6000
