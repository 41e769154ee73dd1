"""The built FMUs as an FMI host sees them: model descriptions, behaviour
against the pure models, error reporting, several FMUs in one process,
standalone use and reproducible builds.

The instances are driven through fmpy's FMU2Slave, in this process except
for a smoke run and the standalone run in child processes. Notes on
pythonfmu 0.7.0 that shape these tests:

* its logger forwards messages to the host only when the instance was created
  with loggingOn = fmi2True (or after fmi2SetDebugLogging), whatever their
  status, so the instances here are made with logging on;
* a Python exception in a slave becomes fmi2Fatal, and pythonfmu then
  releases the instance's Python objects without forgetting them: a later
  fmi2Terminate calls into the freed object and fmi2FreeInstance releases them
  a second time, either of which can crash the process. FMI 2.0 forbids any
  further call after fmi2Fatal anyway, so such an instance is abandoned here,
  never terminated or freed.
"""
import inspect
import math
import os
import shutil
import subprocess
import sys
import zipfile
from ctypes import byref
from pathlib import Path

import numpy as np
import pytest
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Discard,
    fmi2Error,
    fmi2Fatal,
)
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu

from cosim.catalog import DEFAULT_VARIANTS, VARIANTS
from cosim.fmu.build import build_fmus
from fmus.controller.model import Controller
from fmus.environment.model import Current
from fmus.fins.model import FIN_NAMES, QuasiSteadyFins
from fmus.sensors.model import Sensors
from fmus.vehicle.model import FORCE_NAMES, Vehicle

REPO = Path(__file__).resolve().parents[1]
HOSTS = Path(__file__).with_name("hosts")  # the child-process hosts
BLOCKS = ("vehicle", "fins", "sensors", "controller", "environment", "guidance")
FILE_NAMES = {"vehicle": "UuvVehicle.fmu", "fins": "UuvFins.fmu",
              "sensors": "UuvSensors.fmu", "controller": "UuvController.fmu",
              "environment": "UuvEnvironment.fmu", "guidance": "UuvGuidance.fmu"}
TOL = 1e-12
ABANDONED = []  # instances that returned fmi2Fatal (see the module docstring)


def close(actual, expected):
    return math.isclose(actual, expected, rel_tol=TOL, abs_tol=TOL)


def assert_outputs_match(actual, expected, context):
    assert set(actual) == set(expected), context
    bad = {name: (actual[name], expected[name]) for name in expected
           if not close(actual[name], expected[name])}
    assert not bad, f"{context}: FMU != model for {bad}"


# -- an FMU instance with a log-capturing logger -------------------------------

def make_callbacks(records):
    """fmi2CallbackFunctions whose logger appends (status, category, message)."""
    def logger(environment, instance_name, status, category, message):
        records.append((status, (category or b"").decode(), (message or b"").decode()))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(callbacks))  # formats the variadic message natively, as fmpy does
    return callbacks


class Instance:
    """One FMU2Slave instance: values by variable name, logs in ``self.logs``."""

    def __init__(self, unzipdir, name):
        self.unzipdir = str(unzipdir)
        self.md = read_model_description(self.unzipdir)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.output_names = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.logs = []
        self.callbacks = make_callbacks(self.logs)  # kept alive with the instance
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fatal = False
        self.freed = False
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)

    def vr(self, name):
        return self.variables[name].valueReference

    def set(self, **values):
        for name, value in values.items():
            kind = self.variables[name].type
            if kind == "Real":
                self.fmu.setReal([self.vr(name)], [float(value)])
            elif kind == "Integer":
                self.fmu.setInteger([self.vr(name)], [int(value)])
            elif kind == "Boolean":
                self.fmu.setBoolean([self.vr(name)], [bool(value)])
            else:
                raise TypeError(f"{name}: {kind}")

    def get(self, names):
        return dict(zip(names, self.fmu.getReal([self.vr(n) for n in names])))

    def outputs(self):
        return self.get(self.output_names)

    def _call(self, function, *args, **kwargs):
        try:
            return function(*args, **kwargs)
        except FMICallException as error:
            if error.status == fmi2Fatal:
                self.fatal = True
            raise

    def initialize(self, start_time=0.0, **values):
        """setupExperiment, enterInitializationMode, set ``values``, exitInitializationMode."""
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self._call(self.fmu.exitInitializationMode)

    def step(self, t, h):
        self._call(self.fmu.doStep, currentCommunicationPoint=t, communicationStepSize=h)

    def errors(self):
        return [message for status, _, message in self.logs if status == fmi2Error]

    def free(self):
        """Terminate and free; an instance that returned fmi2Fatal is abandoned instead."""
        if self.freed:
            return
        self.freed = True
        if self.fatal:
            ABANDONED.append(self)  # keep its callbacks alive; never call it again
            return
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.fixture(autouse=True)
def _restore_sys_path():
    """Each pythonfmu instance puts its resources folder on sys.path; take them off again."""
    saved = list(sys.path)
    yield
    sys.path[:] = saved


