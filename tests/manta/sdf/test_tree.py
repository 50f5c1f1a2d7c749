"""The model tree: frame semantics against closed forms, nested models, includes (with and
without merge), joints, collisions, and every bad input at once with its file:line."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta.sdf import SdfError, SdfUriError
from manta.sdf.tree import read_tree

from .conftest import inertial

HALF_PI = math.pi / 2


def model(body: str, version: str = "1.9") -> str:
    return f"<sdf version='{version}'><model name='m'>{body}</model></sdf>"


def test_link_poses_relative_to_model_link_and_frame(write):
    t = read_tree(write("f.sdf", model(f"""
        <pose>5 0 0 0 0 0</pose>
        <link name='a'><pose>1 0 0 0 0 {HALF_PI}</pose>{inertial(1, 1, 1, 1)}</link>
        <link name='b'><pose relative_to='a'>1 0 0 0 0 0</pose>{inertial(1, 1, 1, 1)}</link>
        <frame name='f' attached_to='b'><pose>0 0 2 0 0 0</pose></frame>
        <link name='c'><pose relative_to='f'>0 0 0 0 0 0</pose>{inertial(1, 1, 1, 1)}</link>
        <joint name='j' type='fixed'><parent>a</parent><child>b</child></joint>
        <joint name='k' type='fixed'><parent>b</parent><child>c</child></joint>""")))
    # a at (1,0,0) turned 90 deg: b is 1 m along a's x = the model's y
    assert t.links["b"].pose.p == pytest.approx([1, 1, 0])
    assert t.links["c"].pose.p == pytest.approx([1, 1, 2])      # f: attached to b, 2 m up
    assert t.frames["f"].p == pytest.approx([1, 1, 2])
    assert t.pose.p == pytest.approx([5, 0, 0])                 # the model in its world
    # a joint's frame defaults to its child link's
    assert t.joints["j"].pose.p == pytest.approx([1, 1, 0])


def test_nested_model_names_and_poses(write):
    t = read_tree(write("n.sdf", model(f"""
        <link name='base'>{inertial(1, 1, 1, 1)}</link>
        <model name='arm'><pose>0 0 1 0 0 {HALF_PI}</pose>
          <link name='tip'><pose>2 0 0 0 0 0</pose>{inertial(1, 1, 1, 1)}</link>
        </model>
        <joint name='j' type='revolute'><parent>base</parent><child>arm::tip</child>
          <axis><xyz>1 0 0</xyz></axis></joint>""")))
    tip = t.links["arm::tip"]
    assert tip.pose.p == pytest.approx([0, 2, 1])
    # 1.7+: the axis is in the joint frame (the child's, turned 90 deg): x -> model y
    assert t.joints["j"].axis == pytest.approx([0, 1, 0], abs=1e-12)


def test_include_without_and_with_merge(write, monkeypatch, tmp_path):
    write("models/puck/model.sdf", model(f"""
        <link name='link'><pose>0 0 0.5 0 0 0</pose>{inertial(0.1, 1e-4, 1e-4, 1e-4)}</link>
        <frame name='top'><pose relative_to='link'>0 0 0.1 0 0 0</pose></frame>"""))
    monkeypatch.setenv("GAZEBO_MODEL_PATH", str(tmp_path / "models"))
    t = read_tree(write("i.sdf", model(f"""
        <link name='base_link'>{inertial(1, 1, 1, 1)}</link>
        <include><uri>model://puck</uri><name>gps0</name><pose>1 0 0 0 0 0</pose></include>
        <include merge='true'><uri>model://puck</uri><pose>0 2 0 0 0 0</pose></include>
        <joint name='gps0_joint' type='fixed'><parent>base_link</parent><child>gps0::link</child>
        </joint>
        <joint name='merged_joint' type='fixed'><parent>base_link</parent><child>link</child>
        </joint>""")))
    assert t.links["gps0::link"].pose.p == pytest.approx([1, 0, 0.5])
    assert t.links["link"].pose.p == pytest.approx([0, 2, 0.5])       # merged: no prefix
    assert t.frames["top"].p == pytest.approx([0, 2, 0.6])
    assert t.frames["_merged__m__model__"].p == pytest.approx([0, 2, 0])
    assert len(t.files) == 3


def test_axis_frames_of_old_versions(write):
    body = f"""
        <link name='a'>{inertial(1, 1, 1, 1)}</link>
        <link name='b'><pose>0 0 0 0 0 {HALF_PI}</pose>{inertial(1, 1, 1, 1)}</link>
        <joint name='j' type='revolute'><parent>a</parent><child>b</child>
          <axis><xyz>1 0 0</xyz><use_parent_model_frame>{{upmf}}</use_parent_model_frame>
          <limit><lower>-0.5</lower><upper>0.25</upper></limit>
          <dynamics><damping>0.3</damping><friction>0.1</friction>
          <spring_stiffness>2</spring_stiffness><spring_reference>0.1</spring_reference>
          </dynamics></axis></joint>"""
    j = read_tree(write("a16.sdf", model(body.format(upmf=1), "1.6"))).joints["j"]
    assert j.axis == pytest.approx([1, 0, 0])              # the parent model's frame
    j = read_tree(write("b16.sdf", model(body.format(upmf=0), "1.6"))).joints["j"]
    assert j.axis == pytest.approx([0, 1, 0], abs=1e-12)   # the joint (child) frame
    j = read_tree(write("c14.sdf", model(body.format(upmf=0), "1.4"))).joints["j"]
    assert j.axis == pytest.approx([1, 0, 0])              # 1.4: always the model frame
    assert (j.lower, j.upper, j.damping, j.friction, j.spring_stiffness,
            j.spring_reference) == (-0.5, 0.25, 0.3, 0.1, 2.0, 0.1)


def test_axis_expressed_in_a_frame(write):
    t = read_tree(write("e.sdf", model(f"""
        <frame name='tilted'><pose>0 0 0 0 0 {HALF_PI}</pose></frame>
        <link name='a'>{inertial(1, 1, 1, 1)}</link><link name='b'>{inertial(1, 1, 1, 1)}</link>
        <joint name='j' type='prismatic'><parent>a</parent><child>b</child>
          <axis><xyz expressed_in='tilted'>1 0 0</xyz></axis></joint>""")))
    assert t.joints["j"].axis == pytest.approx([0, 1, 0], abs=1e-12)


def test_inertial_in_the_model_frame_and_collisions(write):
    t = read_tree(write("c.sdf", model(f"""
        <link name='a'><pose>0 0 1 0 0 {HALF_PI}</pose>
          {inertial(2, 1, 2, 3, pose='0.5 0 0 0 0 0')}
          <collision name='c'><pose>0 0 -0.1 0 0 0</pose><geometry><cylinder><radius>0.2</radius>
            <length>0.1</length></cylinder></geometry></collision>
        </link>""")))
    link = t.links["a"]
    assert link.inertial.com == pytest.approx([0, 0.5, 1])
    # turned 90 deg about z: the link's x inertia is the model's y
    assert np.diag(link.inertial.inertia) == pytest.approx([2, 1, 3])
    c = link.collisions[0]
    assert (c.shape, c.size) == ("cylinder", (0.2, 0.1)) and c.pose.p == pytest.approx([0, 0, .9])


def test_every_problem_at_once_with_file_and_line(write):
    p = write("bad.sdf", model(f"""
        <link name='a'>{inertial(0, 1, 1, 1)}</link>
        <link name='b'>{inertial(-1, 1, 1, 1)}</link>
        <link name='c'>{inertial(1, 1, 1, -1)}</link>
        <link name='d'>{inertial(1, 1, 1, 5)}</link>
        <joint name='j' type='fixed'><parent>a</parent><child>ghost</child></joint>
        """.replace("><", ">\n<")))
    with pytest.raises(SdfError) as e:
        read_tree(p)
    msgs = [str(x) for x in e.value.problems]
    assert len(msgs) == 5, msgs
    text = "\n".join(msgs)
    assert "mass must be > 0 kg, got 0.0" in text and "got -1.0" in text
    assert "not positive definite" in text and "triangle inequality" in text
    assert "its child 'ghost' is not a link" in text
    assert all(m.startswith(f"{p}:") for m in msgs)
    # the lines are those of the elements
    ghost = next(x for x in e.value.problems if "ghost" in x.message)
    assert ghost.element == "child" and p.read_text().splitlines()[
        int(ghost.where.rsplit(":", 1)[1]) - 1].strip().startswith("<child>ghost")


def test_frame_cycle_and_unknown_include(write, monkeypatch, tmp_path):
    monkeypatch.setenv("GAZEBO_MODEL_PATH", str(tmp_path))
    with pytest.raises(SdfError, match="form a cycle"):
        read_tree(write("cyc.sdf", model("""
            <frame name='x' attached_to='y'/><frame name='y' attached_to='x'/>""")))
    with pytest.raises(SdfError) as e:
        read_tree(write("inc.sdf", model("<include><uri>model://missing</uri></include>")))
    assert isinstance(e.value, SdfError) and "model://missing" in str(e.value)
    assert any(isinstance(e.value, cls) for cls in (SdfError, SdfUriError))


def test_a_world_file_names_its_models(write):
    with pytest.raises(SdfError, match=r"a world holding \['iris'\]: pass the vehicle"):
        read_tree(write("w.world", "<sdf version='1.6'><world name='w'><model name='iris'/>"
                                   "</world></sdf>"))
