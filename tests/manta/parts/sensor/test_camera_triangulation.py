"""Two CentroidCameras on a fixed rig triangulate a static drone through the EKF: the estimate
converges to the truth within 3 sigma, and the error shrinks as the baseline grows."""
from __future__ import annotations

import numpy as np
import pytest

from camera_probe import MOI
from manta import Craft, Sim, World
from manta.estimation import EKF
from manta.parts import CentroidCamera, Mass, OpticalSource

TRUTH = np.array([25.0, 1.5, 2.0])
SIGMA = 1.0  # px
DT = 0.05
STEPS = 120
KNOWN = ("rig.position", "rig.velocity", "rig.attitude", "rig.angular_velocity",
         "drone.velocity", "drone.attitude", "drone.angular_velocity")

#: The first guess, 2.2 m off, with a 2 m prior sigma; the rig and the drone's motion are known.
#: (A guess several metres off at 25 m range makes the first bearing updates overshoot, the
#: usual EKF linearisation failure, not a camera one.)
GUESS_ERROR = np.array([-2.0, 0.8, -0.6])
P0 = {**{k: 0.0 for k in KNOWN}, "drone.position": 4.0}


def rig_world(baseline: float) -> World:
    w = World()
    rig = w.add(Craft("rig"))
    rig.add(Mass("m", mass=5.0, moi=MOI))
    for k, y in enumerate((baseline / 2, -baseline / 2)):
        rig.add(CentroidCamera(f"c{k}", width=1280, height=720, hfov_deg=50.0,
                               pixel_sigma=SIGMA, transform=(0.0, y, 0.0)))
    drone = w.add(Craft("drone", position=tuple(TRUTH)))
    drone.add(Mass("m", mass=1.0, moi=MOI))
    drone.add(OpticalSource("body", semi_axes=(0.3, 0.3, 0.1)))
    return w


def triangulate(baseline: float, seeds) -> list[tuple[np.ndarray, np.ndarray]]:
    """(error, position covariance) of the EKF after STEPS ticks, per seed."""
    w = rig_world(baseline)
    names = [f"rig.c{k}.drone_body_{c}" for k in (0, 1) for c in ("u", "v")]
    ekf = EKF(w, DT, backend="vm", P0=P0)
    pos = ekf.layout["drone.position"].index
    out = []
    for seed in seeds:
        sim = Sim(w, DT, seed=seed)
        ekf.reset({"drone.position": TRUTH + GUESS_ERROR}, P0=P0)
        for _ in range(STEPS):
            y = sim.step()
            ekf.step(None, {n: y[n] for n in names})
        P = ekf.covariance[pos, pos]
        out.append((ekf.error(sim.state)[pos], P))
    return out


def test_camera_triangulation_converges_within_3_sigma():
    for err, P in triangulate(2.0, seeds=(1, 2, 3)):
        sd = np.sqrt(np.diag(P))
        assert np.all(np.abs(err) < 3 * sd), f"error {err} vs 3 sigma {3 * sd}"
        assert float(err @ np.linalg.solve(P, err)) < 14.2  # chi-square(3), p = 0.997
        assert sd[0] < 0.1  # range resolved to well under the 2 m prior sigma


def test_camera_triangulation_error_shrinks_with_baseline():
    seeds = range(4)
    rms, sd_range = [], []
    for b in (0.5, 2.0, 8.0):
        runs = triangulate(b, seeds)
        rms.append(float(np.sqrt(np.mean([np.sum(e ** 2) for e, _ in runs]))))
        sd_range.append(float(np.sqrt(runs[0][1][0, 0])))
    assert sd_range[0] > sd_range[1] > sd_range[2], sd_range
    assert rms[0] > rms[1] > rms[2], rms
    # Range sigma of a stereo pair ~ z^2 sigma_px / (f b): four times the baseline, ~1/4.
    assert sd_range[0] / sd_range[1] == pytest.approx(4.0, rel=0.25)