@pytest.fixture(scope="module")
def process_safe(built_fmus):
    """None when several instances run in one child process (tests/hosts/several_instances.py), else
    what went wrong. Run before any instance in this process: should several instances crash (pythonfmu
    0.7.0 did without the entry template's fix), every in-process test below errors with this report
    instead of the crash taking the whole pytest session down."""
    completed = subprocess.run([sys.executable, str(HOSTS / "several_instances.py")] +
                               [str(built_fmus[b]) for b in BLOCKS],
                               capture_output=True, text=True, timeout=120)
    if completed.returncode == 0 and "SMOKE OK" in completed.stdout:
        return None
    return (f"several FMU instances in one process failed (exit code {completed.returncode}); "
            f"stderr:\n{completed.stderr[-3000:]}")


def test_several_instances_in_a_child_process(process_safe):
    assert process_safe is None, process_safe


@pytest.fixture(scope="module")
def unzipped(built_fmus, tmp_path_factory, process_safe):
    """{block: folder} of the built FMUs, extracted once for this module."""
    if process_safe is not None:
        pytest.fail(f"not run in this process: {process_safe}")
    root = tmp_path_factory.mktemp("unzipped")
    return {block: extract(str(path), unzipdir=str(root / block)) for block, path in built_fmus.items()}


@pytest.fixture
def instances(process_safe):
    """Factory ``open(unzipdir, name)`` of instances freed at teardown, even when a test fails."""
    if process_safe is not None:
        pytest.fail(f"not run in this process: {process_safe}")
    opened = []

    def open_instance(unzipdir, name):
        instance = Instance(unzipdir, name)
        opened.append(instance)
        return instance

    yield open_instance
    for instance in reversed(opened):
        instance.free()


# -- 1. model descriptions ------------------------------------------------------

def test_built_fmu_files(built_fmus):
    assert set(built_fmus) == set(BLOCKS)
    for block, path in built_fmus.items():
        assert Path(path).name == FILE_NAMES[block]
        assert Path(path).is_file()


@pytest.mark.parametrize("block", BLOCKS)
def test_model_description_valid_with_units_and_descriptions(built_fmus, block):
    path = str(built_fmus[block])
    assert validate_fmu(path) == []
    md = read_model_description(path)
    assert md.coSimulation is not None
    assert md.coSimulation.modelIdentifier == FILE_NAMES[block][:-4]
    assert md.description
    defined = {unit.name for unit in md.unitDefinitions}
    assert defined
    used = set()
    for variable in md.modelVariables:
        assert variable.description and variable.description.strip(), f"{variable.name} has no description"
        if variable.type == "Real":
            assert variable.unit, f"Real {variable.name} has no unit"
            assert variable.unit in defined, f"{variable.name}: unit {variable.unit!r} not in UnitDefinitions"
            used.add(variable.unit)
    assert defined == used, f"unused unit definitions {defined - used}"
    causalities = {v.causality for v in md.modelVariables}
    # the environment is the only block without inputs: the water depends on nothing of the vehicle's;
    # the set-point guidance the only one without parameters: it leaves the set points to the controller
    assert {"environment": {"output", "parameter"}, "guidance": {"input", "output"}}.get(
        block, {"input", "output", "parameter"}) <= causalities


