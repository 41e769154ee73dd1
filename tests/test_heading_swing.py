"""Why the heading swings: a limit cycle of the paper's saturated heading law, checked by physics.

Around hover the yaw axis is (Iz - Nrdot) r' = N(delta) - |Nrr| |r| r with N_r = 0 (the paper's
linear hull terms are negligible), and law (8) with the paper's K_r = 0 closes it through heading
alone: the linearised loop K_psi N'(0) / ((Iz - Nrdot) s^2) has its phase at -180 deg at every
frequency, a phase margin of exactly 0, and every delay makes it negative. The loop's delays are the
controller's hold (Ts / 2), the compass's hold seen by the controller (T_compass / 2 when the
compass is the slower) and the one communication step h a co-simulation loop lags: in all
tau = max(T_compass, Ts) / 2 + h. A heading disturbance then grows until the quadratic yaw drag,
whose describing function is the damping 8 |Nrr| R / (3 pi) at yaw-rate amplitude R, and the
saturated curvature differential (kappa_turn) balance it. Harmonic balance of the loop
N1(A) / A e^{-j w tau} / (j w (j w I + D_eq)) = -1 gives two equations,

    tan(w tau) = 8 |Nrr| A / (3 pi I),    N1(A) / A = I w^2 / cos(w tau),

for the heading amplitude A and frequency w, N1(A) the fundamental of the yaw moment of the
saturated law (the controller and fins models themselves) for a heading error A sin. The runs
below must follow that: the same swing with ideal sensors after a heading step (the dive alone
never disturbs the heading, hence the ideal dive's 1e-40 deg), twice the swing with the
realistic sensors' 5 Hz compass even with every noise turned off, and the noisy realistic dive at
the noise-free amplitude: the noise only starts the limit cycle, it does not size it. The paper's
yaw-rate feedback K_r adds phase atan(K_r w / K_psi): the noise-free heading keeps swinging exactly
while the linear phase margin stays negative.
"""
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import cosim
from fmus.controller.model import SPECS as CONTROLLER
from fmus.controller.model import Controller
from fmus.fins.model import QuasiSteadyFins
from fmus.sensors.model import SPECS as IDEAL_SENSORS
from fmus.sensors.model_realistic import SPECS as REALISTIC_SENSORS
from fmus.vehicle.model import SPECS as VEHICLE

STEP = 0.2  # rad, the heading command that disturbs the ideal dive
SETTLED = 15.0  # s, from when the swing is measured
QUIET = {f"sensors.{name}": 0.0 for name in
         ("gyro_noise_density", "accel_noise_density", "compass_noise_density", "depth_noise_density", "gyro_bias")}
TOLERANCE = 0.12  # describing function against the run: the swing is not a pure sine


def yaw_inertia():
    return VEHICLE["Iz"].default - VEHICLE["Nrdot"].default


def yaw_moment(heading_error, controller=Controller("gen2"), fins=QuasiSteadyFins("gen2")):
    """N (N.m) the controller's law (8) and the fins make in hover for a heading error (rad), K_r = 0."""
    curvature = controller.heading_law(-heading_error, 0.0, 0.0, 0.0)
    return fins.body_forces(*fins.fin_forces((0.0,) * 4, curvature, 0.0))[5]


def fundamental(amplitude, points=720):
    """N1(A): the first harmonic of the yaw moment for a heading error A sin(theta)."""
    sines = np.sin(np.linspace(0.0, 2.0 * math.pi, points, endpoint=False))
    return 2.0 * float(np.mean([yaw_moment(amplitude * s) * s for s in sines]))


def loop_delay(T_compass, step=0.01):
    return max(T_compass, CONTROLLER["Ts"].default) / 2.0 + step


def limit_cycle(tau):
    """(A rad, f Hz) of the harmonic balance above for a loop delay tau (s)."""
    inertia, drag = yaw_inertia(), -VEHICLE["Nrr"].default

    def amplitude(w):
        return 3.0 * math.pi * inertia * math.tan(w * tau) / (8.0 * drag)

    def balance(w):
        return fundamental(amplitude(w)) / amplitude(w) - inertia * w * w / math.cos(w * tau)

    w = brentq(balance, 0.01, 0.99 * math.pi / (2.0 * tau))
    return amplitude(w), w / (2.0 * math.pi)


def phase_margin(tau, K_r=0.0):
    """deg, of the loop linearised at hover, N'(0) (1 + K_r s / K_psi) e^{-s tau} / (I s^2) (N_r = 0),
    N'(0) the yaw moment per rad of heading error through law (8) and the fins."""
    slope = (yaw_moment(1e-5) - yaw_moment(-1e-5)) / 2e-5  # K_psi N'(0), N.m/rad
    K_psi, inertia = CONTROLLER["K_psi"].default, yaw_inertia()
    crossover = brentq(lambda w: slope * math.hypot(1.0, K_r * w / K_psi) / (inertia * w * w) - 1.0, 1e-3, 1e3)
    return math.degrees(math.atan(K_r * crossover / K_psi) - crossover * tau)


