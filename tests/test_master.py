"""The master (cosim.master): stepping order and its exact arithmetic on toy
FMUs, the Gauss-Seidel order of the real system, algebraic loops, scheduled
changes and ramps, and a run stopped by an FMU error.

The toy FMUs are the pythonfmu sources in tests/toys/ (built by tests/toy_builder.py),
wired by the SSDs in tests/data/ssd/. pythonfmu writes no output dependencies (FMI default:
every output depends on every input), so the toys write them explicitly in ``to_xml``.
"""
import csv
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from toy_builder import build_toy

import cosim
from cosim.errors import AlgebraicLoopError, RunError
from cosim.master.algorithms import GaussSeidel, Jacobi
from cosim.master.execution import Execution
from cosim.master.manipulators import Change
from cosim.master.observers import Recorder
from cosim.master.ordering import gauss_seidel_order
from cosim.scenario.definition import Scenario
from cosim.system.ssd import load_system

# -- toy FMUs ---------------------------------------------------------------------------
TOY_SYSTEMS = Path(__file__).resolve().parent / "data" / "ssd"


@pytest.fixture(scope="module")
def toy_fmus(tmp_path_factory):
    """[path of each toy FMU of tests/toys/, built once for this module]."""
    out = tmp_path_factory.mktemp("toy_fmus")
    return [build_toy(module, out) for module in ("uuvtest_ramp_source", "uuvtest_accumulator", "uuvtest_gain")]


def load_toy_system(name, toy_fmus, folder):
    """The System of tests/data/ssd/<name>.ssd, copied into ``folder`` with the toy FMUs it names."""
    (folder / "resources").mkdir(parents=True, exist_ok=True)
    for fmu in toy_fmus:
        shutil.copy2(fmu, folder / "resources" / fmu.name)
    return load_system(shutil.copy(TOY_SYSTEMS / f"{name}.ssd", folder / "SystemStructure.ssd"))


@pytest.fixture(scope="module")
def ramp_system(toy_fmus, tmp_path_factory):
    """src.y -> acc.u; the accumulator comes first in the SSD, so the
    Gauss-Seidel order has to be derived, not copied from the file."""
    return load_toy_system("ramp", toy_fmus, tmp_path_factory.mktemp("ramp_system"))


def run_toy(system, algorithm, h, steps):
    execution = Execution(system, algorithm)
    recorder = Recorder([("src", "y"), ("acc", "x")])
    execution.observers.append(recorder)
    try:
        execution.instantiate()
        execution.initialize()
        execution.run(steps * h, h)
    finally:
        execution.terminate()
    return execution, recorder.results()


# -- (a) stepping order ------------------------------------------------------------------
H, N = 0.1, 10


def test_gauss_seidel_order_of_toy_follows_the_connection(ramp_system):
    execution, _ = run_toy(ramp_system, GaussSeidel(), H, 1)
    # the declared dependencies came through: neither output feeds through
    assert execution.slaves["acc"].dependencies == {"x": []}
    assert execution.slaves["src"].dependencies == {"y": []}
    assert execution.algorithm.order == ["src", "acc"]


