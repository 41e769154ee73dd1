"""The co-simulation master on fmpy's FMU2Slave and FMU3Slave (FMI 2.0 and 3.0
FMUs, alone or mixed in one system).

Split as libcosim splits it:

* an **algorithm** decides the stepping order (:class:`GaussSeidel` in an
  order derived from the connection graph and the FMUs' declared output
  dependencies, or :class:`Jacobi`);
* **observers** only receive events and record (:class:`Recorder`);
* **manipulators** change inputs and tunable parameters at communication
  points (:class:`Schedule`).

Time advances on an integer step counter (t = t0 + n h), never by t += h.
"""
import functools
import math
import operator
from ctypes import byref
from dataclasses import dataclass
from typing import Dict, List, Tuple

import numpy as np
from fmpy import extract
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2True, fmi2ValueReference, fmi2Warning
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Error, fmi3Float64

from ..errors import AlgebraicLoopError, Interrupted, RunError
from ..system.ssd import System


# -- slaves -----------------------------------------------------------------
class Slave:
    """One FMI 2.0 FMU instance: value references by name, batched gets and sets, its log.

    ``raw[kind]`` are the exchange's FMI functions straight through ctypes, bound to
    the instance ("getReal", "setReal": (value references, count, values); "doStep":
    (t, h)), their C names in ``FUNCTION_NAMES``; :class:`Slave3` is the FMI 3.0 one.
    """
    FUNCTION_NAMES = {"getReal": "fmi2GetReal", "setReal": "fmi2SetReal", "doStep": "fmi2DoStep"}
    # variable type -> (fmpy getter, fmpy setter, Python type of a value)
    ACCESSORS = {"Real": ("getReal", "setReal", float), "Integer": ("getInteger", "setInteger", int),
                 "Boolean": ("getBoolean", "setBoolean", bool), "String": ("getString", "setString", str)}

    def __init__(self, component, unzip_dir):
        md = component.model_description
        self.name = component.name
        self.model_description = md
        self.variables = component.variables
        self.log: List[Tuple[int, str]] = []
        self.failed = None  # "error" (only fmi2FreeInstance may follow) or "fatal" (nothing may)
        self.fmu = self._make_fmu(md, unzip_dir, component.name)
        self._logger_ref = None
        self.dependencies = {}
        for unknown in md.outputs:
            deps = unknown.dependencies
            names = None if deps is None else [d.name for d in deps]
            self.dependencies[unknown.variable.name] = names

    def _make_fmu(self, md, unzip_dir, instance_name):
        return FMU2Slave(guid=md.guid, unzipDirectory=unzip_dir,
                         modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)

    def instantiate(self):
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        def logger(component_environment, instance_name, status, category, message):
            self.log.append((status, message.decode(errors="replace") if message else ""))

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._logger_ref = callbacks  # ctypes callbacks must outlive the instance
        self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
        functions, instance = self.fmu._functions, self.fmu.component
        self.raw = {"getReal": functools.partial(functions["fmi2GetReal"], instance),
                    "setReal": functools.partial(functions["fmi2SetReal"], instance),
                    "doStep": lambda t, h, step=functions["fmi2DoStep"]: step(instance, t, h, fmi2True)}

    def initialization_calls(self, start_time):
        """[(function, what)] that enter initialization mode at ``start_time``."""
        return [(lambda: self.fmu.setupExperiment(startTime=start_time), "setupExperiment"),
                (self.fmu.enterInitializationMode, "enterInitializationMode")]

    def vr(self, name):
        return self.variables[name].valueReference

    def set_value(self, name, value):
        variable = self.variables[name]
        access = self.ACCESSORS.get(variable.type)
        if access is None:
            raise ValueError(f"{self.name}.{name}: type {variable.type} cannot be set")
        _, setter, cast = access
        getattr(self.fmu, setter)([variable.valueReference], [cast(value)])

    def get_value(self, name):
        variable = self.variables[name]
        getter = self.ACCESSORS[variable.type][0]
        value = getattr(self.fmu, getter)([variable.valueReference])[0]
        return value.decode("utf-8") if isinstance(value, bytes) else value

    def last_error(self):
        """The most recent error or fatal message the FMU logged, or ''."""
        for status, message in reversed(self.log):
            if status >= 3:
                return message
        return ""


