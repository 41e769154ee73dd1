"""Bad input, lost data, Ctrl-C and faults inside a step: every one ends in the
project's own error (one line and exit 2 for bad input, 1 for a failed run, 130
for Ctrl-C on the CLI), and nothing a user owns is touched. Other signals, full
disks, symbolic links and concurrent builds: tests/test_reliable_runs.py.

One test (or one parametrized test) per class of fault; property-based tests
(hypothesis) over the scenario loader and the CLI's argument handling.
"""
import math
import os
import shutil
import signal
import subprocess
import threading
import tomllib
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from ssp_edit import edit_parameter_set

import cosim
import cosim.master.execution
import cosim.runner.runner
from cosim.cli import main as cli
from cosim.cli import paper
from cosim.errors import ScenarioError, SystemDescriptionError
from cosim.runner.outputs import check_output_folder
from cosim.scenario.definition import load
from cosim.system.ssd import load_system


@pytest.fixture(scope="module")
def ssp(built_ssp):
    """The session's build of the default variants (builds are byte-reproducible: test_fmus checks)."""
    return built_ssp


def run_cli(argv, capsys):
    """(exit status, stdout, stderr) of the console script, in this process."""
    try:
        status = cli.main([str(a) for a in argv])
    except SystemExit as stop:  # argparse's own usage errors
        status = stop.code
    out, err = capsys.readouterr()
    return status, out, err


# -- time settings ------------------------------------------------------------
@pytest.mark.parametrize("flags, message", [
    (["--stop-time", "-5"], "--stop-time -5.0: must be a finite number of seconds > 0"),
    (["--stop-time", "0"], "--stop-time 0.0: must be a finite number of seconds > 0"),
    (["--step", "-0.01"], "--step -0.01: must be a finite number of seconds > 0"),
    (["--step", "0"], "--step 0.0: must be a finite number of seconds > 0"),
    (["--stop-time", "inf"], "--stop-time inf: must be a finite"),
    (["--stop-time", "nan"], "--stop-time nan: must be a finite"),
    (["--stop-time", "0.015"], "is not a whole number of communication steps of 0.01 s"),
])
def test_bad_time_settings_on_the_cli(flags, message, capsys, ssp):
    status, out, err = run_cli(["run", "dive", "--ssp", ssp, *flags], capsys)
    assert status == 2
    assert err.strip().splitlines() == [f"error: {err.strip().split('error: ', 1)[1]}"]
    assert message in err and out == ""


@pytest.mark.parametrize("settings_", [dict(step_size=0), dict(step_size=-0.01), dict(stop_time=math.inf),
                                       dict(stop_time=math.nan), dict(stop_time=-1.0), dict(stop_time="10"),
                                       dict(step_size=True)])
def test_bad_time_settings_in_the_api(settings_, ssp):
    with pytest.raises(ScenarioError, match="must be a finite number of seconds > 0"):
        cosim.run("dive", ssp=ssp, **settings_)


@pytest.mark.parametrize("line, message", [
    ("stop_time = 0.0", "stop_time = 0.0: must be a finite"),
    ("stop_time = -3", "stop_time = -3.0: must be a finite"),
    ("stop_time = inf", "stop_time: inf is not finite"),
    ("stop_time = 1.0\nstep_size = 0", "step_size = 0.0: must be a finite"),
    ("stop_time = 1.0\n[record]\ninterval = 0", "[record] interval = 0: must be a whole number >= 1"),
    ("stop_time = 1.0\n[record]\ninterval = 1.5", "[record] interval = 1.5: must be a whole number >= 1"),
])
def test_bad_time_settings_in_a_scenario_file(line, message, tmp_path):
    path = tmp_path / "times.toml"
    path.write_text(line + "\n")
    with pytest.raises(ScenarioError) as refused:
        load(path)
    assert str(path) in str(refused.value) and message in str(refused.value)


