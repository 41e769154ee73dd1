"""The closed loop of Fig. 7 on the blocks' own slaves, in this process, without FMI.

Each component of the SSD (``cosim.system.ssd.SSD_TEMPLATE``) is the block slave
its FMU wraps (``fmus/<block>/slave.py``: the default variant of each block, the
vehicle 6-DOF or planar), called directly instead of through an exporter and FMI.
The SSD's connections carry the values, and the master's own rules drive them:
the Gauss-Seidel order derived from the outputs' declared dependencies, the
algorithm's transfers and initialization passes
(:class:`cosim.master.algorithms.GaussSeidel`), and the schedule
(:class:`cosim.master.manipulators.Schedule`). So a run here gives the master's
results to the last bit (tests/test_closed_loop_attitude.py) without the build
and the FMI calls, a changed SSD changes both alike, and the report's
sensitivity runs use it.
"""
import functools
import math

from fmus.common.parameters import parameter_set as set_values

from ..catalog import DEFAULT_VARIANTS, PARAMETER_SETS, VARIANTS
from ..master.algorithms import GaussSeidel
from ..master.manipulators import Schedule
from ..master.observers import Recorder
from ..master.ordering import check_algebraic_loops
from ..system.ssd import SSD_TEMPLATE, parse_ssd

CASTS = {"Real": float, "Integer": int, "Boolean": bool, "String": str}  # a value as the FMU's setter passes it


@functools.lru_cache(maxsize=1)
def _system():
    return parse_ssd(SSD_TEMPLATE)


class _InProcess:
    """What an exporter gives a block slave (see fmus/common/slave.py), for a slave called
    directly: an error it logs raises ValueError (no FMU has to be kept alive), a warning
    is dropped."""

    class Status:  # the members a block slave logs with
        warning, error = "warning", "error"

    def log(self, message, status):
        if status == self.Status.error:
            raise ValueError(message)


def _block_slave(name, variant, parameter_set, overrides):
    """The block slave of component ``name`` with the parameter set's values and
    ``overrides``, in initialization mode."""
    slave_class = VARIANTS[name][variant].slave_class()
    slave = type(f"InProcess{slave_class.__name__}", (slave_class, _InProcess), {"instance_name": name})()
    slave.dependencies = {port.name: list(port.depends_on) for port in slave.outputs}  # as the FMU declares
    slave.parameters.update(set_values(slave.specs, parameter_set))
    for key, value in overrides.items():
        spec = slave.specs.get(key)
        slave.parameters[key] = CASTS[spec.type](value) if spec else value  # an unknown name fails at the model
    slave.enter_initialization_mode()
    return slave


def _read(slave, variable):
    """A variable's value as the FMU's getter returns it (stale outputs brought up to date)."""
    slave.before_get()
    for values in (slave.output_values, slave.input_values, slave.parameters):
        if variable in values:
            return values[variable]
    raise KeyError(variable)


