"""The one MODEL.py loader (manta.model_file): its three errors, content keys, the contract."""
from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from manta.model_file import (BuildNotAWorld, ModelContractError, ModelFile, ModelFileError,
                              ModelFileRaised, ModelWithoutBuild, load_model, load_world)

WORLD = """\
from manta import Craft, GravityField, World
from manta.parts import Mass, Thruster


def build(mass=1.0):
    world = World()
    world.add(GravityField())
    box = world.add(Craft("box"))
    box.add(Mass("body", mass=mass, moi=(0.1, 0.1, 0.1)))
    box.add(Thruster("up", force=(0.0, 0.0, 20.0)))
    return world
"""


def _model(tmp_path: Path, text: str, name: str = "model.py") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_model_file_without_build_names_the_file_and_a_near_miss(tmp_path):
    p = _model(tmp_path, "x = 1\n\n\ndef build_world():\n    return None\n")
    with pytest.raises(ModelWithoutBuild, match=r"must define build\(\)") as e:
        load_world(p)
    assert str(p) in str(e.value) and "build_world() at line 4" in str(e.value)
    assert isinstance(e.value, AttributeError) and isinstance(e.value, ModelFileError)


def test_model_file_build_not_a_world_names_the_line_of_build(tmp_path):
    p = _model(tmp_path, "import math\n\n\ndef build():\n    return 42\n")
    with pytest.raises(BuildNotAWorld, match=rf"{p}:4: build\(\) must return a manta.World, "
                                             r"got int"):
        load_world(p)


def test_model_file_that_raises_names_the_line_that_raised(tmp_path):
    p = _model(tmp_path, "import math\n\nVALUE = 1 / 0\n")
    with pytest.raises(ModelFileRaised, match=rf"{p}:3: ZeroDivisionError") as e:
        load_world(p)
    assert isinstance(e.value.__cause__, ZeroDivisionError)
    p2 = _model(tmp_path, WORLD.replace("return world", "raise KeyError('no rotor')"), "b.py")
    with pytest.raises(ModelFileRaised, match=rf"{p2}:11: KeyError: 'no rotor' \(while calling"):
        load_world(p2)
    p3 = _model(tmp_path, "def build(:\n", "c.py")
    with pytest.raises(ModelFileRaised, match=rf"{p3}:1: SyntaxError"):
        load_world(p3)


def test_model_file_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_world(tmp_path / "nope.py")


def test_model_file_is_keyed_by_content_not_path(tmp_path):
    p = _model(tmp_path, WORLD)
    first = ModelFile(str(p))
    assert first.world().crafts[0].name == "box"
    p.write_text(WORLD.replace('Craft("box")', 'Craft("crate")'))
    second = ModelFile(str(p))
    assert first.key != second.key and first.path == second.path
    assert second.world().crafts[0].name == "crate"  # the edit is seen, not a cached module
    # a worker handed a digest its copy of the file does not have refuses it
    with pytest.raises(ModelFileError, match="changed since it was loaded"):
        ModelFile(first.path, "0" * 64).module()


def test_model_file_campaign_cache_sees_an_edited_model(tmp_path):
    """The worker's compiled-sim cache is keyed by the file's content: an edit takes effect."""
    p = _model(tmp_path, WORLD + "\ninputs = {'box.up.throttle': 1.0}\n"
               "metrics = {'z': lambda traj: traj['box.position'][:, -1, 2]}\n")
    kw = dict(runs=3, duration=0.5, dt=0.01, client="serial")
    before = load_model(p).campaign(**kw)["z"]
    p.write_text(p.read_text().replace("force=(0.0, 0.0, 20.0)", "force=(0.0, 0.0, 0.0)"))
    after = load_model(p).campaign(**kw)["z"]
    # 20 N on 1 kg: (20 - 9.81) / 2 * 0.25 m up in 0.5 s; without it, free fall
    np.testing.assert_allclose(before, (20.0 - 9.81) / 2 * 0.25, rtol=1e-6)
    np.testing.assert_allclose(after, -9.81 / 2 * 0.25, rtol=1e-6)


def test_model_contract_inputs_controller_metrics(tmp_path):
    p = _model(tmp_path, WORLD + "\ninputs = {'box.up.throttle': 0.5}\n")
    m = load_model(p)
    assert m.inputs == {"box.up.throttle": 0.5} and m.metrics is None
    traj = m.run(0.5, dt=0.01)
    assert traj["box.position"][-1, 2] == pytest.approx((10.0 - 9.81) / 2 * 0.25, rel=1e-6)
    # a controller that holds the box still: thrust = weight, from the state it is given
    p2 = _model(tmp_path, WORLD + "\ndef controller(t, outputs, state):\n"
                "    return {'box.up.throttle': 9.81 / 20.0 - state['box.velocity'][..., 2]}\n",
                "ctl.py")
    traj = load_model(p2).run(1.0, dt=0.01)
    assert np.max(np.abs(traj["box.position"][:, 2])) < 1e-9
    assert traj["box.up.throttle"][0] == pytest.approx(9.81 / 20.0)


@pytest.mark.parametrize("tail, match", [
    ("inputs = {'box.up.throttle': 1}\ndef controller(t, o, s):\n    return {}\n", "both"),
    ("inputs = [1, 2]\n", "must be a dict"),
    ("controller = 3\n", "must be a function"),
    ("metrics = {'a': 3}\n", "not functions"),
    ("dispersions = 5\n", "must be a dict"),
])
def test_model_contract_errors_name_the_file(tmp_path, tail, match):
    p = _model(tmp_path, WORLD + "\n" + tail)
    with pytest.raises(ModelContractError, match=match) as e:
        load_model(p)
    assert str(p) in str(e.value)
