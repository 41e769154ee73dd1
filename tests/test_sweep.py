"""Sweeps and Monte Carlo: the spec, the run expansion, instance reuse, the
process pool and a real dask.distributed cluster (processes), failures,
resume and Ctrl-C."""
import csv
import json
import math
import os
import signal
import threading
from pathlib import Path

import numpy as np
import pytest
from test_provenance import run_cli

import cosim
from cosim.cli import main as cli
from cosim.errors import SweepError
from cosim.runner import runner
from cosim.scenario.definition import load as load_scenario
from cosim.study import sweep as sweeps
from cosim.study import workers
from cosim.study.expansion import expand
from cosim.study.spec import load_spec
from cosim.study.validation import check_values
from cosim.system.cache import Build
from cosim.system.ssd import load_system

SHORT = 2.0
SHORT_DIVE = str(Path(__file__).with_name("data") / "short_dive.toml")


def spec_dict(**extra):
    spec = {"scenario": SHORT_DIVE, "metrics": ["depth at 1.5-2 s"]}
    spec.update(extra)
    return spec


GRID = spec_dict(grid={"controller.K_z": [150.0, "3 deg/cm"], "controller.K_theta": [50.0, 100.0]},
                 parameters={"vehicle.xg": "2 mm"}, traces=["vehicle.depth"])  # units: 300 deg/m, 0.002 m
MONTE_CARLO = {"scenario": SHORT_DIVE, "use": {"sensors": "realistic"},
               "random": {"n": 4, "seed": 3, "sampling": "lhs",
                          "sensors.seed": {"integers": [0, 999]},
                          "vehicle.m,vehicle.volume": {"uniform": [0.9, 1.1], "relative": True},
                          "vehicle.Zww": {"normal": [-46.0, 2.0]}}}


def depth_at_end(rows, out):
    """The last depth of every run's trace, by run id."""
    return {int(r["run_id"]): np.genfromtxt(out / "traces" / f"run_{int(r['run_id']):04d}.csv", delimiter=",",
                                            names=True)["vehicledepth"][-1] for r in rows}


# -- the spec --------------------------------------------------------------------------------------
@pytest.mark.parametrize("change, message", [
    (dict(grids={}), "unknown key(s) grids (did you mean 'grid'?)"),
    (dict(grid={"controller.K_z": []}), "must be a non-empty list"),
    (dict(grid={"controller.K_z": [1.0, math.nan]}), "nan is not finite"),
    (dict(grid={"K_z": [1.0]}), "must be 'component.variable'"),
    (dict(random={"seed": 1, "vehicle.m": {"uniform": [1, 2]}}), "[random] needs n"),
    (dict(random={"n": 2, "vehicle.m": {"uniform": [2, 1]}}), "needs lo < hi"),
    (dict(random={"n": 2, "vehicle.m": {"normal": [1, 0]}}), "standard deviation > 0"),
    (dict(random={"n": 2, "vehicle.m": {"uniform": [1, 2], "normal": [1, 1]}}), "exactly one of"),
    (dict(random={"n": 2, "sampling": "sobol", "vehicle.m": {"uniform": [1, 2]}}), "sampling = 'sobol'"),
    (dict(random={"n": 0, "vehicle.m": {"uniform": [1, 2]}}), "n: 0 must be a whole number >= 1"),
    (dict(metrics=["depth at 1.5 s"]), "(did you mean 'depth at 1.5-2 s'?)"),
    (dict(use={"fins": "flaping"}), "no variant 'flaping'"),
    (dict(seeds=[1.5]), "seeds: 1.5 must be a whole number"),
    (dict(stop_time=0.015), "not a whole number of communication steps"),
    (dict(grid={"vehicle.m": [1.0]}, random={"n": 1, "vehicle.m": {"uniform": [1, 2]}}), "swept twice"),
])
def test_a_bad_spec_is_refused_before_anything_runs(change, message):
    with pytest.raises((SweepError, cosim.ScenarioError)) as refused:
        load_spec(spec_dict(**change))
    assert message in str(refused.value)


