"""The zoo's multicopters flown by a real PX4 at each airframe's own defaults, from the SDF alone
(`manta sitl MODEL --scenario s.toml --px4 BUILD --airframe NAME`): typhoon_h480 under
6011_gazebo-classic_typhoon_h480 takes off, holds and lands, and stands still while disarmed
(it slid east at 2 m/s on its free gimbal before its legs had feet); iris under
10015_gazebo-classic_iris holds within 0.3 m, flies a four-waypoint mission and lands.
Skips without the zoo (MANTA_SDF_ZOO) or a PX4 SITL build (MANTA_PX4_BUILD)."""
from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from .conftest import ZOO_HINT, zoo_models

ZOO = zoo_models()
pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(ZOO is None, reason=f"the SDF zoo is not here: {ZOO_HINT}")]
CLASSIC = "PX4-SITL_gazebo-classic/models"
HOVER = """
    name = "hover"
    speed = "max"
    arm_after = 5
    timeout = 150
    [[mission]]
    kind = "takeoff"
    alt = 5
    [[mission]]
    kind = "waypoint"
    north = 0
    east = 0
    alt = 5
    hold = 10
    [[mission]]
    kind = "land"
    [criteria]
    landed_within = 1.0
    max_tilt = 30.0
    """
SQUARE = [(10.0, 0.0), (10.0, 10.0), (0.0, 10.0), (0.0, 0.0)]
MISSION = HOVER.replace('name = "hover"', 'name = "square"').replace(
    "timeout = 150", "timeout = 240").replace("    [[mission]]\n    kind = \"land\"", "".join(
        f"    [[mission]]\n    kind = \"waypoint\"\n    north = {n}\n    east = {e}\n"
        f"    alt = 5\n" for n, e in SQUARE) + "    [[mission]]\n    kind = \"land\"").replace(
    "[criteria]", "[criteria]\n    max_path_deviation = 3.0\n"
                  "    no_ground_contact_before_landing = true")


def fly(tmp: Path, model: str, airframe: str, scenario: str, instance: int
        ) -> tuple[subprocess.CompletedProcess, dict[str, np.ndarray]]:
    from peers import require
    build = require("px4")
    folder = ZOO / CLASSIC / model
    if not folder.is_dir():
        pytest.skip(f"{folder} is not in the zoo: {ZOO_HINT}")
    s = tmp / "s.toml"
    s.write_text(textwrap.dedent(scenario), encoding="utf-8")
    env = dict(os.environ, GAZEBO_MODEL_PATH=str(ZOO / CLASSIC))
    r = subprocess.run([sys.executable, "-m", "manta.cli", "sitl", str(folder), "--scenario",
                        str(s), "--px4", str(build), "--airframe", airframe, "--instance",
                        str(instance), "--log", str(tmp), "--quiet", "--no-plot"],
                       capture_output=True, text=True, env=env, timeout=1500)
    path = tmp / "flight_1.csv"
    assert path.exists(), r.stdout[-3000:] + r.stderr[-3000:]
    with path.open() as f:
        rows = list(csv.DictReader(f))
    craft = next(k for k in rows[0] if k.endswith(".east")).split(".")[0]
    cols = {k.split(".", 1)[1] if k.startswith(craft + ".") else k:
            np.array([float(row[k]) for row in rows]) for k in rows[0] if rows[0][k] != ""}
    cols["t"] = cols["time_us"] * 1e-6
    return r, cols


@pytest.fixture(scope="module")
def typhoon(tmp_path_factory):
    return fly(tmp_path_factory.mktemp("typhoon"), "typhoon_h480",
               "gazebo-classic_typhoon_h480", HOVER, 21)


@pytest.fixture(scope="module")
def iris(tmp_path_factory):
    return fly(tmp_path_factory.mktemp("iris"), "iris", "gazebo-classic_iris", MISSION, 22)


def test_typhoon_stands_still_disarmed_then_takes_off_holds_and_lands(typhoon):
    r, c = typhoon
    assert r.returncode == 0, r.stdout[-3000:]
    armed = c["armed"] > 0.5
    first = int(np.argmax(armed))
    assert first > 0, "PX4 armed it"
    speed = np.hypot(c["v_east"], c["v_north"])
    # on its feet before arming: no slide (it slid at up to 2 m/s on its gimbal camera)
    assert speed[:first].max() < 0.05 and abs(c["pitch_deg"][first - 1]) < 2.0
    assert c["up"].max() > 4.5, "took off to the mission's 5 m"
    assert not armed[-1] and abs(c["up"][-1] - c["up"][0]) < 0.1, "landed and disarmed"
    assert math.hypot(c["east"][-1], c["north"][-1]) < 1.0


def test_iris_holds_within_0_3_m_flies_the_square_and_lands(iris):
    r, c = iris
    assert r.returncode == 0, r.stdout[-3000:]
    # the hold: the 10 s at (0, 0, 5 m above its start) before it leaves for the first
    # corner (1 m north); judged over its middle 8 s
    leave = c["t"][int(np.argmax(c["north"] > 1.0))]
    hold = (c["t"] > leave - 9.0) & (c["t"] < leave - 1.0)
    off = np.sqrt(c["east"][hold] ** 2 + c["north"][hold] ** 2 +
                  (c["up"][hold] - c["up"][0] - 5.0) ** 2)
    assert hold.sum() > 100 and off.max() < 0.3, off.max()
    for n, e in SQUARE:
        reach = np.sqrt((c["north"] - n) ** 2 + (c["east"] - e) ** 2).min()
        assert reach < 1.0, (n, e, reach)
    assert c["armed"][-1] < 0.5 and abs(c["up"][-1] - c["up"][0]) < 0.1
