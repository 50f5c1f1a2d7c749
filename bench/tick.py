"""Benchmark: the quadrotor tick. Every figure is printed next to a baseline measured in the same
run (a pure-Python-floats RK4 step of the same model), because these machines are noisy.

    python bench/tick.py            # prints a table of us/tick and ratios to the baseline

A second table puts the articulated examples (gimballed quadrotor, three-wheel satellite)
against the plain quadrotor measured in the same run.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import quadrotor as q  # noqa: E402
from _timing import best  # noqa: E402
from manta import Sim  # noqa: E402


# -- the baseline: the same quadrotor in pure-Python floats, RK4 ------------------------------
def _python_quad():
    rotors = [(x, y, -spin * q.KM * q.MAX_THRUST) for _, x, y, spin in q.ROTORS]
    Ixx, Iyy, Izz = q.INERTIA
    m, g, kd = q.MASS, q.G, 0.5 * 1.225 * 0.05

    def deriv(s, u):
        px, py, pz, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz = s
        r00 = 1 - 2 * (qy * qy + qz * qz); r01 = 2 * (qx * qy - qw * qz); r02 = 2 * (qx * qz + qw * qy)
        r10 = 2 * (qx * qy + qw * qz); r11 = 1 - 2 * (qx * qx + qz * qz); r12 = 2 * (qy * qz - qw * qx)
        r20 = 2 * (qx * qz - qw * qy); r21 = 2 * (qy * qz + qw * qx); r22 = 1 - 2 * (qx * qx + qy * qy)
        T = tx = ty = tz = 0.0
        for (x, y, km), ui in zip(rotors, u):
            f = q.MAX_THRUST * ui * ui
            T += f
            tx += y * f
            ty -= x * f
            tz += km * ui * ui
        bvx = r00 * vx + r10 * vy + r20 * vz
        bvy = r01 * vx + r11 * vy + r21 * vz
        bvz = r02 * vx + r12 * vy + r22 * vz
        fx = -kd * bvx * abs(bvx); fy = -kd * bvy * abs(bvy); fz = T - kd * bvz * abs(bvz)
        ax = (r00 * fx + r01 * fy + r02 * fz) / m
        ay = (r10 * fx + r11 * fy + r12 * fz) / m
        az = (r20 * fx + r21 * fy + r22 * fz) / m - g
        dqw = 0.5 * (-qx * wx - qy * wy - qz * wz)
        dqx = 0.5 * (qw * wx + qy * wz - qz * wy)
        dqy = 0.5 * (qw * wy - qx * wz + qz * wx)
        dqz = 0.5 * (qw * wz + qx * wy - qy * wx)
        dwx = (tx - (Izz - Iyy) * wy * wz) / Ixx
        dwy = (ty - (Ixx - Izz) * wz * wx) / Iyy
        dwz = (tz - (Iyy - Ixx) * wx * wy) / Izz
        return (vx, vy, vz, ax, ay, az, dqw, dqx, dqy, dqz, dwx, dwy, dwz)

    def step(s, u, dt):
        k1 = deriv(s, u)
        k2 = deriv([a + dt / 2 * b for a, b in zip(s, k1)], u)
        k3 = deriv([a + dt / 2 * b for a, b in zip(s, k2)], u)
        k4 = deriv([a + dt * b for a, b in zip(s, k3)], u)
        s = [a + dt / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4)]
        n = math.sqrt(s[6] ** 2 + s[7] ** 2 + s[8] ** 2 + s[9] ** 2)
        s[6:10] = [c / n for c in s[6:10]]
        return s

    return step


def main() -> None:
    dt, n = 0.004, 20000
    py_step = _python_quad()
    state = [0.0] * 13
    state[6] = 1.0
    u = [q.hover_throttle()] * 4
    holder = [state]

    def py():
        holder[0] = py_step(holder[0], u, dt)

    base = best(py, n // 4)
    rows = [("pure-Python floats RK4 step (baseline)", base)]

    for backend in ("vm", "c"):
        t0 = time.perf_counter()
        sim = Sim(q.build(), dt, seed=1, backend=backend)
        build_s = time.perf_counter() - t0
        cmd = q.throttles(q.hover_throttle())
        rows.append((f"Sim.step({backend}) dict in, dict out", best(lambda: sim.step(cmd), n)))
        rows.append((f"Sim.step({backend}) no inputs", best(sim.step, n)))
        sim.run(4.0)  # builds (and for C compiles) the rollout once
        t0 = time.perf_counter()
        sim.run(40.0)
        rows.append((f"Sim.run({backend}) per tick", (time.perf_counter() - t0) / 10000))
        rows.append((f"trace + build Sim({backend}) [s, not per tick]", build_s))

    print(f"{'quadrotor tick, dt = 4 ms':50s} {'us':>10s} {'x baseline':>11s}")
    for name, sec in rows:
        if "[s," in name:
            print(f"{name:50s} {sec:10.3f}s")
        else:
            print(f"{name:50s} {sec * 1e6:10.3f} {sec / base:11.3f}")
    articulated(dt, n)


def articulated(dt: float, n: int) -> None:
    """Cost per tick of the articulated examples against the plain quadrotor, same run: the
    pan-tilt gimbal quadrotor (2 joints, 8 x 8 system; its camera's target rover left out) and
    the three-wheel satellite (3 joints, 9 x 9)."""
    import gimbal_multirotor as gm  # noqa: E402 (examples/)
    import satellite_slew as sat  # noqa: E402
    models = (("plain quadrotor (6 x 6)", lambda: q.build()),
              ("gimballed quadrotor (2 joints)", lambda: gm.build(rover=False)),
              ("three-wheel satellite (3 joints)", lambda: sat.build()))
    print(f"\n{'articulated models, dt = 4 ms':50s} {'us':>10s} {'x quadrotor':>11s}")
    ref: dict[str, float] = {}
    for label, build in models:
        for backend in ("vm", "c"):
            t0 = time.perf_counter()
            sim = Sim(build(), dt, seed=1, backend=backend)
            build_s = time.perf_counter() - t0
            sim.run(4.0)  # builds (and for C compiles) the rollout once
            cells = {f"Sim.step({backend})": best(sim.step, n // 4),
                     f"Sim.run({backend}) per tick": best(lambda: sim.run(8.0), 1) / 2000}
            for what, sec in cells.items():
                ref.setdefault(what, sec)
                print(f"{label + ': ' + what:50s} {sec * 1e6:10.3f} {sec / ref[what]:11.3f}")
            print(f"{label + ': build Sim(' + backend + ') [s]':50s} {build_s:10.3f}s")


if __name__ == "__main__":
    main()
