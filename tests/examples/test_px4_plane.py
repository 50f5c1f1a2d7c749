"""examples/px4_plane.py's flight physics against closed forms from its wing coefficients:
the trimmed glide (its ratio and speed from the lift and drag at the trim angle of attack), the
stall (the lift curve's peak and the stall speed), and the runway (it rests on its wheels, and
its takeoff roll has the closed-form distance)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import px4_plane as P
from manta import Sim
from manta.ir import quat_to_matrix

DT = 0.004


def fuselage(v_body) -> tuple[float, float]:
    """(lift, drag) of the fuselage's per-axis quadratic drag at body air velocity v_body."""
    k = 0.5 * P.RHO * 0.02 * 0.4
    f = -k * v_body * np.abs(v_body)
    speed = np.linalg.norm(v_body)
    up = np.array([-v_body[2], 0.0, v_body[0]]) / speed      # perpendicular, in x-z, upward
    return float(f @ up), float(-f @ v_body / speed)


def lift_and_drag(alpha: float, speed: float) -> tuple[float, float]:
    """The closed form: q sum(CL S), q sum(CD S) of the surfaces, plus the fuselage (N)."""
    q = 0.5 * P.RHO * speed * speed
    cls, cds = P.aero_coefficients(alpha)
    v_body = speed * np.array([math.cos(alpha), 0.0, -math.sin(alpha)])
    lf, df = fuselage(v_body)
    return q * cls + lf, q * cds + df


@pytest.fixture(scope="module")
def glide():
    sim = Sim(P.build(noise=False), dt=DT)
    sim.reset(P.launch(height=150.0, speed=15.0))
    return sim.run(45.0)


def test_the_trimmed_glide_has_the_closed_form_glide_ratio_and_speed(glide):
    a = P.flight_angles(glide)
    late = glide.t > 35.0                       # the phugoid has died out
    alpha, speed = a["alpha"][late].mean(), a["speed"][late].mean()
    assert np.ptp(a["alpha"][late]) < 2e-3 and np.ptp(a["speed"][late]) < 0.05, "steady"
    lift, drag = lift_and_drag(alpha, speed)
    v = glide["plane.velocity"][late]
    ratio = np.hypot(v[:, 0], v[:, 1]).mean() / -v[:, 2].mean()
    assert ratio == pytest.approx(lift / drag, rel=0.01)
    # a steady glide carries the weight: L^2 + D^2 = (m g)^2
    assert math.hypot(lift, drag) == pytest.approx(P.TOTAL_MASS * P.G, rel=0.01)
    assert abs(a["roll"][late]).max() < 1e-3, "wings level: nothing rolls it"
    # the glider trims with the wing at a small positive angle of attack, above the stall
    assert 0 < alpha + P.WING_INCIDENCE < math.radians(5) and speed > 3 * P.stall_speed()


def body_air(alpha: float, speed: float) -> dict[str, tuple]:
    """A level-winged plane at 100 m whose body sees the air at `alpha` (flying east)."""
    return {"plane.position": (0.0, 0.0, 100.0),
            "plane.velocity": (speed * math.cos(alpha), 0.0, -speed * math.sin(alpha))}


def with_cg_imu() -> Sim:
    """The plane with one more IMU at its centre of mass (the airframe and the four surfaces
    on their hinges): its specific force is the total aerodynamic force over the total mass,
    whatever angular acceleration the aerodynamic moment gives the body."""
    world = P.build(noise=False)
    craft = world.craft("plane")
    hinges = [np.asarray(s.transform) for s in craft.parts() if isinstance(s, P.Servo)]
    cg = P.SURFACE_MASS * np.sum(hinges, axis=0) / P.TOTAL_MASS
    craft.add(P.IMU("cg_imu", transform=tuple(cg)))
    return Sim(world, dt=DT)


def measured_lift_and_drag(sim: Sim, alpha: float, speed: float) -> tuple[float, float]:
    """The aerodynamic force the IMU at the centre of mass feels (specific force x mass: no
    thrust, no ground at 100 m), split along and across the air."""
    sim.reset(body_air(alpha, speed))
    f = np.asarray(sim.outputs["plane.cg_imu.accel"]) * P.TOTAL_MASS
    R = quat_to_matrix(np.asarray(sim.state["plane.attitude"]))
    v_body = R.T @ np.asarray(sim.state["plane.velocity"])
    up = np.array([-v_body[2], 0.0, v_body[0]]) / speed
    return float(f @ up), float(-f @ v_body / speed)


