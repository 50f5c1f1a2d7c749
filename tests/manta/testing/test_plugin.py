"""The pytest plugin: registered, its options, the skip without an autopilot, and a flight
through the fixture that is closed when its test fails (against the fake PX4 that flies
missions, tests/support/mission_peer.py)."""
from __future__ import annotations

import json
import socket
from importlib.metadata import entry_points
from pathlib import Path

import pytest

pytest_plugins = ["pytester"]
ROOT = Path(__file__).resolve().parents[3]
INSTANCE = 22                   # engineer S's PX4 instances: 20-29


def test_the_plugin_is_a_pytest11_entry_point_with_its_options(pytester):
    plugins = {ep.name: ep.value for ep in entry_points(group="pytest11")}
    assert plugins.get("manta") == "manta.testing.plugin"
    out = pytester.runpytest("--help")
    text = out.stdout.str()
    assert "--manta-px4=BUILD" in text and "--manta-ardupilot=PATH" in text


def test_a_flight_without_its_autopilot_skips_naming_how_to_give_it(pytester, monkeypatch):
    for var in ("MANTA_PX4_BUILD", "MANTA_ARDUCOPTER", "MANTA_ARDUPLANE"):
        monkeypatch.delenv(var, raising=False)
    pytester.makepyfile(test_needs_px4="""
        def test_flight(manta_flight):
            manta_flight({"model": "m.py"})
        def test_ardupilot(manta_flight):
            manta_flight({"model": "m.py", "autopilot": "ardupilot"})
    """)
    out = pytester.runpytest("-rs")
    out.assert_outcomes(skipped=2)
    text = out.stdout.str()
    assert "pass --manta-px4=... or set MANTA_PX4_BUILD" in text
    assert "pass --manta-ardupilot=... or set MANTA_ARDUCOPTER / MANTA_ARDUPLANE" in text


INNER = """
import json
from pathlib import Path
import mission_peer

SCENARIO = {{
    "name": "motor_out", "timeout": 9, "arm_after": 0.5,
    "mission": [{{"kind": "takeoff", "alt": 3}}, {{"kind": "land"}}],
    "criteria": {{"max_tilt": 30, "landed_within": 1.0}},
}}

def test_motor_out(manta_flight):
    peer = mission_peer.start({port}, {gcs}, {hover})
    flight = manta_flight(SCENARIO, model={model!r}, instance={instance}, launch=False)
    while flight.mission_time() < 2.0 and not flight.stop.is_set():
        flight.stop.wait(0.1)
    flight.apply({{"kind": "motor", "motor": 1, "fraction": 0.0}})
    result = flight.wait(120)
    tilt = flight.truth("quad.attitude")
    Path({record!r}).write_text(json.dumps({{
        "checks": {{c.name: c.passed for c in result.checks}},
        "samples": len(flight.times), "size": tilt.shape[1],
        "junit": str(result.junit), "reason": result.reason}}))
    assert result.passed, result.summary()
"""


@pytest.mark.slow
def test_a_failing_flight_test_is_judged_and_cleaned_up(pytester, tmp_path):
    import quadrotor
    record = tmp_path / "record.json"
    pytester.makepyfile(test_inner=INNER.format(
        port=4560 + INSTANCE, gcs=18570 + INSTANCE, hover=quadrotor.hover_throttle(),
        model=str(ROOT / "examples" / "px4_quadrotor.py"), instance=INSTANCE,
        record=str(record)))
    out = pytester.runpytest_inprocess("-x", "-q")
    out.assert_outcomes(failed=1)
    assert "max_tilt" in out.stdout.str()
    seen = json.loads(record.read_text())
    # the motor cut mid-flight: the tilt fails; the truth was recorded at 50 Hz
    assert seen["checks"]["max_tilt"] is False and seen["checks"]["landed_within"] is False
    assert seen["size"] == 4 and seen["samples"] > 100
    assert Path(seen["junit"]).exists()
    for port in (4560 + INSTANCE,):                 # the simulator port is closed again
        with socket.socket() as s:               # (TIME_WAIT allowed: none listens)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind(("127.0.0.1", port))
            s.listen(1)


def test_dispersions_are_params_drawn_once_from_the_seed():
    from manta.testing import dispersions
    runs = dispersions(ROOT / "examples" / "hexacopter.py", runs=3, seed=4)
    again = dispersions(ROOT / "examples" / "hexacopter.py", runs=3, seed=4)
    assert [p.id for p in runs] == ["dispersion0", "dispersion1", "dispersion2"]
    values = [p.values[0] for p in runs]
    assert values == [p.values[0] for p in again]
    masses = [v["hexa.body.mass"] for v in values]
    assert len(set(masses)) == 3 and all(abs(m - 2.0) < 0.3 for m in masses)
    assert len(values[0]["hexa.m1.force_quadratic"]) == 3
    with pytest.raises(ValueError, match="has no `dispersions`"):
        dispersions(ROOT / "examples" / "px4_quadrotor.py", runs=2)
