"""A user's first hour: metrics and titles follow the values a run used, sweeps are
discoverable, and a user's own FMU is reported as such."""
import json
import shutil

import numpy as np
import pytest

import cosim
import cosim.study.spec
from cosim import progress
from cosim.cli import listing, show
from cosim.errors import ScenarioError, ScenarioWarning
from cosim.runner.outputs import summary
from cosim.scenario import definition, metrics
from cosim.study import plots as plots_of_a_sweep


def test_a_dive_to_20_cm_is_measured_against_20_cm():
    result = cosim.run("dive", overrides={"controller.z_com": "20 cm", "controller.K_z": "2 deg/cm"},
                       stop_time=35.0, write_files=False)
    t, depth = result.results["time"], result.results["vehicle.depth"]
    settled = depth[(t >= 25) & (t <= 30)]
    assert np.max(np.abs(settled - 0.2)) < 0.01  # the loop holds the commanded 20 cm
    # the metric measures the approach to 20 cm: the first sample at 90 % of it, by hand
    by_hand = t[np.nonzero(depth >= 0.9 * 0.2)[0][0]]
    assert result.metrics["dive: time to 90 % of z_com"] == pytest.approx(by_hand, abs=1e-9)
    assert result.metrics["dive: depth error 25-30 s"] == pytest.approx(100 * np.max(np.abs(settled - 0.2)))
    assert "dive: time to 90 % of z_com" not in result.metric_notes
    # the title (the description) says what was run, not the scenario file's nominal values
    assert "z_com = 20 cm" in result.scenario.description and "K_z = 2 deg/cm" in result.scenario.description
    assert "{" not in result.scenario.description


def test_show_and_list_fill_in_the_nominal_values():
    text = show.describe("dive")
    assert "z_com = 40 cm" in text and "K_z = 3 deg/cm" in text
    assert "target = 0.4 (start value of controller.z_com)" in text
    scenario = definition.nominal(definition.load("current_hold"))
    assert "z_com = 40 cm" in scenario.description


def test_a_target_naming_no_variable_is_refused_with_its_metric():
    metric = {"name": "m", "kind": "settling_error", "signal": "vehicle.depth", "target": "controller.nope",
              "window": [0.0, 1.0]}

    def lookup(key, where):
        raise ScenarioError(f"{where}: {key} has no start value in this run")
    with pytest.raises(ScenarioError, match=r"metric 'm': target: controller.nope has no start value"):
        metrics.for_run(metric, lookup)
    with pytest.raises(ScenarioError, match=r"target: 'z_com' must be 'component.variable'"):
        definition.read_metric("f.toml: [[metric]] #1", {**metric, "target": "z_com"})


def test_a_placeholder_is_written_in_its_unit():
    lookup = definition.start_value_lookup({"controller": {"K_z": 300.0, "z_com": 0.4}},
                                           lambda c, v: {"K_z": "deg/m", "z_com": "m"}[v])
    assert definition.fill_in("K_z = {controller.K_z:deg/cm}, {controller.z_com}", lookup, "d") == \
        "K_z = 3 deg/cm, 0.4 m"
    with pytest.raises(ScenarioError, match=r"d: \{vehicle.m\}: vehicle.m has no start value"):
        definition.fill_in("{vehicle.m}", lookup, "d")


def test_list_names_the_sweeps_and_show_describes_one(capsys):
    listing.run(None)
    printed = capsys.readouterr().out
    assert "sweeps (" in printed and "  dive_gains " in printed and "  dive_montecarlo " in printed
    text = show.describe("dive_gains")
    assert text.startswith("sweep dive_gains") and "16 runs" in text  # 4 K_z x 4 K_theta
    assert "grid controller.K_z = 150, 300, 450, 600" in text
    assert "200 random draws" in show.describe("dive_montecarlo")
    with pytest.raises(ScenarioError, match="sweeps: dive_gains, dive_montecarlo"):
        show.describe("dive_gainz")


def test_a_user_fmu_is_reported_as_the_users_even_a_copy_of_ours(tmp_path, built_fmus):
    mine = tmp_path / "my_imu.fmu"
    shutil.copy(built_fmus["sensors"], mine)  # our ideal sensors' FMU, under the user's name
    result = cosim.run("dive", use={"sensors": str(mine)}, stop_time=2.0, out_dir=tmp_path / "out")
    assert result.variants["sensors"] == "my_imu.fmu"
    assert result.variants_label == "sensors=my_imu.fmu"
    assert "variants: sensors=my_imu.fmu" in summary(result)
    manifest = json.loads(result.files["manifest"].read_text(encoding="utf-8"))
    assert manifest["variants"]["sensors"] == "my_imu.fmu" and manifest["variants"]["fins"] == "quasi_steady"


def test_a_sweep_says_why_its_metrics_are_nan_and_reports_progress_into_a_log(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(progress, "LINES_PER_TOTAL", 2)
    spec = {"scenario": "dive", "stop_time": 2.0, "metrics": ["dive: time to 90 % of z_com"],
            "grid": {"controller.K_z": [150.0, 300.0, 450.0, 600.0]}}
    with pytest.warns(ScenarioWarning) as caught:
        result = cosim.sweep(spec, workers=1, out_dir=tmp_path, progress=True)
    said = [str(w.message) for w in caught]
    # the resurfacing command at 30 s lies past the sweep's 2 s stop time, as a run warns
    assert any("[[schedule]] #1 sets controller.z_com at t = 30 s, at or after the stop time 2 s" in m
               for m in said)
    reason = "never reached 90 % of the change within 2 s of the command"
    assert all(row["status"] == "ok" and row["notes"] == f"dive: time to 90 % of z_com: {reason}"
               for row in result.rows)
    assert f"sweep: dive: time to 90 % of z_com is NaN in all 4 finished runs ({reason}): no plot of it" in said
    assert not [kind for kind in result.files if kind.startswith("plot")]
    # stderr is no terminal here: a plain line at every half of the runs, and the last
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("run ")]
    assert [line.split(" (")[0] for line in lines] == ["run 2/4", "run 4/4"]


def test_the_sweep_plots_label_the_metrics_with_their_units():
    spec = {"scenario": "dive", "grid": {"controller.K_z": [150.0, 300.0]}}
    labelled = plots_of_a_sweep._with_metric_units(cosim.study.spec.load_spec(spec))
    assert plots_of_a_sweep._label(labelled, "dive: overshoot") == "dive: overshoot (%)"
    assert plots_of_a_sweep._label(labelled, "dive: depth error 25-30 s") == "dive: depth error 25-30 s (cm)"