def test_full_up_elevator_keeps_most_of_the_gazebo_plugins_linear_authority():
    """The elevator is a Naca00xx flap at zero incidence on the tail: deflected by d (trailing
    edge up), its lift changes by q S_e CL_max (sin 2(a - d) - sin 2a), measured as the
    aircraft's lift change; at full travel that is over 70 % of the LiftDrag plugin's linear
    control_joint_rad_to_cl (-4 per rad on 0.01 m^2), where a flap carved out of the tail at its
    -0.2 rad incidence kept 42 % (past Naca00xx's 45 deg peak)."""
    sim = with_cg_imu()
    alpha, speed, d = -0.09, 12.0, P.SURFACE_TRAVEL
    q = 0.5 * P.RHO * speed ** 2
    lift_0, _ = measured_lift_and_drag(sim, alpha, speed)
    sim.reset({**body_air(alpha, speed), "plane.elevator.angle": d})
    f = np.asarray(sim.outputs["plane.cg_imu.accel"]) * P.TOTAL_MASS
    R = quat_to_matrix(np.asarray(sim.state["plane.attitude"]))
    v_body = R.T @ np.asarray(sim.state["plane.velocity"])
    lift_d = float(f @ (np.array([-v_body[2], 0.0, v_body[0]]) / speed))
    closed = q * P.ELEVATOR_AREA * P.CL_MAX * (math.sin(2 * (alpha - d)) - math.sin(2 * alpha))
    change = lift_d - lift_0
    assert change == pytest.approx(closed, rel=0.01)
    gazebo = q * -4.0 * d * 0.01
    assert change / gazebo > 0.7


def test_the_lift_curve_peaks_at_the_stall_and_carries_the_weight_at_the_stall_speed():
    sim = with_cg_imu()
    v_s = P.stall_speed()
    assert v_s == pytest.approx(math.sqrt(2 * 1.52 * 9.81 / (1.225 * 2.4 * 4.752798721 / 2)))
    stall = math.radians(45.0) - P.WING_INCIDENCE           # the wing at CL_max
    lifts = {}
    for deg in (-5.0, 0.0, 10.0, 30.0, 40.0, 45.0, 50.0, 60.0):
        alpha = stall + math.radians(deg - 45.0)
        lift, drag = measured_lift_and_drag(sim, alpha, v_s)
        closed = lift_and_drag(alpha, v_s)
        # (to 1e-3: the free-floating surfaces turn a little against the body's rotation)
        assert (lift, drag) == pytest.approx(closed, rel=1e-3, abs=1e-3), deg
        lifts[deg] = lift
    assert max(lifts, key=lifts.get) == 45.0, "past 45 deg the wing stalls: lift falls"
    # at the stall speed the wing's CL_max carries the weight (the tail adds or takes <1%)
    assert lifts[45.0] == pytest.approx(P.TOTAL_MASS * P.G, rel=0.01)
    # below it no angle of attack holds level flight
    slow = [measured_lift_and_drag(sim, stall + math.radians(d), 0.95 * v_s)[0]
            for d in (-10.0, -5.0, 0.0, 5.0, 10.0)]
    assert max(slow) < P.TOTAL_MASS * P.G


def resting_height(pitch: float) -> float:
    """The centre of mass's height (world z) with the main wheels on the runway at `pitch`
    (rad, nose up), their springs uncompressed."""
    x_main = P.WHEELS[1][1]
    return P.GROUND_Z - x_main * math.sin(pitch) - P.WHEEL_Z * math.cos(pitch)


def test_it_rests_on_its_wheels_and_rolls_freely():
    """On its three wheels at the closed-form attitude (the nose wheel 3.5 cm higher than the
    mains, 0.31 m ahead of them) and height, the springs' sag under 1.5 kg aside; then a push
    rolls it against its rolling resistance."""
    sim = Sim(P.build(noise=False), dt=DT)
    traj = sim.run(1.5)
    z = traj["plane.position"][-20:, 2]
    pitch = P.flight_angles(traj)["pitch"][-1]
    assert pitch == pytest.approx(P.GROUND_PITCH, abs=math.radians(0.2))
    assert np.ptp(z) < 1e-4 and resting_height(P.GROUND_PITCH) - 0.003 < z[-1] < \
        resting_height(P.GROUND_PITCH)
    # at rest the IMU reads gravity in the nose-down body
    assert traj["plane.imu.accel"][-1] == pytest.approx(
        (P.G * math.sin(pitch), 0.0, P.G * math.cos(pitch)), abs=0.05)
    # a push of 2 N along the runway against the wheels' rolling resistance C_rr m g and their
    # viscous friction c v: a = (2 - C_rr m g - c v) / m
    sim.reset()
    sim.run(1.0)
    thrust = 2.0
    sim.set_inputs({"plane.propeller.throttle": math.sqrt(thrust / P.MAX_THRUST)})
    traj = sim.run(2.0)
    v = traj["plane.velocity"][-1, 0]
    # the propeller's lapse takes thrust / V0 per m/s: an extra linear drag on the roll
    c = 3 * P.WHEEL_FRICTION + thrust / P.ZERO_THRUST_SPEED
    push = thrust - P.WHEEL_ROLLING_RESISTANCE * P.TOTAL_MASS * P.G
    closed = push / c * (1 - math.exp(-c * 2.0 / P.TOTAL_MASS))     # drag of the air aside
    assert v == pytest.approx(closed, rel=0.05)


