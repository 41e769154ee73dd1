"""The attitude terms of the paper's eq. (7) in closed loop: a disturbance that pitches or
rolls the vehicle (an external moment step, an off-centre mass) is held at the angle where
the hydrostatic and the fins' restoring moments balance it, as worked out here by hand.

Hand derivation (Fossen body axes, z down; fins at x_F, x_B = -x_F, y_L = -y_R):
eq. (7) adds +-(K_theta theta + K_q q) deg to the front/back fins and +-(K_phi phi + K_p p)
to the left/right; a fin's body-z force is -k_lift Phi = |k_lift| Phi, and its moments
about the origin are (r x F)_x = y F_z, (r x F)_y = -x F_z. Summed:

    M_fins = -2 |k_lift| (x_F - x_B) (K_theta theta + K_q q)
    K_fins = -2 |k_lift| (y_R - y_L) (K_phi phi + K_p p)

and the CB a distance BG above the CG adds -BG W sin(angle) (Fossen eq. 4.6). A steady
disturbance moment M_d is held where BG W sin(theta) + K_fin theta = M_d. Linearised,
I theta'' + c theta' + k theta = M_d, I = Iy - Mqdot, c = -Mq + 2 |k_lift| (x_F - x_B) K_q,
k = BG W + K_fin: the classic second-order step.

Most runs use the pure models in the master's exchange (cosim.reports.pure_loop, which gives the
master's results to the last bit, checked below); one runs the built FMUs through the master.
"""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

import cosim
from cosim.master.manipulators import Change
from cosim.reports import pure_loop
from cosim.scenario.definition import Scenario
from fmus.controller.model import SPECS as CONTROLLER_SPECS
from fmus.fins.model import SPECS as FIN_SPECS
from fmus.sensors.model import SPECS as SENSOR_SPECS
from fmus.vehicle.model import Vehicle

VEHICLE = Vehicle()
P = VEHICLE.params
FIN = {name: spec.default for name, spec in FIN_SPECS.items()}
GAIN = {name: spec.default for name, spec in CONTROLLER_SPECS.items()}
SENSOR = {name: spec.default for name, spec in SENSOR_SPECS.items()}
BGW = (P["zg"] - P["zb"]) * VEHICLE.W                  # hydrostatic stiffness, N m/rad
LIFT = abs(FIN["k_lift"])                              # N/deg
PITCH_ARM = FIN["x_F"] - FIN["x_B"]
ROLL_ARM = FIN["y_R"] - FIN["y_L"]
HOVER = {"controller.z_com": 0.0}                      # hold the surface, heading 0, no speed
RECORD = ["vehicle.theta", "vehicle.phi", "vehicle.psi", "vehicle.depth", "vehicle.u"]


def held_angle(disturbance, fin_stiffness, offset_weight=0.0):
    """The angle a where BG W sin(a) + K_fin a = M_d + offset_weight cos(a) (rad)."""
    balance = lambda a: BGW * math.sin(a) + fin_stiffness * a - disturbance - offset_weight * math.cos(a)
    return brentq(balance, -1.0, 1.0, xtol=1e-15)


def step_overshoot(inertia, damping, stiffness):
    """Fractional overshoot exp(-pi zeta / sqrt(1 - zeta^2)) of the linear second-order step."""
    zeta = damping / (2.0 * math.sqrt(stiffness * inertia))
    return math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta)) if zeta < 1.0 else 0.0


def pitch_fin_stiffness(gains=GAIN):
    return 2 * LIFT * PITCH_ARM * gains["K_theta"]        # N m/rad (K_theta in deg/rad)


def roll_fin_stiffness(gains=GAIN):
    return 2 * LIFT * ROLL_ARM * gains["K_phi"]


def check_pitch_step(results, moment, t_step, gains=GAIN):
    theta, t = results["vehicle.theta"], results["time"]
    expected = held_angle(moment, pitch_fin_stiffness(gains))
    inertia = P["Iy"] - P["Mqdot"]
    # Bound on the peak: the linear step response with the hull's damping -Mq alone. The sensors
    # and the controller hold their samples, delaying the fins' terms by at most
    # tau = Ts + T_accel; to first order a delayed stiffness K_fin theta(t - tau) is a negative
    # damping K_fin tau, smaller than what the K_q term adds, so the fins' net damping stays
    # positive; the quadratic Mqq only damps more.
    tau = GAIN["Ts"] + SENSOR["T_accel"]
    assert pitch_fin_stiffness(gains) * tau <= 2 * LIFT * PITCH_ARM * gains["K_q"]
    overshoot = step_overshoot(inertia, -P["Mq"], BGW + pitch_fin_stiffness(gains))
    assert theta[-1] == pytest.approx(expected, rel=1e-5)
    assert expected < theta.max() <= expected * (1 + overshoot)
    assert np.max(np.abs(theta[t <= t_step])) <= 1e-15       # at rest until the step (W = B to round-off)
    # a pure pitch: the fore-aft symmetric fins give no heave force, nothing rolls or yaws
    for name in ("vehicle.phi", "vehicle.psi", "vehicle.depth", "vehicle.u"):
        assert np.max(np.abs(results[name])) <= 1e-12, name
    return expected


@pytest.fixture(scope="module")
def pitch_step_through_the_fmus(built_ssp):
    scenario = Scenario(name="pitch_step", path=None, stop_time=20.0, parameters=dict(HOVER),
                        schedule=[Change(1.0, "vehicle", "ext_M", 0.1)], record_variables=list(RECORD))
    return cosim.run(scenario, ssp=built_ssp).results


