"""Signal maps: units through pint, frames, attitude forms (against scipy's rotations), the
validation that reports every problem at once, and the map file."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bridge.maps import convert
from bridge.maps.mapping import MappingError, load_map, read_map, resolve_model
from bridge.maps.signals import (FORMS, Actuation, Field, SignalMap, SignalMapError, SignalView,
                            attitude_converter, compile_map, unit_factor)
from bridge.steppers.base import Role, Signal

# ENU <- NED and FRD <- FLU as matrices (both their own inverse)
P_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
P_FRD_FLU = np.diag([1.0, -1.0, -1.0])


@pytest.mark.parametrize("unit, si, factor", [
    ("deg/s", "rad/s", math.pi / 180.0), ("g", "m/s^2", 9.80665), ("mg", "m/s^2", 9.80665e-3),
    ("gauss", "T", 1e-4), ("mG", "T", 1e-7), ("nT", "T", 1e-9), ("uT", "T", 1e-6),
    ("ft", "m", 0.3048), ("kn", "m/s", 1852.0 / 3600.0), ("km/h", "m/s", 1.0 / 3.6),
    ("deg", "rad", math.pi / 180.0), ("m/s^2", "m/s^2", 1.0)])
def test_unit_factors_are_the_definitions(unit, si, factor):
    assert unit_factor(unit, si) == pytest.approx(factor, rel=1e-15)


def test_unknown_units_and_dimension_mismatches_are_named():
    with pytest.raises(ValueError, match=r"unit 'deg/s' .* does not measure acceleration"):
        unit_factor("deg/s", "m/s^2")
    with pytest.raises(ValueError, match="unknown unit 'furlong/fortnightz'"):
        unit_factor("furlong/fortnightz", "m/s")
    with pytest.raises(ValueError, match="magnetic field"):
        unit_factor("m", "T")


def _manta_attitudes(count=20, seed=1):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(count, 4))
    return [tuple(x / np.linalg.norm(x)) for x in q]


def _r_ned_frd(q_wxyz):
    """The body FRD -> world NED rotation matrix of manta's attitude (FLU -> ENU)."""
    w, x, y, z = q_wxyz
    r_enu_flu = Rotation.from_quat([x, y, z, w]).as_matrix()
    return P_ENU_NED @ r_enu_flu @ P_FRD_FLU


def _same_rotation(a, b, tol=1e-12):
    return min(np.max(np.abs(np.subtract(a, b))), np.max(np.abs(np.add(a, b)))) < tol


@pytest.mark.parametrize("form", list(FORMS))
@pytest.mark.parametrize("direction", ["body_to_world", "world_to_body"])
def test_every_attitude_form_in_ned_frd_gives_mantas_quaternion(form, direction):
    turn = attitude_converter(form, world="NED", body="FRD", direction=direction)
    for q in _manta_attitudes():
        r = _r_ned_frd(q)
        rot = Rotation.from_matrix(r if direction == "body_to_world" else r.T)
        values = {"quaternion_wxyz": lambda: np.roll(rot.as_quat(), 1),
                  "quaternion_xyzw": lambda: rot.as_quat(),
                  "euler_zyx_deg": lambda: rot.as_euler("ZYX", degrees=True)[::-1],
                  "euler_zyx_rad": lambda: rot.as_euler("ZYX")[::-1],
                  "dcm_rowmajor": lambda: rot.as_matrix().reshape(-1)}[form]()
        if form.startswith("euler") and direction == "world_to_body":
            continue        # Euler angles are of the body -> world rotation (checked below)
        assert _same_rotation(turn(list(values)), q), (form, direction)


def test_level_north_in_ned_is_mantas_yaw_of_90_degrees():
    turn = attitude_converter("euler_zyx_deg", world="NED", body="FRD", direction="body_to_world")
    s = math.sqrt(0.5)
    assert _same_rotation(turn([0.0, 0.0, 0.0]), (s, 0.0, 0.0, s), 1e-15)
    # and through the PX4 codec's conversion back: the identity, FRD -> NED
    assert _same_rotation(convert.quat_flu_enu_to_frd_ned(turn([0.0, 0.0, 0.0])),
                          (1.0, 0.0, 0.0, 0.0), 1e-15)


