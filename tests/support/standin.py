"""A small quadrotor Stepper in pure Python with manta's signal names, for testing the bridge
before (and apart from) the real `manta.Sim`. Rigid body on the ground plane, four thrusters
at PX4's none_iris geometry, IMU, magnetometer and a 10 Hz position sensor, seeded noise."""
from __future__ import annotations

import math

from manta.runtime import rng

from bridge.maps import convert
from bridge.steppers.base import Role, Signal

MASS = 1.5
MAX_THRUST = 8.0                 # N per motor at throttle 1 (linear curve)
HOVER = MASS * 9.81 / (4 * MAX_THRUST)
YAW_COEF = 0.06                  # N m of reaction torque per N of thrust
INERTIA = (0.029, 0.029, 0.055)
# none_iris rotors in FRD: (x, y, turns CCW?) -> FLU: y flips
ROTORS = [(0.1515, -0.245, +1), (-0.1515, 0.1875, +1), (0.1515, 0.245, -1), (-0.1515, -0.1875, -1)]
FIELD_ENU_T = (0.008e-4, 0.215e-4, -0.427e-4)   # PX4 home field (0.215, 0.008, 0.427) G NED
SIGMA = {"accel": 0.02, "gyro": 0.002, "B": 2e-7, "position": 0.05}


class StandinQuad:
    def __init__(self, *, dt_us: int = 4000, seed: int = 0, name: str = "quad",
                 crafts: int = 1, gps_rate: float = 10.0, noise: bool = True) -> None:
        self.dt_us, self.seed, self.gps_rate = dt_us, seed, gps_rate
        self.sigma = dict(SIGMA) if noise else {k: 0.0 for k in SIGMA}
        self.dt = dt_us * 1e-6
        self.names = [name] if crafts == 1 else [f"{name}{i}" for i in range(crafts)]
        self.signals = {}
        for c in self.names:
            for slot in ("position", "velocity", "angular_velocity"):
                self.signals[f"{c}.{slot}"] = Signal(f"{c}.{slot}", 3, Role.STATE)
            self.signals[f"{c}.attitude"] = Signal(f"{c}.attitude", 4, Role.STATE)
            for i in range(4):
                n = f"{c}.m{i + 1}.throttle"
                self.signals[n] = Signal(n, 1, Role.INPUT)
            for n, rate, sig in ((f"{c}.imu.accel", None, "accel"), (f"{c}.imu.gyro", None, "gyro"),
                                 (f"{c}.mag.B", None, "B"), (f"{c}.gps.position", gps_rate,
                                                              "position")):
                self.signals[n] = Signal(n, 3, Role.OUTPUT, rate, self.sigma[sig] or None)
        self.steps = 0
        self.reset()

    def reset(self, position=(0.0, 0.0, 0.0)) -> None:
        self.n = 0
        self.x = {c: {"p": list(position), "v": [0.0] * 3, "q": [1.0, 0.0, 0.0, 0.0],
                      "w": [0.0] * 3, "u": [0.0] * 4, "f": [0.0, 0.0, 0.0]} for c in self.names}
        self._gps = {}
        self._publish()

    def step(self, inputs) -> None:
        for name, v in inputs.items():
            c, part, _ = name.split(".")
            self.x[c]["u"][int(part[1:]) - 1] = float(v)
        for c in self.names:
            self._integrate(self.x[c])
        self.n += 1
        self.steps += 1
        self._publish()

    def _integrate(self, s) -> None:
        dt = self.dt
        thrusts = [MAX_THRUST * min(max(u, 0.0), 1.0) for u in s["u"]]
        total = sum(thrusts)
        tx = sum(y * f for (x, y, d), f in zip(ROTORS, thrusts))
        ty = sum(-x * f for (x, y, d), f in zip(ROTORS, thrusts))
        tz = sum(-d * YAW_COEF * f for (x, y, d), f in zip(ROTORS, thrusts))
        f_world = convert.rotate(s["q"], (0.0, 0.0, total))
        acc = [f_world[0] / MASS, f_world[1] / MASS, f_world[2] / MASS - 9.81]
        w = s["w"]
        for i, t in enumerate((tx, ty, tz)):
            w[i] += dt * t / INERTIA[i]
        for i in range(3):
            s["v"][i] += dt * acc[i]
        for i in range(3):
            s["p"][i] += dt * s["v"][i]
        if s["p"][2] <= 0.0:                       # ground: no sinking, no sliding
            s["p"][2] = 0.0
            s["v"] = [0.0, 0.0, max(0.0, s["v"][2])]
            if acc[2] < 0.0:
                acc = [0.0, 0.0, 0.0]
                s["w"] = [0.0, 0.0, 0.0]
        half = [0.5 * dt * c for c in s["w"]]
        q = convert.quat_mul(s["q"], (1.0, *half))
        norm = math.sqrt(sum(c * c for c in q))
        s["q"] = [c / norm for c in q]
        s["f"] = acc

    def _publish(self) -> None:
        self._values = {}
        w = rng.normals(self.seed, self.n, 12 * len(self.names)).tolist()
        for k, c in enumerate(self.names):
            s = self.x[c]
            qc = (s["q"][0], -s["q"][1], -s["q"][2], -s["q"][3])
            sf = convert.rotate(qc, (s["f"][0], s["f"][1], s["f"][2] + 9.81))
            b = convert.rotate(qc, FIELD_ENU_T)
            o = 12 * k
            vals = self._values
            sig = self.sigma
            vals[f"{c}.imu.accel"] = [sf[i] + sig["accel"] * w[o + i] for i in range(3)]
            vals[f"{c}.imu.gyro"] = [s["w"][i] + sig["gyro"] * w[o + 3 + i] for i in range(3)]
            vals[f"{c}.mag.B"] = [b[i] + sig["B"] * w[o + 6 + i] for i in range(3)]
            from manta.stepping.rates import due
            if due(self.n, self.dt, self.gps_rate) or c not in self._gps:
                self._gps[c] = [s["p"][i] + sig["position"] * w[o + 9 + i] for i in range(3)]
            vals[f"{c}.gps.position"] = list(self._gps[c])
            vals[f"{c}.position"] = list(s["p"])
            vals[f"{c}.velocity"] = list(s["v"])
            vals[f"{c}.attitude"] = list(s["q"])
            vals[f"{c}.angular_velocity"] = list(s["w"])

    def values(self):
        return self._values

    def select(self, names):
        """Every value is computed anyway: `values()` keeps giving them all."""
