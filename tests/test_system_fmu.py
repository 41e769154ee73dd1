"""Gen2Uuv.fmu, the closed loop as one FMU (`uuv-cosim build --system-fmu`): its interface
against the blocks it embeds, fmpy's validation, and its dive against our master's with the
same (Gauss-Seidel) stepping order. fmpy simulates the container in a fresh child process
(tests/hosts/simulate_system_fmu.py), as a single-FMU user's script would, and one test runs our
build and run after it in that process; our master runs it here (``run --fmu``); libcosim's C API
and ecos's CLI run it as a single FMU, with no Python of theirs (tests/test_portable.py's hosts)."""
import csv
import hashlib
import json
import shutil
import stat
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from test_portable import compile_host, run_clean, site_packages, values_printed
from test_readme import blocks, command_lines, section
from test_readme import run as run_readme_command

import cosim
from cosim.cli import main as cli
from cosim.cli.build import gauss_seidel_order
from cosim.cli.console import EXIT_BAD_INPUT
from cosim.errors import ScenarioError, SystemDescriptionError, VariantError
from cosim.scenario.definition import load as load_scenario
from cosim.system import container
from cosim.system.ssd import load_system
from cosim.system.ssv import bound_parameter_file, read_ssv

DIVE_DEPTH = 0.4  # m, the Gen2 set's controller.z_com
CHILD = Path(__file__).resolve().parent / "hosts" / "simulate_system_fmu.py"
RESURFACING_TIME = 30.0  # s, the dive scenario's [[schedule]] controller.z_com = 0


def build(out, *flags):
    assert cli.main(["build", "--system-fmu", "--out", str(out), *flags]) == 0
    return out / container.SYSTEM_FMU_NAME


@pytest.fixture(scope="module")
def system_fmu(tmp_path_factory):
    return build(tmp_path_factory.mktemp("system_fmu"))


def simulate(fmu, start_values=None, then_ours=False):
    """The container's 60 s dive and resurfacing, as a single-FMU user runs it (fmpy.simulate_fmu,
    the resurfacing command as an input table), in a fresh child process: {time, depth, ...}
    (tests/hosts/simulate_system_fmu.py; with ``then_ours``, our run after it in that process)."""
    with tempfile.TemporaryDirectory(prefix="uuv_cosim_container_run_") as tmp:
        out = Path(tmp) / "run.npz"
        subprocess.run([sys.executable, str(CHILD), str(fmu), str(out), json.dumps(start_values or {}),
                        *(["--then-ours"] if then_ours else [])],
                       check=True, capture_output=True, text=True, timeout=900)
        with np.load(out) as saved:
            return {name: saved[name] for name in saved.files}


def time_to_90_percent(t, depth, target):
    return t[np.argmax(depth >= 0.9 * target)]


def at(t, values, when):
    return values[np.flatnonzero(np.isclose(t, when))[0]]


def ours(overrides=None):
    result = cosim.run("dive", algorithm="gauss-seidel", overrides=overrides or {})
    return result.results["time"], result.results["vehicle.depth"], result.metrics


def variables(fmu):
    return {v.name: v for v in read_model_description(str(fmu)).modelVariables}


def test_fmpy_validates_it(system_fmu):
    assert validate_fmu(str(system_fmu)) == []


def test_every_block_parameter_input_and_output_under_its_name_with_unit_and_range(system_fmu):
    exposed = variables(system_fmu)
    system = load_system(system_fmu.parent / "gen2_uuv.ssp")
    driven = {(c.end_element, c.end_connector) for c in system.connections}
    for name, component in system.components.items():
        for variable in component.variables.values():
            key = f"{name}.{variable.name}"
            if variable.causality == "input" and (name, variable.name) in driven:
                assert key not in exposed, f"{key} is driven by a connection inside the container"
                continue
            if variable.causality not in ("parameter", "input", "output"):
                continue
            outer = exposed[key]
            assert outer.causality == variable.causality, key
            assert (outer.unit, outer.min, outer.max) == (variable.unit, variable.min, variable.max), key
    for key in ("controller.z_com", "controller.psi_com", "controller.u_com"):  # set points: tunable, as in the block
        assert (exposed[key].causality, exposed[key].variability) == ("parameter", "tunable"), key
    for key in ("vehicle.ext_X", "vehicle.ext_Z", "vehicle.ext_N", "controller.kappa_cmd_LF"):
        assert exposed[key].causality == "input", key
    for key in ("vehicle.depth", "vehicle.theta", "sensors.depth_m", "controller.kappa_LF", "fins.Z"):
        assert exposed[key].causality == "output", key
    assert exposed["controller.K_z"].unit == "deg/m" and exposed["vehicle.m"].unit == "kg"