@pytest.mark.parametrize("algorithm, formula", [
    # Jacobi: every slave steps from the outputs at t_n, so acc.u = y(t_n) = n h over step n:
    #   x(t_k) = sum_{n=0}^{k-1} (n h) h = h^2 k (k - 1) / 2
    (Jacobi, lambda k: H * H * k * (k - 1) / 2),
    # Gauss-Seidel src before acc: acc reads y after src's step, y(t_{n+1}) = (n + 1) h:
    #   x(t_k) = sum_{n=0}^{k-1} ((n + 1) h) h = h^2 k (k + 1) / 2
    (GaussSeidel, lambda k: H * H * k * (k + 1) / 2),
    # Gauss-Seidel in the reverse order degenerates to Jacobi (acc steps before src)
    (lambda: GaussSeidel(order=["acc", "src"]), lambda k: H * H * k * (k - 1) / 2),
], ids=["jacobi", "gauss-seidel", "gauss-seidel-reversed"])
def test_toy_trajectory_matches_hand_formula(ramp_system, algorithm, formula):
    _, results = run_toy(ramp_system, algorithm(), H, N)
    k = np.arange(N + 1)
    assert len(results) == N + 1
    np.testing.assert_allclose(results["time"], k * H, rtol=0, atol=1e-15)
    np.testing.assert_allclose(results["src.y"], k * H, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(results["acc.x"], formula(k), rtol=1e-12, atol=1e-15)
    # the exact integral of t over [0, 1] is 0.5: Jacobi is h/2 low, Gauss-Seidel h/2 high
    expected = 0.45 if formula(N) < 0.5 else 0.55
    assert results["acc.x"][-1] == pytest.approx(expected, rel=1e-12)


# -- (b) the real system's order -----------------------------------------------------------
@pytest.fixture(scope="module")
def built(built_ssp):
    """The session's build of the default variants (builds are byte-reproducible: test_fmus checks)."""
    return built_ssp


def test_gauss_seidel_order_of_real_system(built):
    system = load_system(built)
    execution = Execution(system, GaussSeidel())
    try:
        execution.instantiate()
        # fins.X -> vehicle and vehicle.u_r -> fins.U both feed through (u_r depends on the current the
        # environment drives): the earlier connection, fins -> vehicle, orders them, as before the
        # environment existed; the environment (no inputs) steps before the vehicle it feeds; the
        # guidance just before the controller it commands (its position from the vehicle is the delayed edge)
        order = ["sensors", "guidance", "controller", "fins", "environment", "vehicle"]
        assert gauss_seidel_order(system, execution.slaves) == order
        assert execution.algorithm.order == order
    finally:
        execution.terminate()


# -- (c) algebraic loops --------------------------------------------------------------------
def test_algebraic_loop_is_reported_by_name(toy_fmus, tmp_path):
    system = load_toy_system("algebraic_loop", toy_fmus, tmp_path)
    execution = Execution(system, GaussSeidel())
    try:
        with pytest.raises(AlgebraicLoopError) as caught:
            execution.instantiate()
    finally:
        execution.terminate()
    message = str(caught.value)
    assert message.startswith("algebraic loop")
    for name in ("a.u", "a.y", "b.u", "b.y"):
        assert name in message
    # the cycle as the detector walks it, closed on its first variable
    assert message.endswith("a.u -> a.y -> b.u -> b.y -> a.u")


def test_loop_through_a_state_is_no_algebraic_loop(toy_fmus, tmp_path):
    # gain (feedthrough) -> accumulator (a state, no feedthrough) -> gain: the state breaks
    # the loop, so it is accepted; Gauss-Seidel steps the accumulator first (the gain reads
    # its new state) and the connection gain.y -> acc.u carries the loop's one-step delay.
    system = load_toy_system("state_loop", toy_fmus, tmp_path)
    execution = Execution(system, GaussSeidel())
    try:
        execution.instantiate()
        assert execution.algorithm.order == ["acc", "gain"]
        execution.initialize()
        execution.run(0.5, 0.1)
        assert execution.value("acc", "x") == 0.0  # x' = k x from x = 0 stays at rest
    finally:
        execution.terminate()


# -- (d) manipulators ----------------------------------------------------------------------
RECORD = ["controller.z_com", "controller.Phi_bias_LF", "vehicle.depth"]


def short_run(built, stop_time, schedule=()):
    scenario = Scenario(name="manipulators", path=None, stop_time=stop_time,
                        schedule=list(schedule), record_variables=list(RECORD))
    return cosim.run(scenario, ssp=built).results


@pytest.fixture(scope="module")
def baseline(built):
    return short_run(built, 2.5)


def row(results, t):
    index = int(np.argmin(np.abs(results["time"] - t)))
    assert results["time"][index] == pytest.approx(t, abs=1e-12)
    return index


def test_step_change_arrives_at_its_communication_point(built, baseline):
    """Semantics (as in libcosim): the row at t is recorded at the end of the step
    that ends at t, *before* the manipulators act at t; a change scheduled at
    t = 2.0 s is set at that communication point and is in effect for the step
    [2.0, 2.01]. So z_com reads 0.4 in the rows up to t = 2.0 and 0.1 from the
    row t = 2.01; nothing computed up to t = 2.0 can see it."""
    results = short_run(built, 2.5, [Change(2.0, "controller", "z_com", 0.1)])
    i = row(results, 2.0)
    np.testing.assert_array_equal(results["time"], baseline["time"])
    assert results["time"][i] == 2.0 and results["time"][i + 1] == pytest.approx(2.01, abs=1e-12)
    assert np.all(results["controller.z_com"][:i + 1] == 0.4)   # ... 1.99, 2.00
    assert np.all(results["controller.z_com"][i + 1:] == 0.1)   # 2.01, ...
    # bit-identical to the run without the change up to and including t = 2.0
    for name in ("controller.Phi_bias_LF", "vehicle.depth"):
        np.testing.assert_array_equal(results[name][:i + 1], baseline[name][:i + 1])
    # the controller samples at 2.0 (a multiple of Ts = 0.05) and answers in the step [2.0, 2.01]
    assert results["controller.Phi_bias_LF"][i + 1] != baseline["controller.Phi_bias_LF"][i + 1]
    assert results["vehicle.depth"][-1] != baseline["vehicle.depth"][-1]


def test_ramp_reaches_its_value_at_the_end_of_the_ramp(built):
    """A ramp from t0 = 1.0 s over 0.5 s to 0.2: at each communication point t_n
    the value set is 0.4 + clip((t_n - t0) / 0.5, 0, 1) (0.2 - 0.4), in effect for
    the step from t_n, so the row at t_{n+1} shows the value set at t_n; the end
    value 0.2 is set at t = 1.5 s and shown from the row t = 1.51 on."""
    results = short_run(built, 2.0, [Change(1.0, "controller", "z_com", 0.2, ramp_duration=0.5)])
    t = results["time"]
    set_at = np.concatenate([[0.0], t[:-1]])  # the communication point each row's value was set at
    expected = 0.4 + np.clip((set_at - 1.0) / 0.5, 0.0, 1.0) * (0.2 - 0.4)
    np.testing.assert_allclose(results["controller.z_com"], expected, rtol=0, atol=1e-12)
    assert results["controller.z_com"][row(results, 1.0)] == 0.4
    assert results["controller.z_com"][row(results, 1.01)] == 0.4   # set at 1.0: fraction 0
    assert results["controller.z_com"][row(results, 1.26)] == pytest.approx(0.3, abs=1e-12)
    assert results["controller.z_com"][row(results, 1.5)] == pytest.approx(0.204, abs=1e-12)
    end = row(results, 1.51)
    assert np.all(results["controller.z_com"][end:] == 0.2)  # reached exactly, then held


# -- (e) an FMU error stops the run ------------------------------------------------------------
def test_fmu_error_stops_the_run_and_keeps_the_results(built, tmp_path):
    out = tmp_path / "out"
    scenario = Scenario(name="nan_gain", path=None, stop_time=2.0, record_variables=["vehicle.depth"],
                        schedule=[Change(1.0, "controller", "K_z", float("nan"))])
    with pytest.raises(RunError) as caught:
        cosim.run(scenario, ssp=built, out_dir=out)
    message = str(caught.value)
    # component, variable and time: the controller refuses the NaN gain at its next step
    assert message.startswith("component controller:")
    assert "K_z" in message and "nan" in message
    assert "t = 1 s" in message
    result = caught.value.results
    assert result is not None and result.error == message
    rows = result.results
    # rows 0, 0.01, ..., 1.0: the step from 1.0 failed, so 1.0 is the last communication point
    assert len(rows) == 101
    assert rows["time"][-1] == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.isfinite(rows["vehicle.depth"])) and rows["vehicle.depth"][-1] > 0
    # with out_dir the recorded part is written
    with open(result.files["csv"], newline="") as file:
        table = list(csv.reader(file))
    assert table[0] == ["time [s]", "vehicle.depth [m]"]
    assert len(table) == 1 + 101
    assert float(table[-1][0]) == pytest.approx(1.0)
    assert float(table[-1][1]) == rows["vehicle.depth"][-1]
    assert "STOPPED EARLY" in result.files["summary"].read_text(encoding="utf-8")


def test_run_after_a_failed_run_still_works(built):
    # the failed instance is abandoned, not freed (pythonfmu would crash); a new run is clean
    results = short_run(built, 0.2)
    assert len(results) == 21 and np.all(np.isfinite(results["vehicle.depth"]))


def test_runs_one_after_another_leave_sys_path_as_long(built):
    # pythonfmu puts an FMU's resources folder first on sys.path at every instantiation; the
    # block slaves keep one entry, or a scripted loop of runs would search an ever longer path
    short_run(built, 0.01)
    before = list(sys.path)
    for _ in range(3):
        short_run(built, 0.01)
    assert sys.path == before
