"""FMI 3.0: the blocks exported by pythonfmu3 from the same slave descriptions as the FMI 2.0 FMUs.

Every FMI 3.0 FMU (every block, every variant) is checked against its FMI 2.0
twin: the same interface (names, value references, types, units and their
definitions, descriptions, start values, ranges, output dependencies), the
same outputs step by step over one random input history with random
communication steps from a non-zero start time; fmpy's validation finds no
problem; builds are reproducible. The dive runs in our master in FMI 3.0 and
in a mixed system as it runs in FMI 2.0; the loader starts the recorded Python
in a C host and in ecos.

Instances are driven through the master's own slaves (cosim.master.Slave and
Slave3), so these tests exercise the calls the master makes.
"""
import csv
import ctypes
import json
import shutil
import stat
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import fmi2Real, fmi2ValueReference
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback
from fmpy.validation import validate_fmu
from test_portable import DEBIAN_LIBPYTHON, compile_host, run_clean, site_packages, values_printed

import cosim
import cosim.fmu.portable
from cosim.catalog import DEFAULT_VARIANTS, VARIANTS
from cosim.cli import main as cli
from cosim.fmu.build import build_fmu
from cosim.master.slaves import make_slave
from cosim.system.interface import read_description
from cosim.system.ssd import Component, load_system

RECIPES = [(block, variant) for block, variants in VARIANTS.items() for variant in variants]
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
START_TIME = 0.25  # s: not 0, so that a start time lost on the way would show


@pytest.fixture(autouse=True)
def _restore_sys_path():
    """Each pythonfmu(3) instance puts its resources folder on sys.path; take them off again."""
    saved = list(sys.path)
    yield
    sys.path[:] = saved


@pytest.fixture(scope="module")
def twins(tmp_path_factory):
    """{(block, variant): {2: FMI 2.0 .fmu, 3: FMI 3.0 .fmu}} of every block variant."""
    out = tmp_path_factory.mktemp("twins")
    return {(block, variant): {fmi: build_fmu(VARIANTS[block][variant], out / f"fmi{fmi}", fmi=fmi)
                               for fmi in (2, 3)}
            for block, variant in RECIPES}


# -- the interface ---------------------------------------------------------------------
@pytest.mark.parametrize("block, variant", RECIPES)
def test_every_fmi3_fmu_validates(twins, block, variant):
    fmu = twins[block, variant][3]
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    assert md.fmiVersion == "3.0" and md.coSimulation.modelIdentifier == fmu.stem
    with zipfile.ZipFile(fmu) as archive:
        names = archive.namelist()
    assert f"binaries/x86_64-linux/{cosim.fmu.portable.REAL_BINARY}" in names  # the loader replaced it
    assert f"binaries/x86_64-windows/{fmu.stem}.dll" in names
    assert not any(name.startswith("sources/") for name in names)


def _variables(md):
    return {v.name: v for v in md.modelVariables}


def _unit_definitions(md):
    fields = ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")
    return {u.name: None if u.baseUnit is None else tuple(getattr(u.baseUnit, f) for f in fields)
            for u in md.unitDefinitions}


def _dependencies(unknowns):
    return {u.variable.name: sorted(d.name for d in u.dependencies) for u in unknowns}


@pytest.mark.parametrize("block, variant", RECIPES)
def test_fmi3_interface_is_the_fmi2_interface(twins, block, variant):
    md2 = read_model_description(str(twins[block, variant][2]))
    md3 = read_model_description(str(twins[block, variant][3]))
    v2, v3 = _variables(md2), _variables(md3)
    assert set(v3) == set(v2) | {"time"}
    time = v3["time"]
    assert (time.causality, time.variability, time.unit, time.start) == ("independent", "continuous", "s", None)
    for name, old in v2.items():
        new = v3[name]
        assert new.type == FMI3_TYPES[old.type], name
        for attribute in ("valueReference", "causality", "variability", "initial", "description", "unit",
                          "start", "min", "max"):
            assert getattr(new, attribute) == getattr(old, attribute), f"{name}.{attribute}"
    # the same unit definitions; FMI 3.0 uses seconds for time at least
    assert _unit_definitions(md3) == dict(_unit_definitions(md2), s=(0, 0, 1, 0, 0, 0, 0, 0, 1.0, 0.0))
    assert _dependencies(md3.outputs) == _dependencies(md2.outputs)
    assert _dependencies(md3.initialUnknowns) == _dependencies(md2.initialUnknowns)
    for attribute in ("modelName", "description", "author", "license", "generationDateAndTime"):
        assert getattr(md3, attribute) == getattr(md2, attribute), attribute
    assert md3.coSimulation.canHandleVariableCommunicationStepSize is True
    assert md2.coSimulation.canHandleVariableCommunicationStepSize is True


