"""The values the components exchange: one array of slots, one binding per component.

Every output the master reads has a slot in :attr:`Exchange.slots`, a C array of
doubles (a component's outputs side by side): the connected outputs, then every
other Real output, so that observers find them read already, as libcosim's
observers do. getReal writes a component's outputs straight into its slots; its
inputs are gathered from the slots by index. The algorithms
(:mod:`cosim.master.algorithms`) decide when a component's outputs are read and
its inputs transferred, through the functions :meth:`Exchange.transfer_function`
and :meth:`Exchange.read_function` give them; observers read through
:meth:`Exchange.recording`.

This is the hot path (every component, every step), so everything a transfer
needs (value references, buffers, indices, the checked FMI functions) is bound
once per component, in :class:`_Binding`, and the functions are closures over it:
a step looks nothing up by name.
"""
import math
import operator
from ctypes import addressof, byref, c_int, c_long, c_size_t, pointer
from typing import Dict, List, Tuple

from ..errors import RunError
from . import kernel

# an algorithm's kind of call -> (the step kernel's kind of it, the FMI function it makes)
KERNEL_CALLS = {"transfer": (kernel.SET_INPUTS, "setReal"), "step": (kernel.DO_STEP, "doStep"),
                "read": (kernel.GET_OUTPUTS, "getReal")}

# what a parameter's value can change by: only the master's own setter (FMI: parameters are
# the environment's to set), so a recorder may keep the value it read until the next set
PARAMETER_CAUSALITIES = ("parameter", "calculatedParameter")


class _Binding:
    """One component's part of the exchange, bound once after instantiation: its checked
    FMI functions (:meth:`cosim.master.slaves.Slave.transfer`, ``stepper``), value-reference
    and value buffers (the output buffer is the component's own part of the slots), and
    where its inputs come from (``gather(view)``, ``view`` the slots as a memoryview).
    ``current``: the slots hold what a getReal of the outputs would return now (no input
    set and no step since they were read);
    ``settings`` counts the values the master set on it other than by the exchange
    (parameters, unconnected inputs), so that a reader knows when to read them again."""
    __slots__ = ("get", "set", "step", "out_vrs", "out_values", "out_view", "n_out", "first", "last",
                 "in_vrs", "in_values", "n_in", "sources", "gather", "current", "settings")

    def __init__(self, exchange, slave):
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference
        name = slave.name
        outputs, connections = exchange.read_of[name], exchange.inputs_of[name]
        self.current, self.settings = False, 0
        self.step = slave.stepper()
        self.n_out, self.n_in = len(outputs), len(connections)
        self.out_vrs = (fmi2ValueReference * self.n_out)(*[slave.vr(o) for o in outputs])
        self.first = exchange.slot_of[(name, outputs[0])] if outputs else 0
        self.last = self.first + self.n_out
        # getReal writes into the slots themselves: no copy, no list per read
        self.out_values = (fmi2Real * self.n_out).from_buffer(exchange.slots, self.first * 8)
        self.out_view = exchange.view[self.first:self.last]
        self.in_vrs = (fmi2ValueReference * self.n_in)(*[slave.vr(c.end_connector) for c in connections])
        self.in_values = (fmi2Real * self.n_in)()
        self.get = slave.transfer("getReal", self.out_vrs, self.out_values)
        self.set = slave.transfer("setReal", self.in_vrs, self.in_values)
        self.sources = sources = [exchange.slot_of[(c.start_element, c.start_connector)] for c in connections]
        self.gather = (operator.itemgetter(*sources) if len(sources) > 1
                       else lambda view, i=(sources or [0])[0]: (view[i],))