def test_pitch_moment_step_is_held_by_eq7_through_the_fmus(pitch_step_through_the_fmus):
    expected = check_pitch_step(pitch_step_through_the_fmus, 0.1, 1.0)
    # eq. 7 stiffens the hydrostatics: without the fins the same moment pitches further
    assert expected < 0.8 * math.asin(0.1 / BGW)


def test_pure_loop_gives_the_masters_run_to_the_last_bit(pitch_step_through_the_fmus):
    pure = pure_loop.run(HOVER, 20.0, 0.01, [Change(1.0, "vehicle", "ext_M", 0.1)], RECORD)
    for name in ["time"] + RECORD:
        np.testing.assert_allclose(pure[name], pitch_step_through_the_fmus[name], rtol=0, atol=1e-15)


def test_without_attitude_gains_only_the_hydrostatics_hold_the_pitch():
    gains = dict(GAIN, K_theta=0.0, K_q=0.0)
    results = pure_loop.run(dict(HOVER, **{"controller.K_theta": 0.0, "controller.K_q": 0.0}), 24.0, 0.01,
                            [Change(1.0, "vehicle", "ext_M", 0.1)], RECORD)
    assert check_pitch_step(results, 0.1, 1.0, gains) == pytest.approx(math.asin(0.1 / BGW), rel=1e-12)


def test_roll_moment_step_is_held_by_eq7():
    """Roll: I = Ix - Kpdot is small and the fins' arm short; the peak stays within the linear
    bound with the hull's damping alone (as for pitch)."""
    results = pure_loop.run(HOVER, 8.0, 0.01, [Change(1.0, "vehicle", "ext_K", 0.1)], RECORD)
    phi = results["vehicle.phi"]
    expected = held_angle(0.1, roll_fin_stiffness())
    assert roll_fin_stiffness() * (GAIN["Ts"] + SENSOR["T_accel"]) <= 2 * LIFT * ROLL_ARM * GAIN["K_p"]
    overshoot = step_overshoot(P["Ix"] - P["Kpdot"], -P["Kp"], BGW + roll_fin_stiffness())
    assert phi[-1] == pytest.approx(expected, rel=1e-6)
    assert phi.max() <= expected * (1 + overshoot) + 1e-12
    for name in ("vehicle.theta", "vehicle.psi", "vehicle.depth"):
        assert np.max(np.abs(results[name])) <= 1e-12, name


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_off_centre_mass_is_trimmed_where_the_moments_balance(axis):
    """A CG 1 mm forward (or to starboard) of the origin: its weight's moment -x_g W cos(theta)
    (+y_g W cos(phi)) is held by the righting moments; the depth loop keeps the surface."""
    offset = 1e-3
    if axis == "pitch":
        overrides, angle, stiffness, weight = {"vehicle.xg": offset}, "vehicle.theta", pitch_fin_stiffness(), -1
        duration = 20.0
    else:
        overrides, angle, stiffness, weight = {"vehicle.yg": offset}, "vehicle.phi", roll_fin_stiffness(), 1
        duration = 6.0
    results = pure_loop.run(dict(HOVER, **overrides), duration, 0.01, (), RECORD)
    expected = held_angle(0.0, stiffness, weight * offset * VEHICLE.W)
    assert weight * expected > 0            # nose down for a forward CG, starboard down for a starboard one
    assert results[angle][-1] == pytest.approx(expected, rel=1e-5)
    # the offset CG couples roll and pitch accelerations into heave (M_RB's m S(r_g)): the
    # origin moves by some 10 um, which the depth loop (time constant about 4.5 s) takes back
    depth = np.abs(results["vehicle.depth"])
    assert depth.max() < 0.05 * offset and depth[-1] < 0.5 * depth.max()
    assert abs(results["vehicle.psi"][-1]) <= 1e-12


def test_closed_loop_converges_as_the_communication_step_shrinks():
    """Forward at half speed, turning and pitched by a moment step: the only first-order error
    of the exchange is the zero-order hold of the fins' flow speed U = u_r over a step (the
    sample instants of sensors and controller fall on every grid here, and RK4 inside the
    vehicle is accurate to 1e-9), so halving the step halves the difference."""
    schedule = [Change(1.0, "vehicle", "ext_M", 0.02), Change(1.0, "controller", "psi_com", 0.5)]
    parameters = dict(HOVER, **{"controller.u_com": 0.6})
    runs = {}
    for step in (0.01, 0.005, 0.0025):
        results = pure_loop.run(parameters, 8.0, step, schedule, RECORD)
        runs[step] = results[::int(round(0.05 / step))]        # the common 50 ms grid
    columns = ("vehicle.theta", "vehicle.psi", "vehicle.u", "vehicle.depth")
    coarse = {c: np.max(np.abs(runs[0.01][c] - runs[0.005][c])) for c in columns}
    fine = {c: np.max(np.abs(runs[0.005][c] - runs[0.0025][c])) for c in columns}
    for c in columns:
        assert 1.8 < coarse[c] / fine[c] < 2.2, c
    # size of the hold error: the thrust error 4 |slope| u' (h/2) acts on (m - Xudot) for at most
    # the run's length; between 10 and 5 ms the hold differs by a quarter of 10 ms
    u = runs[0.0025]["vehicle.u"]
    u_rate = np.max(np.abs(np.diff(u))) / 0.05
    bound = 4 * abs(FIN["thrust_flow_slope"]) * u_rate * (0.01 / 4) * 8.0 / (P["m"] - P["Xudot"])
    assert coarse["vehicle.u"] < bound
    assert u[-1] > 0.3 and abs(runs[0.0025]["vehicle.theta"][-1]) > 1e-3     # it did move