def test_parameter_start_values_are_exactly_the_parameter_files(twins):
    """Written with repr: 16 significant digits would change some doubles by one ulp."""
    for (block, variant), fmus in twins.items():
        specs = VARIANTS[block][variant].slave_class().specs
        for fmi, fmu in fmus.items():
            for variable in read_model_description(str(fmu)).modelVariables:
                spec = specs.get(variable.name)
                if spec is not None and spec.type == "Real":
                    assert float(variable.start) == spec.default, (fmi, block, variable.name)


def test_fmi3_builds_are_reproducible(twins, tmp_path, monkeypatch):
    monkeypatch.setattr(cosim.fmu.portable, "_compiled", {})  # the FMI 3.0 loader compiled afresh, too
    for (block, variant), fmus in twins.items():
        again = build_fmu(VARIANTS[block][variant], tmp_path / f"{block}_{variant}", fmi=3)
        assert again.read_bytes() == fmus[3].read_bytes(), f"{block} {variant}: two FMI 3.0 builds differ"


# -- the behaviour: FMI 2.0 and 3.0 step by step ---------------------------------------------
class Driven:
    """An FMU instance through the master's slave (FMI 2.0 or 3.0), all outputs read at once."""

    def __init__(self, fmu, name):
        md = read_description(fmu)
        component = Component(name, str(fmu), connectors={}, binding_sources=[], model_description=md)
        self.slave = make_slave(component, extract(str(fmu)))
        self.slave.instantiate()
        variables = md.modelVariables
        self.inputs = [v for v in variables if v.causality == "input"]
        self.output_names = [v.name for v in variables if v.causality == "output"]
        self._in = (fmi2ValueReference * len(self.inputs))(*[v.valueReference for v in self.inputs])
        self._in_values = (fmi2Real * len(self.inputs))()
        self._out = (fmi2ValueReference * len(self.output_names))(
            *[self.slave.vr(name) for name in self.output_names])
        self._out_values = (fmi2Real * len(self.output_names))()
        # unchecked: the tests judge the statuses (a discard, a failed instance's getReal)
        self._set = self.slave.transfer("setReal", self._in, self._in_values, checked=False)
        self._get = self.slave.transfer("getReal", self._out, self._out_values, checked=False)
        self._step = self.slave.stepper(checked=False)

    def set_inputs(self, values):
        self._in_values[:] = values
        assert self._set() == 0

    def outputs(self):
        assert self._get() == 0
        return dict(zip(self.output_names, self._out_values))

    def initialize(self, start_time, inputs):
        for function, _ in self.slave.initialization_calls(start_time):
            function()
        self.set_inputs(inputs)
        self.slave.fmu.exitInitializationMode()

    def step(self, t, h):
        return self._step(t, h)

    def free(self):
        self.slave.fmu.terminate()
        self.slave.fmu.freeInstance()


# plausible magnitudes per unit: saturation limits are crossed (deg, curvature), the vehicle stays upright
INPUT_RANGES = {"N": (-1.0, 1.0), "N.m": (-0.05, 0.05), "m/s": (-0.3, 1.3), "deg": (-60.0, 60.0),
                "1": (-0.2, 1.2), "rad": (-3.5, 3.5), "rad/s": (-1.0, 1.0), "m/s2": (-12.0, 12.0),
                "m": (0.0, 1.0)}