# -- nothing of the user's is deleted or overwritten ---------------------------
def test_running_an_ssp_leaves_the_folder_beside_it_alone(ssp, tmp_path, capsys):
    archive = tmp_path / "mission.ssp"
    shutil.copy2(ssp, archive)
    mine = tmp_path / "mission"
    mine.mkdir()
    (mine / "notes.txt").write_text("precious")
    status, _, err = run_cli(["run", "dive", "--ssp", archive, "--stop-time", "0.1", "--out", tmp_path / "o"],
                             capsys)
    assert status == 0, err
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]
    assert (mine / "notes.txt").read_text() == "precious"


def test_building_into_a_folder_keeps_its_other_contents(tmp_path):
    mine = tmp_path / "ssp"  # the name the packager once used for its staging folder
    mine.mkdir()
    (mine / "keep.txt").write_text("mine")
    cosim.build(tmp_path)
    assert (mine / "keep.txt").read_text() == "mine"


def test_a_second_run_is_named_apart_unless_overwrite(ssp, tmp_path):
    out = tmp_path / "out"
    first = cosim.run("dive", ssp=ssp, stop_time=0.1, out_dir=out)
    second = cosim.run("dive", ssp=ssp, stop_time=0.2, out_dir=out)
    assert first.files["csv"].name == "dive.csv" and second.files["csv"].name == "dive_2.csv"
    assert len(first.files["csv"].read_text().splitlines()) == 1 + 11  # the first run's file is intact
    third = cosim.run("dive", ssp=ssp, stop_time=0.3, out_dir=out, overwrite=True)
    assert third.files["csv"].name == "dive.csv"
    assert len(third.files["csv"].read_text().splitlines()) == 1 + 31


# -- output folders are checked before anything runs ----------------------------
def refuse_to_run(*args, **kwargs):
    raise AssertionError("the run started although its output folder is unusable")


@pytest.mark.parametrize("make, message", [
    (lambda tmp: (tmp / "afile").write_text("x") and tmp / "afile", "is a file, not a folder"),
    (lambda tmp: (tmp / "afile").write_text("x") and tmp / "afile" / "sub", "is a file, so the folder"),
])
def test_an_unusable_out_folder_is_refused_before_the_run(make, message, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cosim.runner.runner, "cached_build", refuse_to_run)
    monkeypatch.setattr(cosim.runner.runner, "load_system", refuse_to_run)
    status, _, err = run_cli(["run", "dive", "--out", make(tmp_path)], capsys)
    assert status == 2 and message in err
    monkeypatch.setattr(paper, "cached_build", refuse_to_run)
    status, _, err = run_cli(["paper", "--out", make(tmp_path)], capsys)
    assert status == 2 and message in err


def test_a_read_only_out_folder_is_refused(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    # root may write into any folder whatever its mode, but not into an immutable one
    lock, unlock = ((["chattr", "+i", str(locked)], ["chattr", "-i", str(locked)]) if os.geteuid() == 0
                    else (["chmod", "500", str(locked)], ["chmod", "700", str(locked)]))
    if subprocess.run(lock, capture_output=True).returncode != 0:
        pytest.skip(f"this file system cannot make {locked} read-only with {' '.join(lock[:2])}")
    try:
        status, _, err = run_cli(["run", "dive", "--out", locked / "out"], capsys)
    finally:
        subprocess.run(unlock, check=True)
    assert status == 2 and "permission denied" in err


def test_checking_a_missing_out_folder_makes_nothing_and_races_nothing(tmp_path):
    """Two runs into one new folder: one's check must not fail on the folder the other
    makes meanwhile, nor take away the folder or the files the other made."""
    out = tmp_path / "new" / "out"
    check_output_folder(out)
    assert list(tmp_path.iterdir()) == []
    failures, both_ready = [], threading.Barrier(2)

    def other_run(folder):
        both_ready.wait()
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "dive.csv").write_text("t\n")

    for attempt in range(100):
        folder = tmp_path / f"run{attempt}" / "out"
        other = threading.Thread(target=other_run, args=(folder,))
        other.start()
        both_ready.wait()
        try:
            check_output_folder(folder)
        except (cosim.OutputError, OSError) as error:
            failures.append(str(error))
        other.join()
        assert (folder / "dive.csv").read_text() == "t\n"
    assert failures == []