# -- 2. FMU == pure model -------------------------------------------------------

def test_vehicle_matches_model(unzipped, instances):
    fmu = instances(unzipped["vehicle"], "vehicle")
    inputs = {"fin_Z": 0.684, "fin_N": 0.1}
    fmu.initialize(**inputs)
    model = Vehicle()
    tau = np.array([inputs.get(f"fin_{n}", 0.0) for n in FORCE_NAMES])
    assert_outputs_match(fmu.outputs(), model.outputs(tau), "vehicle at t = 0")
    h = 0.01
    for k in range(200):
        fmu.step(k * h, h)
        model.step(h, tau)
        assert_outputs_match(fmu.outputs(), model.outputs(tau), f"vehicle at t = {(k + 1) * h:g}")
    final = fmu.outputs()
    assert final["z"] > 0.0 and final["psi"] > 0.0  # it dives and turns: the inputs arrived
    assert fmu.errors() == []


def test_vehicle_parameters_reach_the_model(unzipped, instances):
    fmu = instances(unzipped["vehicle"], "vehicle_heavy")
    values = {"m": 16.2, "u0": 0.3, "theta0": 0.05}
    inputs = {"fin_X": 0.5, "ext_M": -0.02, "current_E": 0.1}
    fmu.initialize(**values, **inputs)
    model = Vehicle(**values)
    tau = np.array([0.5, 0, 0, 0, -0.02, 0])
    current = np.array([0.0, 0.1, 0.0])
    assert_outputs_match(fmu.outputs(), model.outputs(tau, current), "vehicle at t = 0")
    for k in range(20):
        fmu.step(k * 0.05, 0.05)
        model.step(0.05, tau, current)
    assert_outputs_match(fmu.outputs(), model.outputs(tau, current), "vehicle at t = 1")


def fins_commands(k):
    """Assorted fin commands and flow speed at step k (some beyond the saturation limits)."""
    phi = [40 * math.sin(0.3 * k + i) for i in range(4)]
    kappa = [0.5 + 0.6 * math.cos(0.2 * k + 2 * i) for i in range(4)]
    return phi, kappa, 0.05 * (k % 13) - 0.1


def fins_inputs(phi, kappa, U):
    values = {f"Phi_bias_{f}": phi[i] for i, f in enumerate(FIN_NAMES)}
    values.update({f"kappa_{f}": kappa[i] for i, f in enumerate(FIN_NAMES)})
    values["U"] = U
    return values


def test_fins_match_model(unzipped, instances):
    fmu = instances(unzipped["fins"], "fins")
    model = QuasiSteadyFins()
    fmu.initialize(**fins_inputs(*fins_commands(0)))
    assert_outputs_match(fmu.outputs(), model.outputs(*fins_commands(0)), "fins at t = 0")
    for k in range(1, 40):
        fmu.set(**fins_inputs(*fins_commands(k)))
        fmu.step((k - 1) * 0.02, 0.02)
        assert_outputs_match(fmu.outputs(), model.outputs(*fins_commands(k)), f"fins at step {k}")
    assert fmu.errors() == []


def test_fins_parameters_reach_the_model(unzipped, instances):
    fmu = instances(unzipped["fins"], "fins_tuned")
    values = {"k_lift": -0.005, "thrust_forward": 2.0, "Phi_max": 30.0, "z_P": 0.02}
    commands = ([10.0, -35.0, 20.0, 5.0], [0.1, 0.9, 0.4, 1.0], 0.3)
    fmu.initialize(**values, **fins_inputs(*commands))
    assert_outputs_match(fmu.outputs(), QuasiSteadyFins(**values).outputs(*commands), "fins at t = 0")


def truth(k):
    """True motion at step k for the sensors."""
    t = 0.01 * k
    return {"p": 0.1 * math.sin(t), "q": -0.05 * math.cos(2 * t), "r": 0.2 * t,
            "fx": 0.3 * math.sin(3 * t), "fy": -0.2 * t, "fz": -9.81 + 0.1 * math.cos(t),
            "psi": 0.5 + 1.3 * t, "depth": 0.1 + 0.02 * k}