@pytest.mark.parametrize("block, variant", RECIPES)
def test_fmi2_and_fmi3_give_identical_outputs_on_one_random_input_history(twins, block, variant):
    rng = np.random.default_rng(sum(map(ord, block + variant)))
    old, new = (Driven(twins[block, variant][fmi], f"{block}_{variant}_fmi{fmi}") for fmi in (2, 3))
    try:
        assert [v.name for v in new.inputs] == [v.name for v in old.inputs]
        # the environment has no inputs
        low, high = np.array([INPUT_RANGES[v.unit] for v in old.inputs] or np.zeros((0, 2))).T

        def random_inputs():
            return list(rng.uniform(low, high))

        start = random_inputs()
        old.initialize(START_TIME, start)
        new.initialize(START_TIME, start)
        assert new.outputs() == old.outputs(), "at initialization"
        t = START_TIME
        for n in range(150):
            inputs, h = random_inputs(), float(rng.uniform(0.002, 0.03))  # a new step size every step
            old.set_inputs(inputs)
            new.set_inputs(inputs)
            assert new.outputs() == old.outputs(), f"after setting the inputs at t = {t}"  # feedthrough
            assert (old.step(t, h), new.step(t, h)) == (0, 0), f"step {n} from t = {t}"
            t += h
            assert new.outputs() == old.outputs(), f"after step {n} to t = {t}"
        # the same messages (the planar vehicle warns of out-of-plane inputs), no error
        logs = [[(status, message.replace(slave.name, "<instance>")) for status, message in slave.log]
                for slave in (old.slave, new.slave)]
        assert logs[0] == logs[1] and not [m for status, m in logs[0] if status >= 3], logs
    finally:
        old.free()
        new.free()


def test_fmi3_faults_are_logged_naming_the_value_and_the_instance_stays_freeable(twins):
    fins = Driven(twins["fins", "quasi_steady"][3], "fins3")
    try:
        for function, _ in fins.slave.initialization_calls(0.0):
            function()
        fins.slave.set_value("kappa_balance", 1.5)
        fins.slave.fmu.exitInitializationMode()
        assert fins.slave.last_error() == "fins3: parameter kappa_balance = 1.5 is out of range: it must be < 1"
        assert fins.step(0.0, 0.01) == 2  # fmi3Discard, with the message again
        assert fins.slave.last_error().startswith("fins3 cannot step: fins3: parameter kappa_balance = 1.5")
        assert all(np.isfinite(list(fins.outputs().values())))  # the last valid values, the failure logged
        assert fins.slave.last_error().startswith("fins3 has failed")
    finally:
        fins.free()
    vehicle = Driven(twins["vehicle", "6dof"][3], "vehicle3")
    try:
        vehicle.initialize(0.0, [0.0] * len(vehicle.inputs))
        vehicle.slave.set_value("fin_Z", float("nan"))
        assert vehicle.step(0.0, 0.01) == 2
        assert vehicle.slave.last_error() == "vehicle3: input fin_Z = nan is not finite at t = 0 s"
    finally:
        vehicle.free()


def test_without_the_loader_pythonfmu3_loses_the_start_time(twins):
    """What the loader's start-time handover is for: pythonfmu3's own binary never tells the
    slave the start time, so the flapping fins' initial forces are the ones at t = 0."""
    fmu = twins["fins", "flapping"][3]
    folder = extract(str(fmu))
    md = read_model_description(folder)
    messages = []
    bare = FMU3Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier="libpythonfmu-export",
                     instanceName="bare")  # binaries/x86_64-linux/libpythonfmu-export.so itself
    bare.instantiate(loggingOn=True, logMessage=lambda env, status, category, message: messages.append(
        (status, message.decode())))
    loaded = Driven(fmu, "loaded")
    try:
        thrust = [_variables(md)["thrust_LF"].valueReference]
        bare.enterInitializationMode(startTime=START_TIME)
        bare.exitInitializationMode()
        loaded.initialize(START_TIME, [float(v.start) for v in loaded.inputs])
        assert bare.getFloat64(thrust)[0] != loaded.outputs()["thrust_LF"]
        bare.doStep(START_TIME, 0.01)
        assert any(status == 1 and f"the first step starts at t = {START_TIME:g} s" in message
                   for status, message in messages), messages
    finally:
        loaded.free()
        bare.terminate()
        bare.freeInstance()


def test_the_loader_refuses_model_exchange_with_a_message(twins):
    folder = Path(extract(str(twins["vehicle", "6dof"][3])))
    loader = ctypes.CDLL(str(folder / "binaries" / "x86_64-linux" / "UuvVehicle.so"))
    messages = []
    log = fmi3LogMessageCallback(lambda env, status, category, message: messages.append((status, message)))
    loader.fmi3InstantiateModelExchange.restype = ctypes.c_void_p
    instance = loader.fmi3InstantiateModelExchange(b"me", b"token", str(folder / "resources").encode(),
                                                    ctypes.c_bool(False), ctypes.c_bool(True), None, log)
    assert instance is None
    assert messages == [(3, b"uuv-cosim loader: this FMU implements co-simulation only (no model exchange)")]