def test_the_runs_are_the_product_of_the_axes_in_a_fixed_order():
    spec = load_spec(spec_dict(grid={"controller.K_z": [1.0, 2.0, 3.0]}, seeds=[5, 6],
                               use=[{}, {"fins": "flapping"}]))
    runs = expand(spec)
    assert len(runs) == 3 * 2 * 2 and [r.run_id for r in runs] == list(range(12))
    assert runs[0].values == (("controller.K_z", 1.0, False),) and runs[0].seed == 5
    assert runs[1].seed == 6 and runs[2].use == (("fins", "flapping"),)
    assert runs[-1].values[0][1] == 3.0


def test_latin_hypercube_draws_one_sample_per_stratum_and_repeat_from_the_seed():
    random = {"n": 20, "seed": 7, "sampling": "lhs", "vehicle.Zww": {"uniform": [-50.0, -40.0]},
              "controller.K_z": {"uniform": [0.0, 1.0]}}
    runs = expand(load_spec(spec_dict(random=random)))
    assert expand(load_spec(spec_dict(random=dict(random)))) == runs
    assert expand(load_spec(spec_dict(random=dict(random, seed=8)))) != runs
    for column, (low, high) in ((0, (-50.0, -40.0)), (1, (0.0, 1.0))):
        values = np.array([r.values[column][1] for r in runs])
        strata = np.floor((values - low) / (high - low) * 20).astype(int)
        assert sorted(strata) == list(range(20))  # exactly one draw in each twentieth


def test_a_joint_relative_draw_scales_its_targets_by_one_factor():
    spec = load_spec(spec_dict(random={"n": 3, "seed": 1, "vehicle.m,vehicle.volume":
                                       {"uniform": [0.9, 1.1], "relative": True}}))
    for run in expand(spec):
        (m, fm, rm), (v, fv, rv) = run.values
        assert (m, v) == ("vehicle.m", "vehicle.volume") and fm == fv and rm and rv and 0.9 <= fm <= 1.1


# -- instance reuse ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def realistic_ssp(tmp_path_factory):
    return cosim.build(tmp_path_factory.mktemp("sweep_realistic"), use={"sensors": "realistic"})


def test_reset_instances_give_the_rows_of_fresh_ones(realistic_ssp):
    """fmi2Reset between runs, with a seeded stochastic block, after a run with other values."""
    system = load_system(realistic_ssp)
    first, second = load_scenario(SHORT_DIVE), load_scenario(SHORT_DIVE)
    for s, gain, seed in ((first, 150.0, 1), (second, 450.0, 2)):
        s.stop_time = SHORT
        s.parameters.update({"controller.K_z": gain, "sensors.seed": seed})
    execution = runner.new_execution(system, first)
    try:
        runner.execute(execution, first)
        reused, failure = runner.execute(execution, second)
    finally:
        execution.terminate()
    assert failure is None
    fresh = cosim.run(second, ssp=realistic_ssp)
    np.testing.assert_array_equal(reused.results, fresh.results)


def test_a_sweep_runs_its_scenarios_own_variants_unless_the_spec_chooses_others(tmp_path):
    """A scenario file's ``use`` holds in a sweep of it, as in `uuv-cosim run` of it; a spec's
    ``use`` of a block wins over the scenario's."""
    scenario = tmp_path / "dive_realistic.toml"
    scenario.write_text('use = { sensors = "realistic" }\n' + Path(SHORT_DIVE).read_text())
    metric = "depth at 1.5-2 s"
    near = {"controller.z_com": 0.01}  # a command the fins follow unsaturated, so the sensors matter
    spec = {"scenario": str(scenario), "metrics": [metric], "seeds": [7], "parameters": near}
    swept = sweeps.sweep(spec, workers=1).rows
    chosen = sweeps.sweep(dict(spec, use=[{"sensors": "ideal"}]), workers=1).rows
    alone = cosim.run(str(scenario), overrides={"sensors.seed": 7, **near})
    ideal = cosim.run(SHORT_DIVE, overrides=near)
    assert swept[0]["use"] == "sensors=realistic" and swept[0][metric] == alone.metrics[metric]
    assert chosen[0]["use"] == "sensors=ideal" and chosen[0][metric] == ideal.metrics[metric]
    assert alone.metrics[metric] != ideal.metrics[metric]  # the variants differ in this metric