def test_results_survive_an_output_folder_that_breaks_during_the_run(ssp, tmp_path, monkeypatch):
    out = tmp_path / "out"
    original = cosim.master.execution.Execution.run

    def run_then_break_the_folder(self, *args, **kwargs):
        original(self, *args, **kwargs)
        out.write_text("someone put a file here")  # the folder cannot be created any more

    monkeypatch.setattr(cosim.master.execution.Execution, "run", run_then_break_the_folder)
    result = cosim.run("dive", ssp=ssp, stop_time=0.2, out_dir=out)
    assert out.read_text() == "someone put a file here"
    saved = result.files["csv"]
    assert saved.parent != out and len(saved.read_text().splitlines()) == 1 + 21
    assert any(f"could not write into {out}" in w and str(saved.parent) in w for w in result.warnings)
    assert result.write_error.startswith(f"could not write into {out}")
    shutil.rmtree(saved.parent)


# -- Ctrl-C ---------------------------------------------------------------------
def interrupt_once_running(monkeypatch, after_steps=400):
    """Send SIGINT from another thread shortly after the run has begun stepping."""
    original = cosim.master.algorithms._Algorithm.setup
    calls = []

    def counting(self, execution):
        original(self, execution)
        step = self.step  # with the step kernel's calls, where the run has it

        def counted_step(execution, t, h):
            calls.append(t)
            if len(calls) == after_steps:
                threading.Timer(0.05, os.kill, (os.getpid(), signal.SIGINT)).start()
            return step(execution, t, h)
        self.step = counted_step

    monkeypatch.setattr(cosim.master.algorithms._Algorithm, "setup", counting)


def test_ctrl_c_stops_at_a_communication_point_and_keeps_the_rows(ssp, tmp_path, capsys, monkeypatch):
    """SIGINT from another thread lands wherever the main thread is, most often
    inside an FMU's Python code: the run must still stop cleanly."""
    before = signal.getsignal(signal.SIGINT)
    interrupt_once_running(monkeypatch)
    status, out, err = run_cli(["run", "dive", "--ssp", ssp, "--stop-time", "600", "--out", tmp_path], capsys)
    assert status == 130
    assert "interrupted at t = " in err and "Fatal" not in err and "unknown error" not in err
    stopped_at = float(err.split("interrupted at t = ")[1].split()[0])
    rows = np.genfromtxt(tmp_path / "dive.csv", delimiter=",", names=True)
    assert 0 < stopped_at < 600 and rows["time_s"][-1] == pytest.approx(stopped_at)  # header "time [s]"
    assert np.all(np.isfinite(rows["vehicledepth_m"]))  # header "vehicle.depth [m]"
    assert signal.getsignal(signal.SIGINT) is before  # restored


def test_ctrl_c_in_the_api_raises_interrupted_with_the_results(ssp, monkeypatch):
    interrupt_once_running(monkeypatch)
    with pytest.raises(cosim.Interrupted) as stopped:
        cosim.run("dive", ssp=ssp, stop_time=600)
    results = stopped.value.results.results
    assert results["time"][-1] == pytest.approx(stopped.value.time) and len(results) > 1


# -- faults between communication points ---------------------------------------------
def test_pitch_singularity_is_caught_in_the_substep_and_only_valid_rows_kept(ssp):
    with pytest.raises(cosim.RunError) as failed:
        cosim.run("dive", ssp=ssp, stop_time=10, overrides={"vehicle.ext_M": 20.0})
    message = str(failed.value)
    assert "pitch theta reaches +-90 deg" in message or "too close to +-90 deg" in message
    assert "RK4 substep from t = " in message and "state at its start: " in message
    rows = failed.value.results.results
    assert np.all(np.abs(rows["vehicle.theta"]) < math.pi / 2)
    substep_start = float(message.split("RK4 substep from t = ")[1].split()[0])
    assert rows["time"][-1] <= substep_start < rows["time"][-1] + 0.01


