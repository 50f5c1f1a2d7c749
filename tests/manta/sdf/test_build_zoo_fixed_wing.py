"""The zoo's fixed wings (PX4-SITL_gazebo-classic's plane and plane_lidar), wherever the zoo has
been fetched (MANTA_SDF_ZOO, or GAZEBO_MODEL_PATH): the imported plane against
examples/px4_plane.py on the motor-off glide, and plane_lidar's lidar as a Rangefinder.

The glide ratios differ by 27 % (6.29 against 4.94), and the imported plane is the right one for
PX4's gazebo-classic_plane: it is the LiftDrag plugin's own formulas on the SDF's own numbers,
the plane PX4's airframe 1030 was tuned on in Gazebo. That plugin's drag coefficient is
cda |alpha| (linear, zero at zero angle of attack: no profile drag), so the wing alone has
L/D = cla / cda = 7.41 at any angle below the stall, and the tail (0.01 m^2 at a0 = -0.2 rad,
lifting down at cl -1.2) brings the plane to 6.3; the SDF has no fuselage drag. The example
models the same wing as Naca00xx panels with a profile drag CD_0 and an induced term, and adds
a fuselage's quadratic drag: a more physical polar, but not Gazebo's plane, and 22 % more drag.
"""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

from manta import Sim
from manta.parts import LiftDrag, Rangefinder
from manta.sdf import import_sdf

from .conftest import ZOO_HINT, zoo_models

ZOO = zoo_models()
pytestmark = pytest.mark.skipif(ZOO is None, reason=f"the SDF zoo is not here: {ZOO_HINT}")
DT = 0.004


@pytest.fixture(autouse=True)
def _zoo_path(monkeypatch):
    assert ZOO is not None
    models = ZOO / "PX4-SITL_gazebo-classic" / "models"
    if not (models / "plane").is_dir():
        pytest.skip(f"model://plane is not in the zoo: {ZOO_HINT}")
    extra = os.environ.get("GAZEBO_MODEL_PATH", "")
    monkeypatch.setenv("GAZEBO_MODEL_PATH", os.pathsep.join([str(models)] + ([extra] if extra
                                                                               else [])))


def flight_path(traj, craft: str, late: np.ndarray) -> tuple[float, float, float]:
    """(glide ratio, speed, body angle of attack rad) averaged over the `late` samples."""
    from manta.ir import quat_to_matrix
    v = traj[f"{craft}.velocity"][late]
    alpha = [math.atan2(w[2], -w[0]) for w in (
        quat_to_matrix(q).T @ (-vi) for q, vi in zip(traj[f"{craft}.attitude"][late], v))]
    return (float(np.hypot(v[:, 0], v[:, 1]).mean() / -v[:, 2].mean()),
            float(np.linalg.norm(v, axis=1).mean()), float(np.mean(alpha)))


def plugin_glide_ratio(craft, alpha: float) -> float:
    """sum(S cl) / sum(S cd) of the craft's LiftDrag panels at body angle of attack `alpha`,
    wings level, surfaces centred: liftdrag_plugin.cpp's cl = cla (a0 + alpha),
    cd = |cda (a0 + alpha)| below the stall (a vertical panel sees alpha = a0)."""
    lift = drag = 0.0
    for p in craft.parts():
        if not isinstance(p, LiftDrag):
            continue
        horizontal = abs(float(np.asarray(p.upward)[2])) > 0.9
        a = p.a0 + (alpha if horizontal else 0.0)
        assert abs(a) < p.alpha_stall, f"{p.name} stalled"
        lift += p.area * p.cla * a * (1.0 if horizontal else 0.0)
        drag += p.area * abs(p.cda * a)
    return lift / drag


@pytest.mark.slow
def test_imported_plane_glides_at_the_liftdrag_plugins_closed_form_not_the_examples():
    import px4_plane as P
    m = import_sdf("model://plane", dt=DT, noise=False)
    sim = Sim(m.world, dt=DT)
    sim.reset({"plane.position": (0.0, 0.0, 150.0), "plane.velocity": (15.0, 0.0, 0.0)})
    traj = sim.run(45.0)
    late = traj.t > 35.0                         # the phugoid has died out
    ratio, speed, alpha = flight_path(traj, "plane", late)
    # 6.29 against the closed form's 6.35 at zero deflection (1.05 %, measured 09:33 UTC): the
    # rest is not accounted for (a suspect, not checked: the servos hold their 5 g surfaces
    # against gravity on 2 N m/rad loops, a 1e-3 rad sag whose control term the closed form
    # leaves out)
    assert ratio == pytest.approx(plugin_glide_ratio(m.craft, alpha), rel=0.015)
    assert ratio == pytest.approx(6.29, abs=0.05) and speed == pytest.approx(13.45, abs=0.2)
    wing = m.craft.part("left_wing")
    assert wing.cla / wing.cda == pytest.approx(7.41, abs=0.01)   # the wing's L/D, any alpha
    # the example, the same launch: 22 % more drag (profile drag, fuselage), 4.94
    ex = Sim(P.build(noise=False), dt=DT)
    ex.reset(P.launch(height=150.0, speed=15.0))
    tr = ex.run(45.0)
    ex_ratio, _, _ = flight_path(tr, "plane", tr.t > 35.0)
    assert ex_ratio == pytest.approx(4.94, abs=0.05)
    assert ratio / ex_ratio == pytest.approx(1.27, abs=0.02)


def test_plane_lidar_carries_the_lidar_as_a_downward_rangefinder():
    """plane_lidar = plane + model://lidar (a one-beam ray sensor along its x, pitched 90 deg
    down, 15 cm up): a Rangefinder pointing down, with the ray's span, noise and rate, which
    the SITL bridge sends as DISTANCE_SENSOR (airframe 1030's FW_LND_USETER 1 needs it)."""
    m = import_sdf("model://plane_lidar", dt=DT)
    (lidar,) = [p for p in m.craft.parts() if isinstance(p, Rangefinder)]
    assert lidar.axis == pytest.approx((0.0, 0.0, -1.0), abs=1e-8)   # 1.57079633 rad
    assert (lidar.min_distance, lidar.max_distance, lidar.rate) == (0.06, 35.0, 20.0)
    assert lidar.distance_noise_sigma == 0.02
    # 15 cm above the model origin, the plane's base link 0.246 m above that (plane.sdf)
    base = m.tree.links["plane::base_link"].pose.p
    assert lidar.transform == pytest.approx((0.0, 0.0, 0.15 - base[2]), abs=1e-6)
