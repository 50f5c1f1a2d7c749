"""Identify the quadrotor's mass, inertia and drag from a flight log.

A flight is flown in the Sim (the example quadrotor with a promotable drag coefficient, LQR on a
moving set point plus a throttle dither for excitation) and logged with noisy sensors; `Fit`
then recovers `quad.body.mass`, `quad.body.moi` and `quad.airframe.cd_area` from the log
alone (inputs and sensor outputs; the logged states seed the shooting nodes).

Run it: `python examples/identify_quadrotor.py` prints estimates +- standard errors against the
truth and writes the residual plots to `out/identify_quadrotor.png`.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quadrotor as quadmodel  # noqa: E402  (the example airframe)

from manta import Craft, DensityField, GravityField, MagneticField, Sim, World  # noqa: E402
from manta.ir.frames import CraftFrame  # noqa: E402
from manta.ir.values import Scalar, Vec3  # noqa: E402
from manta.ir.wrench import Wrench  # noqa: E402
from manta.parts import IMU, Magnetometer, Mass, PositionSensor, Thruster  # noqa: E402
from manta.parts._declarations import Parameter  # noqa: E402
from manta.parts.base import Part  # noqa: E402

CD_AREA = 0.05  # m^2: drag coefficient times reference area (Cd 1, 0.05 m^2)
PARAMETERS = ("quad.body.mass", "quad.body.moi", "quad.airframe.cd_area")


class QuadraticDrag(Part):
    """Isotropic quadratic drag with a promotable coefficient: F = -1/2 rho CdA |v| v (part
    frame, v the air-relative velocity of the mount point)."""

    cd_area = Parameter(CD_AREA, manifold="R1", unit="m^2",
                        description="drag coefficient times reference area")

    def update(self, ctx: Any) -> Wrench:
        rho = Scalar.coerce(ctx.field(DensityField).at(ctx.part_position))
        v = ctx.to_craft(ctx.part_velocity).sx
        speed = ca.sqrt(ca.dot(v, v) + 1e-12)
        return Wrench(Vec3[CraftFrame](-0.5 * speed * v) * Scalar.coerce(self.cd_area) * rho)


def build(*, imu_bias: bool = False) -> World:
    """The example quadrotor with QuadraticDrag in place of its DragSurface."""
    world = World()
    world.add(GravityField(g=(0.0, 0.0, -quadmodel.G)))
    world.add(DensityField(rho=1.225))
    world.add(MagneticField(B=quadmodel.EARTH_FIELD_ENU))
    quad = world.add(Craft("quad"))
    quad.add(Mass("body", mass=quadmodel.MASS, moi=quadmodel.INERTIA))
    for name, x, y, spin in quadmodel.ROTORS:
        quad.add(Thruster(name, transform=(x, y, 0.0),
                          force_quadratic=(0.0, 0.0, quadmodel.MAX_THRUST),
                          torque_quadratic=(0.0, 0.0, -spin * quadmodel.KM * quadmodel.MAX_THRUST)))
    quad.add(QuadraticDrag("airframe"))
    b = 1.0 if imu_bias else 0.0
    quad.add(IMU("imu", gyro_noise_sigma=0.003, accel_noise_sigma=0.03,
                 gyro_bias_sigma=1e-4 * b, accel_bias_sigma=1e-3 * b))
    quad.add(Magnetometer("mag", B_noise_sigma=1e-7))
    quad.add(PositionSensor("gps", rate=10.0, position_noise_sigma=0.3))
    return world


def fly(world: World, *, seed: int, duration: float = 12.0, dt: float = 0.01,
        parameters: dict[str, Any] | None = None) -> Any:
    """A logged flight: LQR about hover tracking a set point that sweeps +-6 m in x and y and
    +-2 m in z, with a seeded throttle dither on every rotor. `parameters` flies a craft whose
    promotable parameters differ from the declared ones (e.g. {"quad.body.mass": 1.65})."""
    from manta.control import LQRController, lqr, trim
    names = [f"quad.{n}.throttle" for n, *_ in quadmodel.ROTORS]
    hover = trim(world, inputs=names)
    gain = lqr(world, hover.state, hover, dt=dt, R=10.0,
               Q={"quad.position": 1.0, "quad.velocity": 0.5, "quad.attitude": 20.0,
                  "quad.angular_velocity": 1.0})
    ctrl = LQRController(gain, limits=(0.05, 1.0))
    sim = Sim(world, dt, seed=seed, parameters=list(parameters or ()))
    sim.set_parameters(parameters or {})
    rng = np.random.default_rng(seed)
    dither = rng.normal(0.0, 0.04, size=(int(duration / dt) + 2, 4))
    phase = rng.uniform(0, 2 * math.pi, 3)

    def command(t: float, outputs: Any) -> dict:
        target = [6.0 * math.sin(0.9 * t + phase[0]), 6.0 * math.sin(0.7 * t + phase[1]),
                  2.0 * math.sin(1.1 * t + phase[2])]
        ctrl.set_target({"quad.position": target})
        u = ctrl(sim.state)
        k = int(round(t / dt))
        return {n: float(np.clip(u[n] + dither[k, i], 0.0, 1.0)) for i, n in enumerate(names)}

    return sim.run(duration, inputs=command)


def truth() -> dict[str, Any]:
    return {"quad.body.mass": quadmodel.MASS, "quad.body.moi": np.array(quadmodel.INERTIA),
            "quad.airframe.cd_area": CD_AREA}


def identify(records: Any, *, world: World | None = None, dt: float = 0.01,
             parameters: Any = PARAMETERS, progress: bool | None = None) -> Any:
    """Fit the parameters from the records, starting 20 % off the truth."""
    from manta.fit import Fit
    world = world or build()
    guess = {k: 1.2 * np.asarray(v) for k, v in truth().items() if k in parameters}
    fit = Fit(world, parameters=list(parameters), dt=dt, segment=1.0)
    return fit.run(records, guess=guess, progress=progress)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="folder for the plot")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    world = build()
    log = fly(world, seed=args.seed)
    result = identify(log, world=world, progress=True)
    print(result.summary())
    for k, v in truth().items():
        err = (np.atleast_1d(result.estimates[k]) - np.atleast_1d(v)) / np.atleast_1d(
            result.stderr[k])
        print(f"  truth {k} = {v}; error / stderr = {np.round(err, 2)}")
    out = Path(args.out)
    path = result.plot(out / "identify_quadrotor.png")
    print(f"plot {path}")


if __name__ == "__main__":
    main()