class Raw:
    """A stepper with foreign names (values set by hand)."""

    def __init__(self, signals, values):
        self.signals, self._values, self.dt_us, self.n = signals, values, 4000, 0
        self.stepped = []

    def reset(self):
        self.n = 0

    def step(self, inputs):
        self.stepped.append(dict(inputs))
        self.n += 1

    def values(self):
        return self._values

    def select(self, names):
        self.selected = list(names)


def _raw():
    sig = {n: Signal(n, 1, Role.OUTPUT) for n in ("ax", "ay", "az", "lat", "lon", "h_ft")}
    sig.update({"omega_b": Signal("omega_b", 3, Role.OUTPUT),
                "euler": Signal("euler", 3, Role.OUTPUT),
                "v_ned": Signal("v_ned", 3, Role.STATE),
                "alt": Signal("alt", 1, Role.OUTPUT),
                "rpm[1]": Signal("rpm[1]", 1, Role.INPUT)})
    vals = {"ax": [0.1], "ay": [0.2], "az": [-1.0], "omega_b": [10.0, -20.0, 30.0],
            "euler": [0.0, 0.0, 90.0], "v_ned": [1.0, 2.0, -3.0], "lat": [47.397742],
            "lon": [8.545594], "alt": [498.0], "h_ft": [100.0]}
    return Raw(sig, vals)


def test_a_view_converts_into_manta_conventions_and_transforms_inputs():
    raw = _raw()
    smap = SignalMap(craft="quad",
                     accel=Field(["ax", "ay", "az"], frame="FRD", unit="g"),
                     gyro=Field("omega_b", frame="FRD", unit="deg/s"),
                     velocity=Field("v_ned", frame="NED"),
                     attitude=Field("euler", form="euler_zyx_deg", frame="NED"),
                     gps_position=Field(["lat", "lon", "alt"], frame="WGS84", unit="deg"),
                     altitude=Field("h_ft", unit="ft"),
                     airspeed=Field("omega_b[2]", unit="kn"),
                     actuators={0: Actuation("rpm[1]", scale=1000.0, offset=100.0)})
    view = SignalView(raw, [smap])
    v = view.values()
    g = 9.80665
    assert v["quad.imu.accel"] == pytest.approx([0.1 * g, -0.2 * g, 1.0 * g], rel=1e-15)
    r = math.radians
    assert v["quad.imu.gyro"] == pytest.approx([r(10.0), r(20.0), r(-30.0)], rel=1e-15)
    assert v["quad.velocity"] == [2.0, 1.0, 3.0]
    # yaw 90 in NED faces east: manta's identity
    assert _same_rotation(v["quad.attitude"], (1.0, 0.0, 0.0, 0.0), 1e-15)
    assert v["quad.gps.position"] == pytest.approx([0.0, 0.0, 10.0], abs=1e-6)
    assert v["quad.baro.altitude"] == pytest.approx([30.48])
    assert v["quad.airspeed.airspeed"] == pytest.approx([-20.0 * 1852.0 / 3600.0])
    assert view.signals["quad.attitude"].role is Role.STATE
    view.step({"rpm[1]": 0.5})
    assert raw.stepped == [{"rpm[1]": 600.0}]
    assert view.overrides() == {"quad": {"actuators": {0: {"input": "rpm[1]", "min": 0.0,
                                                           "max": 1.0}}}}
    text = "\n".join(view.describe())
    assert "ax, ay, az (FRD, g -> FLU, m/s^2)" in text and "rpm[1] = 100 + 1000 * u" in text