class Slave3(Slave):
    """One FMI 3.0 co-simulation FMU instance (fmpy's FMU3Slave), the same interface as
    :class:`Slave`. Variable types come as the SSP connector types (Real is Float64,
    Integer is Int32: :func:`cosim.system.interface.read_description`)."""
    FUNCTION_NAMES = {"getReal": "fmi3GetFloat64", "setReal": "fmi3SetFloat64", "doStep": "fmi3DoStep"}
    ACCESSORS = {"Real": ("getFloat64", "setFloat64", float), "Integer": ("getInt32", "setInt32", int),
                 "Boolean": ("getBoolean", "setBoolean", bool), "String": ("getString", "setString", str)}

    def _make_fmu(self, md, unzip_dir, instance_name):
        return FMU3Slave(guid=md.guid, unzipDirectory=unzip_dir,
                         modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)

    def instantiate(self):
        def log_message(instance_environment, status, category, message):
            self.log.append((status, message.decode(errors="replace") if message else ""))

        self.fmu.instantiate(loggingOn=True, logMessage=log_message)  # fmpy keeps the callback alive
        functions, instance = self.fmu._functions, self.fmu.component
        get, put = functions["fmi3GetFloat64"], functions["fmi3SetFloat64"]
        flags = [fmi3Boolean() for _ in range(3)]  # eventHandlingNeeded, terminateSimulation, earlyReturn
        references = [byref(flag) for flag in flags]
        last_time = fmi3Float64()
        last_time_reference = byref(last_time)

        def do_step(t, h, step=functions["fmi3DoStep"]):
            status = step(instance, t, h, True, *references, last_time_reference)
            if flags[1].value and status <= fmi2Warning:  # the FMU ends the simulation: stop as on an error
                self.log.append((fmi3Error, f"asked to terminate the simulation (terminateSimulation) at "
                                            f"t = {last_time.value:g} s"))
                return fmi3Error
            return status

        self.raw = {"getReal": lambda vrs, n, values: get(instance, vrs, n, values, n),
                    "setReal": lambda vrs, n, values: put(instance, vrs, n, values, n),
                    "doStep": do_step}

    def initialization_calls(self, start_time):
        return [(lambda: self.fmu.enterInitializationMode(startTime=start_time), "enterInitializationMode")]


def make_slave(component, unzip_dir):
    """The :class:`Slave` (FMI 2.0) or :class:`Slave3` (FMI 3.0) of a component's FMU."""
    is_fmi3 = component.model_description.fmiVersion.startswith("3.")
    return (Slave3 if is_fmi3 else Slave)(component, unzip_dir)


# -- the order ----------------------------------------------------------------
def _depends(slave, output, input_name):
    deps = slave.dependencies.get(output, [])
    return deps is None or input_name in deps  # None: depends on every input (FMI default)


def check_algebraic_loops(system, slaves):
    """Raise AlgebraicLoopError naming the variables of a feedthrough cycle."""
    graph = {}
    for c in system.connections:
        graph.setdefault((c.start_element, c.start_connector), set()).add((c.end_element, c.end_connector))
    connected_outputs = {}
    for c in system.connections:
        connected_outputs.setdefault(c.start_element, set()).add(c.start_connector)
    for c in system.connections:
        slave = slaves[c.end_element]
        for output in connected_outputs.get(c.end_element, ()):
            if _depends(slave, output, c.end_connector):
                graph.setdefault((c.end_element, c.end_connector), set()).add((c.end_element, output))
    state, stack = {}, []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt):] + [nxt]
                raise AlgebraicLoopError("algebraic loop (direct feedthrough all around): "
                                         + " -> ".join(f"{a}.{b}" for a, b in cycle))
            if state.get(nxt) is None:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if state.get(node) is None:
            visit(node)


