"""PX4's estimate (a ULog written by tests/support/ulog_writer.py as PX4 lays these topics out)
against a closed-form truth: the injected errors come back as their RMS and maximum, with the
EKF origin placed by its latitude, longitude and altitude or by the first sample."""
from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("pyulog", reason="pip install -e '.[compare]' (pyulog reads PX4's ULog)")

import compare_flight as cf  # noqa: E402
from bridge.compare import CompareError, compare, read_estimate  # noqa: E402


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    d = tmp_path_factory.mktemp("px4")
    return cf.write_ulog(d / "log.ulg"), cf.write_csv(d / "flight_1.csv")


def vertical() -> np.ndarray:
    return cf.V_AMP * np.sin(2 * np.pi * cf.times() / cf.V_PERIOD)


def test_the_ulog_reads_back_as_px4_logged_it(flight):
    est = read_estimate(flight[0])
    assert est.source == "PX4 ULog"
    assert est.position.t.size == cf.times().size          # the invalid sample is dropped
    lat, lon, alt = cf.origin_geodetic()
    assert est.origin is not None
    assert est.origin[:2] == pytest.approx((lat, lon), abs=1e-9)     # doubles
    assert est.origin[2] == pytest.approx(alt, abs=1e-4)             # ref_alt is a float
    assert sorted(est.innovations) == ["baro_vpos", "gps_hpos[0]", "gps_hpos[1]",
                                       "test ratio baro_vpos", "test ratio gps_hpos[0]",
                                       "test ratio gps_hpos[1]"]
    assert est.innovations["test ratio gps_hpos[0]"].t.size == 121          # 2 Hz


def test_errors_are_the_injected_ones_with_the_ekf_origin_placed_geodetically(flight):
    cmp = compare(*flight, home=cf.HOME)
    assert cmp.time_offset == 0.0                          # lockstep: PX4's clock is manta's
    assert "EKF origin" in cmp.origin and "home" in cmp.origin
    s, vz = cmp.stats, vertical()
    assert (s["  horizontal (m)"].rms, s["  horizontal (m)"].max) == pytest.approx((0.5, 0.5),
                                                                                   abs=1e-4)
    assert s["  vertical (m)"].rms == pytest.approx(math.sqrt(np.mean(vz ** 2)), abs=1e-5)
    assert s["  vertical (m)"].max == pytest.approx(cf.V_AMP, abs=1e-5)
    assert s["position (m)"].max == pytest.approx(math.hypot(0.5, cf.V_AMP), abs=1e-4)
    speed = float(np.linalg.norm(cf.VEL_ERR))
    assert (s["velocity (m/s)"].rms, s["velocity (m/s)"].max) == pytest.approx((speed, speed),
                                                                               abs=1e-5)
    for row in ("attitude (deg)", "  yaw (deg)"):
        assert (s[row].rms, s[row].max) == pytest.approx((2.0, 2.0), abs=1e-3)
    assert s["  roll (deg)"].max == pytest.approx(0.0, abs=1e-3)
    table = cmp.table()
    assert "position (m)" in table and "gps_hpos[0]" in table


def test_without_a_home_the_first_sample_places_the_origin(flight):
    cmp = compare(*flight, home=None)
    assert "first estimate" in cmp.origin
    assert cmp.stats["  horizontal (m)"].max == pytest.approx(0.0, abs=1e-4)   # bias absorbed
    assert cmp.stats["  vertical (m)"].max == pytest.approx(cf.V_AMP, abs=1e-5)


def test_the_plot_is_written(flight, tmp_path):
    png = compare(*flight, home=cf.HOME).plot(tmp_path / "est.png")
    assert png is not None and png.stat().st_size > 10_000


def test_bad_inputs_name_the_file_and_the_fix(flight, tmp_path):
    with pytest.raises(CompareError, match="unknown log kind '.txt'"):
        compare(tmp_path / "x.txt", flight[1])
    with pytest.raises(CompareError, match="no such log file"):
        compare(tmp_path / "missing.ulg", flight[1])
    (tmp_path / "junk.ulg").write_bytes(b"not a ulog at all")
    with pytest.raises(CompareError, match="junk.ulg"):
        compare(tmp_path / "junk.ulg", flight[1])
    with pytest.raises(CompareError, match="crafts in it: \\['quad'\\]"):
        compare(flight[0], flight[1], craft="plane")
    with pytest.raises(CompareError, match="do not overlap"):
        compare(flight[0], flight[1], home=cf.HOME, time_offset=1000.0)
