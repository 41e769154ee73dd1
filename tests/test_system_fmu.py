"""Gen2Uuv.fmu, the closed loop as one FMU (`uuv-cosim build --system-fmu`): its interface
against the blocks it embeds, fmpy's validation, and its dive against our master's with the
same (Gauss-Seidel) stepping order. The container is simulated by fmpy in a child process
(tests/hosts/simulate_system_fmu.py), as a single-FMU tool would load it, and by libcosim's
C API and ecos's CLI as a single FMU, with no Python of theirs (tests/test_portable.py's hosts)."""
import csv
import json
import shutil
import stat
import subprocess
import sys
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
from cosim.errors import SystemDescriptionError
from cosim.system import container
from cosim.system.ssd import load_system
from cosim.system.ssv import bound_parameter_file, read_ssv

CHILD = Path(__file__).resolve().parent / "hosts" / "simulate_system_fmu.py"
DIVE_DEPTH = 0.4  # m, the Gen2 set's controller.z_com


def build(out, *flags):
    assert cli.main(["build", "--system-fmu", "--out", str(out), *flags]) == 0
    return out / container.SYSTEM_FMU_NAME


@pytest.fixture(scope="module")
def system_fmu(tmp_path_factory):
    return build(tmp_path_factory.mktemp("system_fmu"))


def simulate(fmu, tmp_path, start_values=None):
    """(time, depth) of the container's 60 s dive and resurfacing, run by fmpy in a child process."""
    out = tmp_path / "depth.npy"
    subprocess.run([sys.executable, str(CHILD), str(fmu), str(out), json.dumps(start_values or {})],
                   check=True, capture_output=True, text=True, timeout=600)
    table = np.load(out)
    return table[:, 0], table[:, 1]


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


def test_the_dive_is_ours_with_gauss_seidel(system_fmu, tmp_path):
    t_ours, depth_ours, metrics = ours()
    t, depth = simulate(system_fmu, tmp_path)
    assert abs(time_to_90_percent(t, depth, DIVE_DEPTH) - metrics["dive: time to 90 % of z_com"]) <= 0.01
    assert abs(at(t, depth, 30.0) - at(t_ours, depth_ours, 30.0)) <= 1e-9
    # the physics: settled on the command before the resurfacing, back at the surface by 60 s
    assert abs(at(t, depth, 30.0) - DIVE_DEPTH) < 0.005
    assert abs(depth[-1]) < 0.005


def test_a_parameter_set_on_the_fmu_acts_as_our_set(system_fmu, tmp_path):
    gain = 150.0  # deg/m: half the paper's K_z, a slower dive
    t_ours, depth_ours, metrics = ours({"controller.K_z": gain})
    t, depth = simulate(system_fmu, tmp_path, {"controller.K_z": gain})
    assert abs(at(t, depth, 30.0) - at(t_ours, depth_ours, 30.0)) <= 1e-9
    assert time_to_90_percent(t, depth, DIVE_DEPTH) > 14.07 + 0.5  # half the gain: clearly slower


def test_fmi3_container_of_fmi3_blocks_and_a_mixed_one_dive_the_same(system_fmu, tmp_path):
    fmu3 = build(tmp_path / "fmi3", "--fmi", "3")
    assert read_model_description(str(fmu3)).fmiVersion == "3.0"
    assert validate_fmu(str(fmu3)) == []
    mixed = build(tmp_path / "mixed", "--fmi", "fins=3")  # one FMI 3.0 block: an FMI 2.0 container
    assert read_model_description(str(mixed)).fmiVersion == "2.0"
    t2, depth2 = simulate(system_fmu, tmp_path)
    for fmu in (fmu3, mixed):
        t, depth = simulate(fmu, tmp_path)
        assert abs(at(t, depth, 30.0) - at(t2, depth2, 30.0)) <= 1e-9, fmu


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
def our_gauss_seidel_dive():
    return ours()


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
    assert commands[0].startswith("uuv-cosim build --system-fmu") and len(commands) == 5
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
