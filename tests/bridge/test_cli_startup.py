"""`manta`'s start does not pay for pymavlink: its dialects (a fifth of a second to import) are
read when something flies (the PX4 wire layouts, the launcher's ground link, the scenario's
ground station), never by `manta --help` or `manta sitl --help`."""
from __future__ import annotations

import subprocess
import sys

PROBE = r"""
import sys
from manta.cli import main
seen = []
for argv in (["manta", "--help"], ["manta", "sitl", "--help"]):
    sys.argv = argv
    try:
        main()
    except SystemExit as e:
        assert e.code in (0, None), (argv, e.code)
    seen.append(sorted(m for m in sys.modules if m.split(".")[0] == "pymavlink"))
print("SEEN", seen)
"""


def test_manta_help_and_sitl_help_import_no_pymavlink():
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "--scenario" in out.stdout and "--speed" in out.stdout, "sitl's help was printed"
    line = next(x for x in out.stdout.splitlines() if x.startswith("SEEN"))
    assert line == "SEEN [[], []]", line


def test_the_lazy_layouts_are_the_dialects_own():
    from pymavlink.dialects.v20 import ardupilotmega, common

    from bridge.launch import ground
    from bridge.px4 import wire
    assert wire.SPECS is wire.specs()
    assert wire.SPECS[107].crc_extra == common.MAVLink_hil_sensor_message.crc_extra
    assert ground.mavlink is ardupilotmega