def test_parameter_starts_are_the_chosen_parameter_set(tmp_path):
    fmu = build(tmp_path, "--parameter-set", "gen1")
    system = load_system(tmp_path / "gen2_uuv.ssp")
    exposed = variables(fmu)
    checked = 0
    for name in system.components:
        path = bound_parameter_file(system, name, "gen1")
        for variable, value in ({} if path is None else read_ssv(path)).items():
            assert float(exposed[f"{name}.{variable}"].start) == pytest.approx(float(value), rel=1e-15), variable
            checked += 1
    assert checked > 20


def test_the_dive_is_ours_with_gauss_seidel(system_fmu):
    t_ours, depth_ours, metrics = ours()
    t, depth = (simulate(system_fmu)[k] for k in ("time", "depth"))
    assert abs(time_to_90_percent(t, depth, DIVE_DEPTH) - metrics["dive: time to 90 % of z_com"]) <= 0.01
    assert abs(at(t, depth, 30.0) - at(t_ours, depth_ours, 30.0)) <= 1e-9
    # the physics: settled on the command before the resurfacing, back at the surface by 60 s
    assert abs(at(t, depth, 30.0) - DIVE_DEPTH) < 0.005
    assert abs(depth[-1]) < 0.005


def test_our_runs_after_the_container_in_one_process(system_fmu):
    """In a fresh process the container's blocks are the first to import pythonfmu, from the
    copy each FMU bundles, in the folder fmpy unpacks the container into and removes after the
    run. A build after that must still take pythonfmu's binaries from the installed package
    (it wrote FMUs without any, which then failed to load: "Cannot find shared library")."""
    run = simulate(system_fmu, then_ours=True)
    bundled = Path(str(run["pythonfmu"]))
    assert "site-packages" not in bundled.parts and not bundled.exists()  # the state the bug needs
    metrics = json.loads(str(run["metrics"]))
    assert abs(at(run["time"], run["depth"], 30.0) - at(run["ours_time"], run["ours_depth"], 30.0)) <= 1e-9
    assert abs(time_to_90_percent(run["time"], run["depth"], DIVE_DEPTH)
               - metrics["dive: time to 90 % of z_com"]) <= 0.01


def test_a_parameter_set_on_the_fmu_acts_as_our_set(system_fmu):
    gain = 150.0  # deg/m: half the paper's K_z, a slower dive
    t_ours, depth_ours, metrics = ours({"controller.K_z": gain})
    t, depth = (simulate(system_fmu, {"controller.K_z": gain})[k] for k in ("time", "depth"))
    assert abs(at(t, depth, 30.0) - at(t_ours, depth_ours, 30.0)) <= 1e-9
    assert time_to_90_percent(t, depth, DIVE_DEPTH) > 14.07 + 0.5  # half the gain: clearly slower


def test_fmi3_container_of_fmi3_blocks_and_a_mixed_one_dive_the_same(system_fmu, tmp_path):
    fmu3 = build(tmp_path / "fmi3", "--fmi", "3")
    assert read_model_description(str(fmu3)).fmiVersion == "3.0"
    assert validate_fmu(str(fmu3)) == []
    mixed = build(tmp_path / "mixed", "--fmi", "fins=3")  # one FMI 3.0 block: an FMI 2.0 container
    assert read_model_description(str(mixed)).fmiVersion == "2.0"
    t2, depth2 = (simulate(system_fmu)[k] for k in ("time", "depth"))
    for fmu in (fmu3, mixed):
        t, depth = (simulate(fmu)[k] for k in ("time", "depth"))
        assert abs(at(t, depth, 30.0) - at(t2, depth2, 30.0)) <= 1e-9, fmu
    on_fmu3 = cosim.run("dive", fmu=fmu3, write_files=False)  # our master on the FMI 3.0 container
    assert abs(at(on_fmu3.results["time"], on_fmu3.results["vehicle.depth"], 30.0) - at(t2, depth2, 30.0)) <= 1e-9
    assert on_fmu3.fmi_label == "FMI 3.0"


