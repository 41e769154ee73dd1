"""The uuv-cosim command line: success paths and exit codes, through the installed console
script (a subprocess) where a run is cheap, in process (cosim.cli.main) for `paper --check`,
whose report is written from recorded metrics (tests/data/paper_metrics.toml) instead of its runs.

Bad input (exit 2) and failed runs (exit 1) are the CLI's error handling, tested with it."""
import csv
import json
import os
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.cli import main as cli
from cosim.cli import paper
from cosim.readers import read_toml
from cosim.reports import paper as paper_report
from cosim.reports import sensitivity
from cosim.scenario.definition import load

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = Path(sys.executable).with_name("uuv-cosim")
if not SCRIPT.exists():
    SCRIPT = Path(shutil.which("uuv-cosim") or "uuv-cosim")


def uuv_cosim(*args, cwd, source=None):
    """Run the console script; ``source`` puts a copy of the sources first on the path."""
    env = dict(os.environ)
    if source is not None:
        env["PYTHONPATH"] = str(source)
    return subprocess.run([str(SCRIPT), *map(str, args)], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=600)


def test_list_shows_the_scenarios(tmp_path):
    done = uuv_cosim("list", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    for name in ("dive", "turn", "turn_damped", "heave_gen2"):
        assert f"  {name} " in done.stdout


def test_build_writes_the_fmus_and_the_ssp(tmp_path):
    done = uuv_cosim("build", "--out", tmp_path / "b", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "b" / "gen2_uuv.ssp").stat().st_size > 10_000
    assert sorted(p.name for p in (tmp_path / "b" / "fmus").glob("*.fmu")) == [
        "UuvController.fmu", "UuvEnvironment.fmu", "UuvFins.fmu", "UuvGuidance.fmu", "UuvSensors.fmu",
        "UuvVehicle.fmu"]
    assert f"built {tmp_path / 'b' / 'gen2_uuv.ssp'}" in done.stdout


def test_run_writes_what_the_api_computes(tmp_path, built_ssp):
    done = uuv_cosim("run", "dive", "--ssp", built_ssp, "--stop-time", 3, "--set", "controller.K_z=200",
                     "--out", tmp_path / "o", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "scenario dive:" in done.stdout and "dive: time to 90 % of z_com:" in done.stdout
    for suffix in (".csv", ".png", "_summary.txt"):
        assert (tmp_path / "o" / f"dive{suffix}").stat().st_size > 0
    with open(tmp_path / "o" / "dive.csv", newline="") as file:
        rows = list(csv.DictReader(file))
    assert len(rows) == 301                                    # t = 0, 0.01, ..., 3 s
    expected = cosim.run("dive", overrides={"controller.K_z": 200.0}, stop_time=3, ssp=built_ssp)
    assert float(rows[-1]["vehicle.depth [m]"]) == expected.results["vehicle.depth"][-1]   # units in the header
    assert float(rows[-1]["controller.Phi_bias_LF [deg]"]) == expected.results["controller.Phi_bias_LF"][-1]


def test_derive_exits_0_when_the_files_are_current(tmp_path):
    done = uuv_cosim("derive", cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.startswith("gen2: Cd_cross = 0.6832")
    assert "derivation gives" not in done.stdout


def test_derive_exits_1_on_a_stale_value_and_write_repairs_it(tmp_path):
    source = tmp_path / "src"
    for folder in ("cosim", "fmus", "ssp"):
        shutil.copytree(ROOT / folder, source / folder, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", source)
    path = source / "fmus" / "vehicle" / "parameters.json"
    original = path.read_text(encoding="utf-8")
    document = json.loads(original)
    document["parameters"]["Iz"]["values"]["gen2"] *= 2.0
    path.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")

    stale = uuv_cosim("derive", cwd=tmp_path, source=source)
    assert stale.returncode == 1
    assert f"{path}: Iz [gen2] is " in stale.stdout and "derivation gives 0.801610378466" in stale.stdout
    assert stale.stdout.count("derivation gives") == 1

    written = uuv_cosim("derive", "--write", cwd=tmp_path, source=source)
    assert written.returncode == 0 and "parameter files rewritten" in written.stdout
    assert path.read_text(encoding="utf-8") == original
    assert uuv_cosim("derive", cwd=tmp_path, source=source).returncode == 0


PAPER_METRICS = ROOT / "tests" / "data" / "paper_metrics.toml"


def _flat_trace(scenario):
    """Two rows of zeros in every column the report's figures plot for ``scenario``."""
    columns = {column for _, runs, column, *_ in paper_report.FIGURES.values() if scenario in dict(runs)}
    if scenario in paper_report.COMMANDS:
        columns.add(paper_report.COMMANDS[scenario][0])
    trace = np.zeros(2, dtype=[("time", float)] + [(column, float) for column in sorted(columns)])
    trace["time"] = [0.0, 1.0]
    return trace


@pytest.fixture(scope="module")
def recorded_report():
    """(results, spread) as cosim.reports.paper.run_report returns them, without its runs: each
    scenario's metrics from tests/data/paper_metrics.toml with flat traces for the figures, and a
    spread in which no assumption moves a prediction."""
    metrics, _ = read_toml(PAPER_METRICS, what="metrics")
    results = {name: cosim.RunResult(load(name), _flat_trace(name), metrics[name])
               for name in paper_report.scenario_names()}
    nominal = {(p.scenario, p.metric): metrics[p.scenario][p.metric] for p in sensitivity.PREDICTIONS}
    by_case = {(a.name, c.label): nominal for a in sensitivity.ASSUMPTIONS for c in a.cases}
    return results, sensitivity.Spread(nominal, by_case)


@pytest.mark.parametrize("dive_time, exit_code", [(None, 0), (16.5, 1)])
def test_paper_check_exit_code(monkeypatch, tmp_path, capsys, recorded_report, dive_time, exit_code):
    """`paper --check` exits 0 with every number within the paper's tolerance, 1 when one leaves it
    (the Fig. 10 dive outside 14 +- 2 s). The report is written from recorded metrics: its runs are
    tests/test_paper_runs.py's."""
    results, spread = recorded_report
    if dive_time is not None:
        dive = results["dive"]
        results = dict(results, dive=replace(dive, metrics=dict(dive.metrics, **{
            "dive: time to 90 % of z_com": dive_time})))
    monkeypatch.setattr(paper, "run_report", lambda ssp, progress=None, workers=None: (results, spread))
    assert cli.main(["paper", "--check", "--out", str(tmp_path / "report")]) == exit_code
    out, err = capsys.readouterr()
    report = (tmp_path / "report" / "report.md").read_text(encoding="utf-8")
    assert "## Sensitivity of the predictions to the assumed inputs" in report
    assert f"report: {tmp_path / 'report' / 'report.md'}" in out
    if exit_code:
        assert "outside their tolerance" in err
        assert "| 16.500 s |" in out
    else:
        assert err.count("outside") == 0
        assert "| 14.070 s |" in out


@pytest.mark.parametrize("args, message", [
    (["run", "dive", "--stop-time", "-5"], "error: --stop-time -5"),
    (["run", "dive", "--set", "controller.K_zz=1"], "did you mean 'K_z'"),
    (["run", "dive", "--set", "vehicle.m=0"], "outside its declared range (0, inf]"),
    (["build", "--out", "{file}"], "is a file"),
    (["paper", "--out", "{file}"], "is a file"),
    (["sweep", "dive_gains", "--workers", "0", "--out", "{tmp}/s"], "--workers"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, built_ssp, args, message):
    """Through the console script: exit 2, one line on stderr, nothing on stdout, before any run."""
    (tmp_path / "afile").write_text("not a folder")
    args = [a.format(file=tmp_path / "afile", tmp=tmp_path) for a in args]
    if args[0] == "run":
        args += ["--ssp", str(built_ssp)]
    done = uuv_cosim(*args, cwd=tmp_path)
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert done.stdout == ""


def test_a_failed_run_exits_1_and_keeps_its_rows(tmp_path, built_ssp):
    """A pitch moment large enough to take theta through 90 deg: the vehicle stops the run at
    the RK4 substep where it happens; the rows before it are written."""
    done = uuv_cosim("run", "dive", "--ssp", built_ssp, "--stop-time", 5, "--set", "vehicle.ext_M=50",
                     "--out", tmp_path / "o", cwd=tmp_path)
    assert done.returncode == 1, (done.stdout, done.stderr)
    assert "error: component vehicle: doStep at t = " in done.stderr and "Euler-angle kinematics" in done.stderr
    rows = (tmp_path / "o" / "dive.csv").read_text().splitlines()
    assert 2 < len(rows) < 501