# -- where the runs go -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def in_process(tmp_path_factory):
    out = tmp_path_factory.mktemp("grid_in_process")
    return sweeps.sweep(GRID, workers=1, out_dir=out), out


def test_the_sweep_table_has_a_row_per_run_and_its_files(in_process):
    result, out = in_process
    assert [r["run_id"] for r in result.rows] == [0, 1, 2, 3] and not result.failed
    with open(out / "sweep.csv", newline="") as file:
        rows = list(csv.DictReader(file))
    assert list(rows[0]) == ["run_id", "controller.K_z", "controller.K_theta", "depth at 1.5-2 s",
                             "status", "error", "notes", "wall_time_s"]
    assert [float(r["controller.K_z"]) for r in rows] == [150.0, 150.0, 300.0, 300.0]
    manifest = (out / "manifest.json").read_text()
    assert '"spec_sha256"' in manifest and "UuvVehicle.fmu" in manifest and '"package_version"' in manifest
    assert json.loads(manifest)["units"] == {"controller.K_z": "deg/m", "controller.K_theta": "deg/rad",
                                             "depth at 1.5-2 s": "m"}
    assert result.spec.parameters == {"vehicle.xg": pytest.approx(0.002)}
    assert len(list((out / "traces").glob("run_*.csv"))) == 4
    assert any(path.suffix == ".png" for path in result.files.values())  # the heat map of K_z x K_theta
    # the gains did something: the depths after 2 s differ between K_z values
    depths = depth_at_end(rows, out)
    assert depths[0] != depths[2]


def test_a_process_pool_gives_the_same_rows(in_process, tmp_path):
    reference, reference_out = in_process
    pooled = sweeps.sweep(GRID, workers=2, out_dir=tmp_path)
    assert [r["status"] for r in pooled.rows] == ["ok"] * 4
    assert depth_at_end(pooled.rows, tmp_path) == depth_at_end(reference.rows, reference_out)


@pytest.fixture(scope="module")
def dask_client():
    """A real dask.distributed LocalCluster of two worker processes (not threads)."""
    distributed = pytest.importorskip("distributed", reason="installed with the test extra")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        yield client


def assert_same_rows(a, b):
    """Every column of every row the same, but the wall time."""
    assert a.columns == b.columns and len(a.rows) == len(b.rows)
    for name in a.columns:
        if name != "wall_time_s":
            np.testing.assert_array_equal(a.column(name), b.column(name), err_msg=name)


def test_a_dask_cluster_of_processes_gives_the_same_rows(in_process, dask_client, tmp_path):
    reference, reference_out = in_process
    remote = sweeps.sweep(GRID, client=dask_client, out_dir=tmp_path)
    assert [r["status"] for r in remote.rows] == ["ok"] * 4
    assert_same_rows(remote, reference)
    assert depth_at_end(remote.rows, tmp_path) == depth_at_end(reference.rows, reference_out)


@pytest.fixture(scope="module")
def monte_carlo_pooled(tmp_path_factory):
    return sweeps.sweep(MONTE_CARLO, workers=2, out_dir=tmp_path_factory.mktemp("monte_carlo_pool"))


def test_a_monte_carlo_repeats_from_its_seed_in_the_pool(monte_carlo_pooled, tmp_path):
    once = sweeps.sweep(MONTE_CARLO, workers=1, out_dir=tmp_path)
    assert [r["status"] for r in once.rows] == ["ok"] * 4
    assert_same_rows(once, monte_carlo_pooled)
    masses, volumes = once.column("vehicle.m"), once.column("vehicle.volume")
    np.testing.assert_allclose(masses / volumes, 1000.0, rtol=1e-12)  # still neutrally buoyant


