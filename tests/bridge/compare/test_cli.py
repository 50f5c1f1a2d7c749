"""`manta sitl --compare-log LOG` (an observer after each session's flight log) and
`python -m bridge.compare LOG CSV`: the table printed, the plot written, bad input in one line."""
from __future__ import annotations

import argparse
import os
import re
import time

import pytest

pytest.importorskip("pyulog", reason="pip install -e '.[compare]' (pyulog reads PX4's ULog)")

import compare_flight as cf  # noqa: E402
from bridge.cli import register  # noqa: E402
from bridge.cli.observers import observers  # noqa: E402
from bridge.compare.__main__ import main  # noqa: E402
from bridge.compare.cli import CompareAfterFlight, newest_log  # noqa: E402
from bridge.observers.log import FlightLog  # noqa: E402


@pytest.fixture
def flight(tmp_path):
    return cf.write_ulog(tmp_path / "log.ulg"), cf.write_csv(tmp_path / "flight_1.csv")


def test_python_m_bridge_compare_prints_the_table_and_writes_the_plot(flight, capsys):
    ulg, csv = flight
    assert main([str(ulg), str(csv), "--home", "47.397742,8.545594,488"]) == 0
    out = capsys.readouterr().out
    assert "PX4 ULog estimate vs manta truth, craft 'quad'" in out
    assert re.search(r"\n +horizontal \(m\) +0\.5 +0\.5\n", out)
    assert csv.with_name("flight_1_estimate.png").is_file()
    assert main([str(ulg), str(csv), "--home", "47,8"]) == 2
    assert "--home '47,8': pass lat,lon,alt" in capsys.readouterr().err


def test_sitl_takes_compare_log_and_compares_after_the_session(flight, tmp_path, capsys):
    ulg, csv = flight
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["sitl", "model.py", "--compare-log", str(tmp_path), "--quiet",
                              "--log", str(tmp_path)])
    obs = observers(args, None, lambda kind, msg: None)
    assert isinstance(obs[0], FlightLog) and isinstance(obs[1], CompareAfterFlight)
    after = obs[1]
    obs[0].paths.append(csv)            # as the FlightLog of a finished session has it
    after.on_session_start([], 4000)
    os.utime(ulg)                       # the autopilot wrote its log during the session
    after.on_session_end(None)
    assert after.results and after.results[0].stats["  horizontal (m)"].max == pytest.approx(
        0.5, abs=1e-4)
    assert "plot:" in capsys.readouterr().out


def test_the_newest_log_of_a_folder_is_taken_and_a_stale_one_refused(tmp_path):
    old = cf.write_ulog(tmp_path / "a" / "old.ulg") if (tmp_path / "a").mkdir() is None else None
    assert old is not None
    os.utime(old, (time.time() - 3600, time.time() - 3600))
    with pytest.raises(ValueError, match="no .ulg or .bin log written under it"):
        newest_log(tmp_path, since=time.time() - 60)
    new = tmp_path / "a" / "new.ulg"
    new.write_bytes(old.read_bytes())
    assert newest_log(tmp_path, since=time.time() - 60) == new
    assert newest_log(old) == old
    with pytest.raises(ValueError, match="no such file or folder"):
        newest_log(tmp_path / "nowhere")
