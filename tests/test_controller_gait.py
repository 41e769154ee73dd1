"""The open-loop gait controller variant (controller=gait): interface, schedule
semantics (steps, ramps, sampling, saturation), malformed schedules, String
parameters through SSV and the master, and the paper's open-loop runs."""
import math

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import cosim
from cosim.catalog import VARIANTS
from cosim.errors import RunError
from cosim.fmu.build import build_fmu
from cosim.master.execution import Execution
from cosim.scenario import definition as scenarios
from cosim.system.interface import interface_mismatches
from cosim.system.ssd import SSD_TEMPLATE, load_system, parse_ssd
from cosim.system.ssv import read_ssv, write_ssv
from fmus.controller.model import FIN_NAMES
from fmus.controller.model_gait import SPECS, GaitController
from fmus.controller.slave import ControllerSlave

KAPPA_HOVER = SPECS["kappa_hover"].default
TS = SPECS["Ts"].default


@pytest.fixture(scope="module")
def gait_fmu(tmp_path_factory):
    return build_fmu(VARIANTS["controller"]["gait"], tmp_path_factory.mktemp("gait_fmu"))


@pytest.fixture(scope="module")
def gait_ssp(tmp_path_factory):
    return cosim.build(tmp_path_factory.mktemp("gait_ssp"), use={"controller": "gait"})


def commands(model):
    out = model.outputs()
    return [out[f"Phi_bias_{f}"] for f in FIN_NAMES], [out[f"kappa_{f}"] for f in FIN_NAMES]


def run_samples(model, stop, h=0.01, u=None):
    """{step index n: (Phi list, kappa list)} after model.sample(n h) for n h <= stop."""
    return {n: commands_after(model, n * h, u) for n in range(int(round(stop / h)) + 1)}


def commands_after(model, t, u=None):
    model.sample(t, u or {})
    return commands(model)


# -- the FMU -------------------------------------------------------------------
def test_fmu_valid_with_the_paper_controllers_interface(gait_fmu):
    assert validate_fmu(str(gait_fmu)) == []
    component = parse_ssd(SSD_TEMPLATE).components["controller"]
    assert interface_mismatches(component, gait_fmu) == []
    md = read_model_description(str(gait_fmu))
    variables = {v.name: v for v in md.modelVariables}
    for causality, ports in (("input", ControllerSlave.inputs), ("output", ControllerSlave.outputs)):
        assert {n for n, v in variables.items() if v.causality == causality} == {p.name for p in ports}
    gait = variables["gait"]
    assert (gait.type, gait.causality, gait.variability) == ("String", "parameter", "fixed")
    assert gait.start == SPECS["gait"].default


def test_string_parameters_through_ssv_and_the_master(gait_ssp, tmp_path):
    text = "0: all.kappa=hover; 1.5: LF.Phi=-20 ramp 0.5"
    write_ssv(tmp_path / "p.ssv", "p", {"gait": text, "Ts": 0.1}, SPECS)
    assert read_ssv(tmp_path / "p.ssv") == {"gait": text, "Ts": 0.1}
    assert SPECS["gait"].problem(text) is None and "is not a string" in SPECS["gait"].problem(1.0)
    execution = Execution(load_system(gait_ssp))
    try:
        execution.instantiate()
        slave = execution.slaves["controller"]
        assert slave.get_value("gait") == SPECS["gait"].default  # the bound .ssv's value
        slave.set_value("gait", text)
        assert slave.get_value("gait") == text
    finally:
        execution.terminate()


def test_malformed_schedule_fails_initialization_naming_gait(gait_ssp):
    scenario = scenarios.load("gait_yaw_then_heave")
    scenario.use = {}
    with pytest.raises(RunError, match=r"parameter gait: entry 2 '5: XX.Phi=3': unknown fin 'XX'"):
        cosim.run(scenario, overrides={"controller.gait": "0: LF.kappa=0.4; 5: XX.Phi=3"},
                  stop_time=1.0, ssp=gait_ssp)


# -- the schedule ----------------------------------------------------------------
def test_before_the_first_entry_hover_and_the_default_is_hover():
    model = GaitController(gait="3: all.Phi=5")
    assert commands_after(model, 0.0) == ([0.0] * 4, [KAPPA_HOVER] * 4)
    default = GaitController()
    for t in (0.0, 50.0, 1e4):
        assert commands_after(default, t) == ([0.0] * 4, [KAPPA_HOVER] * 4)


def test_steps_take_effect_at_the_first_sample_at_or_after_their_time():
    model = GaitController(gait="0: all.kappa=0.3; 1.02: LF.Phi=10 RB.kappa = hover; 2: all.Phi=-5 LB.Phi=7")
    samples = run_samples(model, 3.0)
    assert samples[0] == ([0.0] * 4, [0.3] * 4)
    assert samples[104] == ([0.0] * 4, [0.3] * 4)               # 1.04 s: the 1.02 s entry is not yet sampled
    assert samples[105] == ([10.0, 0.0, 0.0, 0.0], [0.3, 0.3, 0.3, KAPPA_HOVER])  # the 1.05 s sample
    assert samples[199][0] == [10.0, 0.0, 0.0, 0.0]
    assert samples[200][0] == [-5.0, 7.0, -5.0, -5.0]           # a step on a sample instant: at once
    assert samples[300] == ([-5.0, 7.0, -5.0, -5.0], [0.3, 0.3, 0.3, KAPPA_HOVER])
    # the sensor inputs and set points change nothing
    other = GaitController(gait="0: all.kappa=0.3; 1.02: LF.Phi=10 RB.kappa = hover; 2: all.Phi=-5 LB.Phi=7",
                           z_com=2.0, psi_com=1.0)
    u = {name: 1.0 for name in ("depth", "roll", "pitch", "heading", "p", "q", "r")}
    assert run_samples(other, 3.0, u=u) == samples


