"""Runs say what they were: values with units, NaN metrics with their reason,
a manifest per run, outputs named by variant, units in the data files,
`uuv-cosim show`, and the options a user expects."""
import json
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.cli import main as cli
from cosim.quantities import convert, display_factor
from cosim.reports import checkout
from cosim.runner import outputs, plots

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def ssp(built_ssp):
    """The session's build of the default variants (builds are byte-reproducible: test_fmus checks)."""
    return built_ssp


def run_cli(argv, capsys):
    try:
        status = cli.main([str(a) for a in argv])
    except SystemExit as stop:
        status = stop.code
    out, err = capsys.readouterr()
    return status, out, err


# -- units ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("text, unit, expected", [
    ("3 deg/cm", "deg/m", 300.0), ("0.5", "m", 0.5), ("36 km/h", "m/s", 10.0), ("1 rad", "deg", 180 / math.pi),
    ("2 kg*m^2", "kg.m2", 2.0), ("1 g/cm^3", "kg/m3", 1000.0), ("9.81 m/s^2", "m/s2", 9.81),
])
def test_values_with_units_convert_to_the_declared_unit(text, unit, expected):
    assert convert(text, unit, "here") == pytest.approx(expected, rel=1e-12)


def _placeholder_units():
    """(declared unit, shown unit) of every placeholder in the built-in scenarios' descriptions."""
    from cosim.scenario import definition
    from fmus.common.parameters import load_specs
    specs = {block: load_specs(REPO / "fmus" / block / "parameters.json")
             for block in ("controller", "vehicle", "fins", "sensors", "environment", "guidance")}
    pairs = set()
    for path in (REPO / "cosim" / "scenario" / "builtins").glob("*.toml"):
        for key, unit in definition.PLACEHOLDER.findall(path.read_text()):
            component, variable = key.split(".")
            if unit and component in specs and variable in specs[component]:
                pairs.add((specs[component][variable].unit, unit.strip()))
    return sorted(pairs)


def test_the_built_in_descriptions_have_placeholders_in_units():
    assert ("m", "cm") in _placeholder_units() and ("deg/m", "deg/cm") in _placeholder_units()


@pytest.mark.parametrize("declared, shown", _placeholder_units() + [
    ("m", "mm"), ("rad", "deg"), ("rad/s", "deg/s"), ("m/s2", "cm/s2"), ("N.m", "kN.m"), ("kg.m2", "kg.cm2"),
    ("deg/m", "rad/km"), ("1/rad", "1/deg"), ("s/rad", "ms/deg"), ("Hz", "kHz"), ("kg.m2/s", "kg.cm2/ms")])
def test_a_value_shown_in_another_unit_is_scaled_as_pint_converts_it(declared, shown):
    from cosim.quantities import pint_expression
    factor = display_factor(declared, shown)
    assert factor is not None, (declared, shown)
    assert factor == pytest.approx(convert(f"1.0 {pint_expression(declared)}", shown, "here"), rel=1e-14)


@pytest.mark.parametrize("declared, shown", [("m", "s"), ("1", "1/rad"), ("m/s", "km/h"), ("kg", "g"),
                                             ("rad/s/sqrt(Hz)", "rad/s/sqrt(Hz)"), ("m", "ft"), ("K", "degC"),
                                             ("m/s", "m.s-1")])
def test_units_outside_the_blocks_table_are_left_to_pint(declared, shown):
    assert display_factor(declared, shown) is None


def test_the_papers_k_z_on_the_command_line(ssp, tmp_path, capsys):
    status, out, err = run_cli(["run", "dive", "--ssp", ssp, "--stop-time", "20", "--out", tmp_path,
                                "--set", "controller.K_z=3 deg/cm"], capsys)
    assert status == 0, err
    assert "set controller.K_z = 300 deg/m (--set controller.K_z=3 deg/cm)" in out
    manifest = json.loads((tmp_path / "dive_manifest.json").read_text())
    assert manifest["overrides"]["controller.K_z"] == {"value": 300.0, "unit": "deg/m",
                                                       "source": "--set controller.K_z=3 deg/cm"}
    # the same dive as the default K_z = 300 deg/m
    assert manifest["metrics"]["dive: time to 90 % of z_com"] == pytest.approx(14.07, abs=0.01)


def test_a_unit_of_the_wrong_dimension_is_refused(ssp, capsys):
    status, _, err = run_cli(["run", "dive", "--ssp", ssp, "--set", "controller.K_z=3 kg"], capsys)
    assert status == 2 and "'3 kg' is not in a unit of the variable's dimension (it is in deg/m)" in err


