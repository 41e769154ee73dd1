"""The execution of a system: instantiate its FMUs, initialize, run, terminate.

The co-simulation master on fmpy (FMI 2.0 and 3.0 FMUs, alone or mixed in one
system), split as libcosim splits one:

* :mod:`cosim.master.slaves`: one FMU instance each, and the one check of an FMI call;
* :mod:`cosim.master.exchange`: the values between the components;
* :mod:`cosim.master.algorithms`: the stepping order and the transfers
  (:class:`~cosim.master.algorithms.GaussSeidel` in the order of
  :mod:`cosim.master.ordering`, or :class:`~cosim.master.algorithms.Jacobi`);
* :mod:`cosim.master.observers`: they only record (``record(execution, step_index, t)``);
* :mod:`cosim.master.manipulators`: they change inputs and tunable parameters at
  communication points (``apply(execution, t, h)``).

Time advances on an integer step counter (t = t0 + n h), never by t += h.
"""
from typing import Dict

from ..errors import Interrupted, RunError
from ..fmu.runtime import needed_in_a_python_host
from ..system.ssd import System, fmu_digest
from ..system.unpacked import unpacked_fmu
from .algorithms import GaussSeidel
from .exchange import Exchange
from .ordering import check_algebraic_loops
from .slaves import Slave, make_slave


class Execution:
    """Instantiates the system's FMUs and runs them at a fixed communication step."""

    def __init__(self, system: System, algorithm=None, start_time=0.0):
        self.system = system
        self.algorithm = algorithm or GaussSeidel()
        self.start_time = start_time
        self.slaves: Dict[str, Slave] = {}
        self.exchange = Exchange(system)
        self.observers = []
        self.manipulators = []
        self.time = start_time
        self._unpacked = {}
        self.stop_requested = False

    def request_stop(self):
        """Stop at the next communication point (safe from a signal handler: it only sets a flag)."""
        self.stop_requested = True

    def clear_stop_request(self):
        """Forget a stop asked for before (a run clears it before it lets a signal ask)."""
        self.stop_requested = False

    # setup
    def instantiate(self):
        for name, component in self.system.components.items():
            fmu = str(component.fmu_path)
            if fmu not in self._unpacked:
                # this process has its interpreter: the Python an FMU carries stays in the archive
                self._unpacked[fmu] = unpacked_fmu(fmu, fmu_digest(component), include=needed_in_a_python_host)
            slave = make_slave(component, str(self._unpacked[fmu].folder))
            slave.instantiate()
            self.slaves[name] = slave
            self.exchange.bind(slave)
        check_algebraic_loops(self.system, self.slaves)
        self.algorithm.setup(self)

    def reset(self):
        """Bring every instance back to its state after instantiation (fmi2Reset:
        pythonfmu builds a fresh slave object), ready for another run; raises
        RunError if an instance cannot be reset (then make a new Execution)."""
        for name, slave in self.slaves.items():
            if slave.failed is not None:
                raise RunError(f"component {name} failed in the previous run and cannot be reset")
            slave.log.clear()
            slave.call(slave.fmu.reset, "reset")
        self.exchange.clear()
        self.time = self.start_time

    def apply_parameters(self, values):
        """Set start values before initialization: {component: {variable: value}}."""
        for component, assignments in values.items():
            slave = self.slaves[component]
            for name, value in assignments.items():
                slave.call(slave.set_value, f"setting {name} = {value!r}", name, value)

    def initialize(self):
        """Enter initialization, let the algorithm make the outputs consistent, exit."""
        for slave in self.slaves.values():
            for function, what in slave.initialization_calls(self.start_time):
                slave.call(function, what)
        self.time = self.start_time
        self.algorithm.initialize(self)
        for slave in self.slaves.values():
            slave.call(slave.fmu.exitInitializationMode, "exitInitializationMode")
        self.algorithm.start(self)

    # what algorithms, observers and manipulators call
    def step_function(self, name):
        return self.exchange.step_function(name)

    def compiled_step(self, sequence):
        """The algorithm's calls in the step kernel (:meth:`Exchange.compiled_step`), or None:
        also when a subclass steps its components its own way (its ``step_function``)."""
        if getattr(type(self).step_function, "__code__", None) is not _OWN_STEP_FUNCTION:
            return None
        return self.exchange.compiled_step(sequence)

    def value(self, component, variable):
        return self.exchange.value(component, variable)

    def set_value(self, component, variable, value):
        self.exchange.changed(component)  # a tunable parameter can change outputs
        slave = self.slaves[component]
        slave.call(slave.set_value, f"setting {variable} = {value!r} at t = {self.time:g} s", variable, value)

    # running
    def run(self, stop_time, step_size, progress=None):
        """Step from the start time to ``stop_time`` at ``step_size`` (s); raises
        :class:`Interrupted` at the first communication point after :meth:`request_stop`."""
        steps = int(round((stop_time - self.start_time) / step_size))
        start, step, observers = self.start_time, self.algorithm.step, self.observers
        manipulators = self.manipulators
        for observer in observers:
            observer.record(self, 0, self.time)
        for n in range(steps):
            if self.stop_requested:
                raise Interrupted(self.time)
            t = self.time = start + n * step_size
            for manipulator in manipulators:
                manipulator.apply(self, t, step_size)
            step(self, t, step_size)
            self.time = start + (n + 1) * step_size
            for observer in observers:
                observer.record(self, n + 1, self.time)
            if progress is not None:
                progress(n + 1, steps)

    def terminate(self):
        for slave in self.slaves.values():
            if slave.failed == "fatal":
                # FMI allows no call after fmi2Fatal, and pythonfmu has released the Python
                # object by then: calling into it (even fmi2FreeInstance) can crash the process
                continue
            if slave.failed is None:
                try:
                    slave.fmu.terminate()
                except Exception:
                    pass  # it is freed below all the same
            try:
                slave.fmu.freeInstance()
            except Exception:
                pass
        for unpacked in self._unpacked.values():
            unpacked.close()
        self._unpacked.clear()


_OWN_STEP_FUNCTION = Execution.step_function.__code__