def gauss_seidel_order(system, slaves):
    """Component stepping order for Gauss-Seidel.

    A connection A.y -> B.u is *strong* when B's outputs depend directly on u
    and A.y is itself computed from A's connected inputs (not a state): then B
    must step after A. Strong edges are added first, then the others, each
    set in the SSD's connection order and only as long as it closes no
    cycle; the first that would is the one-step delay of the loop. Two strong
    edges can oppose each other without an algebraic loop between variables
    (fins.X -> vehicle feeds through to the accelerations, and vehicle.u_r,
    which depends on the current the environment feeds it, -> fins.U): the
    earlier connection wins. Ties keep the SSD's component order.
    """
    names = list(system.components)
    connected_inputs = {}
    for c in system.connections:
        connected_inputs.setdefault(c.end_element, set()).add(c.end_connector)
    edges = set()

    def strong(c):
        source, target = slaves[c.start_element], slaves[c.end_element]
        feeds_through = any(_depends(target, o, c.end_connector) for o in target.dependencies)
        source_deps = source.dependencies.get(c.start_connector, [])
        from_inputs = source_deps is None or bool(set(source_deps) & connected_inputs.get(c.start_element, set()))
        return feeds_through and from_inputs

    def reaches(a, b):
        seen, todo = set(), [a]
        while todo:
            n = todo.pop()
            if n == b:
                return True
            if n not in seen:
                seen.add(n)
                todo.extend(t for s, t in edges if s == n)
        return False

    for c in system.connections:
        a, b = c.start_element, c.end_element
        if a != b and strong(c) and not reaches(b, a):
            edges.add((a, b))
    for c in system.connections:
        a, b = c.start_element, c.end_element
        if a != b and (a, b) not in edges and not reaches(b, a):
            edges.add((a, b))
    order, remaining = [], list(names)
    while remaining:
        ready = [n for n in remaining if not any(t == n and s in remaining for s, t in edges)]
        if not ready:  # a guard: every edge was added only if it closed no cycle
            raise AlgebraicLoopError("components " + ", ".join(remaining) + " form a feedthrough cycle")
        order.append(ready[0])
        remaining.remove(ready[0])
    return order


class GaussSeidel:
    """Step components one after another; each reads the newest outputs."""
    name = "gauss-seidel"

    def __init__(self, order=None):
        self.order = order

    def setup(self, execution):
        if self.order is None:
            self.order = gauss_seidel_order(execution.system, execution.slaves)

    def step(self, execution, t, h):
        for name in self.order:
            execution.transfer_inputs(name)
            execution.do_step(name, t, h)
            execution.read_outputs(name)


class Jacobi:
    """Step every component from the outputs at t, then exchange (one-step delay)."""
    name = "jacobi"

    def __init__(self):
        self.order = None

    def setup(self, execution):
        self.order = list(execution.system.components)

    def step(self, execution, t, h):
        for name in self.order:
            execution.transfer_inputs(name)
        for name in self.order:
            execution.do_step(name, t, h)
        for name in self.order:
            execution.read_outputs(name)


# -- observers ---------------------------------------------------------------
class Recorder:
    """Records variables every ``interval`` steps; ``results()`` returns a numpy
    structured array with a ``time`` column and ``comp.var`` columns. Values come
    from the exchange's slots where they are current, else with one getReal per
    component and record (:meth:`Execution.reader`)."""

    def __init__(self, variables, interval=1):
        self.variables = list(variables)  # [(component, variable)]
        self.interval = max(1, int(interval))
        self.rows = []
        self._groups = None
        self._readers = None
        self._columns = None

    def record(self, execution, step_index, t):
        if step_index % self.interval:
            return
        if self._groups is None:
            self._groups = {}
            for column, (component, variable) in enumerate(self.variables):
                self._groups.setdefault(component, []).append((column, variable))
            self._readers = [execution.reader(component, [variable for _, variable in entries])
                             for component, entries in self._groups.items()]
            self._columns = [column for entries in self._groups.values() for column, _ in entries]
        row = [t]
        for read in self._readers:
            row += read(execution)
        self.rows.append(row)  # columns grouped by component; results() restores the order

    def results(self):
        dtype = [("time", float)] + [(f"{c}.{v}", float) for c, v in self.variables]
        data = np.array(self.rows, dtype=float).reshape(len(self.rows), len(self.variables) + 1)
        table = np.empty(len(self.rows), dtype=dtype)
        table["time"] = data[:, 0]
        for position, column in enumerate(self._columns or ()):
            table[dtype[column + 1][0]] = data[:, position + 1]
        return table


# -- manipulators --------------------------------------------------------------
@dataclass
class Change:
    """Set ``component.variable`` at ``time`` (s); with ``ramp_duration`` > 0 move
    linearly from the value at ``time`` to ``value`` over that duration."""
    time: float
    component: str
    variable: str
    value: float
    ramp_duration: float = 0.0