def test_units_in_scenario_files_and_sweeps(ssp, tmp_path):
    scenario = tmp_path / "units.toml"
    scenario.write_text('stop_time = 1.0\n[parameters]\n"controller.K_z" = "2 deg/cm"\n"vehicle.m" = "15000 g"\n')
    result = cosim.run(scenario, ssp=ssp)
    assert result.overrides["controller.K_z"]["value"] == pytest.approx(200.0)
    assert result.overrides["vehicle.m"]["value"] == pytest.approx(15.0)
    from cosim.study import sweep as study
    table = study.sweep({"scenario": str(scenario), "grid": {"controller.K_z": ["1 deg/cm", "4 deg/cm"]}},
                        workers=1)
    assert [row["status"] for row in table.rows] == ["ok", "ok"]


# -- NaN metrics say why -------------------------------------------------------------------------------
def test_nan_metrics_give_their_reason(ssp):
    result = cosim.run("dive", ssp=ssp, stop_time=20.0, overrides={"controller.K_z": 30.0})
    notes = result.metric_notes
    assert notes["dive: depth error 25-30 s"] == "window 25-30 s lies beyond the end of the run at 20 s"
    assert notes["dive: time to 90 % of z_com"] == "never reached 90 % of the change within 20 s of the command"
    assert notes["resurfacing: time to 90 %"].startswith("the command at t = 30 s lies beyond the end")
    text = outputs.summary(result)
    assert "dive: time to 90 % of z_com: nan s (never reached 90 % of the change within 20 s" in text
    assert "dive: depth error" in text and all(math.isnan(result.metrics[n]) for n in notes)


# -- manifest, names, formats -----------------------------------------------------------------------------
def test_the_manifest_says_what_was_run(tmp_path):
    result = cosim.run("dive", stop_time=0.5, use={"fins": "flapping"}, out_dir=tmp_path,
                       overrides={"controller.K_r": 1.0})
    assert result.files["csv"].name == "dive_fins-flapping.csv"
    manifest = json.loads(result.files["manifest"].read_text())
    assert manifest["variants"] == {"sensors": "ideal", "controller": "paper", "fins": "flapping", "vehicle": "6dof",
                                   "environment": "still_water", "guidance": "setpoints"}
    assert manifest["overrides"]["controller.K_r"]["unit"] == "s/rad"
    for key in ("scenario", "parameter_set", "stop_time_s", "step_size_s", "algorithm", "package_version",
                "started", "wall_time_s", "warnings"):
        assert key in manifest
    fins = manifest["fmus"]["fins"]
    assert fins["file"] == "UuvFinsFlapping.fmu" and len(fins["sha256"]) == 64
    plain = cosim.run("dive", stop_time=0.5, out_dir=tmp_path)
    assert plain.files["csv"].name == "dive.csv"  # another variant, another file
    assert result.files["csv"].exists()


def test_data_files_carry_units(ssp, tmp_path):
    from scipy.io import loadmat
    csv_result = cosim.run("dive", ssp=ssp, stop_time=0.2, out_dir=tmp_path)
    header = csv_result.files["csv"].read_text().splitlines()[0].split(",")
    assert header[0] == "time [s]" and "vehicle.depth [m]" in header and "vehicle.psi [rad]" in header
    mat = cosim.run("dive", ssp=ssp, stop_time=0.2, out_dir=tmp_path, data_format="mat").files["mat"]
    loaded = loadmat(mat, squeeze_me=True)
    np.testing.assert_array_equal(loaded["vehicle_depth"], csv_result.results["vehicle.depth"])
    assert str(loaded["units"]["vehicle_depth"]) == "m"
    npz = np.load(cosim.run("dive", ssp=ssp, stop_time=0.2, out_dir=tmp_path, data_format="npz").files["npz"])
    np.testing.assert_array_equal(npz["vehicle.depth"], csv_result.results["vehicle.depth"])
    assert json.loads(str(npz["units"]))["vehicle.depth"] == "m"


def test_default_plot_panels_leave_out_flat_signals(ssp):
    result = cosim.run("dive", ssp=ssp, stop_time=5.0)
    panels = plots.default_panels(result)
    assert "vehicle.depth" in panels and "vehicle.w" in panels
    assert "vehicle.psi" not in panels and "vehicle.r" not in panels  # the dive does not turn


def test_plot_panels_are_chosen_and_checked_before_the_run(ssp, tmp_path, capsys):
    status, _, err = run_cli(["run", "dive", "--ssp", ssp, "--stop-time", "0.5", "--out", tmp_path,
                              "--plot", "vehicle.depth,vehicle.thta"], capsys)
    assert status == 2 and "plot panel 'vehicle.thta': not recorded in this run (did you mean 'vehicle.theta'?)" \
        in err and not list(tmp_path.iterdir())
    status, _, err = run_cli(["run", "dive", "--ssp", ssp, "--stop-time", "0.5", "--out", tmp_path,
                              "--plot", "vehicle.depth,vehicle.theta"], capsys)
    assert status == 0 and (tmp_path / "dive.png").exists()


