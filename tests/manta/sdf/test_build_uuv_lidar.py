"""The UUV plugin (PX4's hippocampus) and a one-beam lidar (the zoo's `lidar` model) from small
SDF files of the tests' own: their parts and parameters, and what is reported."""
from __future__ import annotations

import pytest

from manta.parts import Rangefinder, UUVHydrodynamics
from manta.sdf import import_sdf
from manta.sdf.build import GRAVITY

from .conftest import inertial

UUV = """<sdf version='1.6'><model name='sub'>
  <link name='base_link'>{inertial}</link>
  <plugin name='uuv_forces' filename='libgazebo_uuv_plugin.so'>
    <buoyancy><link_name>base_link</link_name><origin>0 0 0.01</origin>
      <compensation>1.1</compensation><height_scale_limit>0.05</height_scale_limit></buoyancy>
    {extra}
    <baseLinkName>base_link</baseLinkName>
    <addedMassLinear>1.11 2.8 2.8</addedMassLinear>
    <addedMassAngular>0.00451 0.0163 0.0163</addedMassAngular>
    <dampingLinear>5.39 17.36 17.36</dampingLinear>
    <dampingAngular>0.00114 0.007 0.007</dampingAngular>
  </plugin>
</model></sdf>"""


def test_the_uuv_plugin_becomes_one_hydrodynamics_part_at_the_base_links_centre(write):
    text = UUV.format(inertial=inertial(1.47, 0.002, 0.01, 0.01, pose="0.02 0 0 0 0 0"),
                      extra="")
    m = import_sdf(write("sub.sdf", text))
    (u,) = [p for p in m.craft.parts() if isinstance(p, UUVHydrodynamics)]
    assert u.transform == pytest.approx((0.02, 0.0, 0.0))        # the link's centre of mass
    assert u.added_mass_linear == (1.11, 2.8, 2.8)
    assert u.added_mass_angular == (0.00451, 0.0163, 0.0163)
    assert u.damping_linear == (5.39, 17.36, 17.36)
    assert u.damping_angular == (0.00114, 0.007, 0.007)
    # compensation x the link's mass x g, at its origin (link frame) from the mount point
    assert u.buoyancy == pytest.approx(1.1 * 1.47 * GRAVITY)
    assert u.cob == pytest.approx((-0.02, 0.0, 0.01)) and u.height_scale_limit == 0.05
    assert not [e for e in m.report.not_modelled if "uuv" in e.why.lower()]


def test_a_buoyancy_on_a_missing_link_or_without_one_is_reported(write):
    text = UUV.format(inertial=inertial(1.47, 0.002, 0.01, 0.01),
                      extra="<buoyancy><link_name>fin</link_name></buoyancy>"
                            "<buoyancy><compensation>1</compensation></buoyancy>")
    m = import_sdf(write("sub2.sdf", text))
    why = " ".join(e.why for e in m.report.not_modelled)
    assert "buoyancy on link 'fin'" in why and "without <link_name>" in why


def test_the_uuv_plugin_needs_its_base_link(write):
    from manta.sdf import SdfError
    text = UUV.format(inertial=inertial(1.0, 0.01, 0.01, 0.01), extra="").replace(
        "<baseLinkName>base_link</baseLinkName>", "")
    with pytest.raises(SdfError, match="baseLinkName"):
        import_sdf(write("sub3.sdf", text))


def lidar_text(samples: int = 1) -> str:
    return f"""<sdf version='1.6'><model name='p'>
      <link name='base_link'>{inertial(1.0, 0.01, 0.01, 0.01)}</link>
      <link name='lidar_link'><pose>0.1 0 -0.05 0 0 0</pose>{inertial(0.01, 1e-6, 1e-6, 1e-7)}
        <sensor name='laser' type='ray'><pose>0 0 0 0 1.57079632679 0</pose>
          <ray><scan><horizontal><samples>{samples}</samples></horizontal></scan>
            <range><min>0.06</min><max>35</max></range>
            <noise><type>gaussian</type><mean>0</mean><stddev>0.02</stddev></noise></ray>
          <plugin name='LaserPlugin' filename='libgazebo_lidar_plugin.so'>
            <min_distance>0.2</min_distance><max_distance>50</max_distance></plugin>
          <update_rate>20</update_rate></sensor></link>
      <joint name='lidar_joint' type='fixed'><parent>base_link</parent>
        <child>lidar_link</child></joint>
    </model></sdf>"""


def test_a_one_beam_lidar_becomes_a_rangefinder_along_its_x_axis(write):
    m = import_sdf(write("p.sdf", lidar_text()))
    (r,) = [p for p in m.craft.parts() if isinstance(p, Rangefinder)]
    assert r.axis == pytest.approx((0.0, 0.0, -1.0), abs=1e-9)   # pitched 90 deg: down
    assert r.transform == pytest.approx((0.1, 0.0, -0.05))
    assert (r.min_distance, r.max_distance, r.rate, r.distance_noise_sigma) == (
        0.06, 35.0, 20.0, 0.02)
    assert any("min_distance 0.2" in e.why for e in m.report.approximated)
    # noise off: the range noise too
    quiet = import_sdf(write("q.sdf", lidar_text()), noise=False)
    (r,) = [p for p in quiet.craft.parts() if isinstance(p, Rangefinder)]
    assert r.distance_noise_sigma == 0.0


def test_a_scanning_lidar_is_reported_not_modelled(write):
    m = import_sdf(write("s.sdf", lidar_text(samples=360)))
    assert not [p for p in m.craft.parts() if isinstance(p, Rangefinder)]
    assert any("scanning lidar" in e.why for e in m.report.not_modelled)
