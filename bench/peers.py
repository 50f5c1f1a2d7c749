"""manta next to its peers, in one run: the example quadrotor in MuJoCo and as a pythonfmu slave.

    python bench/peers.py [--quick]

Every figure is measured in this run, next to the peer it is compared with, and printed with
the ratio and the issue's target (issue 13), because these machines are shared and noisy:

1. `sim.step(u)`, dict in and out, the default `Sim(world, dt)` (noise on, RK4): at most
   MuJoCo's Euler `mj_step` from Python with ctrl in and sensordata out.
2. the array loop `sim.u[:] = u; sim.step(); sim.y`: at most 0.5x MuJoCo's Euler step (and
   with `sim.advance()`, which builds no dict).
3. `sim.run(T)` per tick, default constructor, noise on: at most 0.3 us.
4. `Sim(world, dt, batch=1000)`, default arguments, noise on: at least 10 M craft-steps/s;
   the example's controller traced into the tick, 250 copies (a campaign chunk), noise on:
   at least 5 M craft-steps per CPU second (issue 27), beside `mujoco.rollout`.
5. the FMU: `fmi2DoStep` in a C loop with noise at most 0.4 us; fmpy `setReal + doStep +
   getReal` at least 10x the same model as a pythonfmu slave, next to fmpy's own floor (the
   same calls on an FMU whose step does next to nothing).
6. EKF predict + GPS update (the 13-state quadrotor plus IMU biases): at most 10 us.

Under rows 1-4 the floors that bound them, measured on the same objects in the same run: the C
tick alone, the C loop recording what `sim.run` keeps, `sim.run`'s fixed cost (recorder,
trajectory; row 3 runs 2000 ticks), the call into the tick (the `_manta_fastcall` extension's,
and ctypes' without it), the outputs dict, numpy's own `a[:] = u`; for the batch the C tick,
the noise's share and the bare step kernel.

MuJoCo is optional (`pip install -e .[bench]`): without it its column says so and is skipped.
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "examples"), str(Path(__file__).resolve().parent)]

import quadrotor as q  # noqa: E402
from _timing import best  # noqa: E402

import manta  # noqa: E402

DT = 0.004
US = 1e6
RUN_TICKS = 2000   # the length of row 3's sim.run


# -- MuJoCo: the same quadrotor -----------------------------------------------------------
def _mjcf() -> str:
    """The example quadrotor in MJCF: the same mass, inertia, rotor positions and reaction
    torques, air density for drag, an IMU (accelerometer, gyro), magnetometer and position
    sensor; ctrl = the four rotor thrusts (N)."""
    ixx, iyy, izz = q.INERTIA
    sites = "\n".join(f'      <site name="{n}" pos="{x} {y} 0" size="0.01"/>'
                      for n, x, y, _ in q.ROTORS)
    motors = "\n".join(
        f'    <motor site="{n}" gear="0 0 1 0 0 {-spin * q.KM}" ctrlrange="0 {q.MAX_THRUST}"/>'
        for n, _, _, spin in q.ROTORS)
    return f"""<mujoco model="quad">
  <option timestep="{DT}" gravity="0 0 {-q.G}" density="1.225" integrator="Euler"/>
  <worldbody>
    <body name="quad" pos="0 0 10">
      <freejoint/>
      <inertial pos="0 0 0" mass="{q.MASS}" diaginertia="{ixx} {iyy} {izz}"/>
      <geom type="box" size="0.15 0.15 0.03" contype="0" conaffinity="0" mass="0"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
{sites}
    </body>
  </worldbody>
  <actuator>
{motors}
  </actuator>
  <sensor>
    <accelerometer site="imu"/>
    <gyro site="imu"/>
    <magnetometer site="imu"/>
    <framepos objtype="site" objname="imu"/>
  </sensor>