def test_the_vehicle_model_refuses_to_jump_over_the_singularity():
    """A substep long enough to carry theta from below to above 90 deg (where
    |cos theta| never falls under the lock threshold at a sample) is refused."""
    from fmus.common.marine import GimbalLockError
    from fmus.vehicle.model import Vehicle

    vehicle = Vehicle(h_max=0.05)
    vehicle.nu[4] = 20.0  # rad/s of pitch rate: 1 rad per substep
    vehicle.eta[4] = math.radians(60)
    before = (vehicle.eta.copy(), vehicle.nu.copy())
    with pytest.raises(GimbalLockError, match="substep from t = 2 s to 2.05 s"):
        vehicle.step(0.1, np.zeros(6), t=2.0)
    np.testing.assert_array_equal(vehicle.eta, before[0])  # the state stays at the last valid one
    np.testing.assert_array_equal(vehicle.nu, before[1])


# -- scenario files --------------------------------------------------------------------
@pytest.mark.parametrize("text, message", [
    ('stop_time = 10\n[[metric]]\nkind = "completion_time"\nsignal = "vehicle.depth"\ntarget = 0.4\n',
     "a completion_time metric needs t_command"),
    ('stop_time = 10\n[[metric]]\nkind = "steady_rate"\nsignal = "vehicle.depth"\nwindow = [5, 2]\n',
     "window: [5, 2] must be [t_start, t_end]"),
    ('stop_time = 10\n[[metric]]\nkind = "steady_rate"\nsignal = "vehicle.depth"\nwindow = [1, 2]\ntarget = 1\n',
     "target do(es) not apply to a steady_rate metric"),
    ('stop_time = 10\nparameters = [1, 2]\n', "[parameters]: must be a table, not list"),
    ('stop_time = 10\nschedule = 3\n', "schedule: must be an array of tables"),
    ('stop_time = 10\n[record]\nvariables = "vehicle.depth"\n', "[record] variables must be a list"),
    ('stop_time = 10\ndescription = 3\n', "description: 3 is not a string"),
    ('stop_time = 10\nalgoritm = "jacobi"\n', "unknown key(s) algoritm (did you mean 'algorithm'?)"),
    ('stop_time = 10\nalgorithm = "jacobbi"\n', "(did you mean 'jacobi'?)"),
    ('stop_time = 10\n[parameters]\n"controller.K_z" = nan\n', "[parameters] controller.K_z: nan is not finite"),
    ('stop_time = 10\n[[schedule]]\ntime = -1\nset = "controller.z_com"\nvalue = 0\n', "must be >= 0 s"),
    ('stop_time = 10\n[[schedule]]\ntime = 1\nset = "controller"\nvalue = 0\n', "must be 'component.variable'"),
    ('stop_time = [10]\n', "stop_time: [10] is not a number"),
])
def test_a_scenario_file_is_checked_whole_before_running(text, message, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as refused:
        load(path)
    assert str(path) in str(refused.value) and message in str(refused.value)


def test_an_archive_given_as_scenario_gets_a_hint(ssp, capsys):
    status, _, err = run_cli(["run", ssp], capsys)
    assert status == 2 and f"did you mean `uuv-cosim run SCENARIO --ssp {ssp}`?" in err


def test_a_schedule_entry_after_the_stop_time_warns_naming_it(ssp):
    with pytest.warns(cosim.ScenarioWarning, match=r"\[\[schedule\]\] #1 sets controller.z_com at t = 30 s"):
        result = cosim.run("dive", ssp=ssp, stop_time=1.0)
    assert any("never applied" in w for w in result.warnings)


# -- FMU and SSP files -------------------------------------------------------------------
def test_a_use_file_that_is_not_an_fmu_is_refused(tmp_path, capsys):
    notes = tmp_path / "notes.fmu"
    notes.write_text("not an archive")
    status, _, err = run_cli(["run", "dive", "--use", f"sensors={notes}"], capsys)
    assert status == 2 and f"{notes} is not an FMU (not a zip archive)" in err
    empty = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty, "w") as archive:
        archive.writestr("readme.txt", "hello")
    with pytest.raises(cosim.VariantError, match="no modelDescription.xml"):
        cosim.run("dive", use={"sensors": str(empty)})


