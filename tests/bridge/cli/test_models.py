"""The model `manta sitl` flies: an SDF vehicle by file, model folder or model:// URI, flown by
its own channel list unless --map gives another (bridge/cli/models.py)."""
from __future__ import annotations

import argparse
import tomllib

import pytest

from bridge.cli.models import check_model, model_exists, use_sdf_actuator_map
from manta.sdf import SdfUriError

from ...manta.sdf import conftest as kit


def _args(model: str, **kw) -> argparse.Namespace:
    return argparse.Namespace(model=model, map=None, dt_us=None, no_noise=False, **kw)


@pytest.fixture
def zoo(tmp_path, monkeypatch):
    kit.model_folder(tmp_path)
    monkeypatch.setenv("GAZEBO_MODEL_PATH", str(tmp_path))
    return tmp_path


def test_sdf_files_folders_and_uris_are_models(zoo):
    for m in (str(zoo / "quad" / "model.sdf"), str(zoo / "quad"), "model://quad"):
        check_model(m)
        assert model_exists(m)
    with pytest.raises(FileNotFoundError, match="no such model file or folder.*model://name"):
        check_model(str(zoo / "nothing.py"))
    with pytest.raises(FileNotFoundError, match="a folder without model.config"):
        check_model(str(zoo))


def test_an_sdf_flies_by_its_own_actuator_map_unless_a_map_is_given(zoo, capsys):
    args = _args("model://quad")
    use_sdf_actuator_map(args)
    with open(args.map, "rb") as f:
        table = tomllib.load(f)
    assert table["craft"] == "quad"
    # the mavlink interface's channels: speed = 1000 u + 100 rad/s, throttle = speed / 1100
    assert table["actuators"]["2"] == {"input": "quad.rotor_2.throttle", "min": 0.0, "max": 1.0,
                                       "scale": pytest.approx(kit.SCALE / kit.W_MAX),
                                       "offset": pytest.approx(kit.ZERO_ARMED / kit.W_MAX)}
    assert "flies by its own actuator map (4 channels" in capsys.readouterr().err
    given = _args("model://quad")
    given.map = "mine.toml"
    use_sdf_actuator_map(given)
    assert given.map == "mine.toml"
    py = _args("examples/px4_quadrotor.py")
    use_sdf_actuator_map(py)
    assert py.map is None


def test_an_unknown_uri_names_the_paths_searched(zoo):
    with pytest.raises(SdfUriError, match=f"model://nosuch.*{zoo}"):
        use_sdf_actuator_map(_args("model://nosuch"))