def swing(result, command):
    """(half peak-to-peak of the heading error in rad, frequency in Hz by zero crossings, share of
    the time the curvature differential is saturated) after SETTLED."""
    data = result.results
    later = data["time"] >= SETTLED
    error = data["vehicle.psi"][later] - command
    centred = error - error.mean()
    crossings = np.count_nonzero(np.diff(np.signbit(centred)))
    duration = data["time"][later][-1] - data["time"][later][0]
    turn = CONTROLLER["kappa_hover"].default + CONTROLLER["kappa_turn"].default
    saturated = np.maximum(data["controller.kappa_LF"], data["controller.kappa_RF"])[later] > turn - 1e-6
    return (error.max() - error.min()) / 2.0, crossings / (2.0 * duration), float(np.mean(saturated))


@pytest.fixture(scope="module")
def realistic_ssp(tmp_path_factory):
    return cosim.build(tmp_path_factory.mktemp("realistic"), use={"sensors": "realistic"})


def test_the_paper_heading_loop_has_no_phase_margin_at_hover():
    assert VEHICLE["Nr"].default == 0.0 and CONTROLLER["K_r"].default == 0.0
    assert phase_margin(0.0) == pytest.approx(0.0, abs=1e-9)  # a double integrator under P control
    ideal, realistic = (phase_margin(loop_delay(s["T_compass"].default)) for s in (IDEAL_SENSORS, REALISTIC_SENSORS))
    assert -7.0 < ideal < -4.0 and -18.0 < realistic < -15.0  # the 5 Hz compass triples the lag
    assert phase_margin(loop_delay(REALISTIC_SENSORS["T_compass"].default), K_r=1.0) > 5.0  # Fig. 12's damping


def _check(result, command, T_compass):
    amplitude, frequency, saturated = swing(result, command)
    predicted_amplitude, predicted_frequency = limit_cycle(loop_delay(T_compass))
    assert amplitude == pytest.approx(predicted_amplitude, rel=TOLERANCE)
    assert frequency == pytest.approx(predicted_frequency, rel=TOLERANCE)
    assert saturated > 0.5  # a relay-like cycle: the commands sit at their limits most of the time
    return amplitude


def test_ideal_sensors_swing_after_a_heading_step_as_the_describing_function_says(built_ssp):
    result = cosim.run("dive", ssp=built_ssp, overrides={"controller.psi_com": STEP}, write_files=False)
    amplitude = _check(result, STEP, IDEAL_SENSORS["T_compass"].default)
    assert math.degrees(amplitude) > 4.0  # no settling: the ideal dive's 1e-40 deg is only the lack of a kick


def test_the_compass_hold_not_the_noise_sets_the_realistic_swing(built_ssp, realistic_ssp):
    T_compass = REALISTIC_SENSORS["T_compass"].default
    quiet = cosim.run("dive", ssp=realistic_ssp, overrides={**QUIET, "controller.psi_com": STEP}, write_files=False)
    amplitude = _check(quiet, STEP, T_compass)
    ideal, *_ = swing(cosim.run("dive", ssp=built_ssp, overrides={"controller.psi_com": STEP,
                                                                   "sensors.T_compass": T_compass},
                                write_files=False), STEP)
    assert ideal == pytest.approx(amplitude, rel=0.02)  # the hold alone, without resolution or noise
    noisy, _, saturated = swing(cosim.run("dive", ssp=realistic_ssp, write_files=False), 0.0)
    assert noisy == pytest.approx(limit_cycle(loop_delay(T_compass))[0], rel=0.15) and saturated > 0.5


@pytest.mark.parametrize("sensors, K_r", [("realistic", 0.5), ("ideal", 0.5), ("realistic", 1.0)])
def test_yaw_rate_feedback_ends_the_swing_where_the_phase_margin_turns_positive(sensors, K_r, built_ssp,
                                                                                realistic_ssp):
    specs, ssp = (REALISTIC_SENSORS, realistic_ssp) if sensors == "realistic" else (IDEAL_SENSORS, built_ssp)
    margin = phase_margin(loop_delay(specs["T_compass"].default), K_r)
    result = cosim.run("dive", ssp=ssp, overrides={**QUIET, "controller.psi_com": STEP, "controller.K_r": K_r},
                       write_files=False)
    amplitude, _, saturated = swing(result, STEP)
    if margin < 0.0:  # the linear loop unstable: the cycle stays, smaller than without K_r
        assert 2.0 < math.degrees(amplitude) < math.degrees(limit_cycle(loop_delay(specs["T_compass"].default))[0])
    else:  # stable: the heading settles to within the compass's 0.1 deg resolution and a decaying rest
        assert math.degrees(amplitude) < 0.3 and saturated == 0.0


def test_the_model_card_and_readme_quote_this_analysis():
    root = Path(__file__).resolve().parents[1]
    card, readme = (" ".join((root / name).read_text(encoding="utf-8").split())  # lines joined
                    for name in ("docs/model.md", "README.md"))
    fast, slow = (loop_delay(s["T_compass"].default) for s in (IDEAL_SENSORS, REALISTIC_SENSORS))
    for tau in (fast, slow):
        amplitude, frequency = limit_cycle(tau)
        quoted = f"{math.degrees(amplitude):.1f} deg at {frequency:.2f} Hz"
        assert quoted in card and quoted in readme
    margins = [phase_margin(fast), phase_margin(slow), phase_margin(slow, K_r=0.5), phase_margin(slow, K_r=1.0),
               phase_margin(fast, K_r=0.5)]
    for margin in margins:
        assert f"{margin:+.1f} deg" in card