@pytest.mark.parametrize("make, message", [
    (lambda tmp: tmp / "nothere.ssp", "no such file"),
    (lambda tmp: (tmp / "x.ssp").write_text("text") and tmp / "x.ssp", "not a .ssp archive (not a zip file)"),
    (lambda tmp: _zip(tmp / "y.ssp", {"readme.txt": "x"}), "no SystemStructure.ssd in the archive"),
    (lambda tmp: _zip(tmp / "z.ssp", {"SystemStructure.ssd": "<not-closed"}), "z.ssp:SystemStructure.ssd"),
    (lambda tmp: _zip(tmp / "e.ssp", {"../escape.txt": "x", "SystemStructure.ssd": ""}), "points outside"),
    (lambda tmp: tmp, "is a folder"),
])
def test_bad_ssp_archives_are_refused_naming_the_file(make, message, tmp_path):
    with pytest.raises(SystemDescriptionError) as refused:
        load_system(make(tmp_path))
    assert message in str(refused.value)


def _zip(path, entries):
    with zipfile.ZipFile(path, "w") as archive:
        for name, text in entries.items():
            archive.writestr(name, text)
    return path


def test_a_refused_parameter_set_value_names_its_ssv_file(ssp, tmp_path):
    edited = tmp_path / "mission.ssp"
    edit_parameter_set(ssp, tmp_path / "edited", "gen2_vehicle.ssv", "m", -1.0, edited)
    with pytest.raises(ScenarioError) as refused:
        cosim.run("dive", ssp=edited, stop_time=0.1)
    assert f"{edited}:resources/gen2_vehicle.ssv: vehicle.m = -1.0 kg is outside its declared range (0, inf]" \
        in str(refused.value)


@pytest.mark.parametrize("edit, message", [
    ({"rename": "mass"}, r"gen2_vehicle.ssv: component vehicle has no parameter or input 'mass' \(did you mean 'm', "),
    ({"unit": "m"}, r"gen2_vehicle.ssv: m \(unit 'm'\): .* not in a unit of the variable's dimension \(it is in kg\)"),
])
def test_a_parameter_set_entry_the_fmu_cannot_take_is_refused_before_the_run(ssp, tmp_path, edit, message):
    """An .ssv naming no parameter of its FMU, or giving a value in a unit of another dimension."""
    edited = tmp_path / "mission.ssp"
    edit_parameter_set(ssp, tmp_path / "edited", "gen2_vehicle.ssv", "m", 15.28, edited, **edit)
    with pytest.raises(ScenarioError, match=message):
        cosim.run("dive", ssp=edited, stop_time=0.1)


def test_a_parameter_set_value_is_read_in_its_unit(ssp, tmp_path):
    """An .ssv value with a unit attribute is converted to the variable's unit: the vehicle's
    mass given in grams runs as the same mass in kilograms."""
    mass, _ = edit_parameter_set(ssp, tmp_path / "probe", "gen2_vehicle.ssv", "m", 1.0, tmp_path / "probe.ssp")
    edited = tmp_path / "mission.ssp"
    edit_parameter_set(ssp, tmp_path / "edited", "gen2_vehicle.ssv", "m", float(mass) * 1000.0, edited, unit="g")
    result = cosim.run("heave_gen2", ssp=edited, stop_time=1.0)
    reference = cosim.run("heave_gen2", ssp=ssp, stop_time=1.0)
    assert np.max(np.abs(result.results["vehicle.depth"] - reference.results["vehicle.depth"])) < 1e-12
    assert np.max(reference.results["vehicle.depth"]) > 1e-3  # it moved: the mass matters here


def test_an_exclusive_bound_is_checked_before_the_run(ssp, capsys):
    status, out, err = run_cli(["run", "dive", "--ssp", ssp, "--set", "vehicle.m=0"], capsys)
    assert status == 2 and "vehicle.m = 0.0 kg is outside its declared range (0, inf]" in err and out == ""


def test_setting_an_input_a_connection_drives_is_refused(ssp, capsys):
    """vehicle.current_N comes from the environment block: a value set on it would be overwritten."""
    status, _, err = run_cli(["run", "dive", "--ssp", ssp, "--set", "vehicle.current_N=0.1"], capsys)
    assert status == 2
    assert "vehicle.current_N is an input the connection from environment.current_N drives" in err


