"""The paper's numbers from real runs of the built FMUs through the master.

Open-loop steady states are calibration targets (cosim/reports/derivation.py solves
them in closed form); these runs check that the built system reproduces them
end to end. The closed-loop numbers (dive, turn, damping) are predictions:
nothing was tuned to them. All runs happen once, as `uuv-cosim paper` does.
"""
from pathlib import Path

import numpy as np
import pytest

from cosim import build
from cosim.readers import read_toml
from cosim.reports import derivation, paper, sensitivity
from cosim.scenario.metrics import evaluate_metrics


@pytest.fixture(scope="module")
def results(paper_results):
    return paper_results


@pytest.mark.parametrize("scenario, metric, target", [
    ("heave_gen2", "steady heave rate", 3.1),      # cm/s, Fig. 8
    ("yaw_gen2", "steady yaw rate", 37.0),         # deg/s, Fig. 9
    ("surge_gen2", "max forward speed", 1.2),      # m/s, Fig. 13
    ("heave_gen1", "steady heave rate", 3.8),      # cm/s, Fig. 14
    ("yaw_gen1", "steady yaw rate", 41.0),         # deg/s, Fig. 15
    ("surge_gen1", "max forward speed", 0.41),     # m/s, Fig. 13
])
def test_open_loop_steady_states_within_5_percent(results, scenario, metric, target):
    assert results[scenario].metrics[metric] == pytest.approx(target, rel=0.05)


def test_yaw_gait_has_near_zero_net_surge(results):
    assert abs(results["yaw_gen2"].metrics["mean surge speed"]) < 0.01  # m/s


def test_dive_prediction(results):
    metrics = results["dive"].metrics
    assert metrics["dive: time to 90 % of z_com"] == pytest.approx(14.0, abs=2.0)  # s, Fig. 10
    assert metrics["dive: overshoot"] <= 15.0                                       # %
    assert metrics["dive: depth error 25-30 s"] <= 2.0                              # cm


def test_turn_prediction_and_yaw_rate_damping(results):
    plain, damped = results["turn"].metrics, results["turn_damped"].metrics
    assert plain["turn: time to 90 % of 180 deg"] == pytest.approx(6.0, abs=1.0)  # s, Fig. 11
    assert damped["turn: overshoot"] < plain["turn: overshoot"]                    # Fig. 12


# What our model computes, pinned to the accuracy it has (the paper's tolerances above are
# the paper's; these catch a change of our own model: a gain halved, a term dropped). Times
# are read on the 10 ms record grid; overshoots and errors are continuous in the parameters.
@pytest.mark.parametrize("scenario, metric, value, tolerance", [
    ("dive", "dive: time to 90 % of z_com", 14.07, 0.006),        # s
    ("dive", "dive: overshoot", 0.1170, 0.0005),                  # %
    ("dive", "dive: depth error 25-30 s", 0.0468, 0.0005),        # cm
    ("dive", "resurfacing: time to 90 %", 14.07, 0.006),          # s
    ("turn", "turn: time to 90 % of 180 deg", 6.05, 0.006),       # s
    ("turn", "turn: overshoot", 17.581, 0.002),                   # %
    ("turn_damped", "turn: overshoot", 13.520, 0.002),            # %
])
def test_our_predictions_are_pinned(results, scenario, metric, value, tolerance):
    found = results[scenario].metrics[metric]
    assert found == pytest.approx(value, abs=tolerance), f"{scenario}: {metric} = {found!r}"


def test_report_and_figures(results, paper_spread, tmp_path):
    path, ok = paper.report(results, tmp_path, paper_spread)
    assert ok
    text = path.read_text()
    for row in paper.ROWS:
        assert row.quantity in text
    for name in paper.FIGURES:
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000
    # every prediction with its range over the assumptions, next to the paper's number
    section = text.split("## Sensitivity of the predictions to the assumed inputs")[1].split("\n## ")[0]
    for prediction in sensitivity.PREDICTIONS:
        line = next(line for line in section.splitlines() if line.startswith(f"| {prediction.label} |"))
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        paper_cell = "-" if prediction.paper is None else f"{prediction.paper:g} {prediction.unit}"
        assert cells[1] == paper_cell
        low, high = (float(v) for v in cells[-2].split()[0::2][:2])
        assert low <= results[prediction.scenario].metrics[prediction.metric] <= high