SENSOR_PARAMETERS = {"seed": 7, "T_compass": 0.05, "T_depth": 0.1, "gyro_noise_density": 0.002,
                     "accel_noise_density": 0.01, "gyro_bias": 0.001, "depth_resolution": 0.001,
                     "compass_hard_iron_x": 0.05, "depth_noise_density": 0.0005}


def test_sensors_match_model(unzipped, instances):
    fmu = instances(unzipped["sensors"], "sensors")
    fmu.initialize(**SENSOR_PARAMETERS, **truth(0))
    assert_outputs_match(fmu.outputs(), Sensors(**SENSOR_PARAMETERS).sample(0.0, truth(0)), "sensors at t = 0")
    model = Sensors(**SENSOR_PARAMETERS)
    h = 0.01
    held_depths = set()
    for k in range(100):
        fmu.set(**truth(k))
        fmu.step(k * h, h)
        expected = model.sample(k * h, truth(k))
        actual = fmu.outputs()
        assert_outputs_match(actual, expected, f"sensors at step {k}")
        held_depths.add(actual["depth_m"])
    assert len(held_depths) == 10  # depth sampled every 0.1 s: held in between
    assert fmu.errors() == []


def test_environment_matches_model_with_retuning(unzipped, instances):
    """The default (still-water) FMU with a Gauss-Markov fluctuation set is the pure model,
    step by step; a tunable mean set between steps shows at once."""
    values = {"sigma_N": 0.05, "sigma_E": 0.02, "sigma_D": 0.005, "tau_c": 5.0, "mean_N": 0.1, "seed": 4}
    fmu = instances(unzipped["environment"], "environment")
    fmu.initialize(**values)
    model = Current(**values)
    assert_outputs_match(fmu.outputs(), model.outputs(), "environment at t = 0")
    h = 0.02
    for k in range(200):
        if k == 100:
            fmu.set(mean_E=0.3)
            model.retune({"mean_E": 0.3})
            assert_outputs_match(fmu.outputs(), model.outputs(), "environment after retuning")
        fmu.step(k * h, h)
        if k == 0:
            model.advance_to(0.0)
        model.advance_to((k + 1) * h)
        assert_outputs_match(fmu.outputs(), model.outputs(), f"environment at step {k}")
    assert model.samples == 40      # 4 s at T_sample = 0.1 s: sampled and held between
    assert fmu.errors() == []


def controller_inputs(k):
    t = 0.01 * k
    return {"depth": 0.3 + 0.2 * math.sin(t), "roll": 0.02 * math.cos(3 * t), "pitch": -0.03 * t,
            "heading": 0.4 * math.sin(0.5 * t), "p": 0.01, "q": -0.02 * math.sin(t), "r": 0.05 * t}


def test_controller_matches_model_with_retuning(unzipped, instances):
    fmu = instances(unzipped["controller"], "controller")
    values = {"Ts": 0.03, "u_com": 0.4, "psi_com": 0.2}
    fmu.initialize(**values, **controller_inputs(0))
    model = Controller(**values)
    model.stroke_bias, model.curvature = model.compute(controller_inputs(0))
    assert_outputs_match(fmu.outputs(), model.outputs(), "controller at t = 0")
    h = 0.01
    for k in range(150):
        if k == 60:  # tunable set point and gain changed mid-run
            fmu.set(z_com=0.8, K_z=150.0)
            model.retune({"z_com": 0.8, "K_z": 150.0})
        fmu.set(**controller_inputs(k))
        fmu.step(k * h, h)
        expected = model.sample(k * h, controller_inputs(k))
        actual = fmu.outputs()
        assert_outputs_match(actual, expected, f"controller at step {k}")
    assert fmu.get(["z_com", "K_z"]) == {"z_com": 0.8, "K_z": 150.0}
    # the retuning took effect: the old set point gives other commands for the same inputs
    untuned = Controller(**values)
    untuned.sample(0.0, controller_inputs(149))
    assert any(not close(actual[name], value) for name, value in untuned.outputs().items())
    assert fmu.errors() == []


# -- 3. faults -------------------------------------------------------------------