class Schedule:
    """Applies :class:`Change` events at the communication points they fall on."""

    def __init__(self, changes=()):
        self.changes = sorted(changes, key=lambda c: c.time)
        self._ramp_start = {}

    def apply(self, execution, t, h):
        for change in self.changes:
            if change.ramp_duration > 0:
                if t + 0.5 * h < change.time or t - 0.5 * h > change.time + change.ramp_duration:
                    continue
                start = self._ramp_start.setdefault(
                    id(change), execution.value(change.component, change.variable))
                fraction = min(1.0, max(0.0, (t - change.time) / change.ramp_duration))
                execution.set_value(change.component, change.variable,
                                    start + fraction * (change.value - start))
            elif change.time - 0.5 * h <= t < change.time + 0.5 * h:
                execution.set_value(change.component, change.variable, change.value)


# -- the execution ------------------------------------------------------------------
class _Exchange:
    """One component's part of the value exchange, bound once after instantiation: its
    FMI functions (:attr:`Slave.raw`), value-reference and value buffers, where its
    outputs go in :attr:`Execution.slots` (``first:last``) and where its inputs come
    from (``gather(slots)``). A step of five FMUs makes fifteen such exchanges, so
    nothing here is looked up twice. ``current``: the slots hold what a getReal of the
    outputs would return now (no input set and no step since they were read)."""
    __slots__ = ("log", "get", "set", "step", "out_vrs", "out_values", "n_out", "first", "last",
                 "in_vrs", "in_values", "n_in", "gather", "current")

    def __init__(self, execution, name):
        slave = execution.slaves[name]
        outputs, connections = execution.read_of[name], execution.inputs_of[name]
        self.current = False
        self.log = slave.log
        self.get, self.set, self.step = slave.raw["getReal"], slave.raw["setReal"], slave.raw["doStep"]
        self.n_out, self.n_in = len(outputs), len(connections)
        self.out_vrs = (fmi2ValueReference * self.n_out)(*[slave.vr(o) for o in outputs])
        self.out_values = (fmi2Real * self.n_out)()
        self.first = execution.slot_of[(name, outputs[0])] if outputs else 0
        self.last = self.first + self.n_out
        self.in_vrs = (fmi2ValueReference * self.n_in)(*[slave.vr(c.end_connector) for c in connections])
        self.in_values = (fmi2Real * self.n_in)()
        sources = [execution.slot_of[(c.start_element, c.start_connector)] for c in connections]
        self.gather = (operator.itemgetter(*sources) if len(sources) > 1
                       else lambda slots, i=(sources or [0])[0]: (slots[i],))


