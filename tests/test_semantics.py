"""Co-simulation semantics the review asked to pin down: feedthrough, metrics, refusals."""
import math

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

import cosim
from cosim.errors import ScenarioError
from cosim.scenario import metrics
from fmus.vehicle.model import Vehicle


def _slave(path, name):
    md = read_model_description(str(path))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave, {v.name: v.valueReference for v in md.modelVariables}


def test_declared_feedthrough_follows_inputs_without_a_step(built_fmus):
    fins, vr = _slave(built_fmus["fins"], "fins_feedthrough")
    fins.setReal([vr["kappa_LF"]], [1.0])
    assert fins.getReal([vr["thrust_LF"]]) == [pytest.approx(1.76)]          # N, Fig. 5
    fins.setReal([vr["Phi_bias_RB"]], [45.0])
    assert fins.getReal([vr["lift_RB"]]) == [pytest.approx(-0.171)]          # N, eq. 5
    vehicle, vv = _slave(built_fmus["vehicle"], "vehicle_feedthrough")
    vehicle.setReal([vv["fin_Z"]], [0.684])
    (wdot,) = vehicle.getReal([vv["wdot"]])
    assert wdot == pytest.approx(0.684 / Vehicle().M[2][2], rel=1e-9)  # Z / (m - Zwdot), at rest
    assert vehicle.getReal([vv["z"]]) == [0.0]  # the state moves only in doStep


def test_sampled_blocks_hold_their_outputs_between_steps(built_fmus):
    sensors, vr = _slave(built_fmus["sensors"], "sensors_held")
    sensors.setReal([vr["depth"]], [0.3])
    assert sensors.getReal([vr["depth_m"]]) == [0.0]  # held until the next sample, in doStep
    sensors.doStep(0.0, 0.01)
    assert sensors.getReal([vr["depth_m"]]) == [pytest.approx(0.3)]


def test_completion_time_and_overshoot_either_way_round():
    t = np.linspace(0, 10, 1001)
    turn = -math.pi * np.clip(t / 5, 0, 1.1)  # turns the "wrong" way and overshoots by 10 %
    assert math.isnan(metrics.completion_time(t, turn, 0.0, math.pi))
    assert metrics.completion_time(t, turn, 0.0, math.pi, either_way=True) == pytest.approx(4.5, abs=0.011)
    assert metrics.overshoot(t, turn, 0.0, math.pi, either_way=True) == pytest.approx(0.1, abs=1e-9)
    assert math.isnan(metrics.overshoot(t, 0.5 * turn, 0.0, math.pi, either_way=True))  # never near


def test_completion_time_starts_from_the_value_at_the_command():
    t = np.linspace(0, 10, 1001)
    stuck = np.zeros_like(t)
    with pytest.raises(ValueError, match="already at the target"):
        metrics.completion_time(t, stuck, 5.0, 0.0)


def test_stop_time_must_be_whole_steps():
    with pytest.raises(ScenarioError, match="not a whole number of communication steps"):
        cosim.run("dive", stop_time=1.0, step_size=0.007)


def test_planar_vehicle_warns_about_ignored_out_of_plane_forces():
    result = cosim.run("heave_gen2", use={"vehicle": "planar"}, stop_time=0.5)
    assert any("ignores out-of-plane inputs" in w and "fin_Z" in w for w in result.warnings)
    assert np.all(result.results["vehicle.depth"] == 0.0)