BAD_PARAMETERS = [
    ("vehicle", "m", -1.0, ["-1"]),
    ("vehicle", "Ix", 0.0, ["0"]),
    ("vehicle", "m", float("nan"), ["nan"]),
    ("sensors", "T_gyro", 0.0, ["0"]),
    ("controller", "Ts", 0.0, ["0"]),
]


def assert_refuses_to_run(fmu, what):
    """A failed instance gives no results: its next fmi2DoStep fails (fmi2Discard or worse);
    fmi2GetReal returns finite last-valid values and logs the failure at fmi2Error (raising
    would make pythonfmu 0.7.0 release the instance and crash the host on fmi2FreeInstance).
    Only for an instance that did not return fmi2Fatal."""
    with pytest.raises(FMICallException) as raised:
        fmu.step(0.0, 0.01)
    assert raised.value.status in (fmi2Discard, fmi2Error, fmi2Fatal), what
    logged = len(fmu.errors())
    values = fmu._call(fmu.fmu.getReal, [fmu.vr(fmu.output_names[0])])
    assert all(math.isfinite(v) for v in values), what
    assert len(fmu.errors()) > logged and "has failed" in fmu.errors()[-1], what


def initialize_failing(fmu, **values):
    """Initialize with bad ``values``: returns the fmi2Error messages logged up to the end
    of fmi2ExitInitializationMode, after checking that the instance refused.

    Two contracts pass. Either fmi2ExitInitializationMode fails (fmi2Error or fmi2Fatal:
    a raising slave, which pythonfmu 0.7.0 turns into fmi2Fatal), or, since pythonfmu
    0.7.0 cannot return fmi2Error, it returns after logging at fmi2Error and the instance
    refuses every later step and value.
    """
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    fmu.set(**values)  # accepted in initialization mode: checked at its exit
    try:
        fmu._call(fmu.fmu.exitInitializationMode)
    except FMICallException as error:
        assert error.status in (fmi2Error, fmi2Fatal)
        return fmu.errors()
    messages = fmu.errors()
    assert messages, f"exitInitializationMode accepted {values} without an fmi2Error message"
    assert_refuses_to_run(fmu, f"a step after initializing with {values}")
    return messages


@pytest.mark.parametrize("block, name, value, value_texts", BAD_PARAMETERS,
                         ids=[f"{b}-{n}={v}" for b, n, v, _ in BAD_PARAMETERS])
def test_bad_parameter_fails_initialization_and_is_logged(unzipped, instances, block, name, value,
                                                          value_texts):
    fmu = instances(unzipped[block], f"bad_{block}")
    messages = [m for m in initialize_failing(fmu, **{name: value}) if f"parameter {name} = " in m]
    assert messages, f"no fmi2Error message naming {name}; log: {fmu.logs}"
    message = messages[0]
    assert f"bad_{block}" in message  # names the instance
    after = message.split(f"parameter {name} = ", 1)[1]
    assert any(after.startswith(text) for text in value_texts), message


def test_good_parameters_after_a_bad_one_still_work(unzipped, instances):
    """A failed instance leaves the process usable: a new instance of the same FMU runs."""
    bad = instances(unzipped["vehicle"], "bad_vehicle")
    assert initialize_failing(bad, m=-1.0)
    good = instances(unzipped["vehicle"], "good_vehicle")
    good.initialize(fin_Z=0.684)
    good.step(0.0, 0.1)
    model = Vehicle()
    tau = np.array([0, 0, 0.684, 0, 0, 0])
    model.step(0.1, tau)
    assert_outputs_match(good.outputs(), model.outputs(tau), "vehicle after a failed instance")
    assert good.errors() == []


def test_non_finite_input_fails_the_step(unzipped, instances):
    fmu = instances(unzipped["vehicle"], "nan_vehicle")
    fmu.initialize(fin_Z=0.684)
    for k in range(5):
        fmu.step(k * 0.01, 0.01)
    fmu.set(fin_X=float("nan"))
    with pytest.raises(FMICallException) as raised:
        fmu.step(0.05, 0.01)
    assert raised.value.status in (fmi2Discard, fmi2Error, fmi2Fatal)
    messages = [m for m in fmu.errors() if "fin_X" in m]
    assert messages, f"no fmi2Error message naming fin_X; log: {fmu.logs}"
    assert "nan" in messages[0] and "t = 0.05 s" in messages[0], messages[0]
    if not fmu.fatal:  # the instance stays failed: a finite input does not revive it
        fmu.set(fin_X=0.0)
        assert_refuses_to_run(fmu, "a step after the failed one")