class _InProcessExecution:
    """What the master's algorithm, schedule and recorder need of an execution (and of its
    exchange), on block slaves called directly; the slots are each component's outputs
    as last read (zero before the first read, as the master's), Python floats in a dict."""
    start_time = 0.0

    def __init__(self, system, slaves):
        self.system, self.slaves, self.exchange = system, slaves, self
        self.time = self.start_time
        self.slots = {name: dict.fromkeys(slave.output_values, 0.0) for name, slave in slaves.items()}
        # each component's inputs as (input, the slots of the source, output), bound once
        self.inputs_of = {name: [] for name in system.components}
        for c in system.connections:
            self.inputs_of[c.end_element].append((c.end_connector, self.slots[c.start_element], c.start_connector))

    def transfer_function(self, name):
        sources, slave = self.inputs_of[name], self.slaves[name]
        if not sources:
            return None
        inputs = slave.input_values

        def transfer_inputs(t, h):
            for connector, slots, output in sources:
                inputs[connector] = slots[output]
            slave.after_set()
        return transfer_inputs

    def read_function(self, name):
        slave, slots = self.slaves[name], self.slots[name]

        def read_outputs(t, h):
            slave.before_get()
            slots.update(slave.output_values)
        return read_outputs

    def step_function(self, name):
        return self.slaves[name].do_step

    def snapshot(self):
        return {name: dict(slots) for name, slots in self.slots.items()}

    def recording(self, variables):
        """As the master's exchange records (:meth:`cosim.master.exchange.Exchange.recording`):
        (width, columns, fill), here each value read from its block slave."""
        pairs = [(self.slaves[component], variable) for component, variable in variables]

        def fill(row):
            row[:] = [_read(slave, variable) for slave, variable in pairs]
        return len(pairs), list(range(len(pairs))), fill

    def value(self, component, variable):
        return _read(self.slaves[component], variable)

    def set_value(self, component, variable, value):
        slave = self.slaves[component]
        if variable in slave.parameters:
            slave.parameters[variable] = CASTS[slave.specs[variable].type](value)
        else:
            slave.input_values[variable] = float(value)
        slave.after_set()


def _check_schedule(system, slaves, schedule):
    """Refuse a change of anything but a tunable parameter or an input no connection drives."""
    driven = {(c.end_element, c.end_connector) for c in system.connections}
    for change in schedule:
        slave = slaves.get(change.component)
        spec = slave.specs.get(change.variable) if slave else None
        settable = (spec is not None and spec.variability == "tunable") or (
            slave is not None and change.variable in slave.input_values
            and (change.component, change.variable) not in driven)
        if not settable:
            raise ValueError(f"pure_loop.run: cannot schedule {change.component}.{change.variable}")


def run(parameters=None, stop_time=20.0, step_size=0.01, schedule=(), record=("vehicle.depth",),
        parameter_set=PARAMETER_SETS[0], vehicle=DEFAULT_VARIANTS["vehicle"]):
    """Run the closed loop; returns a structured array with ``time`` and one column per record.

    parameters     {"component.variable": value} start values; None: the parameter set's
    stop_time      s, a whole number of communication steps
    step_size      s, communication step
    schedule       [cosim.master.manipulators.Change]: steps and ramps of tunable
                   parameters and of inputs no connection drives (the vehicle's ext_*)
    record         ["component.variable"] of outputs, inputs or parameters
    parameter_set  "gen2" or "gen1"
    vehicle        "6dof" or "planar" (exact for motion in the horizontal plane)
    """
    steps = int(round(stop_time / step_size))
    if not math.isclose(steps * step_size, stop_time, rel_tol=1e-9):
        raise ValueError(f"stop_time {stop_time:g} s is not a whole number of steps of {step_size:g} s")
    system = _system()
    overrides = {name: {} for name in system.components}
    for key, value in (parameters or {}).items():
        component, name = key.split(".")
        overrides[component][name] = value
    variants = dict(DEFAULT_VARIANTS, vehicle=vehicle)
    execution = _InProcessExecution(system, {
        name: _block_slave(name, variants[name], parameter_set, overrides[name]) for name in system.components})
    _check_schedule(system, execution.slaves, schedule)
    check_algebraic_loops(system, execution.slaves)
    algorithm, manipulator = GaussSeidel(), Schedule(schedule)
    recorder = Recorder([tuple(key.split(".")) for key in record])
    algorithm.setup(execution)
    algorithm.initialize(execution)
    for slave in execution.slaves.values():
        slave.exit_initialization_mode()
    algorithm.start(execution)
    recorder.record(execution, 0, 0.0)
    for n in range(steps):
        t = execution.time = n * step_size
        manipulator.apply(execution, t, step_size)
        algorithm.step(execution, t, step_size)
        recorder.record(execution, n + 1, (n + 1) * step_size)
    return recorder.results()