def test_every_problem_of_a_map_is_reported_together():
    raw = _raw()
    smap = SignalMap(craft="quad",
                     accel=Field(["ax", "ay"], frame="FRD", unit="deg/s"),
                     gyro=Field("omega", frame="FRD", unit="rad/sx"),
                     mag=Field("omega_b", frame="NED"),
                     attitude=Field("euler", form="euler_xyz"),
                     actuators={0: Actuation("rpm1")})
    with pytest.raises(SignalMapError) as e:
        compile_map(smap, raw.signals)
    text = str(e.value)
    assert "source has 2 names, this field needs 3" in text
    assert "unit 'deg/s'" in text and "acceleration" in text
    assert "no variable 'omega'; closest: ['omega_b']" in text
    assert "unknown unit 'rad/sx'" in text
    assert "frame 'NED' is not one of ['FLU', 'FRD']" in text
    assert "form 'euler_xyz' is not one of" in text
    assert "'rpm1' is absent" in text and "closest: ['rpm[1]']" in text
    assert len(e.value.problems) == 7


def test_map_file_signals_and_actuators(tmp_path):
    path = tmp_path / "map.toml"
    path.write_text('craft = "quad"\n'
                    '[signals]\n'
                    'accel = { source = ["ax", "ay", "az"], frame = "FRD", unit = "g" }\n'
                    'gyro = { source = "omega_b", frame = "FRD", unit = "deg/s" }\n'
                    'attitude = { source = "euler", form = "euler_zyx_deg", frame = "NED" }\n'
                    'velocity = { source = "v_ned", frame = "NED" }\n'
                    'position = { source = ["lat", "lon", "alt"], frame = "WGS84" }\n'
                    '[actuators]\n'
                    '0 = { input = "rpm[1]", pwm_min = 1000, pwm_max = 2000 }\n')
    mf = read_map(str(path))
    assert mf.signal_maps["quad"].accel.unit == "g"
    with pytest.raises(MappingError, match="resolve_model"):
        load_map(str(path))
    with pytest.raises(MappingError, match=r"position: frame 'WGS84' is not one of \['ENU'"):
        resolve_model(_raw(), map_path=str(path))     # geodetic only for the GPS
    path.write_text(path.read_text().replace(
        'position = { source = ["lat", "lon", "alt"], frame = "WGS84" }\n', ''))
    view, overrides = resolve_model(_raw(), map_path=str(path))
    # the channel table as PX4's mapping reads it; the pulse band is the SignalView's
    assert overrides["quad"]["actuators"] == {"0": {"input": "rpm[1]"}}
    view.step({"rpm[1]": 0.25})
    assert view.inner.stepped == [{"rpm[1]": 1250.0}], "PX4: the input takes the pulse"
    bad = tmp_path / "bad.toml"
    bad.write_text('[signals]\naccl = { source = "a" }\ngyro = { source = "w", units = "x" }\n'
                   '[actuators]\n0 = { input = "u", scale = "two" }\n')
    with pytest.raises(MappingError) as e:
        read_map(str(bad))
    text = str(e.value)
    assert "unknown field 'accl'; did you mean ['accel']" in text
    assert "unknown keys ['units']" in text and "must be numbers" in text


