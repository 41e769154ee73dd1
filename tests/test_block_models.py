"""Physics and contract tests of the fins, sensors and controller block models.

Expected values are the paper's numbers (eq. 5, Fig. 5, sec. III.B, eq. 7) or
follow from geometry and sign conventions worked out by hand (Fossen body axes:
x forward, y starboard, z down); none is a snapshot of the models' output.
"""
import math
import re

import numpy as np
import pytest

from fmus.common import marine
from fmus.controller.model import Controller, wrap_angle
from fmus.fins.model import QuasiSteadyFins, zero_thrust_curvature
from fmus.sensors.model import Sensors, quantize
from fmus.vehicle.model import Vehicle

DEG = math.pi / 180.0
TWO_PI = 2.0 * math.pi
LF, LB, RF, RB = range(4)
X, Y, Z, K, M, N = range(6)

FINS = QuasiSteadyFins()
FIN_P = FINS.params
KAPPA_ZERO = zero_thrust_curvature(*FINS.coefficients)   # hover gait: no still-water thrust


def tau_of(phi, kappa, U=0.0, fins=FINS):
    return fins.body_forces(*fins.fin_forces(phi, kappa, U))


# =================================================================== fins
def test_lift_is_eq5():
    """f_L = -0.0038 N/deg * Phi_bias; 45 deg -> -0.171 N per fin (paper: -0.17 N)."""
    for phi in (-45.0, -10.0, 0.0, 7.5, 45.0):
        _, lift = FINS.fin_forces(np.full(4, phi), np.full(4, 0.5), 0.0)
        assert np.allclose(lift, -0.0038 * phi, rtol=1e-12, atol=0)
    _, lift = FINS.fin_forces(np.full(4, 45.0), np.zeros(4), 0.0)
    assert np.allclose(lift, -0.171, rtol=1e-12, atol=0)


@pytest.mark.parametrize("kappa, thrust", [
    (1.0, 1.76),     # full forward gait, Fig. 5
    (0.0, -0.7),     # full reverse gait, sec. III.B
    (0.4, 0.7),      # forward gait with 60 % less curvature balances it, sec. III.B
])
def test_still_water_thrust_points(kappa, thrust):
    t, _ = FINS.fin_forces(np.zeros(4), np.full(4, kappa), 0.0)
    assert np.allclose(t, thrust, rtol=0, atol=1e-12)


def test_thrust_decreases_linearly_with_flow_speed():
    speeds = np.array([0.0, 0.3, 0.6, 0.9, 1.2])
    for kappa in (0.0, 0.4, 1.0):
        thrust = np.array([FINS.fin_forces(np.zeros(4), np.full(4, kappa), U)[0][0] for U in speeds])
        slope = np.diff(thrust) / np.diff(speeds)
        assert np.all(slope < 0)                                          # decreases
        assert np.allclose(slope, slope[0], rtol=1e-10, atol=0)           # linearly
        assert np.allclose(np.diff(thrust, 2), 0.0, rtol=0, atol=1e-12)   # zero curvature in U
        assert slope[0] == pytest.approx(FIN_P["thrust_flow_slope"], rel=1e-10)  # same for every gait


def test_thrust_law_is_increasing_on_0_1():
    kappa = np.linspace(0.0, 1.0, 1001)
    thrust = FINS.still_water_thrust(kappa)
    assert np.all(np.diff(thrust) > 0)
    assert thrust[0] == pytest.approx(-0.7, abs=1e-12)
    assert thrust[-1] == pytest.approx(1.76, abs=1e-12)
    # exactly one zero-thrust curvature, between reverse and balance gaits
    assert 0.0 < KAPPA_ZERO < 0.4
    assert FINS.still_water_thrust(KAPPA_ZERO) == pytest.approx(0.0, abs=1e-12)


def test_non_monotonic_thrust_law_is_refused():
    with pytest.raises(ValueError, match=r"thrust_balance = 1\.7.*not increasing"):
        QuasiSteadyFins(thrust_balance=1.7)


