"""Quadrotor FMUs the project did not export, built with pythonfmu (FMI 2.0) and pythonfmu3
(FMI 3.0): each wraps the FMU manta exported of examples/quadrotor.py (the same physics, bit
for bit) behind another tool's conventions, converted inside the slave with scipy's rotations
and plain arithmetic (not with the bridge's code):

    manta_outputs  manta's own names, but the rigid state declared as outputs (the issue's
                   first failure: no craft found)
    manta_arrays   the same as FMI 3 arrays (`quad.imu.accel` one Float64 of 3 values; FMI 3)
    cryptic        every value in one output vector y[1..25], motors u[1..4]: nothing to guess
    ned            acc_x/acc_y/acc_z in g, omega_b[1..3] in deg/s and B_frd[1..3] in gauss (all
                   body FRD); pos_ned, vel_ned, gps_ned (m, NED); euler[1..3] roll, pitch, yaw
                   in deg (FRD -> NED); rates_b[1..3] deg/s; motors as pwm[1..4] in us
    enu_dcm        imu.a / imu.w (FLU, mg and rad/s), mag.b (nT); R_bw[1..9] the row-major
                   world ENU -> body FLU matrix; lat, lon (deg), alt (ft MSL); p_enu (ft),
                   v_enu (km/h); motors as omega_cmd[1..4] rad/s (1000 rad/s = full throttle)

`step` other than the inner FMU's tick makes a slave that takes `inner / step` doSteps per
inner tick (it steps the inner FMU when a whole inner tick has passed, and checks that the
communication points it is given are consecutive).
"""
from __future__ import annotations

from pathlib import Path

HOME = (47.397742, 8.545594, 488.0)
PWM = (1000.0, 2000.0)
OMEGA_FULL = 1000.0           # rad/s at throttle 1