# -- the system --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def dives():
    """The 60 s dive in FMI 2.0 and in FMI 3.0; its first 20 s with the vehicle and the
    controller in FMI 3.0, the fins and sensors in FMI 2.0."""
    return {"fmi2": cosim.run("dive").results, "fmi3": cosim.run("dive", fmi=3).results,
            "mixed": cosim.run("dive", stop_time=20.0, fmi={"vehicle": 3, "controller": 3}).results}


@pytest.mark.parametrize("label", ["fmi3", "mixed"])
def test_the_dive_in_fmi3_is_the_fmi2_dive(dives, label):
    result = dives[label]
    reference = dives["fmi2"][:len(result)]
    assert np.array_equal(result["time"], reference["time"]) and result["time"][-1] in (20.0, 60.0)
    assert np.max(np.abs(result["vehicle.depth"] - reference["vehicle.depth"])) <= 1e-9  # at every recorded step
    assert result.dtype.names == reference.dtype.names
    full = dives["fmi2"]["vehicle.depth"]
    assert abs(full[-1]) < 0.05 < np.max(full)  # the reference dived and resurfaced


def test_a_mixed_build_has_both_versions_in_its_ssp(tmp_path):
    system = load_system(cosim.build(tmp_path, fmi={"fins": 3}))
    versions = {name: c.model_description.fmiVersion for name, c in system.components.items()}
    assert versions == {"vehicle": "2.0", "fins": "3.0", "sensors": "2.0", "controller": "2.0", "environment": "2.0",
                        "guidance": "2.0"}


def test_run_dive_fmi3_on_the_cli_writes_the_fmi2_result(tmp_path, capsys):
    assert cli.main(["run", "dive", "--fmi", "3", "--stop-time", "3", "--out", str(tmp_path)]) == 0
    assert "FMI 3.0" in capsys.readouterr().out
    with open(tmp_path / "dive_fmi3.csv", newline="") as handle:  # named apart from an FMI 2.0 run's
        rows = list(csv.DictReader(handle))
    manifest = json.loads((tmp_path / "dive_fmi3_manifest.json").read_text())
    assert set(manifest["fmi_versions"].values()) == {"3.0"}
    reference = cosim.run("dive", stop_time=3.0).results
    depth = np.array([float(row["vehicle.depth [m]"]) for row in rows])
    assert len(depth) == len(reference) and np.max(np.abs(depth - reference["vehicle.depth"])) <= 1e-9


@pytest.mark.parametrize("flags, message", [
    (["--fmi", "4"], "fmi 4: FMI version '4' is not one of 2, 3"),
    (["--fmi", "fin=3"], "fmi fin=3: no block 'fin' (did you mean 'fins'?)"),
    (["--fmi", "fins=three"], "fmi fins=three: FMI version 'three' is not one of 2, 3"),
])
def test_a_bad_fmi_version_is_refused_naming_it(flags, message, tmp_path, capsys):
    assert cli.main(["build", "--out", str(tmp_path), *flags]) == 2
    assert message in capsys.readouterr().err


def test_list_names_the_fmi_versions(capsys):
    assert cli.main(["list"]) == 0
    assert "FMI versions of the built FMUs (--fmi): 2 (default), 3" in capsys.readouterr().out


def test_an_fmi_version_for_a_built_ssp_is_refused(tmp_path):
    with pytest.raises(cosim.VariantError, match="cannot apply to a built system"):
        cosim.run("dive", ssp=tmp_path / "any.ssp", fmi=3)


# -- hosts without Python --------------------------------------------------------------------
@pytest.fixture(scope="module")
def fmi3_host(tmp_path_factory):
    return compile_host("fmi3_host.c", tmp_path_factory.mktemp("fmi3_host"))


def _unpacked(fmu, folder):
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    return folder, read_model_description(str(fmu))