def test_out_of_range_fin_commands_saturate(unzipped, instances):
    fmu = instances(unzipped["fins"], "fins_saturating")
    commands = ([90.0, -90.0, 10.0, 45.0], [2.0, -1.0, 0.5, 1.0], 0.2)
    fmu.initialize(**fins_inputs(*commands))
    fmu.step(0.0, 0.1)
    model = QuasiSteadyFins()
    out = fmu.outputs()
    assert_outputs_match(out, model.outputs(*commands), "saturated fins")
    limit = model.params["Phi_max"]
    k_lift, slope = model.params["k_lift"], model.params["thrust_flow_slope"]
    assert close(out["lift_LF"], k_lift * limit) and close(out["lift_LB"], -k_lift * limit)
    assert close(out["thrust_LF"], float(model.still_water_thrust(1.0)) + slope * 0.2)
    assert close(out["thrust_LB"], float(model.still_water_thrust(0.0)) + slope * 0.2)
    assert fmu.errors() == []


def test_out_of_range_open_loop_commands_saturate(unzipped, instances):
    fmu = instances(unzipped["controller"], "controller_open_loop")
    commands = {"Phi_cmd_LF": 90.0, "Phi_cmd_LB": -90.0, "Phi_cmd_RF": 12.0, "Phi_cmd_RB": 0.0,
                "kappa_cmd_LF": 2.0, "kappa_cmd_LB": -1.0, "kappa_cmd_RF": 0.3, "kappa_cmd_RB": 1.0}
    fmu.initialize(open_loop=True, **commands)
    fmu.step(0.0, 0.05)
    out = fmu.outputs()
    assert [out[f"Phi_bias_{f}"] for f in FIN_NAMES] == [45.0, -45.0, 12.0, 0.0]
    assert [out[f"kappa_{f}"] for f in FIN_NAMES] == [1.0, 0.0, 0.3, 1.0]
    assert fmu.errors() == []


# -- 4. several FMUs in one process ------------------------------------------------

def resource_modules(path):
    """Top-level Python module/package names bundled in an FMU's resources."""
    names = set()
    with zipfile.ZipFile(path) as archive:
        for entry in archive.namelist():
            parts = entry.split("/")
            if parts[0] != "resources" or len(parts) < 2:
                continue
            if len(parts) == 2:
                if parts[1].endswith(".py"):
                    names.add(parts[1][:-3])
            elif parts[1].isidentifier():  # resources/python-runtime/ (the carried CPython) is no module
                names.add(parts[1])
    return names - {"pythonfmu", "__pycache__"}  # __pycache__: the compiled sources (cosim/fmu/build.py)


def test_bundled_module_names_unique_across_fmus(built_fmus):
    seen = {}
    for block, path in built_fmus.items():
        names = resource_modules(path)
        assert names, f"{block}: no bundled modules"
        with zipfile.ZipFile(path) as archive:
            entry = archive.read("resources/slavemodule.txt").decode().strip()
        assert entry in names, f"{block}: slave module {entry!r} not bundled"
        for name in names:
            assert name not in seen, f"module {name!r} bundled in both {seen[name]} and {block}"
            seen[name] = block


def test_fmus_carry_only_what_they_run(built_fmus):
    """Each FMU bundles its slave's own modules and data, nothing else of the model package:
    no other variant of its block, no other FMI version's exporter, no readme."""
    for block, path in built_fmus.items():
        package = f"resources/uuv_cosim_{block}/"
        with zipfile.ZipFile(path) as archive:
            bundled = {name[len(package):] for name in archive.namelist() if name.startswith(package)}
        others = [recipe for name, recipe in VARIANTS[block].items() if name != DEFAULT_VARIANTS[block]]
        foreign = ({f"{block}/{r.slave_module}.py" for r in others} | {f"{block}/{r.model_module}.py" for r in others}
                   | {"common/fmi3_export.py", f"{block}/readme.md"})
        assert {f"{block}/slave.py", f"{block}/model.py", f"{block}/parameters.json"} <= bundled, block
        assert not bundled & foreign, f"{block}: bundles files it does not run: {sorted(bundled & foreign)}"