</mujoco>"""


def bench_mujoco(n: int) -> dict[str, float] | None:
    """Seconds per `mj_step` with ctrl in and sensordata out, Euler and RK4 (None without
    mujoco)."""
    try:
        import mujoco
    except ImportError:
        return None
    out = {}
    hover = np.full(4, q.MASS * q.G / 4)
    for name, integrator in (("euler", "Euler"), ("rk4", "RK4")):
        model = mujoco.MjModel.from_xml_string(_mjcf().replace('integrator="Euler"',
                                                                f'integrator="{integrator}"'))
        data = mujoco.MjData(model)
        step = mujoco.mj_step

        def tick(model=model, data=data, step=step):
            data.ctrl[:] = hover
            step(model, data)
            return data.sensordata.copy()
        tick()
        out[name] = _fine(tick, n)
    return out


def bench_mujoco_rollout(batch: int, nstep: int) -> dict[str, float] | None:
    """Craft-steps per second of `mujoco.rollout` (MuJoCo's batched rollouts in C, the peer a
    user would pick for them) on the same quadrotor at the same dt, hover thrust, the
    sensors computed: on one thread and on one per CPU (a thread pool, one MjData each), for
    the Euler and RK4 integrators. None without mujoco."""
    try:
        import mujoco
        from mujoco import rollout
    except ImportError:
        return None
    out = {}
    threads = max(1, os.cpu_count() or 1)
    for name, integrator in (("euler", "Euler"), ("rk4", "RK4")):
        model = mujoco.MjModel.from_xml_string(_mjcf().replace('integrator="Euler"',
                                                                f'integrator="{integrator}"'))
        data = mujoco.MjData(model)
        size = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        state0 = np.empty(size)
        mujoco.mj_getState(model, data, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        x0 = np.tile(state0, (batch, 1))
        ctrl = np.full((batch, nstep, model.nu), q.MASS * q.G / 4)
        for k in sorted({1, threads}):
            datas = [mujoco.MjData(model) for _ in range(k)]
            with rollout.Rollout(nthread=k) as r:
                run = lambda: r.rollout(model, datas, x0, ctrl)  # noqa: E731
                run()
                out[f"{name}, {k} thread{'s' if k > 1 else ''}"] = \
                    batch * nstep / best(run, 1, repeat=5)
    return out


# -- manta ---------------------------------------------------------------------------------
def _fine(fn, n: int) -> float:
    """Seconds per call of fn: the best of 100 windows of n // 100 calls. Short windows find
    the quiet moments of a shared machine that 5 long ones miss (the same estimator as
    `best`, at a finer grain)."""
    return best(fn, max(n // 100, 20), repeat=100)


def bench_sim(n: int) -> dict[str, float]:
    """The default Sim (backend "auto": compiled C here where a compiler exists)."""
    os.environ.pop("MANTA_BACKEND", None)
    world = q.build()
    sim = manta.Sim(world, DT)
    u = q.throttles(q.hover_throttle())
    ua = np.full(4, q.hover_throttle())
    sim.step(u)
    out = {"backend": sim.backend, "step": _fine(lambda: sim.step(u), n)}

    def array_step():
        sim.u[:] = ua
        sim.step()
        return sim.y
    out["array_step"] = _fine(array_step, n)

    def array_loop():
        sim.u[:] = ua
        sim.advance()
        return sim.y
    out["array"] = _fine(array_loop, n)
    ticks = RUN_TICKS
    sim.run(ticks * DT, inputs=u)
    out["run"] = best(lambda: sim.run(ticks * DT, inputs=u), 1, repeat=max(n // 400, 10)) / ticks
    out["run_fixed"] = _fine(lambda: sim.run(DT, inputs=u), n // 10)
    out.update(_sim_floors(sim, u, ua, n))
    return out


def _sim_floors(sim, u, ua, n: int) -> dict[str, float]:
    """What bounds each Sim figure, measured on the same sim: the C tick alone, the call into
    it (the extension's or ctypes'), the outputs dict, numpy's `sim.u[:] = u`."""
    rt = sim.runtime
    out: dict[str, float] = {}
    if not hasattr(rt, "run_ticks"):   # the VM: no C runtime to take apart
        return out
    k = 200
    out["c_tick"] = best(lambda: rt.run_ticks(k), 1, repeat=200) / k
    X, Y, U = (np.empty((k, m)) for m in (sim.tick.state.size, sim.tick.output.size,
                                           sim.tick.inputs.size))
    F = np.empty((k, len(sim.tick.output.slots)), dtype=np.uint8)
    out["c_run"] = best(lambda: rt.run_ticks(k, X, Y, U, F), 1, repeat=200) / k
    stepper = rt.kernel.stepper
    if stepper is not None:
        empty: dict = {}
        out["ext_call"] = _fine(lambda: stepper.set_inputs(empty), n)
        out["ext_dict"] = _fine(stepper.outputs, n)
        out["ext_inputs"] = _fine(lambda: stepper.set_inputs(u), n)
    size_fn = rt.kernel.ctick.lib.manta_rt_struct_size
    out["ctypes_call"] = _fine(size_fn, n)
    plain = np.zeros(4)
    out["numpy_set"] = _fine(lambda: plain.__setitem__(slice(None), ua), n)
    return out