def test_the_container_steps_in_our_masters_order(system_fmu):
    order = gauss_seidel_order(system_fmu.parent / "gen2_uuv.ssp")
    with zipfile.ZipFile(system_fmu) as archive:
        configuration = archive.read("resources/container.txt").decode()
    embedded = [line.split()[0] for line in configuration.splitlines() if line.split()[:1]
                and line.split()[0].endswith("_block.fmu")]  # "vehicle_block.fmu 2 0": name, FMI version, kind
    assert [Path(name).stem.removesuffix("_block") for name in embedded] == order


def test_a_wrong_order_and_a_missing_toolbox_are_refused_in_one_line(system_fmu, tmp_path, monkeypatch):
    ssp = system_fmu.parent / "gen2_uuv.ssp"
    with pytest.raises(SystemDescriptionError, match="stepping order vehicle is not one of each"):
        container.build_system_fmu(ssp, tmp_path, ["vehicle"])
    monkeypatch.setitem(sys.modules, "fmu_manipulation_toolbox.assembly", None)
    with pytest.raises(SystemDescriptionError, match="pip install fmu-manipulation-toolbox==2.0"):
        container.build_system_fmu(ssp, tmp_path, ["environment", "guidance", "controller", "fins", "vehicle",
                                                    "sensors"])


@pytest.fixture(scope="module")
def five_fmu_run():
    """Our master's dive on the five FMUs, stepped as the container steps them (Gauss-Seidel)."""
    return cosim.run("dive", algorithm="gauss-seidel")


@pytest.fixture(scope="module")
def our_gauss_seidel_dive(five_fmu_run):
    return five_fmu_run.results["time"], five_fmu_run.results["vehicle.depth"], five_fmu_run.metrics


@pytest.fixture(scope="module")
def fmu_dive(system_fmu, tmp_path_factory):
    """The output folder of `uuv-cosim run dive --fmu Gen2Uuv.fmu`."""
    out = tmp_path_factory.mktemp("fmu_dive")
    assert cli.main(["run", "dive", "--fmu", str(system_fmu), "--out", str(out)]) == 0
    return out


def read_columns(path):
    """{column name: values} of a run's CSV (header cells ``name [unit]``)."""
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    names = [cell.split(" [")[0] for cell in rows[0]]
    return {name: np.array([float(row[i]) for row in rows[1:]]) for i, name in enumerate(names)}


def test_our_run_of_the_fmu_is_the_five_fmu_dive(system_fmu, fmu_dive, five_fmu_run):
    columns = read_columns(fmu_dive / "dive.csv")
    assert list(columns) == list(five_fmu_run.results.dtype.names)  # the columns users know, in our order
    t, depth, z_com = columns["time"], columns["vehicle.depth"], columns["controller.z_com"]
    ours_t, ours_depth = five_fmu_run.results["time"], five_fmu_run.results["vehicle.depth"]
    assert abs(time_to_90_percent(t, depth, DIVE_DEPTH) - five_fmu_run.metrics["dive: time to 90 % of z_com"]) <= 0.01
    manifest = json.loads((fmu_dive / "dive_manifest.json").read_text())
    assert manifest["metrics"]["dive: time to 90 % of z_com"] == pytest.approx(14.07, abs=0.01)
    assert abs(at(t, depth, 30.0) - at(ours_t, ours_depth, 30.0)) <= 1e-9  # the CSV's 17 digits
    # the resurfacing applied at 30 s (after that row is recorded), as on the five FMUs; the vehicle follows it up
    assert np.all(z_com[t <= RESURFACING_TIME + 1e-9] == DIVE_DEPTH) and np.all(z_com[t > RESURFACING_TIME + 1e-9] == 0)
    np.testing.assert_array_equal(z_com, five_fmu_run.results["controller.z_com"])
    assert abs(at(t, depth, 30.0) - DIVE_DEPTH) < 0.005 and abs(depth[-1]) < 0.005
    digest = hashlib.sha256(system_fmu.read_bytes()).hexdigest()
    assert manifest["fmus"] == {"Gen2Uuv": {"file": "Gen2Uuv.fmu", "sha256": digest, "fmi_version": "2.0"}}
    assert manifest["variants"] == five_fmu_run.variants and manifest["algorithm"] == "gauss-seidel"
    assert (fmu_dive / "dive.png").stat().st_size > 10_000
    assert "dive: time to 90 % of z_com: 14.070 s" in (fmu_dive / "dive_summary.txt").read_text()