BLOCK_RUNS = {"vehicle": ("depth", {"fin_Z": 0.684, "fin_M": 0.01}), "fins": ("Z", {"Phi_bias_LF": 20.0}),
              "sensors": ("depth_m", {"depth": 0.3}), "controller": ("Phi_bias_LF", {"depth": 0.1})}


def _run_in_the_c_host_and_here(twins, fmi3_host, block, tmp_path, **environment):
    """Run a block's FMI 3.0 FMU for 1 s in the C host (with ``environment``) and in this
    process; the host's printed values and this process's output."""
    fmu = twins[block, DEFAULT_VARIANTS[block]][3]
    folder, md = _unpacked(fmu, tmp_path / "unpacked")
    output, inputs = BLOCK_RUNS[block]
    variables = _variables(md)
    printed = values_printed(run_clean(
        [fmi3_host, folder, fmu.stem, md.instantiationToken, START_TIME, 0.01, START_TIME + 1.0,
         variables[output].valueReference, *[f"{variables[n].valueReference}={v!r}" for n, v in inputs.items()]],
        tmp_path, **environment))
    # the same calls from this (Python) process: the loader then runs the FMU on this interpreter
    same = Driven(fmu, "in_python")
    try:
        same.initialize(START_TIME, [inputs.get(v.name, float(v.start)) for v in same.inputs])
        for n in range(100):
            assert same.step(START_TIME + n * 0.01, 0.01) == 0
        expected = same.outputs()[output]
    finally:
        same.free()
    return printed, expected


@pytest.mark.parametrize("block", sorted(BLOCK_RUNS))
def test_each_fmi3_fmu_runs_in_a_c_host_without_python(twins, fmi3_host, block, tmp_path):
    printed, expected = _run_in_the_c_host_and_here(twins, fmi3_host, block, tmp_path)
    assert printed["status"] == 0 and printed["time"] == pytest.approx(START_TIME + 1.0, abs=1e-12)
    assert printed["value"] == expected
    assert block != "vehicle" or printed["value"] > 0.005  # the vehicle did sink


def test_an_fmi3_fmu_runs_on_a_python_that_has_no_numpy(twins, fmi3_host, tmp_path):
    """The FMI 3.0 loader on Debian's CPython 3.11 (no numpy, not the build's Python)."""
    assert DEBIAN_LIBPYTHON.is_file(), "the test needs Debian's libpython3.11 (apt-get install libpython3.11)"
    # an embedded CPython looks for "python3" on PATH and takes in the venv it finds there: keep ours off it
    printed, expected = _run_in_the_c_host_and_here(
        twins, fmi3_host, "vehicle", tmp_path, UUV_COSIM_LIBPYTHON=str(DEBIAN_LIBPYTHON),
        UUV_COSIM_PYTHONHOME="/usr", PATH="/usr/bin:/bin")
    assert printed["status"] == 0 and printed["value"] == expected > 0.005


@pytest.mark.parametrize("environment, message", [
    ({"UUV_COSIM_LIBPYTHON": "/nonexistent/libpython3.11.so"},
     "cannot load libpython '/nonexistent/libpython3.11.so' (from UUV_COSIM_LIBPYTHON)"),
    # another libpython (which replaces the FMU's own) with a wrong home
    ({"UUV_COSIM_LIBPYTHON": cosim.fmu.portable.shared_libpython(), "UUV_COSIM_PYTHONHOME": "/nonexistent"},
     "Python home '/nonexistent' holds no standard library"),
])
def test_no_usable_python_is_a_logged_error_and_null_in_fmi3(twins, fmi3_host, environment, message, tmp_path):
    fmu = twins["fins", "quasi_steady"][3]
    folder, md = _unpacked(fmu, tmp_path / "unpacked")
    printed = run_clean([fmi3_host, folder, fmu.stem, md.instantiationToken], tmp_path, **environment)
    assert "instance: NULL" in printed
    assert "status=3 category=logStatusError: uuv-cosim loader: " + message in printed


@pytest.fixture(scope="module")
def ecos(tmp_path_factory):
    binary = tmp_path_factory.mktemp("ecos") / "ecos"
    shutil.copy2(site_packages("ecospy") / "binaries" / "ecos", binary)
    binary.chmod(binary.stat().st_mode | stat.S_IXUSR)  # the wheel ships it without its executable bit
    return binary