def bench_batch(batch: int, ticks: int) -> dict[str, float]:
    sim = manta.Sim(q.build(), DT, batch=batch)
    u = q.throttles(q.hover_throttle())
    sim.step(u)
    out = {"backend": sim.backend, "step": batch / best(lambda: sim.step(u), 5, repeat=40)}
    run = best(lambda: sim.run(ticks * DT, inputs=u, record=["quad.position"], every=ticks),
               1, repeat=20) / ticks
    out["run"] = batch / run
    k = sim.kernel
    if hasattr(k, "begin"):   # the SIMD kernel's C tick, taken apart
        t = sim.t0
        out["c_tick"] = batch / best(lambda: (k.begin(7, t, True), k.end()), 5, repeat=40)
        quiet = best(lambda: k.begin(7, t, False), 5, repeat=40)
        out["noise_us"] = best(lambda: k.begin(7, t, True), 5, repeat=40) - quiet
        out["kernel"] = batch / best(k, 5, repeat=40)
    return out


def bench_ekf(n: int) -> float:
    from manta.estimation import EKF
    world = q.build()
    world.craft("quad").position = (0.0, 0.0, 10.0)
    ekf = EKF(world, DT)
    u = q.throttles(q.hover_throttle())
    z = np.array([0.0, 0.0, 10.0])

    def cycle():
        ekf.predict(u)
        ekf.update("quad.gps.position", z)
    cycle()
    return best(cycle, n)


