"""The tree's frame resolution against libsdformat's own (tests/support/sdf_poses.cc): every
link, joint and frame pose, and every joint axis, of models that use each frame rule."""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from manta.sdf.poses import quat_matrix
from manta.sdf.tree import read_tree

from .conftest import inertial

TOOL = os.environ.get("MANTA_SDF_POSES") or shutil.which("sdf_poses")
pytestmark = pytest.mark.skipif(
    TOOL is None, reason="libsdformat's frame resolution is not here: set MANTA_SDF_POSES to "
    "the binary built by `apt-get install libsdformat-dev && g++ tests/support/sdf_poses.cc "
    "$(pkg-config --cflags --libs sdformat12) -o sdf_poses`")

I = inertial(1.0, 0.1, 0.1, 0.1)

CASES = {
    "relative_to": f"""<sdf version='1.9'><model name='m'><pose>5 0 0 0 0 0</pose>
      <link name='a'><pose>1 0 0 0.3 0 1.5707963267948966</pose>{I}</link>
      <link name='b'><pose relative_to='a'>1 0.5 0 0 0.2 0</pose>{I}</link>
      <frame name='f' attached_to='b'><pose>0 0 2 0.1 0.2 0.3</pose></frame>
      <frame name='g'><pose relative_to='f'>0.3 0 0 0 0 0</pose></frame>
      <link name='c'><pose relative_to='g'>0 0.1 0 0 0 0</pose>{I}</link>
      <joint name='j' type='revolute'><pose>0.1 0 0 0 0 0.4</pose><parent>a</parent>
        <child>b</child><axis><xyz>1 0 0</xyz></axis></joint>
      <joint name='k' type='prismatic'><pose relative_to='a'>0 0 0.2 0 0 0</pose>
        <parent>b</parent><child>c</child><axis><xyz expressed_in='f'>0 1 0</xyz></axis></joint>
    </model></sdf>""",
    "nested": f"""<sdf version='1.9'><model name='m'>
      <link name='base'>{I}</link>
      <model name='arm'><pose>0 0 1 0 0 1.5707963267948966</pose>
        <link name='tip'><pose>2 0 0 0.5 0 0</pose>{I}</link>
        <frame name='mark'><pose relative_to='tip'>0 0 0.3 0 0 0</pose></frame>
        <model name='hand'><pose relative_to='tip'>0.1 0 0 0 0.3 0</pose>
          <link name='finger'><pose>0 0.05 0 0 0 0</pose>{I}</link></model>
      </model>
      <joint name='j' type='revolute'><parent>base</parent><child>arm::tip</child>
        <axis><xyz>1 0 0</xyz></axis></joint>
    </model></sdf>""",
    "axis_16": f"""<sdf version='1.6'><model name='m'>
      <link name='a'>{I}</link>
      <link name='b'><pose>0 0 0 0 0 1.5707963267948966</pose>{I}</link>
      <link name='c'><pose>0 1 0 0.7 0 0</pose>{I}</link>
      <joint name='upmf' type='revolute'><parent>a</parent><child>b</child>
        <axis><xyz>1 0 0</xyz><use_parent_model_frame>1</use_parent_model_frame></axis></joint>
      <joint name='child' type='revolute'><parent>a</parent><child>c</child>
        <pose>0 0 0.1 0 0.2 0</pose><axis><xyz>0 1 0</xyz></axis></joint>
    </model></sdf>""",
}


def libsdformat(path: Path) -> dict[str, np.ndarray]:
    assert TOOL is not None
    out = subprocess.run([TOOL, str(path)], capture_output=True, text=True, timeout=60,
                         check=False)
    assert out.returncode == 0, out.stderr
    poses = {}
    for line in out.stdout.splitlines():
        kind, name, *v = line.split()
        poses[f"{kind} {name}"] = np.array([float(x) for x in v])
    return poses


