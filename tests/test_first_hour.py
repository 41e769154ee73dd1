"""A user's first hour: metrics and titles follow the values a run used, sweeps are
discoverable, and a user's own FMU is reported as such."""
import json
import shutil

import numpy as np
import pytest

import cosim
from cosim.cli import listing, show
from cosim.errors import ScenarioError
from cosim.runner.outputs import summary
from cosim.scenario import definition, metrics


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