def test_all_fmus_in_one_process(built_fmus, tmp_path, instances):
    dirs = {block: extract(str(path), unzipdir=str(tmp_path / block)) for block, path in built_fmus.items()}
    vehicle_a = instances(dirs["vehicle"], "vehicle_a")
    vehicle_b = instances(dirs["vehicle"], "vehicle_b")  # second instance of the same FMU
    fins = instances(dirs["fins"], "fins")
    sensors = instances(dirs["sensors"], "sensors")
    controller = instances(dirs["controller"], "controller")

    vehicle_a.initialize(fin_Z=0.684, fin_N=0.1)
    vehicle_b.initialize(fin_Z=-1.0, m=15.0)
    fins.initialize(**fins_inputs(*fins_commands(3)))
    sensors.initialize(**truth(0))
    controller.initialize(**controller_inputs(0))

    models = {"a": Vehicle(), "b": Vehicle(m=15.0), "fins": QuasiSteadyFins(),
              "sensors": Sensors(), "controller": Controller()}
    models["controller"].stroke_bias, models["controller"].curvature = \
        models["controller"].compute(controller_inputs(0))
    tau_a = np.array([0, 0, 0.684, 0, 0, 0.1])
    tau_b = np.array([0, 0, -1.0, 0, 0, 0])
    h = 0.01
    for k in range(30):  # interleaved steps of all five instances
        t = k * h
        for fmu in (vehicle_a, vehicle_b, fins, sensors, controller):
            if fmu is sensors:
                fmu.set(**truth(k))
            if fmu is controller:
                fmu.set(**controller_inputs(k))
            fmu.step(t, h)
        models["a"].step(h, tau_a)
        models["b"].step(h, tau_b)
        assert_outputs_match(vehicle_a.outputs(), models["a"].outputs(tau_a), f"vehicle_a step {k}")
        assert_outputs_match(vehicle_b.outputs(), models["b"].outputs(tau_b), f"vehicle_b step {k}")
        assert_outputs_match(sensors.outputs(), models["sensors"].sample(t, truth(k)), f"sensors step {k}")
        assert_outputs_match(controller.outputs(), models["controller"].sample(t, controller_inputs(k)),
                             f"controller step {k}")
    assert_outputs_match(fins.outputs(), models["fins"].outputs(*fins_commands(3)), "fins")
    assert vehicle_a.outputs()["z"] > 0 > vehicle_b.outputs()["z"]  # independent states
    for fmu in (vehicle_a, vehicle_b, fins, sensors, controller):
        assert fmu.errors() == []
        fmu.free()

    # the same FMU extracted again after the first copy's instances were freed
    again = extract(str(built_fmus["vehicle"]), unzipdir=str(tmp_path / "vehicle_again"))
    shutil.rmtree(dirs["vehicle"])
    vehicle_c = instances(again, "vehicle_c")
    vehicle_c.initialize(fin_Z=0.684, fin_N=0.1)
    model = Vehicle()
    for k in range(10):
        vehicle_c.step(k * h, h)
        model.step(h, tau_a)
    assert_outputs_match(vehicle_c.outputs(), model.outputs(tau_a), "vehicle from a second extraction")
    vehicle_d = instances(again, "vehicle_d")  # and a second instance of that copy
    vehicle_d.initialize()
    vehicle_d.step(0.0, h)
    model_d = Vehicle()
    model_d.step(h, np.zeros(6))
    assert_outputs_match(vehicle_d.outputs(), model_d.outputs(np.zeros(6)), "vehicle_d")
    assert_outputs_match(vehicle_c.outputs(), model.outputs(tau_a), "vehicle_c after vehicle_d")


# -- 5. standalone ------------------------------------------------------------------

