"""Wind in the FlowField: 1-cosine gusts and the live mean against their closed forms, felt by
the airspeed sensor; Dryden turbulence's exact discretisation against the stationary covariance
and correlations of MIL-F-8785C, its intensities against the specification's formulas and
table, and a long seeded run against its variance and integral scales."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import Craft, DensityField, GravityField, Sim, World
from manta.fields import Dryden, FlowField, Gust
from manta.fields.wind import FT, KT, filter_output, filter_step
from manta.parts import IMU, AirspeedSensor, DragSurface, Mass

DT = 0.02


def world_with(flow: FlowField, *, velocity=(0.0, 0.0, 0.0), altitude: float = 50.0) -> World:
    """One 1 kg craft with a noiseless pitot along +x, coasting at `velocity` in no gravity."""
    world = World()
    world.add(GravityField.empty())
    world.add(DensityField())
    craft = world.add(Craft("c", position=(0.0, 0.0, altitude), velocity=velocity))
    craft.add(Mass("m", mass=1.0, moi=(1.0, 1.0, 1.0)))
    craft.add(AirspeedSensor("pitot", pressure_noise_sigma=0.0))
    world.add(flow)
    return world


def pitot(u: float) -> float:
    """What the noiseless pitot reads for an air speed u into the tube (its 1e-4 m/s
    regularisation, manta.parts.sensor.airspeed)."""
    return math.copysign(math.sqrt(u * u + 1e-8) - 1e-4, u)


def shape(t: float, start: float, duration: float) -> float:
    x = (t - start) / duration
    return 0.5 * (1.0 - math.cos(2.0 * math.pi * x)) if 0.0 <= x <= 1.0 else 0.0


def test_a_plain_flow_field_is_the_constant_it_was_and_mounts_nothing():
    world = world_with(FlowField(velocity=(-3.0, 0.0, 0.0)))
    sim = Sim(world, DT)
    assert [p.name for p in world.craft("c").parts()] == ["m", "pitot"]
    assert sim.step()["c.pitot.airspeed"] == pytest.approx(pitot(3.0), abs=1e-12)
    assert "c.wind.mean" not in sim.tick.params


def test_a_gust_is_one_minus_cosine_in_time_as_the_pitot_and_the_wind_part_read_it():
    gust = Gust(start=0.3, duration=0.8, amplitude=(-4.0, 1.0, 0.5))
    sim = Sim(world_with(FlowField(velocity=(-2.0, 0.0, 0.0), gusts=[gust], live=True)), DT)
    for _ in range(70):
        t = sim.t
        out = sim.step()
        # the outputs are those of the new time
        want = np.array([-2.0, 0.0, 0.0]) + np.array(gust.amplitude) * shape(sim.t, 0.3, 0.8)
        assert out["c.wind.velocity"] == pytest.approx(want, abs=1e-12), t
        assert out["c.pitot.airspeed"] == pytest.approx(pitot(-want[0]), abs=1e-12)


def test_a_drag_surface_feels_the_gust_as_its_closed_form_drag():
    """F = 1/2 rho A Cd |w| w on a craft at rest in the wind w (the IMU reads F / m)."""
    gust = Gust(start=0.0, duration=1.0, amplitude=(3.0, -2.0, 1.0))
    world = world_with(FlowField(gusts=[gust]))
    craft = world.craft("c")
    craft.add(DragSurface.isotropic_quadratic("hull", area=0.2, drag_coefficient=1.1))
    craft.add(IMU("imu"))
    sim = Sim(world, 0.001)
    sim.reset({"c.position": (0.0, 0.0, 50.0)})
    for _ in range(300):
        sim.step()
    # the IMU reads the drag of the previous tick's state at the new time: rebuild both
    t, v = sim.t, np.asarray(sim.state["c.velocity"])
    w = np.array(gust.amplitude) * shape(t, 0.0, 1.0) - v
    drag = 0.5 * 1.225 * 0.2 * 1.1 * np.abs(w) * w
    assert np.asarray(sim.outputs["c.imu.accel"]) == pytest.approx(drag / 1.0, rel=1e-9)


def test_fmu_export_promotes_the_wind_and_the_thrust_fraction_as_tunables():
    """fmu.export promotes every promotable Parameter ("all"): the wind's live parameters and
    each Thruster's thrust_fraction are tunable FMU parameters without more machinery."""
    from manta.parts import Thruster
    world = world_with(FlowField(turbulence=Dryden(severity="light"), live=True))
    world.craft("c").add(Thruster("t", force=(1.0, 0.0, 0.0)))
    names = world.compile(DT, parameters="all").params.names
    assert {"c.wind.mean", "c.wind.gust_start", "c.wind.gust_duration", "c.wind.gust_amplitude",
            "c.wind.turbulence_scale", "c.t.thrust_fraction"} <= set(names)