class Execution:
    """Instantiates the system's FMUs and runs them at a fixed communication step."""

    def __init__(self, system: System, algorithm=None, start_time=0.0):
        self.system = system
        self.algorithm = algorithm or GaussSeidel()
        self.start_time = start_time
        self.slaves: Dict[str, Slave] = {}
        self.inputs_of: Dict[str, List] = {name: [] for name in system.components}
        self.outputs_of: Dict[str, List[str]] = {name: [] for name in system.components}
        for c in system.connections:
            self.inputs_of[c.end_element].append(c)
            if c.start_connector not in self.outputs_of[c.start_element]:
                self.outputs_of[c.start_element].append(c.start_connector)
        # what each exchange reads: the connected outputs, then every other Real output (so
        # that observers find them read already, as libcosim's observers do)
        self.read_of: Dict[str, List[str]] = {
            name: self.outputs_of[name] + [v.name for v in component.model_description.modelVariables
                                           if v.causality == "output" and v.type == "Real"
                                           and v.name not in self.outputs_of[name]]
            for name, component in system.components.items()}
        self.observers = []
        self.manipulators = []
        self.time = start_time
        self._extracted = {}
        # the newest value of every output read, in one list (a component's outputs side
        # by side); inputs are gathered from it by index
        self.slot_of: Dict[Tuple[str, str], int] = {(name, output): index for index, (name, output) in enumerate(
            (name, output) for name, outputs in self.read_of.items() for output in outputs)}
        self.slots: List[float] = [0.0] * len(self.slot_of)
        self._exchange: Dict[str, _Exchange] = {}
        self.stop_requested = False

    def request_stop(self):
        """Stop at the next communication point (safe from a signal handler: it only sets a flag)."""
        self.stop_requested = True

    # setup
    def instantiate(self):
        for name, component in self.system.components.items():
            fmu = str(component.fmu_path)
            if fmu not in self._extracted:
                self._extracted[fmu] = extract(fmu)
            slave = make_slave(component, self._extracted[fmu])
            slave.instantiate()
            self.slaves[name] = slave
            self._exchange[name] = _Exchange(self, name)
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
            self._call(name, slave.fmu.reset, "reset")
        self.slots[:] = [0.0] * len(self.slots)
        for x in self._exchange.values():
            x.current = False
        self.time = self.start_time
        self.stop_requested = False

    def apply_parameters(self, values):
        """Set start values before initialization: {component: {variable: value}}."""
        for component, assignments in values.items():
            slave = self.slaves[component]
            for name, value in assignments.items():
                self._call(component, lambda: slave.set_value(name, value), f"setting {name} = {value!r}")

    def initialize(self):
        """Enter initialization, propagate outputs until consistent, exit."""
        for name, slave in self.slaves.items():
            for function, what in slave.initialization_calls(self.start_time):
                self._call(name, function, what)
        order = self.algorithm.order
        previous = None
        for _ in range(20):
            for name in order:
                self.transfer_inputs(name)
                self.read_outputs(name)
            snapshot = list(self.slots)
            if snapshot == previous:
                break
            previous = snapshot
        for name, slave in self.slaves.items():
            self._call(name, slave.fmu.exitInitializationMode, "exitInitializationMode")
        for name in order:
            self.read_outputs(name)
        for name in order:
            self.transfer_inputs(name)
        self.time = self.start_time

    # the value exchange: the hot path, every component every step (see _Exchange)
    def read_outputs(self, name):
        x = self._exchange[name]
        if not x.n_out:
            return
        seen = len(x.log)
        status = x.get(x.out_vrs, x.n_out, x.out_values)
        if status > fmi2Warning or len(x.log) > seen:  # fmi3Warning alike
            self._after_call(name, "getReal", "getReal", status, seen)
        values = x.out_values[:]
        if not all(map(math.isfinite, values)):
            output, value = next((o, v) for o, v in zip(self.read_of[name], values) if not math.isfinite(v))
            raise RunError(f"component {name}: output {output} = {value!r} is not finite at t = {self.time:g} s")
        self.slots[x.first:x.last] = values
        x.current = True

    def transfer_inputs(self, name):
        x = self._exchange[name]
        if not x.n_in:
            return
        x.in_values[:] = x.gather(self.slots)
        x.current = False
        seen = len(x.log)
        status = x.set(x.in_vrs, x.n_in, x.in_values)
        if status > fmi2Warning or len(x.log) > seen:
            self._after_call(name, "setReal", "setReal", status, seen)

    def do_step(self, name, t, h):
        x = self._exchange[name]
        x.current = False
        seen = len(x.log)
        status = x.step(t, h)
        if status > fmi2Warning or len(x.log) > seen:
            self._after_call(name, "doStep", ("doStep at t = {:g} s", t), status, seen)

    def reader(self, component, variables):
        """A function of the execution that returns the current values of ``variables`` of
        one component as a list (observers call it every step): outputs from the slots
        while they are current, the rest read from the FMU (:meth:`_getter`). It holds no
        reference to the execution, so that an observer keeping it makes no reference
        cycle: an execution is freed (and its FMU instances with it) as soon as it is
        dropped, not at some later garbage collection."""
        x, slots = self._exchange[component], self.slots
        slotted = [(position, self.slot_of[component, v]) for position, v in enumerate(variables)
                   if (component, v) in self.slot_of]
        rest = [(position, v) for position, v in enumerate(variables) if (component, v) not in self.slot_of]
        read_all, read_rest = self._getter(component, variables), self._getter(component, [v for _, v in rest])
        rest_positions = [position for position, _ in rest]

        def read(execution):
            if not x.current:
                return read_all(execution)
            values = [0.0] * len(variables)
            for position, slot in slotted:
                values[position] = slots[slot]
            if rest_positions:
                for position, value in zip(rest_positions, read_rest(execution)):
                    values[position] = value
            return values
        return read

    def _getter(self, component, variables):
        """A function of the execution: the current values of ``variables`` read from the FMU,
        the Real ones with one getReal, any others (Integer, Boolean) one by one."""
        slave = self.slaves[component]
        real_positions = [i for i, v in enumerate(variables) if slave.variables[v].type == "Real"]
        others = [(i, v) for i, v in enumerate(variables) if slave.variables[v].type != "Real"]
        count = len(real_positions)
        vrs = (fmi2ValueReference * count)(*[slave.vr(variables[i]) for i in real_positions])
        values = (fmi2Real * count)()
        get, log = slave.raw["getReal"], slave.log

        def read(execution):
            if count:
                seen = len(log)
                status = get(vrs, count, values)
                if status > fmi2Warning or len(log) > seen:
                    execution._after_call(component, "getReal", "getReal", status, seen)
            if not others:
                return values[:]
            row = [0.0] * len(variables)
            for position, value in zip(real_positions, values):
                row[position] = value
            for position, variable in others:
                row[position] = float(slave.get_value(variable))
            return row
        return read

    def value(self, component, variable):
        slot = self.slot_of.get((component, variable))
        if slot is not None and self._exchange[component].current:
            return self.slots[slot]
        return self.slaves[component].get_value(variable)

    def set_value(self, component, variable, value):
        self._exchange[component].current = False  # a tunable parameter can change outputs
        self._call(component, lambda: self.slaves[component].set_value(variable, value),
                   f"setting {variable} = {value!r} at t = {self.time:g} s")

    def _fmi(self, name, kind, what, *args):
        """An FMI function (``kind`` of :attr:`Slave.raw`) called straight through ctypes
        (fmpy's wrapper costs as much as the call), its status and the FMU's log checked."""
        slave = self.slaves[name]
        seen = len(slave.log)
        status = slave.raw[kind](*args)
        if status > fmi2Warning or len(slave.log) > seen:  # fmi3Warning alike
            self._after_call(name, kind, what, status, seen)

    def _after_call(self, name, kind, what, status, seen):
        """Raise RunError if a call (``kind`` of :attr:`Slave.raw`) failed or the FMU logged
        an error during it (since log entry ``seen``)."""
        slave = self.slaves[name]
        if status > fmi2Warning:
            self._fail(name, what, FMICallException(function=slave.FUNCTION_NAMES[kind], status=status))
        self._check_log(name, what, seen)

    def _call(self, name, function, what, *args):
        """``function(*args)`` into an FMU; a failure or an error message becomes RunError
        naming the component, ``what`` (a string, or a (format, argument) pair) and the FMU's message."""
        slave = self.slaves.get(name)
        seen = len(slave.log) if slave else 0
        try:
            result = function(*args)
        except Exception as error:
            self._fail(name, what, error)
        if slave and len(slave.log) > seen:
            self._check_log(name, what, seen)
        return result

    @staticmethod
    def _describe(what):
        return what if isinstance(what, str) else what[0].format(*what[1:])

    def _fail(self, name, what, error):
        """Raise RunError for a failed call, with the FMU's own last error message if it logged one."""
        detail = ""
        if name in self.slaves:
            status = getattr(error, "status", 4)
            self.slaves[name].failed = "fatal" if status >= 4 else "error"
            detail = self.slaves[name].last_error()
        raise RunError(f"component {name}: {self._describe(what)} failed: {detail or error}") from error

    def _check_log(self, name, what, seen):
        """Raise RunError if the FMU logged an error since ``seen`` yet returned
        (pythonfmu cannot return fmi2Error); warnings pass."""
        slave = self.slaves[name]
        errors = [m for status, m in slave.log[seen:] if status >= 3]
        if errors:
            slave.failed = "error"
            raise RunError(f"component {name}: {self._describe(what)} failed: {errors[0]}")

    # running
    def run(self, stop_time, step_size, progress=None):
        """Step from the start time to ``stop_time`` at ``step_size`` (s); raises
        :class:`Interrupted` at the first communication point after :meth:`request_stop`."""
        steps = int(round((stop_time - self.start_time) / step_size))
        for observer in self.observers:
            observer.record(self, 0, self.time)
        for n in range(steps):
            if self.stop_requested:
                raise Interrupted(self.time)
            t = self.start_time + n * step_size
            self.time = t
            for manipulator in self.manipulators:
                manipulator.apply(self, t, step_size)
            self.algorithm.step(self, t, step_size)
            self.time = self.start_time + (n + 1) * step_size
            for observer in self.observers:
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