def test_standalone_fmu_without_project(built_fmus, tmp_path):
    copy = tmp_path / "copy" / "UuvVehicle.fmu"
    copy.parent.mkdir()
    shutil.copy2(built_fmus["vehicle"], copy)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    completed = subprocess.run([sys.executable, str(HOSTS / "standalone_vehicle.py"), str(REPO), str(copy)],
                               cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr
    lines = [line for line in completed.stdout.splitlines() if line.startswith("RESULT ")]
    assert lines, completed.stdout
    t_end, z, psi = (float(x) for x in lines[-1].split()[1:])
    model = Vehicle()
    tau = np.array([0, 0, 0.684, 0, 0, 0.1])
    for _ in range(100):
        model.step(0.01, tau)
    assert t_end == pytest.approx(1.0)
    assert z == pytest.approx(model.eta[2], rel=1e-9, abs=1e-12)
    assert psi == pytest.approx(model.eta[5], rel=1e-9, abs=1e-12)
    assert z > 0 and psi > 0


# -- 6. reproducible builds ------------------------------------------------------------

def test_builds_are_reproducible(built_fmus, unzipped, instances, tmp_path, monkeypatch):
    # a live instance of each FMU in this process: the builds must still use the sources
    for block in BLOCKS:
        instances(unzipped[block], f"live_{block}").initialize()
    import pythonfmu.builder
    sources = []
    original = pythonfmu.builder.get_model_class

    def recording(script):
        cls = original(script)
        sources.extend(inspect.getfile(c) for c in cls.__mro__[:2])  # entry class and block slave
        return cls

    monkeypatch.setattr(pythonfmu.builder, "get_model_class", recording)
    first = build_fmus(tmp_path / "first")
    import cosim.fmu.portable
    monkeypatch.setattr(cosim.fmu.portable, "_compiled", {})  # compile the loader afresh: its bytes must not vary
    second = build_fmus(tmp_path / "second")
    extracted = [Path(d).resolve() for d in unzipped.values()]
    stale = [f for f in sources if any(root in Path(f).resolve().parents for root in extracted)]
    assert len(sources) == 2 * 2 * len(BLOCKS) and not stale, f"built from an instantiated FMU's modules: {stale}"
    assert set(first) == set(second) == set(built_fmus)
    for block in BLOCKS:
        assert Path(first[block]).name == Path(second[block]).name == FILE_NAMES[block]
        data = Path(first[block]).read_bytes()
        assert data == Path(second[block]).read_bytes(), f"{block}: two builds differ"
        assert data == Path(built_fmus[block]).read_bytes(), f"{block}: differs from the session build"


def test_every_python_source_in_the_resources_comes_compiled_and_checked_against_it(built_fmus):
    """resources/**/__pycache__/*.pyc beside each source (cosim/fmu/build.py compiled_sources):
    this Python's magic number, hash-based and checked (PEP 552 flags 0b11), of the source's hash."""
    import importlib.util
    for block, path in built_fmus.items():
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            sources = [n for n in names if n.startswith("resources/") and n.endswith(".py")
                       and not n.startswith("resources/python-runtime/")]
            assert sources, block
            for source in sources:
                compiled = archive.read(importlib.util.cache_from_source(source))
                assert compiled[:4] == importlib.util.MAGIC_NUMBER, source
                assert int.from_bytes(compiled[4:8], "little") == 0b11, source
                assert compiled[8:16] == importlib.util.source_hash(archive.read(source)), source


def test_the_compiled_sources_stay_beside_their_sources_under_a_pycache_prefix(tmp_path, monkeypatch):
    """PYTHONPYCACHEPREFIX moves a process's own bytecode elsewhere: an FMU built under it still
    carries each pyc in its resources' __pycache__, never under an absolute path."""
    from cosim.fmu.build import compiled_sources
    monkeypatch.setenv("PYTHONPYCACHEPREFIX", str(tmp_path / "bytecode"))
    compiled = compiled_sources({"resources/model.py": b"x = 1\n"})
    assert list(compiled) == [f"resources/__pycache__/model.{sys.implementation.cache_tag}.pyc"]