def test_commands_saturate():
    limit = FIN_P["Phi_max"]
    assert limit == 45.0
    t_hi, l_hi = FINS.fin_forces(np.full(4, 80.0), np.full(4, 1.7), 0.0)
    t_lo, l_lo = FINS.fin_forces(np.full(4, -80.0), np.full(4, -0.3), 0.0)
    t_1, l_max = FINS.fin_forces(np.full(4, limit), np.ones(4), 0.0)
    t_0, l_min = FINS.fin_forces(np.full(4, -limit), np.zeros(4), 0.0)
    assert np.array_equal(t_hi, t_1) and np.array_equal(l_hi, l_max)
    assert np.array_equal(t_lo, t_0) and np.array_equal(l_lo, l_min)
    phi, kappa = FINS.saturate([-100.0, -45.0, 20.0, 46.0], [-1.0, 0.0, 0.5, 2.0])
    assert np.array_equal(phi, [-45.0, -45.0, 20.0, 45.0])
    assert np.array_equal(kappa, [0.0, 0.0, 0.5, 1.0])


@pytest.mark.parametrize("phi", [45.0, 20.0, -30.0])
def test_equal_stroke_bias_is_pure_heave(phi):
    out = FINS.outputs(np.full(4, phi), np.full(4, KAPPA_ZERO), 0.0)
    assert out["Z"] == pytest.approx(4 * 0.0038 * phi, rel=1e-12)   # Phi > 0 pushes down (z down)
    for name in ("X", "Y", "K", "M", "N"):
        assert abs(out[name]) <= 1e-12, name


def test_yaw_gait_is_a_pure_starboard_turn():
    """Left fins forward gait at kappa 0.4, right fins full reverse: each fin ~0.7 N."""
    out = FINS.outputs(np.zeros(4), np.array([0.4, 0.4, 0.0, 0.0]), 0.0)
    assert out["X"] == pytest.approx(0.0, abs=1e-12)
    assert out["N"] == pytest.approx(4 * 0.7 * 0.15, rel=1e-10)
    assert out["N"] > 0                                  # nose to starboard
    for name in ("Y", "Z", "K", "M"):
        assert abs(out[name]) <= 1e-12, name


def test_fin_moment_signs():
    front = tau_of([10.0, 0.0, 10.0, 0.0], np.full(4, KAPPA_ZERO))
    assert front[M] < 0                      # down force ahead of the CG: nose down
    left = tau_of([10.0, 10.0, 0.0, 0.0], np.full(4, KAPPA_ZERO))
    assert left[K] < 0                       # down force on the port side: port down
    assert front[M] == pytest.approx(-2 * 0.0038 * 10 * FIN_P["x_F"], rel=1e-12)
    assert left[K] == pytest.approx(2 * 0.0038 * 10 * FIN_P["y_L"], rel=1e-12)


@pytest.mark.parametrize("name, value", [("Phi_max", 0.0), ("kappa_balance", 1.0),
                                         ("thrust_reverse", 0.1), ("k_lift", float("nan"))])
def test_fin_bad_parameters(name, value):
    with pytest.raises(ValueError, match=rf"parameter {name} = {re.escape(repr(value))}"):
        QuasiSteadyFins(**{name: value})


# ================================================================ sensors
def truth_at(t):
    """A smooth, non-trivial true motion."""
    return dict(p=0.1 * math.sin(3 * t), q=0.2 * math.cos(2 * t), r=0.3 + t,
                fx=0.5 * t, fy=-0.2 + t * t, fz=-9.81 + 0.1 * t,
                psi=0.4 + 2.0 * t, depth=0.5 + 0.3 * t)