_SLAVE = '''\
"""A foreign quadrotor ({variant}): manta's exported FMU behind other conventions."""
import math

import numpy as np
from scipy.spatial.transform import Rotation

from {package} import {base}, {causality}, {variability}, {integer}, {real}
from {package} import DefaultExperiment{extra_import}

INNER = {inner!r}
VARIANT = {variant!r}
INNER_STEP = {inner_step!r}
STEP = {step!r}
HOME = {home!r}
G0 = 9.80665
A, F = 6378137.0, 1.0 / 298.257223563
E2 = F * (2.0 - F)
ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
FLU_FRD = np.diag([1.0, -1.0, -1.0])
MANTA = ("quad.imu.accel", "quad.imu.gyro", "quad.mag.B", "quad.gps.position",
         "quad.position", "quad.velocity", "quad.attitude", "quad.angular_velocity")


def frd(v):
    return [v[0], -v[1], -v[2]]


def ned(v):
    return [v[1], v[0], -v[2]]


def geodetic(enu):
    """WGS-84 lat, lon (deg), alt (m) of a point in the ENU tangent plane at HOME (iterated)."""
    la, lo = math.radians(HOME[0]), math.radians(HOME[1])
    n0 = A / math.sqrt(1.0 - E2 * math.sin(la) ** 2)
    o = np.array([(n0 + HOME[2]) * math.cos(la) * math.cos(lo),
                  (n0 + HOME[2]) * math.cos(la) * math.sin(lo),
                  (n0 * (1.0 - E2) + HOME[2]) * math.sin(la)])
    east = np.array([-math.sin(lo), math.cos(lo), 0.0])
    north = np.array([-math.sin(la) * math.cos(lo), -math.sin(la) * math.sin(lo), math.cos(la)])
    up = np.array([math.cos(la) * math.cos(lo), math.cos(la) * math.sin(lo), math.sin(la)])
    x, y, z = o + enu[0] * east + enu[1] * north + enu[2] * up
    lon, p = math.atan2(y, x), math.hypot(x, y)
    lat = math.atan2(z, p * (1.0 - E2))
    for _ in range(10):
        n = A / math.sqrt(1.0 - E2 * math.sin(lat) ** 2)
        alt = p / math.cos(lat) - n
        lat = math.atan2(z, p * (1.0 - E2 * n / (n + alt)))
    n = A / math.sqrt(1.0 - E2 * math.sin(lat) ** 2)
    return math.degrees(lat), math.degrees(lon), p / math.cos(lat) - n


def rotation(q):
    """manta's attitude (w x y z, FLU -> ENU) as a scipy Rotation."""
    return Rotation.from_quat([q[1], q[2], q[3], q[0]])


def outputs_manta_outputs(y):
    out = {{}}
    for name in MANTA:
        for i, v in enumerate(y[name]):
            out[f"{{name}}[{{i + 1}}]"] = v
    return out


def outputs_manta_arrays(y):
    return {{name: list(y[name]) for name in MANTA}}      # FMI 3 arrays, one per vector


def outputs_cryptic(y):
    flat = [c for name in MANTA for c in y[name]]
    return {{f"y[{{i + 1}}]": c for i, c in enumerate(flat)}}


def outputs_ned(y):
    out = {{}}
    for axis, v in zip("xyz", frd(y["quad.imu.accel"])):
        out[f"acc_{{axis}}"] = v / G0
    vectors = {{"omega_b": [math.degrees(c) for c in frd(y["quad.imu.gyro"])],
               "B_frd": [c * 1e4 for c in frd(y["quad.mag.B"])],
               "pos_ned": ned(y["quad.position"]), "vel_ned": ned(y["quad.velocity"]),
               "gps_ned": ned(y["quad.gps.position"]),
               "rates_b": [math.degrees(c) for c in frd(y["quad.angular_velocity"])]}}
    r_ned_frd = ENU_NED @ rotation(y["quad.attitude"]).as_matrix() @ FLU_FRD
    yaw, pitch, roll = Rotation.from_matrix(r_ned_frd).as_euler("ZYX", degrees=True)
    vectors["euler"] = [roll, pitch, yaw]
    for name, v in vectors.items():
        for i, c in enumerate(v):
            out[f"{{name}}[{{i + 1}}]"] = c
    return out


def outputs_enu_dcm(y):
    ft = 0.3048
    vectors = {{"imu.a": [c / G0 * 1e3 for c in y["quad.imu.accel"]],
               "imu.w": list(y["quad.imu.gyro"]),
               "mag.b": [c * 1e9 for c in y["quad.mag.B"]],
               "p_enu": [c / ft for c in y["quad.position"]],
               "v_enu": [c * 3.6 for c in y["quad.velocity"]],
               "R_bw": list(rotation(y["quad.attitude"]).as_matrix().T.reshape(-1)),
               "omega": list(y["quad.angular_velocity"])}}
    out = {{f"{{n}}[{{i + 1}}]": c for n, v in vectors.items() for i, c in enumerate(v)}}
    lat, lon, alt = geodetic(y["quad.gps.position"])
    out.update(lat=lat, lon=lon, alt=alt / ft)
    return out


INPUTS = {{"manta_outputs": [f"quad.m{{i}}.throttle" for i in range(1, 5)],
          "manta_arrays": [f"quad.m{{i}}.throttle" for i in range(1, 5)],
          "cryptic": [f"u[{{i}}]" for i in range(1, 5)],
          "ned": [f"pwm[{{i}}]" for i in range(1, 5)],
          "enu_dcm": [f"omega_cmd[{{i}}]" for i in range(1, 5)]}}
THROTTLE = {{"manta_outputs": lambda u: u, "manta_arrays": lambda u: u,
            "cryptic": lambda u: u,
            "ned": lambda u: (u - {pwm0!r}) / ({pwm1!r} - {pwm0!r}),
            "enu_dcm": lambda u: u / {omega!r}}}
IDLE = {{"manta_outputs": 0.0, "manta_arrays": 0.0, "cryptic": 0.0, "ned": {pwm0!r},
        "enu_dcm": 0.0}}
OUTPUTS = {{"manta_outputs": outputs_manta_outputs, "manta_arrays": outputs_manta_arrays,
           "cryptic": outputs_cryptic,
           "ned": outputs_ned,
           "enu_dcm": outputs_enu_dcm}}


class {cls}({base}):
    description = "a quadrotor in other conventions ({variant})"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        md = read_model_description(INNER)
        self.md = md
        self.inner = FMU2Slave(guid=md.guid, unzipDirectory=extract(INNER),
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName="inner")
        self.inner.instantiate()
        self.refs = {{v.name: v.valueReference for v in md.modelVariables}}
        self.seed = 0
        self.noise = 1
        self.u = {{name: IDLE[VARIANT] for name in INPUTS[VARIANT]}}     # motors off
        self.next_time = 0.0
        self.pending = 0.0
        self.default_experiment = DefaultExperiment(start_time=0.0, step_size=STEP)
        self.time = 0.0
{time_var}        self.register_variable({integer}("seed", causality={causality}.parameter,
                                       variability={variability}.tunable,
                                       getter=lambda: self.seed,
                                       setter=lambda v: setattr(self, "seed", v)))
        self.register_variable({integer}("noise", causality={causality}.parameter,
                                       variability={variability}.tunable,
                                       getter=lambda: self.noise,
                                       setter=lambda v: setattr(self, "noise", v)))
        for name in INPUTS[VARIANT]:
            self.register_variable({real}(name, causality={causality}.input,
                                          start=IDLE[VARIANT],
                                          getter=self._get_in(name), setter=self._set_in(name)))
        self.y = {{}}
        self.out = OUTPUTS[VARIANT](self._read_inner())
        for name, value in self.out.items():
            shape = {{"dimensions": [Dimension(start=str(len(value)))]}} \
                if isinstance(value, list) else {{}}
            self.register_variable({real}(name, causality={causality}.output,
                                          getter=self._get_out(name), **shape))

    def _get_in(self, name):
        return lambda: self.u[name]

    def _set_in(self, name):
        def setter(v):
            self.u[name] = v
        return setter

    def _get_out(self, name):
        return lambda: self.out[name]

    def _read_inner(self):
        y = {{}}
        for name in MANTA:
            size = 4 if name == "quad.attitude" else 3
            refs = [self.refs[f"{{name}}[{{i}}]"] for i in range(1, size + 1)]
            y[name] = self.inner.getReal(refs)
        return y

    def exit_initialization_mode(self):
        self.inner.setupExperiment(startTime=0.0)
        self.inner.setInteger([self.refs["noise_seed"]], [int(self.seed)])
        self.inner.setBoolean([self.refs["noise_enabled"]], [bool(self.noise)])
        self.inner.enterInitializationMode()
        self.inner.exitInitializationMode()
        self.out = OUTPUTS[VARIANT](self._read_inner())

    def do_step(self, current_time, step_size):
        if abs(current_time - self.next_time) > 1e-9 or abs(step_size - STEP) > 1e-12:
            return {fail}        # not consecutive, or not its step: a bridge bug, reported
        self.next_time = current_time + step_size
        self.time = self.next_time
        self.pending += step_size
        if self.pending < INNER_STEP - 1e-12:
            return {ok}
        self.pending = 0.0
        refs = [self.refs[f"quad.m{{i}}.throttle"] for i in range(1, 5)]
        self.inner.setReal(refs, [THROTTLE[VARIANT](self.u[n]) for n in INPUTS[VARIANT]])
        steps = round(self.next_time / INNER_STEP) - 1       # the inner tick now ending
        self.inner.doStep(currentCommunicationPoint=steps * INNER_STEP,
                          communicationStepSize=INNER_STEP)
        self.out = OUTPUTS[VARIANT](self._read_inner())
        return {ok}
'''

