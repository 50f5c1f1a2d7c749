"""The camera examples, shortened: the chase drone keeps the target in view and its box width
gives the range; the two-camera rig's EKF stays consistent with the truth."""
from __future__ import annotations

import numpy as np


def test_camera_example_chase_bbox_ranges_from_the_box(monkeypatch, tmp_path):
    import chase_bbox as ex
    monkeypatch.setattr(ex, "DURATION", 6.0)
    world = ex.build()
    traj = ex.run(world)
    cam = world.craft("chaser").part("cam")
    assert np.all(traj["chaser.cam.target_hull_vis"] == 1.0)
    rel = ex.box_range(traj, cam.fx) / ex.camera_range(traj, cam.transform) - 1
    assert np.median(np.abs(rel)) < 0.05
    ex.plot(traj, cam.fx, ex.camera_range(traj, cam.transform), tmp_path / "chase.png")
    assert (tmp_path / "chase.png").stat().st_size > 0


def test_camera_example_triangulation_is_consistent(monkeypatch):
    import camera_triangulation as ex
    monkeypatch.setattr(ex, "DURATION", 4.0)
    rec = ex.run(ex.build())
    err = rec["est"] - rec["truth"]
    inside = np.all(np.abs(err) < 3 * rec["sd"], axis=1)
    assert inside[len(inside) // 2:].mean() > 0.9  # errors are correlated over 2 s
    assert np.all(np.abs(err[-1]) < 3 * rec["sd"][-1])
    assert rec["sd"][-1, 0] < 0.2  # range known to decimetres from a 2 m prior