def _ecos_table(path):
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle, skipinitialspace=True))
    header = [name.split("[")[0].replace("::", ".") for name in rows[0]]
    return {name: [row[i] for row in rows[1:]] for i, name in enumerate(header)}


@pytest.mark.parametrize("block", sorted(BLOCK_RUNS))
def test_each_fmi3_fmu_alone_in_ecos_and_fmpy_as_in_fmi2(twins, ecos, block, tmp_path):
    output, inputs = BLOCK_RUNS[block]
    tables, simulated = {}, {}
    for fmi in (2, 3):
        fmu = tmp_path / f"fmi{fmi}" / twins[block, DEFAULT_VARIANTS[block]][fmi].name
        fmu.parent.mkdir()
        shutil.copy2(twins[block, DEFAULT_VARIANTS[block]][fmi], fmu)
        run_clean([ecos, "simulate", "--path", fmu, "--stepSize", 0.01, "--stopTime", 1.0, "-l", "warn"], fmu.parent)
        tables[fmi] = _ecos_table(fmu.with_suffix(".csv"))
        simulated[fmi] = fmpy.simulate_fmu(str(fmu), stop_time=1.0, step_size=0.01, start_values=inputs,
                                           output=[output])
    assert set(tables[3]) == set(tables[2]) | {"instance.time"} and len(tables[3]["time"]) == 100
    assert all(tables[3][name] == values for name, values in tables[2].items())
    assert np.array_equal(simulated[3][output], simulated[2][output]) and len(simulated[3]) > 100


@pytest.fixture(scope="module")
def systems(tmp_path_factory):
    """{2: the FMI 2.0 .ssp, 3: the FMI 3.0 .ssp, "mixed": fins in FMI 3.0}."""
    out = tmp_path_factory.mktemp("systems")
    return {fmi: cosim.build(out / f"fmi{fmi}", fmi={"fins": 3} if fmi == "mixed" else fmi)
            for fmi in (2, 3, "mixed")}


def test_ecos_c_api_runs_the_fmi3_system_as_the_fmi2_system(systems, tmp_path):
    ecos_binaries = site_packages("ecospy") / "binaries"
    host = compile_host("ecos_host.c", tmp_path, ecos_binaries, "libecosc.so")
    depths = [values_printed(run_clean([host, systems[fmi], 0.01, 10.005, "vehicle::depth"], tmp_path))
              for fmi in (2, 3)]
    assert depths[0] == depths[1] and depths[1]["vehicle::depth"] > 0.2  # to the last bit


@pytest.mark.parametrize("fmi", [3, "mixed"])
def test_libcosim_refuses_fmi3_fmus_naming_the_fmi_version(systems, fmi):
    """libcosim (libcosimpy 0.0.6) runs FMI 2.0 only: the README sends its users to the FMI 2.0 build."""
    from libcosimpy._internal import get_last_error_message
    from libcosimpy.CosimExecution import CosimExecution

    with pytest.raises(AssertionError):
        CosimExecution.from_ssp_file(str(systems[fmi]), step_size=10_000_000)
    assert "Unsupported FMI version for FMU" in get_last_error_message()


def test_ecos_runs_the_fmi3_system_as_the_fmi2_system(ecos, systems, tmp_path):
    """ecos 0.7.2 (FMI 3.0 support partial) from the .ssp alone, in a clean environment:
    every column of its CSV equals the FMI 2.0 run's; FMI 3.0 adds each component's time."""
    tables = {}
    for fmi in (2, 3):
        ssp = tmp_path / f"fmi{fmi}.ssp"  # ecos writes its CSV beside the .ssp
        shutil.copy2(systems[fmi], ssp)
        run_clean([ecos, "simulate", "--path", ssp, "--stepSize", 0.01, "--stopTime", 10.0, "-l", "warn"],
                  tmp_path)
        tables[fmi] = _ecos_table(ssp.with_suffix(".csv"))
    components = load_system(systems[2]).components
    assert set(tables[3]) == set(tables[2]) | {f"{c}.time" for c in components}
    assert all(tables[3][name] == values for name, values in tables[2].items())
    # ecos adds up t + h, so its last row lands on 9.99 s or 10 s
    assert abs(float(tables[3]["time"][-1]) - 10.0) < 0.011 and float(tables[3]["vehicle.depth"][-1]) > 0.2