_FMI = {
    2: dict(package="pythonfmu", base="Fmi2Slave", causality="Fmi2Causality",
            variability="Fmi2Variability", real="Real", integer="Integer", extra_import="",
            ok="True", fail="False", time_var=""),
    3: dict(package="pythonfmu3", base="Fmi3Slave", causality="Fmi3Causality",
            variability="Fmi3Variability", real="Float64", integer="Int32",
            extra_import=", Dimension, Fmi3Status, Fmi3StepResult", ok="Fmi3StepResult()",
            fail="Fmi3StepResult(status=Fmi3Status.error)",
            time_var="        self.register_variable(Float64('time', causality=Fmi3Causality"
                     ".independent, variability=Fmi3Variability.continuous))\n"),
}


def build_foreign(folder: Path, *, inner: Path, variant: str, inner_step: float,
                  step: float | None = None, fmi: int = 2, variable_step: bool = True) -> Path:
    """Build one foreign FMU into `folder`; its path."""
    cls = "Foreign" + "".join(w.title() for w in variant.split("_")) + (
        f"Step{round((step or inner_step) * 1e6)}" if step else "") + ("Fmi3" if fmi == 3 else "")
    script = folder / f"{cls}.py"
    script.write_text(_SLAVE.format(variant=variant, inner=str(inner), inner_step=inner_step,
                                    step=step or inner_step, home=HOME, cls=cls, pwm0=PWM[0],
                                    pwm1=PWM[1], omega=OMEGA_FULL, **_FMI[fmi]))
    if fmi == 3:
        from pythonfmu3 import FmuBuilder
    else:
        from pythonfmu import FmuBuilder
    options = {} if variable_step else {"canHandleVariableCommunicationStepSize": False}
    return Path(FmuBuilder.build_FMU(script, dest=folder, **options))


