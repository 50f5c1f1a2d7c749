"""The verdict as JUnit XML."""
from __future__ import annotations

import xml.etree.ElementTree as ET

from bridge.scenario.criteria import Check
from bridge.scenario.junit import write_junit


def test_one_testcase_per_criterion_and_the_failures_message(tmp_path):
    checks = [Check("max_tilt", True, 12.0, 30.0, "deg", "largest tilt 12.0 deg"),
              Check("landed_within", False, 4.2, 3.0, "m", "ended 4.20 m from the target")]
    path = write_junit(tmp_path / "a" / "s.junit.xml", suite="hexa", checks=checks,
                       wall_s=12.5, sim_s=100.0, output="[ 1.00 s] Armed")
    root = ET.parse(path).getroot()
    suite = root.find("testsuite")
    assert (root.get("tests"), root.get("failures")) == ("2", "1")
    assert suite.get("name") == "hexa" and suite.get("time") == "12.500"
    cases = suite.findall("testcase")
    assert [c.get("name") for c in cases] == ["max_tilt", "landed_within"]
    assert cases[0].find("failure") is None
    fail = cases[1].find("failure")
    assert fail.get("message") == "ended 4.20 m from the target"
    assert suite.find("system-out").text == "[ 1.00 s] Armed"
    prop = suite.find("properties/property")
    assert (prop.get("name"), prop.get("value")) == ("sim_time_s", "100.000")