def test_a_monte_carlo_on_a_dask_cluster_of_processes_gives_the_pools_rows(monte_carlo_pooled, dask_client,
                                                                         tmp_path):
    remote = sweeps.sweep(MONTE_CARLO, client=dask_client, out_dir=tmp_path)
    assert [r["status"] for r in remote.rows] == ["ok"] * 4
    assert_same_rows(remote, monte_carlo_pooled)
    assert len(set(remote.column("sensors.seed"))) == 4  # four draws, not one four times


# -- failures, resume, Ctrl-C ----------------------------------------------------------------------------------
def test_a_failed_run_is_a_row_and_the_sweep_goes_on(tmp_path):
    """A normal draw may land outside the declared range (its mean may not): that run fails."""
    result = sweeps.sweep(spec_dict(random={"n": 3, "seed": 0, "vehicle.m": {"normal": [8.0, 8.0]}}),
                          workers=2, out_dir=tmp_path)
    assert [r["status"] for r in result.rows] == ["ok", "ok", "failed"]
    assert "vehicle.m = -5.9" in result.rows[2]["error"] and "outside its declared range" in result.rows[2]["error"]


def test_resume_runs_only_what_is_missing(tmp_path, monkeypatch):
    spec = spec_dict(grid={"controller.K_z": [150.0, 300.0, 450.0]})
    sweeps.sweep(spec, workers=1, out_dir=tmp_path)
    lines = (tmp_path / "sweep.csv").read_text().splitlines()
    (tmp_path / "sweep.csv").write_text("\n".join(lines[:3]) + "\n")  # as if stopped after two runs
    ran = []
    original = workers.Runner.run
    monkeypatch.setattr(workers.Runner, "run", lambda self, task, ssp: ran.append(task["run"].run_id)
                        or original(self, task, ssp))
    with pytest.raises(SweepError, match="exists .* use --resume"):
        sweeps.sweep(spec, workers=1, out_dir=tmp_path)
    result = sweeps.sweep(spec, workers=1, out_dir=tmp_path, resume=True)
    assert ran == [2] and [int(r["run_id"]) for r in result.rows] == [0, 1, 2]
    assert len((tmp_path / "sweep.csv").read_text().splitlines()) == 4
    with pytest.raises(SweepError, match="comes from another spec"):
        sweeps.sweep(spec_dict(grid={"controller.K_z": [1.0]}), workers=1, out_dir=tmp_path, resume=True)


def test_ctrl_c_keeps_every_finished_row(tmp_path, monkeypatch):
    spec = spec_dict(stop_time=60.0, grid={"controller.K_z": [150.0, 300.0, 450.0]})
    original = workers.Runner.run

    def interrupted_in_the_second(self, task, ssp):
        if task["run"].run_id == 1:
            threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
        return original(self, task, ssp)

    monkeypatch.setattr(workers.Runner, "run", interrupted_in_the_second)
    with pytest.raises(sweeps.SweepInterrupted) as stopped:
        sweeps.sweep(spec, workers=1, out_dir=tmp_path)
    assert [r["run_id"] for r in stopped.value.result.rows] == [0]
    with open(tmp_path / "sweep.csv", newline="") as file:
        assert [r["run_id"] for r in csv.DictReader(file)] == ["0"]


def test_the_cli_runs_a_sweep_and_refuses_a_bad_one(tmp_path, capsys):
    spec = tmp_path / "small.toml"
    spec.write_text(f'scenario = "{SHORT_DIVE}"\n[grid]\n"controller.K_z" = [150.0, 300.0]\n')
    assert cli.main(["sweep", str(spec), "--workers", "1", "--out", str(tmp_path / "o")]) == 0
    assert "2 runs, 0 failed" in capsys.readouterr().out
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "o")]) == 2
    assert "use --resume" in capsys.readouterr().err
    spec.write_text('scenario = "dive"\n[grid]\n"controller.K_z" = "300"\n')
    assert cli.main(["sweep", str(spec)]) == 2
    assert f"{spec}: [grid] controller.K_z: must be a non-empty list" in capsys.readouterr().err
    spec.write_text(f'scenario = "{SHORT_DIVE}"\n[grid]\n"controller.K_zz" = [300.0]\n')
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "p")]) == 2
    assert capsys.readouterr().err == (f"error: {spec}: [grid]: component controller has no parameter or input "
                                       "'K_zz' (did you mean 'K_z'?) (`uuv-cosim show controller` lists them)\n")
    assert not (tmp_path / "p").exists()


