"""The built gen2_uuv.ssp in other SSP hosts, unchanged: libcosim (libcosimpy)
and fmpy's simulate_ssp, compared with our master on the closed-loop dive.

Time labels. libcosim keeps time as integer nanoseconds; the time-series
sample of step k (read with from_step=1: from_step=0 drops the last sample) is the
value after the step ending at k h, which is our recorder's row k (row 0 is
the initial value). fmpy's simulate_ssp labels each row with the step's
*start* time but holds the values after the step, so its row k is our row
k + 1. Both offsets are handled explicitly below, by step number.
"""

import numpy as np
import pytest
from ssp_edit import edit_parameter_set

import cosim
import cosim.runner.runner
from cosim.master.execution import Execution
from cosim.scenario.definition import Scenario
from cosim.system.ssv import read_ssv

NS = 10 ** 9
STEP = 0.01
STEP_NS = int(round(STEP * NS))
STOP = 20.0
STEPS = int(round(STOP / STEP))


@pytest.fixture(scope="module")
def built(built_ssp):
    """The session's build of the default variants (builds are byte-reproducible: test_fmus checks)."""
    return built_ssp


@pytest.fixture(scope="module")
def libcosim():
    try:
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except ImportError as error:  # installed with the test extra in CI
        pytest.skip(f"libcosimpy is not importable ({error}); install the test extra to run libcosim")
    log_output_level(CosimLogLevel.WARNING)
    return CosimExecution, CosimObserver, CosimVariableType


def run_libcosim(libcosim, ssp, stop=STOP):
    """Run ``ssp`` in libcosim; (step numbers, times in ns, vehicle.depth, controller.z_com)."""
    CosimExecution, CosimObserver, CosimVariableType = libcosim
    execution = CosimExecution.from_ssp_file(str(ssp), step_size=STEP_NS)
    # slave indices are not in SSD order: look every slave up by name
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    assert sorted(index) == ["controller", "environment", "fins", "guidance", "sensors", "vehicle"]
    reference = {name: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
                 for name, i in index.items()}
    last = CosimObserver.create_last_value()
    series = CosimObserver.create_time_series(buffer_size=2 * STEPS)
    execution.add_observer(last)
    execution.add_observer(series)
    depth = (index["vehicle"], reference["vehicle"]["depth"])
    series.start_time_series(*depth, CosimVariableType.REAL)
    steps = int(round(stop / STEP))
    assert execution.simulate_until(steps * STEP_NS)
    assert execution.status().current_time == steps * STEP_NS
    times, numbers, values = series.time_series_real_samples(*depth, from_step=1, sample_count=steps)
    z_com = last.last_real_values(index["controller"], [reference["controller"]["z_com"]])[0]
    return np.array(numbers), np.array(times), np.array(values), z_com


class LibcosimTime(Execution):
    """Our master, handing the FMUs libcosim's communication times: libcosim
    converts its integer-ns time points to seconds as t_ns / 1e9, and a step
    size as the difference of the converted end and start points, so h varies
    in its last bit from step to step (0.03 - 0.02 = 0.009999999999999998)."""

    def do_step(self, name, t, h):
        start_ns = int(round(t / STEP)) * STEP_NS  # t = n h, start time 0
        super().do_step(name, start_ns / 1e9, (start_ns + STEP_NS) / 1e9 - start_ns / 1e9)


def run_ours(ssp, algorithm="jacobi"):
    scenario = Scenario(name="dive20", path=None, stop_time=STOP, step_size=STEP, algorithm=algorithm,
                        record_variables=["vehicle.depth", "controller.z_com"])
    return cosim.run(scenario, ssp=ssp).results


@pytest.fixture(scope="module")
def ours_jacobi(built):
    return run_ours(built, "jacobi")


@pytest.fixture(scope="module")
def libcosim_run(libcosim, built):
    return run_libcosim(libcosim, built)


# -- libcosim ------------------------------------------------------------------------------
def test_libcosim_runs_the_ssp_and_applies_its_binding(libcosim_run):
    numbers, times, depth, z_com = libcosim_run
    np.testing.assert_array_equal(numbers, np.arange(1, STEPS + 1))
    np.testing.assert_array_equal(times, numbers * STEP_NS)
    assert z_com == 0.4                       # resources/gen2_controller.ssv
    assert np.all(np.isfinite(depth))
    assert depth[-1] > 0.3                    # the 40 cm dive happened


def test_libcosim_agrees_with_our_jacobi_master(libcosim_run, ours_jacobi):
    """Same FMUs, same parameter values (the SSV), same stepping (libcosim's
    fixed-step algorithm is Jacobi: every slave steps from the outputs at t):
    the only difference is the time arithmetic. We pass t = n h and h; libcosim
    passes t_ns / 1e9 and a step size that differs from 0.01 in its last bit on
    some steps, and the vehicle's RK4 integrates with that h. So the depths may
    differ by round-off only: measured 7.2e-16 m over 20 s (of 0.4 m), and
    exactly 0.0 when our master is given libcosim's times (next test). The
    tolerance 1e-9 m is far above round-off and far below any difference of
    semantics: Gauss-Seidel vs Jacobi differ by 4.5e-4 m on this dive, a
    one-step shift of the time labels by 3.1e-4 m.
    """
    numbers, times, depth, _ = libcosim_run
    ours = ours_jacobi
    assert len(ours) == STEPS + 1
    # row k of ours (time k h) is libcosim's sample of step k
    np.testing.assert_allclose(ours["time"][numbers], times / NS, rtol=0, atol=1e-12)
    difference = np.max(np.abs(ours["vehicle.depth"][numbers] - depth))
    assert difference < 1e-9, f"libcosim and our Jacobi master differ by {difference:.3g} m"
    # the initial value (before any step) is the same too: the FMU's start state
    assert ours["vehicle.depth"][0] == 0.0
    # sanity of the tolerance: a one-step label shift would be caught
    assert np.max(np.abs(ours["vehicle.depth"][numbers - 1] - depth)) > 1e-6