def test_a_touchdown_on_the_wheels_is_critically_damped():
    """Dropped level onto its wheels at 1 m/s, the plane's heave on the three wheel springs
    (3 k) and dampers (3 c, critical: 3 c = 2 sqrt(3 k m)) follows the critically damped closed
    form about the loaded rest, x(t) = (x0 + (v0 + w x0) t) e^(-w t), w = sqrt(3 k / m): the
    deepest compression and the speed it comes back up at are the closed form's, and its wheels
    stay on the runway (the old, half-critical dampers bounced it off again)."""
    sim = Sim(P.build(noise=False), dt=0.001)
    sim.run(1.0)
    rest = float(sim.state["plane.position"][2])
    attitude = tuple(float(a) for a in sim.state["plane.attitude"])    # its ground attitude
    v0, above = 1.0, 0.002                       # wheels 2 mm above their unloaded contact
    w = math.sqrt(3 * P.WHEEL_STIFFNESS / P.TOTAL_MASS)
    sag = P.TOTAL_MASS * P.G / (3 * P.WHEEL_STIFFNESS)
    sim.reset({"plane.position": (0.0, 0.0, rest + sag + above), "plane.attitude": attitude,
               "plane.velocity": (0.0, 0.0, -v0)})
    traj = sim.run(0.5)
    z, vz = traj["plane.position"][:, 2], traj["plane.velocity"][:, 2]
    # the closed form from first contact: free fall over `above`, then x0 = sag above the rest
    v_contact = math.sqrt(v0 ** 2 + 2 * P.G * above)
    t = np.linspace(0.0, 0.5, 50001)
    x = (sag + (-v_contact + w * sag) * t) * np.exp(-w * t)
    v = np.gradient(x, t)
    assert z.min() - rest == pytest.approx(x.min(), rel=0.08)
    # it comes back up to its rest as the closed form does, and the wheels never leave the
    # runway again (they would above rest + sag): no bounce
    assert vz.max() == pytest.approx(v.max(), rel=0.15)
    after = int(np.argmin(z))
    assert z[after:].max() < rest + sag


def roll_distance(v0: float, v1: float, *, thrust: float, drag_k: float, friction: float
                  ) -> float:
    """Runway distance (m) from v0 to v1 m/s under constant thrust T, air drag k v^2 and the
    wheels' viscous friction c v: m v dv / ds = T - c v - k v^2 = k (r2 - v)(v - r1) with the
    roots r1 < 0 < r2, so s = (m / k) [A ln((r2 - v0) / (r2 - v1)) + B ln((v1 - r1) / (v0 - r1))]
    with A = r2 / (r2 - r1), B = r1 / (r2 - r1) (partial fractions)."""
    disc = math.sqrt(friction ** 2 + 4 * drag_k * thrust)
    r2, r1 = (-friction + disc) / (2 * drag_k), (-friction - disc) / (2 * drag_k)
    a, b = r2 / (r2 - r1), r1 / (r2 - r1)
    return P.TOTAL_MASS / drag_k * (a * math.log((r2 - v0) / (r2 - v1))
                                    + b * math.log((v1 - r1) / (v0 - r1)))