# -- refused before any run, nothing written ---------------------------------------------------------------
@pytest.fixture
def nothing_runs(monkeypatch, built_ssp):
    """No run may start (Runner.run and the execution fail the test); the default system is built once."""
    def never(*args, **kwargs):
        raise AssertionError("a run started")

    monkeypatch.setattr(workers.Runner, "run", never)
    monkeypatch.setattr(sweeps, "run_tasks", never)
    monkeypatch.setattr(sweeps, "cached_build", lambda out_dir, use=None, rebuild=False: Build(built_ssp, "", False))


@pytest.mark.parametrize("change, message", [
    (dict(grid={"controler.K_z": [1.0]}), "[grid]: no component 'controler' (did you mean 'controller'?)"),
    (dict(grid={"controller.K_zz": [1.0]}), "has no parameter or input 'K_zz' (did you mean 'K_z'?)"),
    (dict(grid={"vehicle.m": [15.0, -1.0]}), "[grid]: vehicle.m = -1.0 kg is outside its declared range"),
    (dict(grid={"vehicle.m": ["abc"]}), "[grid]: vehicle.m: cannot read 'abc' as a number with a unit"),
    (dict(grid={"vehicle.m": ["2 furlong"]}), "'2 furlong' is not in a unit of the variable's dimension (it is in kg)"),
    (dict(grid={"controller.K_z": ["3 m"]}), "controller.K_z: '3 m' is not in a unit of the variable's dimension"),
    (dict(parameters={"vehicle.xg": "2 kg"}), "parameters: vehicle.xg: '2 kg' is not in a unit"),
    (dict(random={"n": 2, "controler.K_z": {"uniform": [1.0, 2.0]}}), "no component 'controler' (did you mean"),
    (dict(random={"n": 2, "vehicle.mm": {"uniform": [0.9, 1.1], "relative": True}}),
     "[random] vehicle.mm uniform = [0.9, 1.1] (relative): component vehicle has no parameter or input 'mm' "
     "(did you mean 'm'?)"),
    (dict(random={"n": 2, "vehicle.m": {"uniform": [-1.0, 20.0]}}),
     "[random] vehicle.m uniform = [-1.0, 20.0]: vehicle.m = -1.0 kg is outside its declared range"),
    (dict(random={"n": 2, "vehicle.m": {"uniform": [-0.1, 1.1], "relative": True}}), "is outside its declared range"),
    (dict(random={"n": 2, "vehicle.m": {"integers": [-3, 20]}}), "vehicle.m = -3 kg is outside its declared range"),
    (dict(random={"n": 2, "vehicle.m": {"normal": [-1.0, 1.0]}}), "vehicle.m = -1.0 kg is outside"),
    (dict(random={"n": 2, "controller.K_z": {"choice": [300.0, "3 m"]}}), "'3 m' is not in a unit"),
    (dict(random={"n": 2, "controller.K_z": {"choice": [300.0, "abc"]}}), "cannot read 'abc'"),
    (dict(grid={"controller.K_z": [1.0]}, traces=["vehicle.dept"]),
     "traces: 'vehicle.dept' is not recorded in these runs (did you mean 'vehicle.depth'?)"),
    (dict(grid={"controller.K_z": [1.0]}, traces=["sensors.depth"]), "(did you mean 'sensors.depth_m'?)"),
])
def test_a_bad_name_or_value_is_refused_before_any_run_and_any_file(nothing_runs, tmp_path, change, message):
    out = tmp_path / "out"
    data = spec_dict(**change)
    with pytest.raises(SweepError) as refused:
        sweeps.sweep(data, workers=2, out_dir=out)
    assert message in str(refused.value) and str(refused.value).startswith("sweep spec: ")
    assert not out.exists()


