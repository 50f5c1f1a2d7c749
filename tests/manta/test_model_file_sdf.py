"""An SDFormat vehicle is a model for `manta run` and `manta campaign` (manta.model_file's
SdfFile): its world is `load_sdf`, keyed by the content of every file it reads."""
from __future__ import annotations

import pickle

import numpy as np
import pytest

from manta.model_file import Model, ModelFileError, SdfFile, load_model
from manta.sdf import SdfError

from .sdf import conftest as kit


def test_an_sdf_is_a_model_that_runs_open_loop(tmp_path, monkeypatch):
    kit.model_folder(tmp_path)
    monkeypatch.setenv("GAZEBO_MODEL_PATH", str(tmp_path))
    for where in (tmp_path / "quad" / "model.sdf", tmp_path / "quad", "model://quad"):
        model = load_model(where)
        assert isinstance(model, Model) and isinstance(model.file, SdfFile)
        assert model.inputs is None and model.dispersions is None and model.metrics is None
    assert load_model(tmp_path / "quad").file.key == load_model("model://quad").file.key
    # motors off: it rests on its colliders, 2 cm above the ground plane under it at the start
    traj = model.run(0.5, dt=0.004)
    z = np.asarray(traj.states["quad.position"])[:, 2]
    assert abs(z[-1] - z[0]) < 0.03
    assert pickle.loads(pickle.dumps(model.file)) == model.file


def test_an_edited_sdf_is_refused_by_the_model_that_read_it(tmp_path):
    path = tmp_path / "quad.sdf"
    path.write_text(kit.quad_text(), encoding="utf-8")
    file = SdfFile(str(path))
    path.write_text(kit.quad_text().replace("0.015", "0.016"), encoding="utf-8")
    assert SdfFile(str(path)).key != file.key
    with pytest.raises(ModelFileError, match="changed since it was loaded"):
        file.world()


def test_a_broken_sdf_names_its_file_and_line(tmp_path):
    path = tmp_path / "bad.sdf"
    path.write_text("<sdf version='1.6'><model name='x'><link name='a'>\n</model></sdf>",
                    encoding="utf-8")
    with pytest.raises(SdfError, match=r"bad\.sdf:\d"):
        load_model(path)
