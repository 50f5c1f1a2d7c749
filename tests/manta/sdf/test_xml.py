"""Files, templates, model folders and URIs, with file:line in every error."""
from __future__ import annotations

import pytest

from manta.sdf import SdfSyntaxError, SdfUriError
from manta.sdf.xml import read, resolve_uri


def test_nodes_remember_file_and_line(write):
    p = write("m.sdf", """
        <sdf version='1.9'>
          <model name='m'>
            <link name='a'/>
          </model>
        </sdf>""")
    root, path, _ = read(p)
    link = root.find("model").find("link")
    assert (link.file, link.line) == (str(p), 3)
    assert link.where == f"{p}:3"


def test_malformed_xml_names_file_and_line(write):
    p = write("bad.sdf", """
        <sdf version='1.9'>
          <model name='m'>
            <link name='a'>
          </model>
        </sdf>""")
    with pytest.raises(SdfSyntaxError) as e:
        read(p)
    assert f"{p}:4" in str(e.value) and "malformed XML" in str(e.value)


def test_template_renders_with_px4_generator_defaults(write):
    p = write("t.sdf.jinja", """
        {%- set m = 0.25 -%}
        <sdf version='1.6'>
          <model name='t'>
            <link name='a'><inertial><mass>{{ m * 4 }}</mass></inertial></link>
            <plugin name='x' filename='y'><port>{{ mavlink_tcp_port }}</port>
              <pi>{{ np.pi / 2 }}</pi></plugin>
          </model>
        </sdf>""")
    root, _, _ = read(p)
    model = root.find("model")
    assert float(model.find("link").find("inertial").get("mass")) == 1.0
    assert model.find("plugin").get("port") == "4560"        # jinja_gen.py's default
    assert float(model.find("plugin").get("pi")) == pytest.approx(1.5707963)
    assert "(rendered)" in model.file


def test_model_folder_takes_the_newest_sdf_its_config_names(write):
    write("m/model.config", """
        <model><name>m</name><sdf version='1.5'>old.sdf</sdf><sdf version='1.10'>new.sdf</sdf>
        </model>""")
    write("m/old.sdf", "<sdf version='1.5'><model name='old'/></sdf>")
    write("m/new.sdf.jinja", "<sdf version='1.10'><model name='new'/></sdf>")
    root, path, _ = read(write("m/other.txt", "").parent)
    assert path.name == "new.sdf.jinja" and root.find("model").attrib["name"] == "new"


def test_model_uri_is_found_on_each_search_variable(write, monkeypatch, tmp_path):
    write("models/gps/model.sdf", "<sdf version='1.9'><model name='gps'/></sdf>")
    for var in ("GZ_SIM_RESOURCE_PATH", "GAZEBO_MODEL_PATH", "SDF_PATH"):
        for other in ("GZ_SIM_RESOURCE_PATH", "IGN_GAZEBO_RESOURCE_PATH", "GAZEBO_MODEL_PATH",
                      "SDF_PATH"):
            monkeypatch.delenv(other, raising=False)
        monkeypatch.setenv(var, str(tmp_path / "models"))
        root, _, _ = read(resolve_uri("model://gps", base=tmp_path, node=root_node()))
        assert root.find("model").attrib["name"] == "gps"
    # a search path may also name the folder ABOVE models/
    monkeypatch.setenv("SDF_PATH", str(tmp_path))
    assert resolve_uri("model://gps", base=tmp_path, node=root_node()).name == "gps"


def test_unknown_uri_lists_the_paths_searched(monkeypatch, tmp_path):
    monkeypatch.setenv("GAZEBO_MODEL_PATH", str(tmp_path / "zoo"))
    for var in ("GZ_SIM_RESOURCE_PATH", "IGN_GAZEBO_RESOURCE_PATH", "SDF_PATH"):
        monkeypatch.delenv(var, raising=False)
    with pytest.raises(SdfUriError) as e:
        resolve_uri("model://nowhere", base=tmp_path, node=root_node())
    msg = str(e.value)
    assert "model://nowhere" in msg and str(tmp_path / "zoo" / "nowhere") in msg
    assert "GAZEBO_MODEL_PATH" in msg and "here.sdf:7" in msg


def root_node():
    from manta.sdf.xml import Node
    return Node("uri", {}, "here.sdf", 7)