def test_mapped_gps_velocity_and_altitude_reach_px4_instead_of_synthesised_ones():
    from pymavlink.dialects.v20 import common as mavlink

    from bridge.maps.mapping import infer_mapping
    from bridge.px4.codec import Px4Codec, Px4Options
    from bridge.px4.synth import SynthOptions

    from standin import StandinQuad
    st = StandinQuad(noise=False)
    signals = dict(st.signals)
    signals.update({"v_gps": Signal("v_gps", 3, Role.OUTPUT),
                    "h_ft": Signal("h_ft", 1, Role.OUTPUT), "tas": Signal("tas", 1, Role.OUTPUT)})
    values = {**st.values(), "v_gps": [1.0, 2.0, -3.0], "h_ft": [100.0], "tas": [10.0]}
    view = SignalView(Raw(signals, values), [SignalMap(
        craft="quad", gps_velocity=Field("v_gps", frame="NED"),
        altitude=Field("h_ft", unit="ft"), airspeed=Field("tas", unit="kn"))])
    m = infer_mapping(view.signals)
    assert (m.gps_velocity, m.altitude) == ("quad.gps.velocity", "quad.baro.altitude")
    assert m.airspeed == "quad.airspeed.airspeed"       # true airspeed, m/s (issue 18's codec)
    assert view.values()[m.airspeed] == pytest.approx([10.0 * 1852.0 / 3600.0])
    text = "\n".join(m.describe())
    assert "HIL_GPS velocity      <- quad.gps.velocity" in text
    assert "baro                  <- quad.baro.altitude (ISA pressure + noise)" in text
    quiet = Px4Options(synth=SynthOptions(baro_noise_pa=0.0, temperature_noise_c=0.0))
    frames = Px4Codec(m, dt_us=4000, options=quiet).encode(0, 4000, view.values())
    msgs = {x.get_type(): x for x in mavlink.MAVLink(None).parse_buffer(frames) or []}
    gps, sensor = msgs["HIL_GPS"], msgs["HIL_SENSOR"]
    assert (gps.vn, gps.ve, gps.vd) == (100, 200, -300), "the model's own, without added noise"
    home = convert.Home()
    assert sensor.pressure_alt == pytest.approx(home.alt + 30.48, abs=1e-3)
    assert sensor.abs_pressure == pytest.approx(convert.isa_pressure_pa(home.alt + 30.48) / 100,
                                                rel=1e-6)
    # without them, the printout says what is synthesised from what
    plain = "\n".join(infer_mapping(st.signals).describe())
    assert "synthesised: ISA pressure + noise at the altitude of quad.position (up)" in plain
    assert "HIL_GPS velocity      <- synthesised: quad.velocity + noise" in plain


def test_guessing_reads_spellings_frame_tags_and_declared_units():
    from bridge.maps.guess import guess_signal_map, map_template
    out = Role.OUTPUT
    sig = {n: Signal(n, 1, out, unit="g") for n in ("sens.ax", "sens.ay", "sens.az")}
    sig.update({"truth.omega": Signal("truth.omega", 3, out, unit="rad/s"),
                "sens.gyro_frd": Signal("sens.gyro_frd", 3, out, unit="deg/s"),
                "sens.mag_nT": Signal("sens.mag_nT", 3, out, unit="nT"),
                "x.pos_ned": Signal("x.pos_ned", 3, Role.STATE, unit="ft"),
                "x.vel": Signal("x.vel", 3, Role.STATE, unit="furlong"),
                "x.q": Signal("x.q", 4, Role.STATE),
                "motor[1]": Signal("motor[1]", 1, Role.INPUT),
                "motor[2]": Signal("motor[2]", 1, Role.INPUT)})
    smap, missing = guess_signal_map(sig)
    assert smap.accel == Field(["sens.ax", "sens.ay", "sens.az"], frame="FRD", unit="g")
    assert smap.gyro == Field("sens.gyro_frd", frame="FRD", unit="deg/s")    # the sensor's
    assert smap.angular_velocity.source == "truth.omega"
    assert smap.mag.source == "sens.mag_nT" and smap.mag.unit == "nT"
    assert smap.position == Field("x.pos_ned", frame="NED", unit="ft")
    assert smap.velocity.frame == "NED" and smap.velocity.unit is None, "not a speed: SI"
    assert (smap.attitude.source, smap.attitude.form, smap.attitude.body) == (
        "x.q", "quaternion_wxyz", "FRD")
    assert [a.input for a in smap.actuators.values()] == ["motor[1]", "motor[2]"]
    assert set(missing) >= {"gps_position", "altitude", "airspeed"}
    text = map_template(sig, smap, model="x.fmu")
    assert 'gyro = { source = "sens.gyro_frd", frame = "FRD", unit = "deg/s" }' in text
    assert "# gps_position = " in text


def test_a_static_pressure_is_taken_as_its_pressure_altitude():
    home = convert.Home()
    p_hpa = convert.isa_pressure_pa(home.alt + 12.5) / 100.0
    raw = Raw({"p_static": Signal("p_static", 1, Role.OUTPUT)}, {"p_static": [p_hpa]})
    view = SignalView(raw, [SignalMap(craft="quad", altitude=Field("p_static", unit="hPa"))])
    assert view.values()["quad.baro.altitude"] == pytest.approx([12.5], abs=1e-9)
    assert "static pressure, hPa -> ISA pressure altitude" in "\n".join(view.describe())

