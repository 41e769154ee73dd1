"""The step kernel (cosim/master/kernel.py, step_kernel.c): a step's FMI calls made from C
give the runs of the calls made from Python, to the bit, and stop where those would
stop, with the same message."""
import ctypes
import math

import numpy as np
import pytest

import cosim
from cosim.errors import RunError
from cosim.master import kernel
from cosim.master.execution import Execution
from cosim.master.manipulators import Change
from cosim.runner.runner import new_execution
from cosim.scenario.definition import Scenario
from cosim.scenario.definition import load as load_scenario
from cosim.system.cache import cached_build
from cosim.system.ssd import load_system

pytestmark = pytest.mark.skipif(kernel.step_function() is None, reason="no C compiler: no step kernel")


def both_ways(monkeypatch, run):
    """run() with the kernel, then with every call from Python (UUV_COSIM_STEP_KERNEL=0)."""
    with_kernel = run()
    monkeypatch.setenv(kernel.SWITCH, "0")
    return with_kernel, run()


def compiled(ssp):
    """Whether a run of ``ssp`` steps in the kernel."""
    execution = new_execution(load_system(ssp), load_scenario("dive"))
    execution.instantiate()
    try:
        return execution.algorithm.compiled is not None  # the kernel's step in place of the planned calls
    finally:
        execution.terminate()


def test_the_default_system_steps_in_the_kernel_unless_it_is_off(built_ssp, monkeypatch):
    assert both_ways(monkeypatch, lambda: compiled(built_ssp)) == (True, False)


def test_an_fmi3_system_steps_in_the_kernel(tmp_path):
    assert compiled(cached_build(tmp_path, fmi=3).ssp)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_the_kernel_gives_the_run_of_the_python_calls_to_the_bit(built_ssp, monkeypatch, algorithm):
    with_kernel, without = both_ways(monkeypatch, lambda: cosim.run(
        "dive", ssp=built_ssp, stop_time=8.0, algorithm=algorithm).results)
    assert with_kernel.dtype == without.dtype and len(with_kernel) == 801
    assert with_kernel.tobytes() == without.tobytes()


@pytest.mark.parametrize("fmi", [3, {"vehicle": 3, "fins": 3}])
def test_fmi3_and_mixed_systems_step_in_the_kernel_to_the_same_bits(monkeypatch, fmi):
    with_kernel, without = both_ways(monkeypatch, lambda: cosim.run("dive", stop_time=4.0, fmi=fmi).results)
    assert len(with_kernel) == 401 and with_kernel.tobytes() == without.tobytes()


def test_an_fmu_error_found_in_the_kernel_reads_as_without_it(built_ssp, monkeypatch):
    scenario = Scenario(name="nan_gain", path=None, stop_time=2.0, record_variables=["vehicle.depth"],
                        schedule=[Change(1.0, "controller", "K_z", float("nan"))])

    def failure():
        with pytest.raises(RunError) as caught:
            cosim.run(scenario, ssp=built_ssp)
        return str(caught.value), caught.value.results.results.tobytes()
    with_kernel, without = both_ways(monkeypatch, failure)
    assert with_kernel == without and with_kernel[0].startswith("component controller:")


def test_a_subclass_that_steps_its_own_way_keeps_its_calls(built_ssp):
    seen = []

    class Counting(Execution):
        def step_function(self, name):
            step = super().step_function(name)
            return lambda t, h: (seen.append(name), step(t, h))[1]

    execution = Counting(load_system(built_ssp))
    execution.instantiate()
    try:
        assert execution.algorithm.compiled is None
    finally:
        execution.terminate()


# -- the kernel itself, on C functions made in Python -----------------------------------------
TRANSFER = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                            ctypes.POINTER(ctypes.c_double))
STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)
STEP3 = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                         *[ctypes.POINTER(ctypes.c_bool)] * 3, ctypes.POINTER(ctypes.c_double))