# -- the sensitivity runs -------------------------------------------------------------------
def test_sensitivity_runs_give_the_reports_numbers_with_the_files_assumptions(results):
    """The sensitivity runs of the turns (pure models, planar vehicle) reproduce the report's FMU runs
    of the 6-DOF vehicle (the pure loop itself is the master's to the last bit:
    tests/test_closed_loop_attitude.py); the dive's metrics all end by the 30 s it is run for."""
    turns = ("turn", "turn_damped")
    found = sensitivity.run_case(sensitivity.Case("as in the parameter files"), turns)
    dive = results["dive"].results
    cut, _ = evaluate_metrics(results["dive"].scenario, dive[dive["time"] <= sensitivity.RUNS["dive"][0] + 1e-9])
    for prediction in (p for p in sensitivity.PREDICTIONS if p.scenario == "dive"):
        assert cut[prediction.metric] == results["dive"].metrics[prediction.metric]
    for prediction in (p for p in sensitivity.PREDICTIONS if p.scenario in turns):
        key = (prediction.scenario, prediction.metric)
        assert found[key] == pytest.approx(results[prediction.scenario].metrics[prediction.metric],
                                           rel=1e-9, abs=1e-9), key


def test_every_sensitivity_case_changes_its_runs(paper_spread):
    for (name, label), found in paper_spread.by_case.items():
        assert any(found[key] != value for key, value in paper_spread.nominal.items()), (name, label)


@pytest.mark.parametrize("assumption", [a for a in sensitivity.ASSUMPTIONS
                                        if any(c.assumed for c in a.cases)], ids=lambda a: a.name)
def test_rederived_sets_keep_the_open_loop_calibration(assumption):
    """Every varied hull or fin geometry is still calibrated to the paper's open-loop heave and yaw:
    4 |k_lift| Phi = -Zw w - Zww w^2 at 3.1 cm/s and 4 T_balance y_fin = -Nrr r^2 at 37 deg/s."""
    P = derivation.PAPER
    for case in assumption.cases:
        derived = derivation.derive_all(case.assumed)["gen2"]
        v, f = derived["vehicle"], derived["fins"]
        w, r = P["heave_gen2"], P["yaw_gen2"]
        assert 4 * abs(f["k_lift"]) * P["Phi_heave"] == pytest.approx(-v["Zw"] * w - v["Zww"] * w * w, rel=1e-12)
        assert 4 * f["thrust_balance"] * f["y_R"] == pytest.approx(-v["Nrr"] * r * r, rel=1e-12)


def test_fin_longitudinal_position_cannot_move_the_symmetric_runs(results):
    """The report does not run x_fin: it enters only Mq and the fins' x_F, x_B (the pitch terms),
    and the dive and the turns barely pitch."""
    nominal = derivation.derive_all()
    moved = derivation.derive_all({"x_fin_fraction": 0.35 / derivation.PAPER["L_gen2"]})
    changed = {(s, b, n) for s in nominal for b in ("vehicle", "fins", "controller")
               for n in nominal[s][b] if nominal[s][b][n] != moved[s][b][n]}
    assert {n for _, _, n in changed} == {"Mq", "x_F", "x_B"}
    for scenario in ("dive", "turn", "turn_damped"):
        assert np.max(np.abs(results[scenario].results["vehicle.theta"])) < 1e-4, scenario


def test_check_fails_when_a_number_is_out_of_tolerance():
    row = paper.ROWS[0]
    assert row.passes(3.1) and not row.passes(3.4) and not row.passes(float("nan"))


@pytest.fixture(scope="module")
def results_full(tmp_path_factory):
    """Every paper run with the complete hydrodynamic vehicle (the gains are the paper's, untouched)."""
    return paper.run_all(build(tmp_path_factory.mktemp("paper_full"), use={"vehicle": "6dof_full"}))


def test_the_full_vehicle_keeps_every_paper_number_within_tolerance(results_full, paper_spread, tmp_path):
    """At hover the full variant's added forces vanish, so the calibrated rows hold by construction;
    the closed-loop predictions move with Lamb's smaller added mass and stay within tolerance."""
    table, ok = paper.table(results_full)
    assert ok, table
    path, _ = paper.report(results_full, tmp_path, paper_spread, use=["vehicle=6dof_full"])
    assert path.read_text().startswith("# uuv-cosim against the Gen2 paper (--use vehicle=6dof_full)")
    assert results_full["surge_gen2"].variants["vehicle"] == "6dof_full"
    # the turn is faster than the default vehicle's (6.05 s): less added inertia in yaw
    assert results_full["turn"].metrics["turn: time to 90 % of 180 deg"] < 6.0


def test_the_recorded_metrics_test_cli_reports_from_are_the_runs_metrics(results):
    """tests/data/paper_metrics.toml stands in for these runs in test_cli.py: it must say what they give
    (to its 4 recorded digits), or the CLI's report test would check a report of numbers we no longer get."""
    recorded, _ = read_toml(Path(__file__).with_name("data") / "paper_metrics.toml", what="metrics")
    assert set(recorded) == set(paper.scenario_names())
    for scenario, metrics in recorded.items():
        for metric, value in metrics.items():
            assert results[scenario].metrics[metric] == pytest.approx(value, rel=5e-4, abs=5e-4), \
                f"{scenario}: {metric}"