def test_overrides_name_their_flag_and_suggest_names(ssp, capsys):
    status, out, err = run_cli(["run", "dive", "--ssp", ssp, "--set", "controler.K_z=3"], capsys)
    assert status == 2 and "--set controler.K_z=3: no component 'controler' (did you mean 'controller'?)" in err
    assert out == "" and len(err.strip().splitlines()) == 1
    with pytest.raises(ScenarioError, match="overrides: component controller has no parameter or input 'K_zz' "
                                            r"\(did you mean 'K_z'\?\)"):
        cosim.run("dive", ssp=ssp, overrides={"controller.K_zz": 3.0})


# -- property-based: any input ends in a run or in the project's own error ---------------------
KEYS = sorted({"description", "parameter_set", "stop_time", "step_size", "algorithm", "use", "parameters",
               "schedule", "record", "metric", "bogus"})
toml_scalars = st.one_of(st.booleans(), st.integers(-5, 100), st.floats(allow_nan=True, allow_infinity=True),
                         st.sampled_from(["gen2", "gen1", "jacobi", "vehicle.depth", "controller.z_com", "x", ""]))
toml_values = st.recursive(toml_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=3),
    st.dictionaries(st.sampled_from(["time", "set", "value", "ramp", "kind", "signal", "window", "target",
                                     "t_command", "interval", "variables", "controller.K_z", "fins"]),
                    inner, max_size=4)), max_leaves=8)


def toml_text(document):
    """A TOML rendering of a generated document (tomllib has no writer)."""
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
        if isinstance(v, (int, str)):
            return repr(v) if isinstance(v, int) else '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return "{" + ", ".join(f'"{k}" = {value(x)}' for k, x in v.items()) + "}"
    return "\n".join(f"{key} = {value(v)}" for key, v in document.items()) + "\n"


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(document=st.dictionaries(st.sampled_from(KEYS), toml_values, max_size=6))
def test_any_scenario_file_loads_or_is_refused_cleanly(document, tmp_path):
    path = tmp_path / "generated.toml"
    text = toml_text(document)
    path.write_text(text)
    try:
        tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return  # our renderer made something that is not TOML: nothing to learn
    try:
        scenario = load(path)
    except ScenarioError as error:
        assert str(path) in str(error)
        return
    assert math.isfinite(scenario.stop_time) and scenario.stop_time > 0 and scenario.step_size > 0


flag_values = {
    "--stop-time": st.sampled_from(["0.02", "0.05", "-1", "0", "nan", "inf", "0.015", "abc", "1e400"]),
    "--step": st.sampled_from(["0.01", "0.005", "0", "-0.01", "nan", "x"]),
    "--algorithm": st.sampled_from(["jacobi", "gauss-seidel", "jacobbi"]),
    "--set": st.sampled_from(["controller.K_z=200", "controller.K_z=inf", "controller.K_z", "vehicle.m=-1",
                              "nothing.x=1", "controller.K_zz=1", "=3", "vehicle.ext_M=nan", "controller.gait=3"]),
    "--use": st.sampled_from(["fins=flapping", "fins=nope", "wings=flapping", "sensors"]),
}


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(scenario=st.sampled_from(["dive", "turn", "div", "nothere.toml"]),
       flags=st.lists(st.sampled_from(sorted(flag_values)), max_size=3),
       data=st.data())
def test_any_command_line_runs_or_fails_cleanly(scenario, flags, data, ssp, tmp_path, capsys):
    argv = ["run", scenario, "--ssp", str(ssp), "--out", str(tmp_path / "out"), "--stop-time", "0.03"]
    for flag in flags:
        argv += [flag, data.draw(flag_values[flag])]
    status, out, err = run_cli(argv, capsys)
    assert status in (0, 1, 2), (argv, err)
    if status == 2 and "usage:" not in err:
        assert err.count("error: ") == 1 and "Traceback" not in err, (argv, err)
    if status == 0:
        assert "csv:" in out