def test_parameter_set_on_the_command_line(ssp, tmp_path, capsys):
    status, out, err = run_cli(["run", "heave_gen2", "--ssp", ssp, "--stop-time", "1", "--out", tmp_path,
                                "--parameter-set", "gen1"], capsys)
    assert status == 0, err
    assert "parameter set gen1" in out
    assert json.loads((tmp_path / "heave_gen2_manifest.json").read_text())["parameter_set"] == "gen1"


# -- finding names ---------------------------------------------------------------------------------------
def test_show_a_block_lists_parameters_inputs_and_outputs(capsys):
    status, out, _ = run_cli(["show", "controller"], capsys)
    assert status == 0
    line = next(text for text in out.splitlines() if text.strip().startswith("K_z "))
    assert "deg/m" in line and "300" in line and "depth gain of eq. 7" in line
    assert "inputs:" in out and "outputs:" in out and "Phi_bias_LF" in out
    status, out, _ = run_cli(["show", "fins=flapping"], capsys)
    assert status == 0 and "UuvFinsFlapping.fmu" in out


def test_show_a_scenario_and_refuse_unknown_names(capsys):
    status, out, _ = run_cli(["show", "dive"], capsys)
    assert status == 0 and "at t = 30 s set controller.z_com = 0" in out
    status, _, err = run_cli(["show", "vehicel"], capsys)
    assert status == 2 and "(did you mean 'vehicle'?)" in err


def test_show_an_fmu_lists_what_it_declares(ssp, tmp_path, capsys):
    with zipfile.ZipFile(ssp) as archive:
        (tmp_path / "UuvController.fmu").write_bytes(archive.read("resources/UuvController.fmu"))
    status, out, _ = run_cli(["show", str(tmp_path / "UuvController.fmu")], capsys)
    assert status == 0 and "FMI 2.0 co-simulation" in out
    line = next(text for text in out.splitlines() if text.strip().startswith("K_z "))
    assert "deg/m" in line and "300.0" in line
    (tmp_path / "notes.fmu").write_text("not an archive")
    status, _, err = run_cli(["show", str(tmp_path / "notes.fmu")], capsys)
    assert status == 2 and "is not an FMU (not a zip archive)" in err


def test_a_refused_name_gets_a_hint_by_description(ssp, capsys):
    status, _, err = run_cli(["run", "dive", "--ssp", ssp, "--set", "vehicle.mass=3"], capsys)
    assert status == 2 and "(did you mean 'm', vehicle mass" in err and "uuv-cosim show vehicle" in err


def test_version(capsys):
    status, out, _ = run_cli(["--version"], capsys)
    assert status == 0 and out.startswith("uuv-cosim ")


# -- the maintenance commands --------------------------------------------------------------------------------
def test_modelcard_check_works_from_an_installed_copy_in_the_clone(monkeypatch, capsys):
    monkeypatch.setattr(checkout, "SOURCE_TREE", None)  # as after a plain `pip install .`
    monkeypatch.chdir(REPO)
    assert cli.main(["modelcard", "--check"]) == 0
    assert "is up to date" in capsys.readouterr().out


def test_modelcard_outside_a_clone_says_what_it_needs(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(checkout, "SOURCE_TREE", None)
    monkeypatch.chdir(tmp_path)
    assert cli.main(["modelcard", "--check"]) == 2
    assert "run it in the repository's folder (a clone), or give --output PATH" in capsys.readouterr().err


def test_derive_says_when_everything_matches(capsys):
    assert cli.main(["derive"]) == 0
    assert "every derived value matches the parameter files" in capsys.readouterr().out


def test_a_mixed_fmi_run_says_which_fmus_are_fmi3(tmp_path):
    result = cosim.run("dive", fmi={"fins": 3}, stop_time=0.1, out_dir=tmp_path)
    assert result.files["csv"].name == "dive_fmi3-fins.csv"
    manifest = json.loads(result.files["manifest"].read_text())
    assert manifest["fmi_versions"]["fins"] == "3.0" and manifest["fmi_versions"]["vehicle"] == "2.0"
    assert "FMI 3.0: fins; 2.0: the others" in outputs.summary(result)


def test_a_schedule_value_takes_a_unit(tmp_path, built_ssp):
    scenario = tmp_path / "dive30.toml"
    scenario.write_text('description = "30 cm"\nstop_time = 0.5\n[[schedule]]\ntime = 0.2\n'
                        'set = "controller.z_com"\nvalue = "30 cm"\n')
    result = cosim.run(scenario, ssp=built_ssp)
    z_com = result.results["controller.z_com"]
    assert z_com[0] == 0.4 and z_com[-1] == pytest.approx(0.3, abs=1e-15)
    scenario.write_text(scenario.read_text().replace("30 cm", "30 kg"))
    with pytest.raises(cosim.ScenarioError, match=r"\[\[schedule\]\] #1 value: '30 kg' is not in a unit of the "
                                                  r"variable's dimension \(it is in m\)"):
        cosim.run(scenario, ssp=built_ssp)