def test_ramps_start_from_the_command_at_their_time_and_are_sampled_and_held():
    model = GaitController(gait="0: all.kappa=0.2; 2: RB.kappa=0.6 LF.Phi=30 ramp 1; 2.5: LF.Phi=0 ramp 1")
    samples = run_samples(model, 4.0)
    assert samples[200][1][3] == pytest.approx(0.2) and samples[200][0][0] == pytest.approx(0.0)
    assert samples[225][1][3] == pytest.approx(0.3)             # 2.25 s: a quarter of the way
    assert samples[227][1][3] == pytest.approx(0.3)             # held between samples
    assert samples[230][1][3] == pytest.approx(0.32)
    assert samples[300][1][3] == pytest.approx(0.6) and samples[400][1][3] == pytest.approx(0.6)
    # LF.Phi ramps to 30 from 2 s, then from its 15 deg at 2.5 s back to 0 by 3.5 s
    assert samples[250][0][0] == pytest.approx(15.0)
    assert samples[300][0][0] == pytest.approx(7.5)
    assert samples[350][0][0] == pytest.approx(0.0, abs=1e-12)
    assert samples[300][1][:3] == [0.2, 0.2, 0.2]


def test_commands_saturate_like_the_paper_controller():
    model = GaitController(gait="0: all.Phi=90 LB.Phi=-60 RF.kappa=1.5 RB.kappa=-0.2; 1: all.Phi=0 ramp 2")
    assert commands_after(model, 0.0) == ([45.0, -45.0, 45.0, 45.0], [KAPPA_HOVER, KAPPA_HOVER, 1.0, 0.0])
    # the ramp starts from the saturated command (45 deg), not from the 90 written
    assert commands_after(model, 2.0)[0] == pytest.approx([22.5, -22.5, 22.5, 22.5])
    narrow = GaitController(gait="0: all.Phi=40 RB.Phi=-40", Phi_max=30.0)
    assert commands_after(narrow, 0.0)[0] == [30.0, 30.0, 30.0, -30.0]


@pytest.mark.parametrize("gait, entry, why", [
    ("0 all.kappa=0.4", "entry 1 '0 all.kappa=0.4'", "expected 'TIME: FIN.QUANTITY=VALUE"),
    ("0: all.kappa=0.4; 2: LX.kappa=1", "entry 2 '2: LX.kappa=1'", "unknown fin 'LX'"),
    ("0: all.phi=4", "entry 1 '0: all.phi=4'", "unknown quantity 'phi'"),
    ("0: LF.kappa=big", "entry 1 '0: LF.kappa=big'", "value 'big' is not a number"),
    ("0: LF.Phi=hover", "entry 1 '0: LF.Phi=hover'", "value 'hover' is not a number"),
    ("0: LF.Phi=inf", "entry 1 '0: LF.Phi=inf'", "is not finite"),
    ("2: all.Phi=1; 1: all.Phi=0", "entry 2 '1: all.Phi=0'", "before the previous entry's 2 s"),
    ("-1: all.Phi=1", "entry 1 '-1: all.Phi=1'", "negative"),
    ("x: all.Phi=1", "entry 1 'x: all.Phi=1'", "time 'x' is not a number"),
    ("0: all.Phi=1 ramp", "entry 1 '0: all.Phi=1 ramp'", "'ramp' needs a duration"),
    ("0: all.Phi=1 ramp -2", "entry 1 '0: all.Phi=1 ramp -2'", "ramp duration -2 s is negative"),
    ("0: all.Phi=1 ramp 2 LF.Phi=3", "entry 1 '0: all.Phi=1 ramp 2 LF.Phi=3'", "after the ramp"),
    ("0: ramp 2", "entry 1 '0: ramp 2'", "no assignment"),
    ("0: all.Phi", "entry 1 '0: all.Phi'", "is not an assignment"),
])
def test_malformed_schedules_raise_naming_gait_the_entry_and_why(gait, entry, why):
    with pytest.raises(ValueError) as raised:
        GaitController(gait=gait)
    message = str(raised.value)
    assert message.startswith("parameter gait: ") and entry in message and why in message, message


# -- the paper's open-loop runs through the gait controller ----------------------
def test_yaw_then_heave_gait_gives_the_papers_open_loop_rates():
    result = cosim.run("gait_yaw_then_heave")
    assert result.metrics["steady yaw rate"] == pytest.approx(37.0, rel=0.05)  # deg/s, Fig. 9
    assert result.metrics["steady heave rate"] == pytest.approx(3.1, rel=0.05)  # cm/s, Fig. 8
    data, t = result.results, result.results["time"]
    yaw, heave = t <= 10.0, t >= 10.01  # sampled at 10 s, seen after the step from 10 s
    assert set(data["controller.kappa_LF"][yaw]) == {0.4} and set(data["controller.kappa_RB"][yaw]) == {0.0}
    assert set(data["controller.Phi_bias_LF"][yaw]) == {0.0}
    assert set(data["controller.kappa_RF"][heave]) == {KAPPA_HOVER}
    assert set(data["controller.Phi_bias_RB"][heave]) == {45.0}
    assert math.isfinite(data["vehicle.depth"][-1])