def test_a_parameter_set_and_an_override_on_the_fmu_are_those_of_the_ssp(system_fmu, fmu_dive):
    ssp = system_fmu.parent / "gen2_uuv.ssp"
    gen2_depth = at(*(read_columns(fmu_dive / "dive.csv")[c] for c in ("time", "vehicle.depth")), 20.0)
    for choice in ({"parameter_set": "gen1"}, {"overrides": {"controller.K_z": "1.5 deg/cm"}}):
        on_fmu = cosim.run("dive", fmu=system_fmu, write_files=False, **choice)
        on_ssp = cosim.run("dive", ssp=ssp, write_files=False, **choice)
        depth = at(on_fmu.results["time"], on_fmu.results["vehicle.depth"], 20.0)
        assert abs(depth - at(on_ssp.results["time"], on_ssp.results["vehicle.depth"], 20.0)) <= 1e-9, choice
        assert abs(depth - gen2_depth) > 1e-5, choice  # it changed the run (gen1: by 0.18 mm), so it was applied
        assert on_fmu.overrides == on_ssp.overrides and on_fmu.scenario.parameter_set == on_ssp.scenario.parameter_set


def test_bad_input_on_the_fmu_is_one_line_naming_the_file_the_variable_and_the_value(system_fmu, tmp_path,
                                                                                     capsys):
    not_an_fmu = tmp_path / "notes.fmu"
    not_an_fmu.write_text("not a zip")
    vehicle_alone = system_fmu.parent / "fmus" / "UuvVehicle.fmu"  # names its variables depth, u, ...
    for arguments, line in (
            (["--fmu", str(not_an_fmu)], f"--fmu {not_an_fmu}: is not an FMU (not a zip archive)"),
            (["--fmu", str(vehicle_alone)], f"--fmu {vehicle_alone}: has no parameter or input controller.z_com, "
                                            f"which {load_scenario('dive').path} [[schedule]] #1 sets to 0.0 at 30 s"),
            (["--fmu", str(system_fmu), "--set", "vehicle.depth=3"],
             f"--fmu {system_fmu}: vehicle.depth is an output, not a parameter or input, which --set "
             "vehicle.depth=3 sets to 3.0"),
            (["--fmu", str(system_fmu), "--set", "vehicle.M=3"],
             f"--fmu {system_fmu}: has no parameter or input vehicle.M, which --set vehicle.M=3 sets to 3.0")):
        assert cli.main(["run", "dive", *arguments, "--out", str(tmp_path)]) == EXIT_BAD_INPUT
        errors = [e for e in capsys.readouterr().err.splitlines() if e.startswith("error")]
        assert len(errors) == 1 and errors[0].startswith(f"error: {line}"), errors
    assert not list(tmp_path.glob("dive*"))


def test_the_fmu_runs_at_its_own_stepping_only(system_fmu):
    with pytest.raises(ScenarioError, match=r"^algorithm jacobi: fmu .*Gen2Uuv.fmu steps its blocks itself, "
                                            r"gauss-seidel in the order sensors, guidance, controller, fins, "
                                            r"environment, vehicle"):
        cosim.run("dive", fmu=system_fmu, algorithm="jacobi", write_files=False)
    asking = load_scenario("dive")
    asking.algorithm = "jacobi"  # as a scenario file's algorithm = "jacobi"
    with pytest.raises(ScenarioError, match=f"^{asking.path}: algorithm jacobi: fmu .*Gen2Uuv.fmu steps its blocks"):
        cosim.run(asking, fmu=system_fmu, write_files=False)
    with pytest.raises(ScenarioError, match=r"^step_size 0.02: fmu .*Gen2Uuv.fmu steps its blocks every 0.01 s"):
        cosim.run("dive", fmu=system_fmu, step_size=0.02, write_files=False)
    for choice in ({"ssp": system_fmu.parent / "gen2_uuv.ssp"}, {"use": ["sensors=realistic"]}, {"fmi": 3}):
        with pytest.raises(VariantError, match=f"cannot apply to fmu {system_fmu}: the FMU is the whole system"):
            cosim.run("dive", fmu=system_fmu, write_files=False, **choice)


def test_the_libcosim_c_host_runs_it_as_one_fmu(system_fmu, our_gauss_seidel_dive, tmp_path):
    libcosimc = site_packages("libcosimpy") / "libcosimc"
    host = compile_host("libcosim_host.c", tmp_path, libcosimc, "libcosimc.so")
    printed = values_printed(run_clean([host, "fmu", system_fmu, 0.01, 30.0, "vehicle.depth"], tmp_path))
    t_ours, depth_ours, _ = our_gauss_seidel_dive
    assert abs(printed["vehicle.depth"] - at(t_ours, depth_ours, 30.0)) <= 1e-9