#: the map file of each variant, as a user would write it for `manta sitl x.fmu --map`
MAPS = {
    "ned": '''\
craft = "quad"
[signals]
accel = { source = ["acc_x", "acc_y", "acc_z"], frame = "FRD", unit = "g" }
gyro = { source = "omega_b", frame = "FRD", unit = "deg/s" }
mag = { source = "B_frd", frame = "FRD", unit = "gauss" }
gps_position = { source = "gps_ned", frame = "NED", unit = "m" }
position = { source = "pos_ned", frame = "NED" }
velocity = { source = "vel_ned", frame = "NED", unit = "m/s" }
attitude = { source = "euler", form = "euler_zyx_deg", frame = "NED", body = "FRD" }
angular_velocity = { source = "rates_b", frame = "FRD", unit = "deg/s" }
[actuators]   # PX4: the input takes the pulse; ArduPilot: its pulse passes through
0 = { input = "pwm[1]", pwm_min = 1000, pwm_max = 2000 }
1 = { input = "pwm[2]", pwm_min = 1000, pwm_max = 2000 }
2 = { input = "pwm[3]", pwm_min = 1000, pwm_max = 2000 }
3 = { input = "pwm[4]", pwm_min = 1000, pwm_max = 2000 }
''',
    "enu_dcm": '''\
craft = "quad"
[signals]
accel = { source = "imu.a", frame = "FLU", unit = "mg" }
gyro = { source = "imu.w", frame = "FLU", unit = "rad/s" }
mag = { source = "mag.b", unit = "nT" }
gps_position = { source = ["lat", "lon", "alt"], frame = "WGS84", unit = "deg", alt_unit = "ft" }
position = { source = "p_enu", unit = "ft" }
velocity = { source = "v_enu", unit = "km/h" }
attitude = { source = "R_bw", form = "dcm_rowmajor", direction = "world_to_body" }
angular_velocity = { source = "omega" }
[actuators]
0 = { input = "omega_cmd[1]", scale = 1000.0 }
1 = { input = "omega_cmd[2]", scale = 1000.0 }
2 = { input = "omega_cmd[3]", scale = 1000.0 }
3 = { input = "omega_cmd[4]", scale = 1000.0 }
''',
}


def ardupilot_map(variant: str) -> str:
    """The map for ArduPilot: its pulse (1000..2000 us -> min..max) passes through as is."""
    return MAPS[variant].replace("pwm_min = 1000, pwm_max = 2000",
                                 "min = 1000.0, max = 2000.0")