class Exchange:
    """The slots of a system's outputs and the transfers between them and the FMUs."""

    def __init__(self, system):
        from fmpy.fmi2 import fmi2Real

        self.inputs_of: Dict[str, List] = {name: [] for name in system.components}
        outputs_of: Dict[str, List[str]] = {name: [] for name in system.components}
        for c in system.connections:
            self.inputs_of[c.end_element].append(c)
            if c.start_connector not in outputs_of[c.start_element]:
                outputs_of[c.start_element].append(c.start_connector)
        self.read_of: Dict[str, List[str]] = {
            name: outputs_of[name] + [v.name for v in component.model_description.modelVariables
                                      if v.causality == "output" and v.type == "Real"
                                      and v.name not in outputs_of[name]]
            for name, component in system.components.items()}
        self.slot_of: Dict[Tuple[str, str], int] = {(name, output): index for index, (name, output) in enumerate(
            (name, output) for name, outputs in self.read_of.items() for output in outputs)}
        self.slots = (fmi2Real * len(self.slot_of))()
        # the slots as doubles to Python: a ctypes array makes a float object per item
        # through its own item access, ten times slower to sum or index than a memoryview
        self.view = memoryview(self.slots).cast("B").cast("d")
        self._bindings: Dict[str, _Binding] = {}
        self._slaves = {}

    def bind(self, slave):
        """Bind an instantiated slave (:class:`cosim.master.slaves.Slave`) to its slots."""
        self._slaves[slave.name] = slave
        self._bindings[slave.name] = _Binding(self, slave)

    def clear(self):
        """Zero the slots, as before the first run."""
        self.slots[:] = [0.0] * len(self.slots)
        for binding in self._bindings.values():
            binding.current = False
            binding.settings += 1

    def snapshot(self):
        """The values in the slots now."""
        return self.slots[:]

    # the transfers, each one component's, as functions of (t, h) bound once
    def read_function(self, name):
        """A function of (t, h) that reads a component's outputs into its slots; a non-finite
        one raises RunError (``t`` only names the time in the message); None if it has none."""
        x = self._bindings[name]
        if not x.n_out:
            return None
        get, view, isfinite, not_finite = x.get, x.out_view, math.isfinite, self._not_finite

        def read_outputs(t, h=None):
            get()
            if not isfinite(sum(view)):  # a NaN or an infinity, or (harmlessly) an overflow of the sum
                error = not_finite(name, t)
                if error is not None:
                    x.current = False
                    raise error
            x.current = True
        return read_outputs

    def _not_finite(self, name, t):
        """The RunError of a component's first output in its slots that is not finite, or None."""
        for output, value in zip(self.read_of[name], self._bindings[name].out_values):
            if not math.isfinite(value):
                return RunError(f"component {name}: output {output} = {value!r} is not finite at t = {t:g} s")
        return None

    def transfer_function(self, name):
        """A function of (t, h) that sets a component's connected inputs from the slots of the
        outputs that drive them; None if it has none."""
        x = self._bindings[name]
        if not x.n_in:
            return None
        set_real, values, gather, view = x.set, x.in_values, x.gather, self.view

        def transfer_inputs(t=None, h=None):
            values[:] = gather(view)
            x.current = False
            set_real()
        return transfer_inputs

    def step_function(self, name):
        """A function of (t, h) that steps a component from ``t`` by ``h``."""
        x = self._bindings[name]
        step = x.step

        def do_step(t, h):
            x.current = False
            step(t, h)
        return do_step

    def compiled_step(self, sequence):
        """The calls of ``sequence`` [(kind, component)], kind "transfer", "step" or "read" in
        the order an algorithm makes them, as one function of (t, h) that the step kernel
        runs (:mod:`cosim.master.kernel`): the same calls, judged the same way, as the
        functions above make; None where the kernel is off or cannot be had, or a
        component's calls stay in Python (:meth:`cosim.master.slaves.Slave.kernel_functions`)."""
        functions = {name: self._slaves[name].kernel_functions() for _, name in sequence}
        run = kernel.step_function() if kernel.enabled() and None not in functions.values() else None
        if run is None:
            return None
        plan, calls, buffers = [], [], []
        for kind, name in sequence:
            slave, x = self._slaves[name], self._bindings[name]
            if kind == "transfer" and x.n_in:
                sources = (c_size_t * x.n_in)(*x.sources)
                buffers.append(sources)
                arguments = (addressof(x.in_vrs), x.n_in, addressof(x.in_values), addressof(sources))
            elif kind == "step":
                arguments = (None, 0, None, None)
            elif kind == "read" and x.n_out:
                arguments = (addressof(x.out_vrs), x.n_out, addressof(x.out_values), None)
            else:
                continue
            (instance, address), (call_kind, function) = functions[name], KERNEL_CALLS[kind]
            version = kernel.FMI3 if slave.FMI_VERSION == 3 else 0
            plan.append((kind, name))
            calls.append(kernel.Call(call_kind + version, address[function], instance, *arguments,
                                     pointer(slave.log_count)))
        array, n, slots = (kernel.Call * len(calls))(*calls), len(calls), addressof(self.slots)
        status, log_before = c_int(), c_long()
        status_reference, log_before_reference = byref(status), byref(log_before)
        final = self._currents_after(plan)
        on_failure = [self._currents_after(plan[:i], failing=plan[i][1]) for i in range(n)]
        judge = self._judge

        def step(t, h):
            first = 0
            while True:
                stopped = run(array, first, n, slots, t, h, status_reference, log_before_reference)
                if stopped == n:
                    break
                try:
                    judge(plan[stopped], t, status.value, log_before.value, array[stopped].last_time)
                except BaseException:
                    for x, current in on_failure[stopped]:
                        x.current = current
                    raise
                first = stopped + 1  # the call logged what was no failure: the step goes on
            for x, current in final:
                x.current = current
        step.buffers = (array, buffers)  # what the kernel reads: alive as long as the step is
        return step

    def _currents_after(self, plan, failing=None):
        """[(binding, current)] of every component in ``plan`` after its calls (and after a
        call of ``failing`` that failed)."""
        current = {name: kind == "read" for kind, name in plan}
        if failing is not None:
            current[failing] = False
        return [(self._bindings[name], value) for name, value in current.items()]

    def _judge(self, call, t, status, log_before, last_time):
        """Raise RunError for a call the step kernel stopped at, as the exchange's own
        functions would have; return if the call logged only what is no failure."""
        kind, name = call
        if status != kernel.NOT_FINITE:
            slave, function = self._slaves[name], KERNEL_CALLS[kind][1]
            seen = len(slave.log) - (slave.log_count.value - log_before)
            if status == kernel.TERMINATED:
                status = slave.terminated(last_time)
            what = f"doStep at t = {t:g} s" if kind == "step" else function
            slave.check(seen, what, status=status, function=slave.FUNCTION_NAMES[function])
            if kind != "read":
                return
        error = self._not_finite(name, t)
        if error is not None:
            raise error

    def changed(self, name):
        """The master set a value on a component (a parameter or an input): its outputs may have changed."""
        x = self._bindings[name]
        x.current = False
        x.settings += 1

    # what observers and manipulators read
    def value(self, component, variable):
        """The current value of one variable: from its slot if current, else from the FMU."""
        slot = self.slot_of.get((component, variable))
        if slot is not None and self._bindings[component].current:
            return self.slots[slot]
        return self._slaves[component].get_value(variable)

    def recording(self, variables):
        """What an observer needs to record ``variables`` [(component, variable)] at every
        communication point: ``(width, columns, fill)``. ``fill(row)`` writes the current
        values into ``row`` (a float64 array of ``width``), laid out as the exchange
        likes it (every slot, then the values the slots do not hold); the value of
        ``variables[i]`` is ``row[columns[i]]``. Outputs come from the slots while they
        are current, the rest from the FMU with one getReal per component (a parameter's
        only after the master set something on its component)."""
        import numpy as np

        n_slots = len(self.slots)
        slots = np.frombuffer(self.slots, dtype=float)
        extras = {}  # component -> its recorded variables that have no slot
        for component, variable in variables:
            if (component, variable) not in self.slot_of:
                extras.setdefault(component, []).append(variable)
        slotted = {}  # component -> its recorded outputs [(variable, slot)]
        for component, variable in variables:
            if (component, variable) in self.slot_of:
                slotted.setdefault(component, []).append((variable, self.slot_of[component, variable]))
        readers = [self._direct_reader(component, outputs) for component, outputs in slotted.items()]
        extra_column, start = {}, n_slots
        for component, names in extras.items():
            readers.append(self._extra_reader(component, names, start))
            extra_column.update({(component, name): start + i for i, name in enumerate(names)})
            start += len(names)
        columns = [self.slot_of.get(key, extra_column.get(key)) for key in variables]

        def fill(row):
            row[:n_slots] = slots
            for read in readers:
                read(row)
        return start, columns, fill

    def _direct_reader(self, component, slotted):
        """For a component's recorded outputs [(variable, slot)]: a function that, when its slots
        are not current (after initialization, before the first step), puts what its FMU
        returns in ``row`` instead of the slots' values."""
        x = self._bindings[component]
        read = self._getter(component, [variable for variable, _ in slotted])
        positions = [column for _, column in slotted]

        def read_fresh(row):
            if not x.current:
                row[positions] = read()
        return read_fresh

    def _extra_reader(self, component, variables, start):
        """A function that puts the current values of ``variables`` (none of them in a slot)
        into ``row[start:start + len(variables)]``: read from the FMU, or, if all are
        parameters, kept from the last read until the master sets something on the component."""
        x, slave = self._bindings[component], self._slaves[component]
        read = self._getter(component, variables)
        end = start + len(variables)
        if not all(slave.variables[v].causality in PARAMETER_CAUSALITIES for v in variables):
            def read_always(row):
                row[start:end] = read()
            return read_always
        kept = {"settings": None, "values": None}

        def read_when_set(row):
            if kept["settings"] != x.settings:
                kept["settings"], kept["values"] = x.settings, read()
            row[start:end] = kept["values"]
        return read_when_set

    def _getter(self, component, variables):
        """A function of no arguments: the current values of ``variables`` read from the FMU,
        the Real ones with one getReal, any others (Integer, Boolean) one by one."""
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference
        slave = self._slaves[component]
        real_positions = [i for i, v in enumerate(variables) if slave.variables[v].type == "Real"]
        others = [(i, v) for i, v in enumerate(variables) if slave.variables[v].type != "Real"]
        count = len(real_positions)
        vrs = (fmi2ValueReference * count)(*[slave.vr(variables[i]) for i in real_positions])
        values = (fmi2Real * count)()
        get = slave.transfer("getReal", vrs, values)

        def read():
            if count:
                get()
            if not others:
                return values[:]
            row = [0.0] * len(variables)
            for position, value in zip(real_positions, values):
                row[position] = value
            for position, variable in others:
                row[position] = float(slave.get_value(variable))
            return row
        return read