def _bench_fmu_module():
    """bench/fmu.py (named like the fmu package, so loaded from its path)."""
    spec = importlib.util.spec_from_file_location("manta_bench_fmu", ROOT / "bench" / "fmu.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _idle_world() -> manta.World:
    """fmpy's floor: a world of the quadrotor's inputs and outputs whose tick does next to
    nothing (a Mass at rest; the outputs are the thrust commands)."""
    import casadi as ca

    from manta.ir import CraftFrame, Scalar, Vec3, Wrench
    from manta.parts import Input, Mass, Output, Part, PartUpdate

    class _Echo(Part):
        throttle = Input(0.0)
        echo = Output()

        def update(self, ctx):
            u = Scalar.coerce(self.throttle).sx
            return PartUpdate(Wrench.zero(CraftFrame),
                              outputs={"echo": Vec3[CraftFrame](ca.vertcat(u, u, u))})

    world = manta.World()
    craft = world.add(manta.Craft("quad"))
    craft.add(Mass("body", mass=1.0, moi=(1.0, 1.0, 1.0)))
    for name, *_ in q.ROTORS:
        craft.add(_Echo(name))
    return world


def bench_fmu(n: int) -> dict[str, float | None]:
    import fmu
    bf = _bench_fmu_module()
    out: dict[str, float | None] = {}
    with tempfile.TemporaryDirectory(prefix="manta_peers_fmu_") as tmp:
        folder = Path(tmp)
        path = folder / "quad.fmu"
        fmu.export(q.build(), path, dt=DT)
        inputs = list(q.throttles(0.0))
        tick = manta.Sim(q.build(), DT, backend="vm").tick
        outputs = [c for s in tick.output.slots for c in s.component_names()]
        loop = bf.FmpyLoop(path, inputs, outputs, "manta")
        loop.run(min(n, 1000))
        out["fmpy"] = bf.best_of(loop.run, n)
        loop.close()
        idle = folder / "idle.fmu"
        fmu.export(_idle_world(), idle, dt=DT)
        idle_out = [c for s in manta.Sim(_idle_world(), DT, backend="vm").tick.output.slots
                    for c in s.component_names()]
        floor = bf.FmpyLoop(idle, [f"quad.{r[0]}.throttle" for r in q.ROTORS], idle_out, "idle")
        floor.run(min(n, 1000))
        out["floor"] = bf.best_of(floor.run, n)
        floor.close()
        out["pythonfmu"] = None
        py_fmu = bf.build_pythonfmu(folder)
        if py_fmu is not None:
            py_in = [i.replace(".", "_") for i in inputs]
            py_out = [f"{s.name.replace('.', '_')}_{i + 1}" for s in tick.output.slots
                      for i in range(s.size)]
            ploop = bf.FmpyLoop(py_fmu, py_in, py_out, "pythonfmu")
            ploop.run(200)
            out["pythonfmu"] = bf.best_of(ploop.run, max(n // 5, 1000))
            ploop.close()
        c = bf.bench_c_loop(path, folder, max(n * 10, 100000))
        out["c_noise"] = None if c is None else c[True] / 1e9
        out["c_quiet"] = None if c is None else c[False] / 1e9
    return out


# -- the table -----------------------------------------------------------------------------
def bench_closed_loop(batch: int = 250, ticks: int = 200) -> dict[str, float]:
    """Craft-steps per CPU second of the example's controller traced into the tick
    (`examples/quadrotor.py`'s `add_controller`), noise on, `batch` copies (a campaign's chunk)
    stepped by the batch kernel's C loop on one thread (`BatchSim.run`: `run_in_tick`, as a
    campaign's chunk runs it), best of 5; and the same open loop (hovering), for its cost."""
    sys.path.insert(0, str(ROOT / "examples"))
    import quadrotor as q

    from manta import Sim
    from manta.control import run_in_tick, start
    out = {}
    for name, world in (("closed", q.add_controller(q.build())), ("open", q.build())):
        sim = Sim(world, DT, batch=batch, seed=1, threads=1)
        start(sim)
        if name == "open":
            sim.set_inputs(q.throttles(q.hover_throttle()))
        run_in_tick(sim, 10 * DT, record=["quad.position"], every=10)
        best = 0.0
        for _ in range(5):
            c0 = time.process_time()
            run_in_tick(sim, ticks * DT, record=["quad.position"], every=ticks)
            best = max(best, batch * ticks / max(time.process_time() - c0, 1e-9))
        out[name] = best
    return out


def _row(what: str, value: str, peer: str = "", verdict: str = "") -> None:
    print(f"  {what:<46} {value:>16}  {peer:<34} {verdict}")


def _check(ok: bool | None) -> str:
    return "" if ok is None else ("[target met]" if ok else "[target missed]")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer ticks (a smoke run)")
    ap.add_argument("--no-fmu", action="store_true", help="skip the FMU rows (no exports)")
    args = ap.parse_args(argv)
    n = 2000 if args.quick else 20000
    print(f"manta {manta.__version__} vs peers, quadrotor dt = {DT} s, best windows; "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}")
    mj = bench_mujoco(n)
    sim = bench_sim(n)
    if mj is None:
        print("  MuJoCo column skipped: mujoco is not installed (pip install -e '.[bench]')")
        euler = None
    else:
        euler = mj["euler"]
        _row("MuJoCo mj_step, ctrl in, sensordata out", f"{euler * US:.2f} us Euler",
             f"{mj['rk4'] * US:.2f} us RK4")
    ratio = (lambda t: f"{t / euler:.2f}x MuJoCo Euler") if euler else (lambda t: "")
    _row(f"sim.step(u) dict, default ({sim['backend']}), RK4",
         f"{sim['step'] * US:.2f} us", ratio(sim["step"]),
         _check(None if euler is None else sim["step"] <= euler))
    _row("array loop: sim.u[:] = u; sim.step(); sim.y", f"{sim['array_step'] * US:.2f} us",
         ratio(sim["array_step"]),
         _check(None if euler is None else sim["array_step"] <= 0.5 * euler))
    _row("  the same with sim.advance() (no dict)", f"{sim['array'] * US:.2f} us",
         ratio(sim["array"]), _check(None if euler is None else sim["array"] <= 0.5 * euler))
    _row("sim.run(T) per tick, default, noise on", f"{sim['run'] * US:.3f} us",
         "target <= 0.3 us", _check(sim["run"] <= 0.3e-6))
    if "c_tick" in sim:
        print("  floors (the same sim, this run):")
        _row("  the C tick alone (run_ticks, nothing kept)", f"{sim['c_tick'] * US:.3f} us")
        _row("  the C loop keeping x, y, u, fresh per tick", f"{sim['c_run'] * US:.3f} us")
        _row("  sim.run's fixed cost (a one-tick run)", f"{sim['run_fixed'] * US:.1f} us",
             f"{sim['run_fixed'] / RUN_TICKS * US:.3f} us a tick over {RUN_TICKS}")
        if "ext_call" in sim:
            _row("  an extension call (the step's call floor)", f"{sim['ext_call'] * US:.3f} us")
            _row("  the outputs dict, built in C", f"{sim['ext_dict'] * US:.3f} us")
            _row("  4 float inputs written from a dict", f"{sim['ext_inputs'] * US:.3f} us")
        _row("  a ctypes call (the floor without extension)", f"{sim['ctypes_call'] * US:.3f} us")
        _row("  numpy a[:] = u (4 floats)", f"{sim['numpy_set'] * US:.3f} us")
    bat = bench_batch(1000, 50)
    _row(f"Sim(batch=1000) step, default ({bat['backend']})",
         f"{bat['step'] / 1e6:.2f} M/s", "craft-steps/s, target >= 10 M",
         _check(bat["step"] >= 10e6))
    _row("  the same through BatchSim.run", f"{bat['run'] / 1e6:.2f} M/s", "",
         _check(bat["run"] >= 10e6))
    if "c_tick" in bat:
        _row("  floor: the C tick alone (begin + end)", f"{bat['c_tick'] / 1e6:.2f} M/s",
             f"noise {bat['noise_us'] * US:.0f} us of it")
        _row("  floor: the bare step kernel, no noise", f"{bat['kernel'] / 1e6:.2f} M/s")
    loop = bench_closed_loop()
    _row("traced closed loop, batch 250, noise on", f"{loop['closed'] / 1e6:.2f} M/CPU s",
         "craft-steps per CPU s, target >= 5 M", _check(loop["closed"] >= 5e6))
    _row("  the same open loop (hover, no controller)", f"{loop['open'] / 1e6:.2f} M/CPU s",
         f"the controller costs {1e9 / loop['closed'] - 1e9 / loop['open']:.0f} ns a step")
    roll = bench_mujoco_rollout(1000, 50)
    if roll is None:
        print("  mujoco.rollout row skipped: mujoco is not installed (pip install -e '.[bench]')")
    else:
        for name, rate in roll.items():
            _row(f"  peer: mujoco.rollout x1000, {name}", f"{rate / 1e6:.2f} M/s",
                 f"manta's batch step {bat['step'] / rate:.1f}x this, closed loop "
                 f"{loop['closed'] / rate:.1f}x")
    ekf = bench_ekf(n // 2)
    _row("EKF predict + GPS update", f"{ekf * US:.2f} us", "target <= 10 us",
         _check(ekf <= 10e-6))
    if args.no_fmu:
        return 0
    try:
        f = bench_fmu(n)
    except Exception as e:  # a missing peer (fmpy, a compiler) must not hide the rest
        print(f"  FMU rows skipped: {type(e).__name__}: {e}")
        return 0
    _row("FMU fmi2DoStep in a C loop, noise on",
         "n/a" if f["c_noise"] is None else f"{f['c_noise'] * US:.3f} us",
         "" if f["c_quiet"] is None else f"noise off {f['c_quiet'] * US:.3f} us",
         _check(None if f["c_noise"] is None else f["c_noise"] <= 0.4e-6))
    _row("FMU through fmpy set+doStep+get", f"{f['fmpy'] * US:.2f} us",
         f"fmpy floor {f['floor'] * US:.2f} us")
    if f["pythonfmu"] is None:
        print("  pythonfmu column skipped: pythonfmu is not installed")
    else:
        _row("  the same model as a pythonfmu slave", f"{f['pythonfmu'] * US:.2f} us",
             f"manta {f['pythonfmu'] / f['fmpy']:.1f}x faster", _check(
                 f["pythonfmu"] >= 10 * f["fmpy"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
