"""Line-of-sight guidance checked by its physics, not by snapshots.

* A vehicle that holds the LOS heading exactly at speed U on a straight leg in still
  water closes on it as de/dt = -U e / sqrt(Delta^2 + e^2), whose solution is
  F(e) = F(e0) - U t with F(e) = sqrt(Delta^2 + e^2) - Delta ln((Delta + sqrt(Delta^2 + e^2)) / |e|):
  the guidance model in a kinematic loop follows it to the integration's accuracy, and
  the co-simulated vehicle follows the same law on its own recorded speed while its
  heading loop keeps up with the command.
* In a constant current V across the leg plain LOS settles where the vehicle's speed
  through the water U cancels the drift, e = Delta V / sqrt(U^2 - V^2); integral LOS
  settles at e = 0, crabbing at -asin(V / U).
"""
import math

import numpy as np
import pytest

import cosim
from cosim.scenario.definition import Scenario
from fmus.guidance.model_waypoints import WaypointGuidance


def closed_form_F(e, lookahead):
    root = math.hypot(lookahead, e)
    return root - lookahead * math.log((lookahead + root) / abs(e))


def test_kinematic_loop_matches_the_closed_form():
    lookahead, speed, e0, dt = 4.0, 0.5, 3.0, 1e-3
    guidance = WaypointGuidance(waypoints=f"0 {e0} 0 {speed}; 500 {e0} 0 {speed}", lookahead=lookahead, Ts=dt)
    north, east = 0.0, 0.0  # e = east - e0 on a leg due north: the vehicle starts 3 m left of it
    for step in range(1, 20001):
        psi = guidance.sample((step - 1) * dt, north, east)["psi_cmd"]
        north, east = north + dt * speed * math.cos(psi), east + dt * speed * math.sin(psi)
        if step % 2000 == 0:
            t, e = step * dt, east - e0
            # the closed form's e at t: F is monotonic in |e|, solved by bisection
            target, low, high = closed_form_F(e0, lookahead) - speed * t, 1e-12, e0
            for _ in range(200):
                middle = 0.5 * (low + high)
                low, high = (middle, high) if closed_form_F(middle, lookahead) < target else (low, middle)
            assert abs(e) == pytest.approx(low, abs=2e-3), f"t = {t:g} s"
            assert e < 0  # approaches from its side, never crosses


def _run(stop_time, waypoints, overrides, use=None):
    scenario = Scenario(name="los", path=None, stop_time=stop_time, use=dict(use or {}))
    return cosim.run(scenario, overrides=overrides, waypoints=waypoints).results


def test_co_simulated_decay_follows_the_closed_form_on_the_recorded_speed():
    lookahead = 6.0
    data = _run(60.0, [(0, 3, 0, 0.3), (200, 3, 0, 0.3)], {"guidance.lookahead": lookahead})
    t, e, speed = data["time"], data["guidance.cross_track_error"], data["vehicle.u_r"]
    assert e[0] == pytest.approx(-3.0)
    predicted = np.empty_like(e)
    predicted[0] = e[0]
    for i in range(len(t) - 1):  # de/dt = -U e / sqrt(Delta^2 + e^2) along the run's own speed
        rate = -speed[i] * predicted[i] / math.hypot(lookahead, predicted[i])
        predicted[i + 1] = predicted[i] + (t[i + 1] - t[i]) * rate
    # while the heading loop keeps up with the LOS command (e from 3 m to 1.7 m), within 4 % of e0
    # (0.096 m measured: the vehicle starts on the leg's heading and first turns onto the LOS one)
    following = t <= 10.0
    assert np.max(np.abs(e - predicted)[following]) < 0.12
    assert abs(e[t >= 10.0][0]) < 0.6 * 3.0
    # then the heading loop's lag brings it in faster, with an overshoot, and it settles on the leg
    assert np.max(e) < 0.25 and np.max(np.abs(e[t >= 50.0])) < 0.2  # 0.21 and 0.17 m measured


@pytest.fixture(scope="module")
def cross_current():
    """Two 150 s runs north in a constant 0.1 m/s current towards east: plain and integral LOS."""
    current = {"environment.mean_N": 0.0, "environment.mean_E": 0.1}
    return {gain: _run(150.0, [(0, 0, 0, 0.3), (200, 0, 0, 0.3)], dict(current, **{"guidance.integral_gain": gain}),
                       use={"environment": "constant"}) for gain in (0.0, 0.5)}


def _steady(data, name):
    window = data["time"] >= 100.0
    return float(np.mean(data[name][window]))


def test_plain_los_settles_at_the_closed_form_offset(cross_current):
    data, lookahead, drift = cross_current[0.0], 2.0, 0.1
    speed = _steady(data, "vehicle.u_r")  # through the water, the fins' free-stream speed
    offset = lookahead * drift / math.sqrt(speed ** 2 - drift ** 2)
    assert offset == pytest.approx(0.38, abs=0.02)  # about 0.53 m/s through the water
    assert _steady(data, "guidance.cross_track_error") == pytest.approx(offset, rel=0.03)
    assert _steady(data, "vehicle.psi") == pytest.approx(-math.asin(drift / speed), abs=0.02)


def test_integral_los_drives_the_steady_offset_to_zero(cross_current):
    data, drift = cross_current[0.5], 0.1
    assert abs(_steady(data, "guidance.cross_track_error")) < 0.01
    speed = _steady(data, "vehicle.u_r")
    assert _steady(data, "vehicle.psi") == pytest.approx(-math.asin(drift / speed), abs=0.02)  # crabbing
