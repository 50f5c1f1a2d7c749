"""A real PX4 flies examples/px4_plane.py through `manta sitl`: PX4 SITL with
PX4_SIM_MODEL=gazebo-classic_plane (airframe 1030) takes off from the runway, climbs to
MIS_TAKEOFF_ALT, loiters, flies a circuit and approaches the mission's NAV_LAND (the landing
itself: an expected failure, see below), driven by the ground station
examples/px4_plane_mission.py: the three commands docs/sitl.md gives. Skips
without a PX4 SITL build (MANTA_PX4_BUILD, or the one the skip message names)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest
from plane_flight import (PLANE, assert_landed, assert_took_off_and_flew_the_mission, fly_mission,
                          port_free)

MAP = PLANE.with_name("px4_plane.toml")
INSTANCE = 3                    # PX4 -i 3: simulator TCP 4563, ground station UDP 18573
BUILD = ("in PX4-Autopilot, `make px4_sitl` (then MANTA_PX4_BUILD=build/px4_sitl_default), "
         "or the leaner board of docs/sitl.md's fixed-wing section in /work/peers/px4: "
         "`cmake -S . -B build/px4_sitl_manta -G Ninja -DCONFIG=px4_sitl_manta && ninja -C "
         "build/px4_sitl_manta`")


def px4_build() -> Path:
    for candidate in (os.environ.get("MANTA_PX4_BUILD"), "/work/peers/px4/build/px4_sitl_manta",
                      "/work/peers/px4/build/px4_sitl_default"):
        if candidate and (Path(candidate) / "bin" / "px4").is_file():
            return Path(candidate)
    pytest.skip(f"no PX4 SITL binary; build one: {BUILD}")


@pytest.fixture(scope="module")
def px4_flight(tmp_path_factory):
    build = px4_build()
    if not port_free(4560 + INSTANCE):
        pytest.skip(f"TCP {4560 + INSTANCE} is taken (another PX4 instance {INSTANCE}?)")
    folder = tmp_path_factory.mktemp("px4_plane")
    r, rows = fly_mission(
        folder, sitl_args=["--map", str(MAP), "--port", str(4560 + INSTANCE), "--speed", "max"],
        autopilot=[str(build / "bin" / "px4"), "-d", "-i", str(INSTANCE), "-w",
                   str(folder / "autopilot"), str(build / "etc")],
        env=dict(os.environ, PX4_SIM_MODEL="gazebo-classic_plane"),
        gcs_args=["--instance", str(INSTANCE)], timeout_s=420)     # ~100 s wall when it lands
    return r, rows, folder


@pytest.mark.slow
def test_px4_takes_the_plane_off_the_runway_and_flies_its_mission(px4_flight):
    r, rows, folder = px4_flight
    assert_took_off_and_flew_the_mission(r, rows, loiter_item=1)
    assert (folder / "flight_1.png").exists()


@pytest.mark.slow
@pytest.mark.xfail(reason="issue 18, open: PX4 aborts the mission landing on the final approach "
                          "('Holding at 30 m above landing waypoint') and loiters instead",
                   strict=False)
def test_px4_lands_the_plane(px4_flight):
    r, rows, _ = px4_flight
    assert_landed(r, rows)
