"""A closed-loop batch with its controller in the tick vs from Python, measured in the same run:
the example quadrotor (noise on) under its `controller`, a campaign chunk of copies.

    python bench/control.py [--copies 250 --duration 10 --dt 0.004 --repeat 3]

Three ways of flying the same chunk, each checked against the first (the largest state
difference is printed: 0 or rounding):

- `python`: `BatchSim.run(inputs=...)`, the controller called from Python on the (N, ...)
  arrays before every step (the dict path);
- `python arrays`: the campaign's fast path (`ArrayControl` over `BatchSim.run_arrays`);
- `traced`: the controller in the tick (`examples/quadrotor.py: add_controller`), the whole
  run one `BatchSim.run` without Python between the steps.

Prints craft-steps per CPU second of each (best of `--repeat`, the build excluded) and the
ratio traced / python; then, for scale, the open loop at constant inputs (the kernel alone)
and the stock `MulticopterCascade` in the tick. Nothing is asserted: the figures depend on the machine and its load.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))

import quadrotor as q  # noqa: E402

from manta import Sim  # noqa: E402
from manta.control import python_inputs, start  # noqa: E402


def timed(fn, repeat: int) -> tuple[float, object]:
    """Best CPU seconds of fn() over `repeat` calls, and its last result."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--copies", type=int, default=250)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--dt", type=float, default=0.004)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    n, steps = args.copies, int(round(args.duration / args.dt))
    record = ["quad.position", "quad.attitude"]
    print(f"closed-loop batch: {n} quadrotors x {steps} steps (dt {args.dt} s), noise on, "
          f"load {os.getloadavg()[0]:.1f}")

    t0 = time.perf_counter()
    open_sim = Sim(q.build(), args.dt, batch=n, seed=1)
    build_open = time.perf_counter() - t0
    t0 = time.perf_counter()
    traced_sim = Sim(q.add_controller(q.build()), args.dt, batch=n, seed=1)
    build_traced = time.perf_counter() - t0
    print(f"  build: open loop {build_open:.2f} s, closed loop (controller traced) "
          f"{build_traced:.2f} s (wall, cache as found)")

    def python():
        open_sim.reset()
        return open_sim.run(args.duration, inputs=python_inputs(open_sim, q.controller),
                            record=record)

    def python_arrays():
        from manta.campaign import ArrayControl
        open_sim.reset()
        return open_sim.run_arrays(args.duration, control=ArrayControl(q.controller, open_sim),
                                   record=record)

    def traced():
        start(traced_sim)
        return traced_sim.run(args.duration, record=record)

    from manta.control import MulticopterCascade
    cascade_world = q.build()
    cascade_world.craft("quad").add(MulticopterCascade(
        "ctl", mass=q.MASS, inertia=q.INERTIA, max_thrust=q.MAX_THRUST, km=q.KM,
        rotors=tuple((f"quad.{r}.throttle", x, y, s) for r, x, y, s in q.ROTORS),
        gyro="quad.imu.gyro", position_setpoint=(0.0, 0.0, q.TARGET_ALTITUDE)))
    cascade_sim = Sim(cascade_world, args.dt, batch=n, seed=1)

    def open_loop():
        open_sim.reset()
        open_sim.set_inputs(q.throttles(q.hover_throttle()))
        return open_sim.run(args.duration, record=record)

    def cascade():
        start(cascade_sim)
        return cascade_sim.run(args.duration, record=record)

    rows = []
    reference = None
    for name, fn in (("python", python), ("python arrays", python_arrays), ("traced", traced)):
        cpu, traj = timed(fn, args.repeat)
        x = traj["quad.position"]
        diff = 0.0 if reference is None else float(np.max(np.abs(x - reference)))
        reference = x if reference is None else reference
        rate = n * steps / cpu
        rows.append((name, cpu, rate))
        print(f"  {name:14s} {cpu:7.3f} CPU s  {rate / 1e6:7.3f} M craft-steps/CPU s  "
              f"(max |position - python's| {diff:.1e} m)")
    py, tr = rows[0][2], rows[2][2]
    print(f"  traced / python: {tr / py:.1f}x; traced / python arrays: {tr / rows[1][2]:.1f}x")
    for name, fn in (("open loop", open_loop), ("traced cascade", cascade)):
        cpu, _ = timed(fn, args.repeat)
        print(f"  {name:14s} {cpu:7.3f} CPU s  {n * steps / cpu / 1e6:7.3f} M craft-steps/CPU s  "
              f"({'constant hover inputs: the kernel alone' if name == 'open loop' else 'MulticopterCascade to 2 m, in the tick'})")


if __name__ == "__main__":
    main()
