"""ArduPilot's estimate (a DataFlash log written by tests/support/dataflash_writer.py, read by
pymavlink's DFReader) against a closed-form truth: EKF core 0 only, its clock found by the
vertical velocities' correlation, the injected errors back as their RMS and maximum."""
from __future__ import annotations

import math

import numpy as np
import pytest

import compare_flight as cf
from bridge.compare import compare, compare_estimate, read_estimate, read_truth

OFFSET = -12.34                 # ArduPilot's clock runs 12.34 s ahead of manta's


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    d = tmp_path_factory.mktemp("ap")
    return (cf.write_dataflash(d / "00000001.BIN", clock_offset_s=OFFSET),
            cf.write_csv(d / "flight_1.csv"))


@pytest.fixture(scope="module")
def est(flight):
    return read_estimate(flight[0])         # DFReader takes seconds: read once


def test_core_0_and_the_origin_read_back(est):
    assert est.source == "ArduPilot DataFlash"
    assert est.position.t.size == cf.times().size
    assert est.origin is not None
    lat, lon, alt = cf.origin_geodetic()
    assert est.origin[:2] == pytest.approx((lat, lon), abs=1e-7)    # ORGN's 1e-7 deg
    assert est.origin[2] == pytest.approx(alt, abs=0.01)             # and its cm
    assert est.innovations["IPN"].values[:, 0] == pytest.approx(0.1, abs=1e-6)


def test_the_clock_is_found_and_the_errors_are_the_injected_ones(flight, est):
    # the clock "auto" (as compare() does for a .bin), the origin from ORGN on the tangent
    # plane at ArduPilot's SITL home (here the same as manta's)
    cmp = compare_estimate(est, read_truth(flight[1]), home=cf.HOME, time_offset="auto",
                           origin="origin")
    assert cmp.time_offset == pytest.approx(OFFSET, abs=1e-9)
    s = cmp.stats
    vz = cf.V_AMP * np.sin(2 * np.pi * cf.times() / cf.V_PERIOD)
    # ORGN rounds the origin to 1e-7 deg (1 cm) and its altitude to 1 cm
    assert s["  horizontal (m)"].max == pytest.approx(0.5, abs=0.02)
    assert s["  vertical (m)"].rms == pytest.approx(math.sqrt(np.mean(vz ** 2)), abs=0.01)
    speed = float(np.linalg.norm(cf.VEL_ERR))
    assert s["velocity (m/s)"].max == pytest.approx(speed, abs=1e-5)
    assert s["attitude (deg)"].rms == pytest.approx(2.0, abs=0.01)          # centidegrees
    assert "IPN" in cmp.table()


def test_compare_places_an_ardupilot_origin_by_its_first_sample(flight):
    """ArduPilot's JSON backend flies about its own SITL home, not manta's: by default the
    first estimate is taken to match the truth (the horizontal bias is absorbed)."""
    cmp = compare(*flight, home=cf.HOME)
    assert "first estimate" in cmp.origin
    assert cmp.time_offset == pytest.approx(OFFSET, abs=1e-9)
    assert cmp.stats["  horizontal (m)"].max == pytest.approx(0.0, abs=1e-4)
    assert cmp.stats["  vertical (m)"].max == pytest.approx(cf.V_AMP, abs=1e-4)


def test_a_log_without_ekf_records_is_refused_with_the_fix(tmp_path, flight):
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"\x00\x01 not a dataflash log " * 40)
    with pytest.raises(ValueError, match="junk.bin: fewer than two XKF1"):
        read_estimate(junk)