def ours(path: Path) -> dict[str, tuple]:
    """Every pose in the model frame, as libsdformat's `Resolve(pose, "__model__")`."""
    t = read_tree(path)
    out: dict[str, tuple] = {}
    for name, link in t.links.items():
        out[f"link {name}"] = (link.pose, None)
    for name, joint in t.joints.items():
        out[f"joint {name}"] = (joint.pose, joint.axis)
    for name, pose in t.frames.items():
        out[f"frame {name}"] = (pose, None)
    return out


def compare(theirs: dict[str, np.ndarray], mine: dict[str, tuple]) -> None:
    for key, v in theirs.items():
        if key not in mine:
            continue
        pose, axis = mine[key]
        np.testing.assert_allclose(pose.p, v[:3], atol=1e-9, err_msg=key)
        np.testing.assert_allclose(pose.R, quat_matrix(*v[3:7]), atol=1e-9, err_msg=key)
        if axis is not None:
            np.testing.assert_allclose(axis, v[7:10], atol=1e-9, err_msg=key)


@pytest.mark.parametrize("case", sorted(CASES))
def test_frames_agree_with_libsdformat(case, write):
    p = write(f"{case}.sdf", CASES[case])
    theirs, mine = libsdformat(p), ours(p)
    assert set(mine) <= set(theirs), sorted(set(mine) - set(theirs))
    compare(theirs, mine)


def test_includes_agree_with_libsdformat(write, tmp_path, monkeypatch):
    write("models/puck/model.config", "<model><name>puck</name><sdf version='1.9'>model.sdf"
                                      "</sdf></model>")
    write("models/puck/model.sdf", f"""<sdf version='1.9'><model name='puck'>
      <pose>0 0 0.2 0 0 0.5</pose>
      <link name='link'><pose>0.1 0 0.5 0 0 0</pose>{I}</link>
      <frame name='top'><pose relative_to='link'>0 0 0.1 0 0 0</pose></frame>
    </model></sdf>""")
    p = write("inc.sdf", f"""<sdf version='1.9'><model name='m'>
      <link name='base_link'>{I}</link>
      <include><uri>model://puck</uri><name>gps0</name><pose>1 0 0 0 0 1.0</pose></include>
      <include merge='true'><uri>model://puck</uri><pose>0 2 0 0.2 0 0</pose></include>
      <include><uri>model://puck</uri><name>own_pose</name></include>
    </model></sdf>""")
    monkeypatch.setenv("SDF_PATH", str(tmp_path / "models"))         # libsdformat's
    monkeypatch.setenv("GAZEBO_MODEL_PATH", str(tmp_path / "models"))
    mine, theirs = ours(p), libsdformat(p)
    # without merge: names under the include's name; with merge: the model's own names and
    # its frame `_merged__<model>__model__`; an include without <pose> keeps the model's
    for key in ("link gps0::link", "frame gps0::top", "link link", "frame top",
                "frame _merged__puck__model__", "link own_pose::link"):
        assert key in theirs and key in mine, (key, sorted(theirs), sorted(mine))
    compare(theirs, mine)


@pytest.mark.parametrize("name", ["x500", "rc_cessna", "standard_vtol", "typhoon_h480"])
def test_zoo_models_agree_with_libsdformat(name, tmp_path, monkeypatch):
    """The real models (where the zoo is here): each one rendered, then both resolve it."""
    from .conftest import ZOO_HINT, zoo_models
    from manta.sdf.xml import read
    zoo = zoo_models()
    folders = [zoo / r / "models" for r in ("PX4-SITL_gazebo-classic", "PX4-gazebo-models")
               ] if zoo else []
    found = [f / name for f in folders if (f / name).is_dir()]
    if not found:
        pytest.skip(f"model {name} is not in the zoo: {ZOO_HINT}")
    path = os.pathsep.join(str(f) for f in folders)
    monkeypatch.setenv("SDF_PATH", path)
    monkeypatch.setenv("GAZEBO_MODEL_PATH", path)
    _, _, text = read(found[0])
    flat = tmp_path / f"{name}.sdf"
    flat.write_text(text)
    mine, theirs = ours(flat), libsdformat(flat)
    assert {k for k in mine if k.startswith("link")} == {k for k in theirs if
                                                         k.startswith("link")}
    compare(theirs, mine)