def test_values_with_units_in_a_choice_are_converted(realistic_ssp):
    spec = load_spec(spec_dict(random={"n": 4, "controller.K_z": {"choice": ["1 deg/cm", 300.0]}}))
    checked = check_values(spec, load_scenario(SHORT_DIVE), [load_system(realistic_ssp)])
    assert checked.random["controller.K_z"].arguments == [pytest.approx(100.0), 300.0]
    assert checked.units == {"controller.K_z": "deg/m"}
    assert {round(v, 9) for run in expand(checked) for _, v, _ in run.values} <= {100.0, 300.0}
    assert spec.random["controller.K_z"].arguments == ["1 deg/cm", 300.0]  # the spec as written is kept


@pytest.mark.parametrize("flags, message", [
    (["--workers", "-3"], "error: --workers: -3 must be a whole number >= 1"),
    (["--workers", "0"], "error: --workers: 0 must be a whole number >= 1"),
    (["--dask", "tcp://127.0.0.1:1"], "error: --dask tcp://127.0.0.1:1: cannot reach the scheduler"),
])
def test_bad_flags_are_refused_before_anything_is_written(nothing_runs, monkeypatch, tmp_path, capsys, flags,
                                                          message):
    pytest.importorskip("distributed", reason="installed with the test extra")
    monkeypatch.setattr(workers, "DASK_TIMEOUT", 1.0)
    spec = tmp_path / "small.toml"
    spec.write_text(f'scenario = "{SHORT_DIVE}"\n[grid]\n"controller.K_z" = [150.0, 300.0]\n')
    status, _, err = run_cli(["sweep", spec, *flags, "--out", tmp_path / "o"], capsys)
    assert status == 2 and err.startswith(message) and err.count("\n") == 1
    assert not (tmp_path / "o").exists()
    monkeypatch.undo()  # the retry with a correct flag runs
    status, out, err = run_cli(["sweep", spec, "--workers", "1", "--out", tmp_path / "o"], capsys)
    assert status == 0 and "2 runs, 0 failed" in out, err


def test_an_output_folder_that_cannot_be_created_is_refused(nothing_runs, tmp_path, capsys):
    spec = tmp_path / "small.toml"
    spec.write_text(f'scenario = "{SHORT_DIVE}"\n[grid]\n"controller.K_z" = [150.0]\n')
    status, _, err = run_cli(["sweep", spec, "--workers", "1", "--out", "/proc/x"], capsys)
    assert status == 2 and err.startswith("error: --out /proc/x: ") and err.count("\n") == 1
    with pytest.raises((SweepError, cosim.OutputError), match="^out_dir /proc/x: "):
        sweeps.sweep(load_spec(spec), workers=1, out_dir="/proc/x")


@pytest.mark.parametrize("n, d, seed", [(1, 1, 0), (4, 3, 3), (7, 2, 12345), (200, 5, 1)])
def test_the_latin_hypercube_draws_are_scipys(n, d, seed):
    from scipy.stats import qmc

    from cosim.study.expansion import latin_hypercube
    assert latin_hypercube(n, d, seed).tobytes() == qmc.LatinHypercube(d=d, seed=seed).random(n).tobytes()


def test_a_normal_draw_is_scipys_normal_quantile():
    from scipy.stats import norm
    spec = load_spec({"scenario": SHORT_DIVE, "metrics": ["depth at 1.5-2 s"],
                      "random": {"n": 2, "seed": 1, "vehicle.Zww": {"normal": [-46.0, 2.0]}}})
    draw = spec.random["vehicle.Zww"]
    for u in (1e-15, 0.001, 0.25, 0.5, 0.7, 0.999999, 1.0):
        assert draw.transform(u) == float(-46.0 + 2.0 * norm.ppf(min(max(u, 1e-12), 1 - 1e-12)))