def test_the_takeoff_roll_has_the_closed_form_distance():
    """At a constant throttle the plane rolls down the runway as m dv/dt = T - c v - k v^2 (k
    from the surfaces' drag at the ground attitude, c the three wheels' viscous friction and the
    propeller's thrust lapse T / V0, and the wheels' rolling resistance C_rr (m g - L v^2) on
    the load the wing's lift L v^2 leaves them: T - C_rr m g and k - C_rr L): the distance
    between two speeds is the closed form's. Nose down on the runway the wing's lift is
    negative (L < 0): it presses the wheels down, and the plane leaves the runway only when
    the elevator rotates it (PX4's runway takeoff does)."""
    sim = Sim(P.build(noise=False), dt=DT)
    sim.run(1.0)                                    # settled on its wheels
    rest = float(sim.state["plane.position"][2])
    throttle = 0.25
    sim.set_inputs({"plane.propeller.throttle": throttle})
    traj = sim.run(6.0)
    x, z, v = (traj["plane.position"][:, 0], traj["plane.position"][:, 2],
               traj["plane.velocity"][:, 0])
    assert z.max() < rest + 1e-4, "the wheels stay on the runway"
    v0, v1 = 1.0, 0.95 * v[-1]                      # from 1 m/s: the motor lag long settled
    # per (m/s)^2 at the ground attitude: as the springs settle it on the roll (within 0.35 deg
    # of GROUND_PITCH), its mean over the speeds integrated
    rolling = (v >= v0) & (v <= v1)
    alpha = float(np.mean(P.flight_angles(traj)["alpha"][rolling]))
    assert alpha == pytest.approx(P.GROUND_PITCH, abs=math.radians(0.5))
    lift_1, drag_1 = lift_and_drag(alpha, 1.0)
    assert lift_1 < 0
    rolled = np.interp(v1, v, x) - np.interp(v0, v, x)
    thrust = P.MAX_THRUST * throttle ** 2
    # the propeller's lapse, T (1 - v / V0), adds T / V0 to the linear term
    crr = P.WHEEL_ROLLING_RESISTANCE
    closed = roll_distance(v0, v1, thrust=thrust - crr * P.TOTAL_MASS * P.G,
                           drag_k=drag_1 - crr * lift_1,
                           friction=3 * P.WHEEL_FRICTION + thrust / P.ZERO_THRUST_SPEED)
    # 2 %: the attitude drifts 0.3 deg over the roll, and C_rr times the lift it changes is
    # half the quadratic term; the closed form holds it at its mean
    assert rolled == pytest.approx(closed, rel=0.02)


def test_its_main_writes_the_glide_plot(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr("sys.argv", ["px4_plane", "--out", str(tmp_path), "--duration", "3"])
    P.main()
    assert (tmp_path / "px4_plane.png").stat().st_size > 10_000
    assert "glide ratio" in capsys.readouterr().out


def banked_turn(sim: Sim, *, bank: float, altitude: float, speed: float):
    """Inputs holding `bank` rad (right wing down), `altitude` m and `speed` m/s: attitude
    loops on the surfaces (signs as PX4's: TE up pitches up, left TE down rolls right), the
    throttle for the speed."""
    def inputs(t, outputs):
        s = sim.state
        R = quat_to_matrix(np.asarray(s["plane.attitude"]))
        roll, pitch = math.atan2(R[2, 1], R[2, 2]), math.asin(R[2, 0])
        w, v = s["plane.angular_velocity"], s["plane.velocity"]
        pitch_sp = math.radians(2) + 0.05 * (altitude - s["plane.position"][2]) - 0.05 * v[2]
        elevator = 1.5 * (pitch_sp - pitch) + 0.3 * w[1]
        aileron = 1.0 * (bank - roll) - 0.2 * w[0]
        throttle = min(max(0.25 + 0.05 * (speed - float(np.linalg.norm(v))), 0.0), 0.6)
        clip = lambda x: max(-0.5, min(0.5, x))      # noqa: E731
        return {"plane.propeller.throttle": throttle, "plane.elevator.deflection_cmd":
                clip(elevator), "plane.left_aileron.deflection_cmd": clip(-aileron),
                "plane.right_aileron.deflection_cmd": clip(aileron),
                "plane.rudder.deflection_cmd": clip(0.3 * w[2])}
    return inputs


def test_a_steady_banked_turn_has_the_closed_form_radius():
    """Flown by attitude loops on its own surfaces, the plane circles with radius
    V^2 / (g tan(bank)): the lift tilted by the bank is the centripetal force."""
    sim = Sim(P.build(noise=False), dt=DT)
    sim.reset(P.launch(height=50.0, speed=15.0))
    traj = sim.run(30.0, inputs=banked_turn(sim, bank=math.radians(25), altitude=50.0,
                                            speed=15.0))
    late = traj.t > 18.0
    a = P.flight_angles(traj)
    p, v = traj["plane.position"][late], traj["plane.velocity"][late]
    assert np.ptp(p[:, 2]) < 0.5 and abs(np.mean(a["roll"][late]) - math.radians(25)) < 0.01
    speed = np.hypot(v[:, 0], v[:, 1]).mean()
    # the circle's centre by least squares, the radius from it
    centre = _circle_centre(p[:, :2])
    radius = np.linalg.norm(p[:, :2] - centre, axis=1)
    assert np.ptp(radius) < 0.02 * radius.mean(), "a circle"
    closed = speed ** 2 / (P.G * math.tan(np.mean(a["roll"][late])))
    assert radius.mean() == pytest.approx(closed, rel=0.02)


def _circle_centre(xy: np.ndarray) -> np.ndarray:
    """Least-squares centre of points on a circle: x^2 + y^2 = 2 a x + 2 b y + c."""
    A = np.column_stack([2 * xy[:, 0], 2 * xy[:, 1], np.ones(len(xy))])
    sol, *_ = np.linalg.lstsq(A, (xy ** 2).sum(axis=1), rcond=None)
    return sol[:2]