class Fake:
    """A component of three calls (set inputs, step, get outputs), each a C function that
    records what it is given and returns what the test says."""

    def __init__(self, slots):
        self.slots = slots
        self.log_count = ctypes.c_long(0)
        self.seen, self.status, self.output, self.log_in = [], {}, [1.0, 2.0], None
        self.vrs = (ctypes.c_uint * 2)(7, 8)
        self.inputs = (ctypes.c_double * 2)()
        self.sources = (ctypes.c_size_t * 2)(1, 0)
        self.functions = [TRANSFER(self._set), STEP(self._step), TRANSFER(self._get)]
        pointer = ctypes.pointer(self.log_count)
        address = [ctypes.cast(f, ctypes.c_void_p).value for f in self.functions]
        self.calls = (kernel.Call * 3)(
            kernel.Call(kernel.SET_INPUTS, address[0], None, ctypes.addressof(self.vrs), 2,
                        ctypes.addressof(self.inputs), ctypes.addressof(self.sources), pointer),
            kernel.Call(kernel.DO_STEP, address[1], None, None, 0, None, None, pointer),
            kernel.Call(kernel.GET_OUTPUTS, address[2], None, ctypes.addressof(self.vrs), 2,
                        ctypes.addressof(slots) + 2 * 8, None, pointer))

    def _answer(self, kind):
        if self.log_in == kind:
            self.log_count.value += 1
        return self.status.get(kind, 0)

    def _set(self, instance, vrs, n, values):
        self.seen.append(("set", [vrs[i] for i in range(n)], values[:n]))
        return self._answer("set")

    def _step(self, instance, t, h, no_set_prior):
        self.seen.append(("step", t, h, no_set_prior))
        return self._answer("step")

    def _get(self, instance, vrs, n, values):
        for i in range(n):
            values[i] = self.output[i]
        self.seen.append(("get", [vrs[i] for i in range(n)]))
        return self._answer("get")

    def run(self, first=0):
        status, before = ctypes.c_int(99), ctypes.c_long(-1)
        stopped = kernel.step_function()(self.calls, first, 3, ctypes.addressof(self.slots), 0.25, 0.01,
                                         ctypes.byref(status), ctypes.byref(before))
        return stopped, status.value, before.value


def test_the_kernel_sets_from_the_slots_steps_and_gets_into_them():
    slots = (ctypes.c_double * 4)(10.0, 20.0, 0.0, 0.0)
    fake = Fake(slots)
    assert fake.run()[0] == 3
    assert fake.seen == [("set", [7, 8], [20.0, 10.0]), ("step", 0.25, 0.01, 1), ("get", [7, 8])]
    assert slots[:] == [10.0, 20.0, 1.0, 2.0]


@pytest.mark.parametrize("kind, index", [("set", 0), ("step", 1), ("get", 2)])
def test_the_kernel_stops_at_a_failed_call_or_one_that_logged(kind, index):
    fake = Fake((ctypes.c_double * 4)())
    fake.status[kind] = 3  # fmi2Error
    assert fake.run() == (index, 3, 0)
    assert len(fake.seen) == index + 1
    fake.status.clear()
    fake.status[kind] = 1  # fmi2Warning: no stop ...
    assert fake.run()[0] == 3
    fake.log_in = kind      # ... unless it logged
    assert fake.run() == (index, 1, 0)  # status, and the log count before the call
    assert fake.run(first=index + 1)[0] == 3  # the rest of the step, once judged


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_the_kernel_stops_at_an_output_that_is_not_finite(bad):
    slots = (ctypes.c_double * 4)()
    fake = Fake(slots)
    fake.output = [1.0, bad]
    assert fake.run() == (2, kernel.NOT_FINITE, 0)
    assert np.isnan(slots[3]) if math.isnan(bad) else slots[3] == bad


@pytest.mark.parametrize("status, expected", [(0, kernel.TERMINATED), (1, kernel.TERMINATED), (3, 3)])
def test_the_kernel_stops_at_an_fmi3_step_that_asks_to_terminate(status, expected):
    """fmi3DoStep's terminateSimulation (with an OK or warning status) comes back as TERMINATED,
    with its lastSuccessfulTime; an error status stays the error."""
    seen = []

    def step3(instance, t, h, no_set_prior, event_handling_needed, terminate, early_return, last_time):
        seen.append((t, h, no_set_prior))
        terminate[0], last_time[0] = True, 0.255
        return status
    function, log_count = STEP3(step3), ctypes.c_long(0)
    calls = (kernel.Call * 1)(kernel.Call(kernel.DO_STEP + kernel.FMI3, ctypes.cast(function, ctypes.c_void_p).value,
                                          None, None, 0, None, None, ctypes.pointer(log_count)))
    got, before = ctypes.c_int(99), ctypes.c_long(-1)
    assert kernel.step_function()(calls, 0, 1, None, 0.25, 0.01, ctypes.byref(got), ctypes.byref(before)) == 0
    assert (got.value, before.value, seen) == (expected, 0, [(0.25, 0.01, True)])
    assert calls[0].last_time == 0.255

