"""A scenario's verdict as JUnit XML (one testsuite, one testcase per criterion), the format CI
systems (GitLab, Jenkins, GitHub's test reporters) read."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Sequence

from .criteria import Check


def write_junit(path: str | Path, *, suite: str, checks: Sequence[Check], wall_s: float,
                sim_s: float, output: str = "") -> Path:
    """Write `checks` to `path` (folders made); the path."""
    failures = sum(not c.passed for c in checks)
    root = ET.Element("testsuites", tests=str(len(checks)), failures=str(failures),
                      time=f"{wall_s:.3f}")
    ts = ET.SubElement(root, "testsuite", name=suite, tests=str(len(checks)),
                       failures=str(failures), errors="0", skipped="0", time=f"{wall_s:.3f}")
    props = ET.SubElement(ts, "properties")
    ET.SubElement(props, "property", name="sim_time_s", value=f"{sim_s:.3f}")
    for c in checks:
        case = ET.SubElement(ts, "testcase", classname=f"scenario.{suite}", name=c.name,
                             time="0")
        if not c.passed:
            fail = ET.SubElement(case, "failure", message=c.detail, type="ScenarioCriterion")
            fail.text = c.detail
        else:
            ET.SubElement(case, "system-out").text = c.detail
    if output:
        ET.SubElement(ts, "system-out").text = output
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    ET.ElementTree(root).write(p, encoding="utf-8", xml_declaration=True)
    return p
