"""Rerun recordings of a run, a batch and a bounding-box camera, read back with Rerun's reader."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rerun", reason="pip install 'manta-sim[view]' (or pip install rerun-sdk)")

from rrd_read import read_rrd, rerun_process  # noqa: E402

from manta import Sim, load_model  # noqa: E402
from manta.cli import main  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
QUAD = ROOT / "examples" / "quadrotor.py"


def _one(rows: list) -> np.ndarray:
    """Rerun's rows of one instance each as an array (rows, ...)."""
    assert all(len(r) == 1 for r in rows)
    return np.array([r[0] for r in rows], float)


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    model = load_model(QUAD)
    sim = Sim(model.world(), 0.01, seed=2)
    traj = sim.run(3.0, inputs=model.drive(sim))
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    assert traj.to_rerun(path, world=sim.world) == path
    return traj, read_rrd(path)


def test_view_pose_and_path_in_the_world_frame(flight):
    traj, rrd = flight
    pose = rrd["/world/quad"]
    np.testing.assert_allclose(pose["sim"], traj.t, atol=1e-9)
    np.testing.assert_allclose(_one(pose["Transform3D:translation"]),
                               traj["quad.position"], rtol=1e-6, atol=1e-7)
    q = _one(pose["Transform3D:quaternion"])  # Rerun stores x, y, z, w
    np.testing.assert_allclose(q[:, [3, 0, 1, 2]], traj["quad.attitude"], atol=1e-7)
    path = np.array(rrd["/paths/quad"]["LineStrips3D:strips"][0][0])
    np.testing.assert_allclose(path, traj["quad.position"], rtol=1e-6, atol=1e-7)
    assert rrd["/world"]["ViewCoordinates:xyz"]  # ENU: right-handed, z up


def test_view_part_frames_and_thrust_vectors(flight):
    import quadrotor as q
    traj, rrd = flight
    for name, x, y, _ in q.ROTORS:
        frame = rrd[f"/world/quad/{name}"]
        np.testing.assert_allclose(frame["Transform3D:translation"][0][0], [x, y, 0.0],
                                   atol=1e-6)
        thrust = np.array(rrd[f"/world/quad/{name}/thrust"]["Arrows3D:vectors"])[:, 0]
        u = traj[f"quad.{name}.throttle"]
        np.testing.assert_allclose(thrust[:, 2], 0.02 * q.MAX_THRUST * u ** 2, rtol=1e-6)
    for part in ("body", "imu", "mag", "gps", "airframe"):
        assert "TransformAxes3D:axis_length" in rrd[f"/world/quad/{part}"]


def test_view_every_output_as_a_time_series(flight):
    traj, rrd = flight
    for name, values in traj.outputs.items():
        series = rrd[f"/timeseries/{name}"]
        np.testing.assert_allclose(series["sim"], traj.t, atol=1e-9)
        np.testing.assert_allclose(np.array(series["Scalars:scalars"]),
                                   np.asarray(values).reshape(len(traj.t), -1), rtol=1e-6)
    assert "/timeseries/quad.position" in rrd and "/timeseries/quad.m1.throttle" in rrd


def test_view_camera_frustum_and_boxes(tmp_path):
    import chase_bbox
    world = chase_bbox.build()
    sim = Sim(world, 0.02, seed=0)
    traj = sim.run(2.0)
    rrd = read_rrd(traj.to_rerun(tmp_path / "chase.rrd", world=world))
    cam = world.craft("chaser").part("cam")
    pin = rrd["/world/chaser/cam"]
    assert pin["Pinhole:resolution"][0][0] == [float(cam.width), float(cam.height)]
    K = np.array(pin["Pinhole:image_from_camera"][0][0]).reshape(3, 3, order="F")
    assert K[0, 0] == pytest.approx(float(cam.fx)) and K[0, 2] == pytest.approx(float(cam.cx))
    boxes = [k for k in rrd if k.startswith("/world/chaser/cam/")]
    assert boxes
    box = rrd[boxes[0]]
    target = boxes[0].rsplit("/", 1)[1]
    xmin = traj[f"chaser.cam.{target}_xmin"]
    vis = traj[f"chaser.cam.{target}_vis"] > 0.5
    assert vis.any()
    centers, half = _one(box["Boxes2D:centers"]), _one(box["Boxes2D:half_sizes"])
    xmax = traj[f"chaser.cam.{target}_xmax"]
    np.testing.assert_allclose(2 * half[vis, 0], (xmax - xmin)[vis], rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(centers[vis, 0], ((xmax + xmin) / 2)[vis], rtol=1e-5, atol=1e-4)
    assert np.all(half[~vis] == 0.0)


def test_view_batch_logs_each_copy(tmp_path):
    model = load_model(QUAD)
    sim = Sim(model.world(), 0.02, batch=3, seed=5)
    traj = sim.run(0.5, inputs={"quad.m1.throttle": 0.8})
    rrd = read_rrd(traj.to_rerun(tmp_path / "batch.rrd"))
    for i in range(3):
        np.testing.assert_allclose(_one(rrd[f"/world/run{i}/quad"]["Transform3D:translation"]),
                                   traj["quad.position"][i], rtol=1e-6, atol=1e-7)
    assert "/timeseries/quad.imu.accel" in rrd


def test_view_manta_run_rrd(tmp_path, capsys):
    path = tmp_path / "cli.rrd"
    assert main(["run", str(QUAD), "--duration", "0.5", "--no-plot", "--rrd", str(path)]) == 0
    assert f"rerun {path}" in capsys.readouterr().out
    rrd = read_rrd(path)
    z = _one(rrd["/world/quad"]["Transform3D:translation"])[:, 2]
    assert len(z) == 126 and np.all(np.isfinite(z))


def test_view_live_to_a_running_viewer(tmp_path):
    """connect=URL streams to a running Rerun (here `rerun --save`, which writes what it
    receives): the same entities arrive."""
    import os
    import socket
    import subprocess
    import time
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    saved = tmp_path / "received.rrd"
    env = {**os.environ, "XDG_CONFIG_HOME": str(tmp_path / "config")}
    with rerun_process(["--bind", "127.0.0.1", "--port", str(port), "--save", str(saved)],
                       env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL):
        for _ in range(100):  # until it listens
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.2)
        model = load_model(QUAD)
        sim = Sim(model.world(), 0.05, seed=1)
        traj = sim.run(1.0, inputs=model.drive(sim))
        assert traj.to_rerun(connect=f"rerun+http://127.0.0.1:{port}/proxy") is None
        for _ in range(100):
            if saved.exists() and "/world/quad" in read_rrd(saved) and len(
                    read_rrd(saved)["/world/quad"]["sim"]) == len(traj.t):
                break
            time.sleep(0.2)
        rrd = read_rrd(saved)
        np.testing.assert_allclose(_one(rrd["/world/quad"]["Transform3D:translation"]),
                                   traj["quad.position"], rtol=1e-6, atol=1e-7)