def test_the_ecos_cli_runs_it_as_one_fmu(system_fmu, our_gauss_seidel_dive, tmp_path):
    ecos = tmp_path / "ecos"  # the wheel ships the CLI without its executable bit
    shutil.copy2(site_packages("ecospy") / "binaries" / "ecos", ecos)
    ecos.chmod(ecos.stat().st_mode | stat.S_IXUSR)
    fmu = tmp_path / system_fmu.name
    shutil.copy2(system_fmu, fmu)
    run_clean([ecos, "simulate", "--path", fmu, "--stepSize", 0.01, "--stopTime", 30.0, "-l", "warn"], tmp_path)
    with open(fmu.with_suffix(".csv"), newline="") as handle:
        rows = list(csv.reader(handle, skipinitialspace=True))
    column = rows[0].index("instance::vehicle.depth[REAL]")
    depth = np.array([float(row[column]) for row in rows[1:]])  # rows at 0, h, ..., 30 s - h; six decimals
    t_ours, depth_ours, _ = our_gauss_seidel_dive
    np.testing.assert_allclose(depth, depth_ours[t_ours < 30.0 - 1e-9], rtol=0, atol=5e-7)


def test_a_variant_chosen_with_use_is_the_block_inside(tmp_path):
    fmu = build(tmp_path, "--use", "sensors=realistic")
    sensors = load_system(tmp_path / "gen2_uuv.ssp").components["sensors"]
    assert sensors.model_description.coSimulation.modelIdentifier == "UuvSensorsRealistic"
    with zipfile.ZipFile(fmu) as archive:
        assert "\nUuvSensorsRealistic\n" in archive.read("resources/container.txt").decode()
    exposed = {name.partition(".")[2] for name in variables(fmu) if name.startswith("sensors.")}
    declared = {v.name for v in sensors.variables.values() if v.causality in ("parameter", "output")}
    assert declared <= exposed and len(declared) > len({"depth_m", "roll", "pitch"})


def test_the_readme_commands_run_as_typed_and_give_what_it_says(tmp_path):
    text = section("## One FMU for single-FMU tools")
    first_block = "```sh\n" + blocks(text, "sh")[0] + "```"  # the second needs the C hosts of test_portable
    commands = command_lines(first_block)
    assert commands[0].startswith("uuv-cosim build --system-fmu") and len(commands) == 6
    for command in commands:
        done = run_readme_command(command, tmp_path)
        assert done.returncode == 0, f"{command}\n{done.stdout}\n{done.stderr}"
    with open(tmp_path / "dive.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    t = np.array([float(row["time"]) for row in rows])
    depth = np.array([float(row["vehicle.depth"]) for row in rows])
    assert f"reaches 90 % of 40 cm at {time_to_90_percent(t, depth, DIVE_DEPTH):.2f} s" in " ".join(text.split())
    with open(tmp_path / "dive_Kz150.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    slower = time_to_90_percent(np.array([float(r["time"]) for r in rows]),
                                np.array([float(r["vehicle.depth"]) for r in rows]), DIVE_DEPTH)
    assert f"half the depth gain, at {slower:.2f} s" in " ".join(text.split())
    ours_on_it = read_columns(tmp_path / "fmu_run" / "dive.csv")
    at_90 = time_to_90_percent(ours_on_it["time"], ours_on_it["vehicle.depth"], DIVE_DEPTH)
    assert f"Its dive reaches 90 % of 40 cm at {at_90:.2f} s" in " ".join(text.split())
    assert json.loads((tmp_path / "fmu_run" / "dive_manifest.json").read_text())["fmus"]["Gen2Uuv"]["file"] \
        == "Gen2Uuv.fmu"
    refused = run_readme_command("uuv-cosim run dive --fmu fmus/UuvVehicle.fmu", tmp_path)
    printed = next(line for line in text.splitlines() if line.startswith("error: --fmu"))
    printed = printed.replace(".../dive.toml", str(load_scenario("dive").path))
    assert refused.returncode == EXIT_BAD_INPUT and refused.stderr.strip().splitlines()[-1] == printed


def test_the_readme_counts_the_ports_a_simulink_user_would_see(system_fmu):
    causalities = [v.causality for v in read_model_description(str(system_fmu)).modelVariables]
    text = " ".join(section("## One FMU for single-FMU tools").split())
    assert f"one block with {causalities.count('input')} input ports" in text
    assert f"{causalities.count('output')} output ports" in text
    assert f"and the {causalities.count('parameter')} parameters in the block's parameter dialog" in text
