"""The stock-part examples build, run and write their plots; their physics claims hold."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from manta import Sim, World

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
NAMES = ["underwater_vehicle", "two_body_orbit", "bouncing_ball", "glider"]


def load(name: str):
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name", NAMES)
def test_example_builds_a_world_that_compiles(name):
    world = load(name).build()
    assert isinstance(world, World)
    assert world.compile(0.01).state.size > 0


@pytest.mark.parametrize("name, args", [
    ("underwater_vehicle", ["--duration", "8"]), ("two_body_orbit", ["--orbits", "1"]),
    ("bouncing_ball", []), ("glider", ["--duration", "10"])])
def test_example_main_writes_its_plot(name, args, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", [name, "--out", str(tmp_path), *args])
    load(name).main()
    assert (tmp_path / f"{name}.png").stat().st_size > 10_000
    assert "plot" in capsys.readouterr().out


def test_two_body_orbit_closes_after_one_period():
    mod = load("two_body_orbit")
    traj = Sim(mod.build(), mod.PERIOD / mod.STEPS_PER_ORBIT).run(mod.PERIOD)
    assert max(mod.closure(traj).values()) < 1e-4
    bary = (mod.GM_EARTH * traj["earth.position"] + mod.GM_MOON * traj["moon.position"]) / mod.MU
    assert np.max(np.abs(bary)) < 1e-3            # metres, over 384,000 km


def test_bouncing_ball_rests_at_the_closed_form_height():
    mod = load("bouncing_ball")
    traj = Sim(mod.build(), 0.002).run(8.0)
    assert traj["ball.position"][-1, 2] == pytest.approx(mod.rest_height(), abs=1e-6)
    assert np.linalg.norm(traj["ball.velocity"][-1]) < 1e-3
    assert traj["ball.position"][:, 2].min() > 0.0          # never through the ground


def test_underwater_vehicle_holds_its_depth():
    mod = load("underwater_vehicle")
    traj = mod.mission(Sim(mod.build(noise=False), 0.01), 40.0)
    assert -traj["auv.position"][-1, 2] == pytest.approx(mod.TARGET_DEPTH, abs=0.05)
    assert np.all(np.isfinite(traj["auv.dvl.velocity"]))