def test_with_libcosim_times_our_master_is_bit_identical(libcosim_run, built, monkeypatch):
    monkeypatch.setattr(cosim.runner.runner, "Execution", LibcosimTime)
    ours = run_ours(built, "jacobi")
    numbers, _, depth, _ = libcosim_run
    np.testing.assert_array_equal(ours["vehicle.depth"][numbers], depth)


def test_gauss_seidel_differs_from_libcosim_by_more_than_round_off(libcosim_run, built):
    # the comparison above does discriminate stepping semantics
    numbers, _, depth, _ = libcosim_run
    ours = run_ours(built, "gauss-seidel")
    assert np.max(np.abs(ours["vehicle.depth"][numbers] - depth)) > 1e-5


def test_libcosim_applies_an_edited_binding(libcosim, built, tmp_path):
    """The gen2 set equals the FMUs' start values, so z_com = 0.4 alone does not
    show that libcosim read the SSV: bind an edited set (z_com = 0.25)."""
    edited = tmp_path / "edited.ssp"
    previous, ssv = edit_parameter_set(built, tmp_path / "edited", "gen2_controller.ssv", "z_com", 0.25, edited)
    assert float(previous) == 0.4
    assert read_ssv(ssv)["z_com"] == 0.25
    _, _, depth, z_com = run_libcosim(libcosim, edited)
    assert z_com == 0.25
    assert depth[-1] == pytest.approx(0.25, abs=0.01)  # settles at the bound depth, not at 0.4


# -- fmpy simulate_ssp ---------------------------------------------------------------------------
def test_fmpy_simulate_ssp_runs_the_dive(built, ours_jacobi):
    """fmpy's master ignores the SSD's parameter bindings, but the FMUs' start
    values are the Gen2 set, so the default 40 cm dive runs. It is fixed-step
    Jacobi too, but starts every connector at 0.0 instead of reading the FMUs'
    initial outputs (e.g. the curvature commands start at kappa_hover, not 0),
    so it agrees with ours only to the first step's transient, not round-off.
    fmpy 0.3.32's get_connections gives an unconnected input connector the
    source of the input before it, which is why the SSD lists no connector for
    the vehicle's undriven ext_* inputs; its current inputs are connectors driven
    by the environment (still water: exact zeros, checked).
    """
    from fmpy.ssp.simulation import simulate_ssp

    result = simulate_ssp(str(built), stop_time=STOP, step_size=STEP)
    # row k: labelled with the start time k h of step k + 1, values at (k + 1) h
    assert len(result) == STEPS
    np.testing.assert_allclose(result["time"], np.arange(STEPS) * STEP, rtol=0, atol=1e-9)
    depth = result["vehicle.depth"]
    assert np.all(np.isfinite(depth))
    assert depth[-1] > 0.3                       # depth at t = 20 s
    assert "vehicle.ext_X" not in result.dtype.names        # no connector: the FMU keeps its start value 0
    for axis in "NED":                                      # driven by the still-water environment
        assert np.all(result[f"vehicle.current_{axis}"] == 0.0)
        assert np.all(result[f"environment.current_{axis}"] == 0.0)
    # the same dive as ours to well under a millimetre (measured 0.62 mm, from the start transient)
    assert np.max(np.abs(depth - ours_jacobi["vehicle.depth"][1:])) < 2e-3


@pytest.mark.parametrize("use", [
    {"vehicle": "planar", "fins": "flapping", "sensors": "realistic", "controller": "gait",
     "environment": "constant"},
    {"vehicle": "6dof_full", "environment": "gauss_markov"},
], ids=["planar-flapping-realistic-gait-constant", "full-gauss_markov"])
def test_every_variant_ssp_runs_in_libcosim(tmp_path, use):
    """A combination exported with `build --use` (String, Integer and Real parameter
    sets bound) loads and steps in libcosim unchanged."""
    libcosim = pytest.importorskip("libcosimpy.CosimExecution", reason="libcosimpy is not installed")
    from libcosimpy.CosimObserver import CosimObserver

    from cosim import build

    ssp = build(tmp_path, use=use)
    execution = libcosim.CosimExecution.from_ssp_file(str(ssp), step_size=int(0.01 * 1e9))
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    psi = {v.name.decode(): v.reference for v in execution.slave_variables(index["vehicle"])}["psi"]
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    assert execution.simulate_until(int(2.0 * 1e9))
    assert np.isfinite(observer.last_real_values(index["vehicle"], [psi])[0])
    if use.get("environment") == "gauss_markov":
        # libcosim applied the bound set (mean 0.1 m/s, seeded fluctuation): the same current and
        # dive as our Jacobi master on the same .ssp (libcosim steps Jacobi)
        environment = {v.name.decode(): v.reference for v in execution.slave_variables(index["environment"])}
        vehicle = {v.name.decode(): v.reference for v in execution.slave_variables(index["vehicle"])}
        current = observer.last_real_values(index["environment"], [environment["current_N"]])[0]
        depth = observer.last_real_values(index["vehicle"], [vehicle["depth"]])[0]
        ours = cosim.run(Scenario(name="two_seconds", path=None, stop_time=2.0, algorithm="jacobi",
                                  record_variables=["environment.current_N", "vehicle.depth"]), ssp=ssp).results
        assert current == ours["environment.current_N"][-1] != 0.1
        assert abs(depth - ours["vehicle.depth"][-1]) < 1e-9