def test_the_mean_and_a_gust_are_set_during_a_flight_without_a_retrace():
    flow = FlowField(velocity=(1.0, 0.0, 0.0), live=True)
    world = world_with(flow)
    sim = Sim(world, DT, parameters=flow.live_parameters(world))
    tick = sim.tick
    assert sim.step()["c.wind.velocity"] == pytest.approx((1.0, 0.0, 0.0), abs=1e-12)
    sim.set_parameters(flow.settings(world, mean=(0.0, -7.0, 0.0),
                                     gust=Gust(start=sim.t + 0.1, duration=0.5,
                                               amplitude=(0.0, 0.0, 2.0))))
    start = sim.t + 0.1
    for _ in range(40):
        out = sim.step()
        want = (0.0, -7.0, 2.0 * shape(sim.t, start, 0.5))
        assert out["c.wind.velocity"] == pytest.approx(want, abs=1e-12)
    assert sim.tick is tick
    with pytest.raises(ValueError, match="live=True"):
        FlowField().live_parameters(world)


def filter_matrices(r: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, L) of one axis's exact tick, read off the linear filter_step."""
    def step(x1, x2, n1, n2):
        a, b = filter_step(x1, x2, n1, n2, r)
        return [float(a), float(b)]
    phi = np.array([step(1, 0, 0, 0), step(0, 1, 0, 0)]).T
    gain = np.array([step(0, 0, 1, 0), step(0, 0, 0, 1)]).T
    return phi, gain


@pytest.mark.parametrize("r", [1e-5, 1e-3, 0.05, 0.7])
def test_the_filter_tick_keeps_the_stationary_covariance_and_the_dryden_correlations(r):
    phi, gain = filter_matrices(r)
    P = np.array([[1.0, 0.5], [0.5, 0.5]])
    assert phi @ P @ phi.T + gain @ gain.T == pytest.approx(P, abs=1e-12)
    c_u = np.array([1.0, 0.0])
    c_v = np.array([math.sqrt(3.0), 1.0 - math.sqrt(3.0)]) / math.sqrt(2.0)
    assert c_v @ P @ c_v == pytest.approx(1.0, abs=1e-12)
    assert filter_output(1.0, 0.0, 1) == pytest.approx(c_v[0])
    assert filter_output(0.0, 1.0, 2) == pytest.approx(c_v[1])
    for k in (1, 3, 10):
        lag = k * r                                 # tau / T
        Pk = np.linalg.matrix_power(phi, k) @ P     # E[x(t + k dt) x(t)^T]
        assert c_u @ Pk @ c_u == pytest.approx(math.exp(-lag), abs=1e-12)
        assert c_v @ Pk @ c_v == pytest.approx((1.0 - lag / 2.0) * math.exp(-lag), abs=1e-12)


def test_the_intensities_follow_mil_f_8785c_low_and_high_and_between():
    d = Dryden(severity="moderate")
    w20 = 30.0 * KT / FT                            # ft/s
    h = 100.0 / FT
    sig, lng = (np.array([float(x) for x in v]) for v in d.intensities(100.0))
    den = 0.177 + 0.000823 * h
    assert sig / FT == pytest.approx([0.1 * w20 / den ** 0.4] * 2 + [0.1 * w20], rel=1e-12)
    assert lng / FT == pytest.approx([h / den ** 1.2] * 2 + [h], rel=1e-12)
    # 3000 m = 9842.5 ft: Figure 7's 1e-3 row between 7500 ft (10.1 ft/s) and 15000 ft (8.0)
    sig, lng = (np.array([float(x) for x in v]) for v in d.intensities(3000.0))
    hi = 10.1 + (8.0 - 10.1) * (3000.0 / FT - 7500.0) / 7500.0
    assert sig / FT == pytest.approx([hi] * 3, rel=1e-12)
    assert lng / FT == pytest.approx([1750.0] * 3, rel=1e-12)
    # 1500 ft: halfway from the low model at 1000 ft (sigma 0.1 W20, L 1000 ft) to 2000 ft
    sig, lng = (np.array([float(x) for x in v]) for v in d.intensities(1500.0 * FT))
    at2000 = 9.6 + (10.6 - 9.6) * (2000.0 - 1750.0) / 2000.0
    assert sig / FT == pytest.approx([(0.1 * w20 + at2000) / 2] * 3, rel=1e-9)
    assert lng / FT == pytest.approx([(1000.0 + 1750.0) / 2] * 3, rel=1e-9)
    # below 10 ft the altitude is floored
    low = [float(x) for x in d.intensities(0.0)[1]]
    assert low[2] == pytest.approx(10.0 * FT)


def test_bad_turbulence_and_gusts_are_refused_with_the_fix():
    with pytest.raises(ValueError, match="severity 'wild'"):
        Dryden(severity="wild")
    with pytest.raises(ValueError, match="probability"):
        Dryden(w20=5.0, probability=0.5)
    with pytest.raises(ValueError, match="sigma=.*length="):
        Dryden(sigma=(1, 1, 1))
    with pytest.raises(ValueError, match="duration"):
        Gust(start=0.0, duration=0.0, amplitude=(1, 0, 0))
    with pytest.raises(TypeError, match="Gust"):
        FlowField(gusts=[(0, 1, 2)])
    world = world_with(FlowField(live=True))
    world.craft("c").add(Mass("wind", mass=0.1))
    with pytest.raises(ValueError, match="rename that part"):
        Sim(world, DT)


