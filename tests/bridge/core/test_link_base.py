"""LinkBase's counted warnings (bridge/core/link_base.py): at the 1st, 2nd, 4th, 8th... time,
whatever each event adds to the count."""
from __future__ import annotations

from bridge.core.link_base import LinkBase
from bridge.core.report import Collect


def counted(steps) -> list[str]:
    link = LinkBase()
    link.name, link.stats, link.report = "link", {"clamped": 0}, Collect()
    for added in steps:
        link.stats["clamped"] += added
        link._warn("clamped", "clamped", added)
    return link.report.of("warning")


def test_one_at_a_time_warns_at_powers_of_two():
    lines = counted([1] * 100)
    assert lines == [f"link: clamped (x{n} so far)" for n in (1, 2, 4, 8, 16, 32, 64)]


def test_an_event_adding_several_warns_when_it_passes_a_power_of_two():
    assert counted([3]) == ["link: clamped (x3 so far)"]           # was silent: 3 is no power
    assert counted([3, 3, 3]) == ["link: clamped (x3 so far)", "link: clamped (x6 so far)",
                                  "link: clamped (x9 so far)"]
    assert len(counted([3] * 1000)) == 11       # 3, 6, 9, 18, ... 3000: bit lengths 2..12