def test_ideal_sensors_hold_exact_values_between_sample_instants():
    periods = dict(T_gyro=0.01, T_accel=0.02, T_compass=0.05, T_depth=0.1)
    s = Sensors(**periods)
    call = 0.005
    for i in range(81):
        t = i * call
        out = s.sample(t, truth_at(t))
        expect = {}
        for channel, period in periods.items():
            n = round(period / call)
            expect[channel] = truth_at(((i // n) * n) * call)   # truth at the last sample instant
        g, a, c, d = (expect[k] for k in ("T_gyro", "T_accel", "T_compass", "T_depth"))
        assert (out["gyro_p"], out["gyro_q"], out["gyro_r"]) == pytest.approx((g["p"], g["q"], g["r"]), abs=1e-15)
        assert (out["acc_x"], out["acc_y"], out["acc_z"]) == pytest.approx((a["fx"], a["fy"], a["fz"]), abs=1e-15)
        assert out["heading"] == pytest.approx(c["psi"] % TWO_PI, abs=1e-12)
        assert out["depth_m"] == pytest.approx(d["depth"], abs=1e-15)


@pytest.mark.parametrize("phi, theta", [(0.0, 0.0), (20 * DEG, 20 * DEG), (-35 * DEG, 10 * DEG),
                                        (170 * DEG, -60 * DEG), (5 * DEG, -85 * DEG)])
def test_tilt_from_accelerometer_at_rest(phi, theta):
    g = 9.81
    f = -np.array(marine.gravity_in_body(phi, theta, g))    # at rest the specific force is -g in body axes
    out = Sensors().sample(0.0, dict(p=0, q=0, r=0, fx=f[0], fy=f[1], fz=f[2], psi=0.0, depth=0.0))
    assert out["roll"] == pytest.approx(phi, abs=1e-12)
    assert out["pitch"] == pytest.approx(theta, abs=1e-12)


def test_tilt_from_vehicle_at_rest_through_the_sensors():
    vehicle = Vehicle(phi0=25 * DEG, theta0=-15 * DEG, psi0=1.0, volume=Vehicle().params["m"] / 1000.0)
    out = vehicle.outputs(np.zeros(6))
    reading = Sensors().sample(0.0, dict(p=out["p"], q=out["q"], r=out["r"], fx=out["fx"],
                                         fy=out["fy"], fz=out["fz"], psi=out["psi"], depth=out["depth"]))
    assert reading["roll"] == pytest.approx(25 * DEG, abs=1e-12)
    assert reading["pitch"] == pytest.approx(-15 * DEG, abs=1e-12)
    assert reading["heading"] == pytest.approx(1.0, abs=1e-12)
    assert math.hypot(reading["acc_x"], reading["acc_y"], reading["acc_z"]) == pytest.approx(9.81, rel=1e-12)


@pytest.mark.parametrize("psi", [0.0, 0.3, -0.1, 7.0, -3 * math.pi, TWO_PI, -TWO_PI, 1e-17, -1e-17, -1e-300])
def test_heading_wrapped_to_0_2pi(psi):
    heading = Sensors().measure_heading(psi)
    assert 0.0 <= heading < TWO_PI
    # same direction as psi
    assert math.cos(heading) == pytest.approx(math.cos(psi), abs=1e-12)
    assert math.sin(heading) == pytest.approx(math.sin(psi), abs=1e-12)


def noisy_run(seed, samples=200):
    s = Sensors(seed=seed, gyro_noise_density=0.002, accel_noise_density=0.01,
                compass_noise_density=0.005, depth_noise_density=0.001)
    readings = []
    for i in range(samples):
        t = i * 0.01
        readings.append(list(s.sample(t, truth_at(0.0)).values()))
    return np.array(readings)


def test_noise_is_reproducible_by_seed():
    a, b, c = noisy_run(7), noisy_run(7), noisy_run(8)
    assert np.array_equal(a, b)
    assert not np.any(np.all(a == c, axis=0))    # every channel differs with another seed


def test_noise_has_the_stated_standard_deviation():
    """sigma = density * sqrt(1 / (2 T)): white noise over the band up to Nyquist."""
    density, T, n = 0.002, 0.01, 3000
    s = Sensors(seed=3, gyro_noise_density=density, T_gyro=T)
    truth = dict(truth_at(0.0), p=0.0, q=0.0, r=0.0)
    samples = np.array([[s.sample(i * T, truth)[k] for k in ("gyro_p", "gyro_q", "gyro_r")]
                        for i in range(n)])
    sigma = density * math.sqrt(1.0 / (2.0 * T))
    assert np.std(samples) == pytest.approx(sigma, rel=0.05)          # ~7 standard errors
    assert abs(np.mean(samples)) < 5 * sigma / math.sqrt(samples.size)
    # independent axes: sample correlation well below 4 / sqrt(n)
    corr = np.corrcoef(samples.T)
    assert np.max(np.abs(corr - np.eye(3))) < 4 / math.sqrt(n)


def test_depth_quantization_gives_multiples_of_the_resolution():
    resolution = 0.01
    s = Sensors(depth_resolution=resolution)
    rng = np.random.default_rng(5)
    for i, depth in enumerate(rng.uniform(0.0, 3.0, 200)):
        reading = s.sample(i * 0.01, dict(truth_at(0.0), depth=depth))["depth_m"]
        steps = reading / resolution
        assert abs(steps - round(steps)) < 1e-9
        assert abs(reading - depth) <= 0.5 * resolution + 1e-12


def test_quantize_clips_to_range_and_bias_adds():
    assert [quantize(x, 0.0, 20.0) for x in (-30.0, 3.0, 30.0)] == [-20.0, 3.0, 20.0]
    assert [quantize(x, 0.5, 0.0) for x in (-0.75, 0.25, 1.25, 1.3)] == [-1.0, 0.0, 1.0, 1.5]  # half to even
    s = Sensors(gyro_bias=0.01, gyro_range=1.0)
    out = s.sample(0.0, dict(truth_at(0.0), p=0.2, q=5.0, r=-5.0))
    assert (out["gyro_p"], out["gyro_q"], out["gyro_r"]) == pytest.approx((0.21, 1.0, -1.0), abs=1e-15)


@pytest.mark.parametrize("name, value", [("T_gyro", 0.0), ("gyro_noise_density", -1.0), ("seed", 1.5)])
def test_sensor_bad_parameters(name, value):
    with pytest.raises(ValueError, match=rf"parameter {name} = {re.escape(repr(value))}"):
        Sensors(**{name: value})


# ============================================================= controller
CTRL = Controller()
CP = CTRL.params


def inputs(**values):
    u = dict(depth=CP["z_com"], roll=0.0, pitch=0.0, p=0.0, q=0.0, heading=CP["psi_com"], r=0.0)
    u.update(values)
    return u


def test_depth_error_drives_all_fins_down_equally():
    """Paper: K_z = 3 deg/cm; 1 cm too shallow -> +3 deg on every fin -> downward force."""
    phi, _ = CTRL.compute(inputs(depth=CP["z_com"] - 0.01))
    assert np.allclose(phi, 3.0, rtol=1e-9, atol=0)
    assert tau_of(phi, np.full(4, KAPPA_ZERO))[Z] > 0          # toward the commanded depth
    phi, _ = CTRL.compute(inputs(depth=CP["z_com"] + 0.01))
    assert np.allclose(phi, -3.0, rtol=1e-9, atol=0)


def test_pitch_feedback_sign():
    theta, q = 0.05, 0.02
    phi, _ = CTRL.compute(inputs(pitch=theta, q=q))
    d = CP["K_theta"] * theta + CP["K_q"] * q
    assert np.allclose(phi, [d, -d, d, -d], rtol=1e-12, atol=0)   # front more, back less
    assert tau_of(phi, np.full(4, KAPPA_ZERO))[M] < 0              # nose-up -> nose-down moment


def test_roll_feedback_sign():
    roll, p = 0.05, 0.02
    phi, _ = CTRL.compute(inputs(roll=roll, p=p))
    d = CP["K_phi"] * roll + CP["K_p"] * p
    assert np.allclose(phi, [d, d, -d, -d], rtol=1e-12, atol=0)   # left more, right less
    assert tau_of(phi, np.full(4, KAPPA_ZERO))[K] < 0              # starboard-down -> port-down moment


def test_stroke_bias_saturates():
    phi, _ = CTRL.compute(inputs(depth=CP["z_com"] - 1.0))
    assert np.array_equal(phi, np.full(4, CP["Phi_max"]))
    phi, _ = CTRL.compute(inputs(depth=CP["z_com"] + 1.0))
    assert np.array_equal(phi, np.full(4, -CP["Phi_max"]))
    phi, _ = CTRL.compute(inputs(pitch=1.0))
    assert np.array_equal(phi, [45.0, -45.0, 45.0, -45.0])


def test_hover_with_no_heading_error_is_zero_thrust():
    _, kappa = CTRL.compute(inputs())
    assert np.allclose(kappa, CP["kappa_hover"], rtol=0, atol=0)
    # the controller's hover curvature is the fins' zero-thrust curvature
    assert CP["kappa_hover"] == pytest.approx(KAPPA_ZERO, abs=1e-9)
    assert np.allclose(FINS.fin_forces(np.zeros(4), kappa, 0.0)[0], 0.0, rtol=0, atol=1e-9)


def test_saturated_turn_is_the_yaw_test_gait():
    kappa = np.array(CTRL.compute(inputs(heading=CP["psi_com"] - 1.0))[1])   # heading error +1 rad
    assert kappa[[LF, LB]] == pytest.approx(FIN_P["kappa_balance"], abs=1e-9)
    assert np.array_equal(kappa[[RF, RB]], [0.0, 0.0])
    tau = tau_of(np.zeros(4), kappa)
    assert tau[X] == pytest.approx(0.0, abs=1e-8)
    assert tau[N] == pytest.approx(4 * 0.7 * 0.15, rel=1e-8)       # nose to starboard: psi grows
    kappa = np.array(CTRL.compute(inputs(heading=CP["psi_com"] + 1.0))[1])   # the other way
    assert np.array_equal(kappa[[LF, LB]], [0.0, 0.0])
    assert tau_of(np.zeros(4), kappa)[N] < 0


def test_heading_error_takes_the_short_way_round():
    c = Controller(psi_com=10 * DEG)
    _, kappa = c.compute(dict(inputs(), heading=350 * DEG))        # 20 deg to starboard, not 340 to port
    assert kappa[LF] > kappa[RF]


def test_forward_speed_feed_forward():
    _, kappa = Controller(u_com=CP["u_max"]).compute(inputs())
    assert np.allclose(kappa, 1.0, rtol=0, atol=1e-15)             # full forward gait at u_max
    _, kappa = Controller(u_com=0.5 * CP["u_max"]).compute(inputs())
    assert np.allclose(kappa, CP["kappa_hover"] + 0.5 * (1 - CP["kappa_hover"]), rtol=1e-12, atol=0)


@pytest.mark.parametrize("angle, expected", [
    (math.pi, math.pi), (-math.pi, math.pi), (3 * math.pi, math.pi), (0.0, 0.0),
    (0.1, 0.1), (-0.1, -0.1), (TWO_PI + 0.1, 0.1), (-TWO_PI - 0.1, -0.1), (math.pi + 0.1, -math.pi + 0.1)])
def test_wrap_angle(angle, expected):
    wrapped = wrap_angle(angle)
    assert -math.pi < wrapped <= math.pi
    assert wrapped == pytest.approx(expected, abs=1e-12)


def test_wrap_angle_pi_exactly():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi


def test_outputs_change_only_at_sample_instants():
    Ts = CP["Ts"]
    c = Controller()
    call = 0.01
    per = round(Ts / call)
    for i in range(51):
        t = i * call
        u = inputs(depth=0.3 + 0.01 * i, heading=0.02 * i)   # changes at every call
        out = c.sample(t, u)
        last = (i // per) * per                              # the last multiple of Ts
        phi, kappa = Controller().compute(inputs(depth=0.3 + 0.01 * last, heading=0.02 * last))
        assert [out[f"Phi_bias_{f}"] for f in ("LF", "LB", "RF", "RB")] == pytest.approx(list(phi), abs=1e-12)
        assert [out[f"kappa_{f}"] for f in ("LF", "LB", "RF", "RB")] == pytest.approx(list(kappa), abs=1e-12)


def test_open_loop_passes_saturated_commands():
    c = Controller(open_loop=True)
    u = inputs()
    u.update({"Phi_cmd_LF": 60.0, "Phi_cmd_LB": -60.0, "Phi_cmd_RF": 12.5, "Phi_cmd_RB": -45.0,
              "kappa_cmd_LF": -0.2, "kappa_cmd_LB": 1.3, "kappa_cmd_RF": 0.5, "kappa_cmd_RB": 0.0})
    out = c.sample(0.0, u)
    assert [out[f"Phi_bias_{f}"] for f in ("LF", "LB", "RF", "RB")] == [45.0, -45.0, 12.5, -45.0]
    assert [out[f"kappa_{f}"] for f in ("LF", "LB", "RF", "RB")] == [0.0, 1.0, 0.5, 0.0]


@pytest.mark.parametrize("name, value", [("Ts", 0.0), ("Phi_max", -1.0), ("kappa_hover", 1.5)])
def test_controller_bad_parameters(name, value):
    with pytest.raises(ValueError, match=rf"parameter {name} = {re.escape(repr(value))}"):
        Controller(**{name: value})