SIGMA, LENGTH, V = (1.0, 2.0, 0.5), (40.0, 40.0, 20.0), 20.0


@pytest.fixture(scope="module")
def turbulent_run():
    """2000 s at 50 Hz of a craft coasting at 20 m/s through fixed-intensity Dryden
    turbulence (T_u = T_v = 2 s, T_w = 1 s), u along east."""
    flow = FlowField(turbulence=Dryden(sigma=SIGMA, length=LENGTH, heading=(1, 0, 0)))
    sim = Sim(world_with(flow, velocity=(V, 0.0, 0.0)), DT, seed=11)
    run = sim.run(2000.0, record=["c.wind.velocity", "c.pitot.airspeed", "c.velocity"])
    return sim, run


def acf(x: np.ndarray, max_lag: int) -> np.ndarray:
    """The normalised sample autocorrelation at lags 0 .. max_lag."""
    x = x - x.mean()
    n = 1 << int(np.ceil(np.log2(2 * x.size)))
    f = np.fft.rfft(x, n)
    r = np.fft.irfft(f * np.conj(f), n)[: max_lag + 1] / np.arange(x.size, x.size - max_lag - 1,
                                                                   -1)
    return r / r[0]


def longitudinal(tau: np.ndarray, T: float) -> np.ndarray:
    return np.exp(-tau / T)


def transverse(tau: np.ndarray, T: float) -> np.ndarray:
    return (1.0 - tau / (2.0 * T)) * np.exp(-tau / T)


def fitted_time_scale(x: np.ndarray, model, T_guess: float) -> float:
    """The T (s) whose closed-form correlation best fits the sample's over lags 0 .. 3 T
    (least squares over a 0.1 % grid): the filter's L / V."""
    lags = int(3 * T_guess / DT)
    r, tau = acf(x, lags), DT * np.arange(lags + 1)
    grid = T_guess * np.linspace(0.5, 1.5, 1001)
    return float(grid[np.argmin([np.sum((r - model(tau, T)) ** 2) for T in grid])])


def test_dryden_variance_and_integral_scales_over_a_long_run(turbulent_run):
    _, run = turbulent_run
    wind = np.asarray(run["c.wind.velocity"])[500:]          # after the filters' transient
    assert np.asarray(run["c.velocity"])[-1] == pytest.approx((V, 0.0, 0.0))
    var = wind.var(axis=0)
    # 2000 s over T = 1..2 s: the variance's sampling error is about 3 to 5 %
    assert var == pytest.approx(np.square(SIGMA), rel=0.12)
    # (seeds 11-14 give variances within 7 %, time scales within 17 %: 1000 T of record)
    # the correlations' time scales, fitted to the closed forms R_u = exp(-tau/T) and
    # R_v = (1 - tau/2T) exp(-tau/T) (integral scales T and T/2: in space L_u and L_v / 2)
    T_u, T_w = LENGTH[0] / V, LENGTH[2] / V
    assert fitted_time_scale(wind[:, 0], longitudinal, T_u) == pytest.approx(T_u, rel=0.25)
    assert fitted_time_scale(wind[:, 1], transverse, T_u) == pytest.approx(T_u, rel=0.25)
    assert fitted_time_scale(wind[:, 2], transverse, T_w) == pytest.approx(T_w, rel=0.25)
    # the correlation at one time scale, against its closed form (sampling error ~0.03)
    assert acf(wind[:, 0], 100)[100] == pytest.approx(math.exp(-1.0), abs=0.08)
    assert acf(wind[:, 1], 100)[100] == pytest.approx(0.5 * math.exp(-1.0), abs=0.08)
    # the pitot feels it: true airspeed = V - u (the gust along the tube)
    air = np.asarray(run["c.pitot.airspeed"])[500:]
    assert air == pytest.approx([pitot(V - u) for u in wind[:, 0]], abs=1e-9)


def test_turbulence_is_reproduced_by_its_seed_and_scaled_live(turbulent_run):
    sim, run = turbulent_run
    flow = FlowField(turbulence=Dryden(sigma=SIGMA, length=LENGTH, heading=(1, 0, 0)),
                     live=True)
    world = world_with(flow, velocity=(V, 0.0, 0.0))
    again = Sim(world, DT, seed=11, parameters=flow.live_parameters(world))
    first = np.asarray(again.run(2.0, record=["c.wind.velocity"])["c.wind.velocity"])
    assert first == pytest.approx(np.asarray(run["c.wind.velocity"])[: first.shape[0]],
                                  abs=1e-12)
    other = Sim(world_with(FlowField(turbulence=Dryden(sigma=SIGMA, length=LENGTH)),
                           velocity=(V, 0.0, 0.0)), DT, seed=12)
    assert not np.allclose(np.asarray(other.run(2.0, record=["c.wind.velocity"])
                                      ["c.wind.velocity"]), first)
    again.set_parameters(flow.settings(world, turbulence_scale=0.0))
    assert again.step()["c.wind.velocity"] == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
