"""The paper's numbers from real runs of the built FMUs through the master.

Open-loop steady states are calibration targets (cosim/derivation.py solves
them in closed form); these runs check that the built system reproduces them
end to end. The closed-loop numbers (dive, turn, damping) are predictions:
nothing was tuned to them.
"""
import math

import pytest

import cosim
from cosim.api import build


@pytest.fixture(scope="module")
def ssp_path(tmp_path_factory):
    return build(tmp_path_factory.mktemp("paper"))


@pytest.mark.parametrize("scenario, metric, paper", [
    ("heave_gen2", "steady heave rate", 3.1),      # cm/s, Fig. 8
    ("yaw_gen2", "steady yaw rate", 37.0),         # deg/s, Fig. 9
    ("surge_gen2", "max forward speed", 1.2),      # m/s, Fig. 13
    ("heave_gen1", "steady heave rate", 3.8),      # cm/s, Fig. 14
    ("yaw_gen1", "steady yaw rate", 41.0),         # deg/s, Fig. 15
    ("surge_gen1", "max forward speed", 0.41),     # m/s, Fig. 13
])
def test_open_loop_steady_states_within_5_percent(ssp_path, scenario, metric, paper):
    result = cosim.run(scenario, ssp=ssp_path)
    assert result.metrics[metric] == pytest.approx(paper, rel=0.05)


def test_yaw_gait_has_near_zero_net_surge(ssp_path):
    result = cosim.run("yaw_gen2", ssp=ssp_path)
    assert abs(result.metrics["mean surge speed"]) < 0.01  # m/s


def test_dive_prediction(ssp_path):
    result = cosim.run("dive", ssp=ssp_path, stop_time=30.0)
    assert result.metrics["dive: time to 90 % of 40 cm"] == pytest.approx(14.0, abs=2.0)  # s, Fig. 10
    assert result.metrics["dive: overshoot"] <= 15.0                                       # %
    assert result.metrics["dive: depth error 25-30 s"] <= 2.0                              # cm


def test_turn_prediction_and_yaw_rate_damping(ssp_path):
    plain = cosim.run("turn", ssp=ssp_path)
    damped = cosim.run("turn_damped", ssp=ssp_path)
    assert plain.metrics["turn: time to 90 % of 180 deg"] == pytest.approx(6.0, abs=1.0)  # s, Fig. 11
    assert damped.metrics["turn: overshoot"] < plain.metrics["turn: overshoot"]            # Fig. 12
    assert math.isfinite(damped.metrics["turn: time to 90 % of 180 deg"])
