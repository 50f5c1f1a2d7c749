"""A real ArduPlane flies examples/px4_plane.py through `manta sitl --autopilot ardupilot`
(the JSON backend, examples/ardupilot_plane.toml, ArduPlane's own frame rate and its SITL
defaults for a plain plane, Tools/autotest/models/plane.parm): a takeoff from the runway, a
loiter, a circuit and a landing, driven by examples/px4_plane_mission.py. Skips without an
ArduPlane SITL binary (MANTA_ARDUPLANE, or the build the skip message names)."""
from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest
from plane_flight import (PLANE, assert_landed, assert_took_off_and_flew_the_mission, fly_mission,
                          port_free)

MAP = PLANE.with_name("ardupilot_plane.toml")
INSTANCE = 3                    # -I 3: JSON UDP 9032, ground station TCP 5790
BUILD = ("in an ardupilot checkout (with its submodules), `./waf configure --board sitl && "
         "./waf plane` (then MANTA_ARDUPLANE=build/sitl/bin/arduplane)")


def arduplane() -> Path:
    for candidate in (os.environ.get("MANTA_ARDUPLANE"),
                      "/work/peers/ardupilot/build/sitl/bin/arduplane"):
        if candidate and Path(candidate).is_file():
            return Path(candidate)
    pytest.skip(f"no ArduPlane SITL binary; build one: {BUILD}")


@pytest.mark.slow
def test_arduplane_takes_off_loiters_and_lands_the_plane(tmp_path):
    binary = arduplane()
    defaults = binary.parents[3] / "Tools" / "autotest" / "models" / "plane.parm"
    if not port_free(9002 + 10 * INSTANCE, socket.SOCK_DGRAM) or not port_free(
            5760 + 10 * INSTANCE):
        pytest.skip(f"ArduPilot instance {INSTANCE}'s ports are taken")
    r, rows = fly_mission(
        tmp_path, sitl_args=["--autopilot", "ardupilot", "--map", str(MAP), "--port",
                             str(9002 + 10 * INSTANCE), "--speed", "max"],
        autopilot=[str(binary), "--model", "JSON:127.0.0.1", "--speedup", "5", "-I",
                   str(INSTANCE), "--defaults", str(defaults)],
        env=dict(os.environ), gcs_args=["--autopilot", "ardupilot", "--instance", str(INSTANCE)],
        timeout_s=1500)
    assert_took_off_and_flew_the_mission(r, rows, loiter_item=2)    # item 0: ArduPilot's home
    assert_landed(r, rows)
