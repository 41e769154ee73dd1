"""The values the components exchange: one list of slots, one binding per component.

Every output the master reads has a slot in :attr:`Exchange.slots` (a
component's outputs side by side): the connected outputs, then every other Real
output, so that observers find them read already, as libcosim's observers do.
A component's inputs are gathered from the slots by index. The algorithms
(:mod:`cosim.master.algorithms`) decide when a component's outputs are read and
its inputs transferred; observers read through :meth:`Exchange.reader`.

This is the hot path (every component, every step), so each component's value
references, buffers and checked FMI functions are bound once, in :class:`_Binding`.
"""
import math
import operator
from typing import Dict, List, Tuple

from ..errors import RunError


class _Binding:
    """One component's part of the exchange, bound once after instantiation: its checked
    FMI functions (:meth:`cosim.master.slaves.Slave.checked`), value-reference and value
    buffers, where its outputs go in the slots (``first:last``) and where its inputs
    come from (``gather(slots)``). ``current``: the slots hold what a getReal of the
    outputs would return now (no input set and no step since they were read)."""
    __slots__ = ("get", "set", "step", "out_vrs", "out_values", "n_out", "first", "last",
                 "in_vrs", "in_values", "n_in", "gather", "current")

    def __init__(self, exchange, slave):
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference
        name = slave.name
        outputs, connections = exchange.read_of[name], exchange.inputs_of[name]
        self.current = False
        self.get, self.set = slave.checked("getReal"), slave.checked("setReal")
        self.step = slave.checked("doStep", "doStep at t = {0:g} s")
        self.n_out, self.n_in = len(outputs), len(connections)
        self.out_vrs = (fmi2ValueReference * self.n_out)(*[slave.vr(o) for o in outputs])
        self.out_values = (fmi2Real * self.n_out)()
        self.first = exchange.slot_of[(name, outputs[0])] if outputs else 0
        self.last = self.first + self.n_out
        self.in_vrs = (fmi2ValueReference * self.n_in)(*[slave.vr(c.end_connector) for c in connections])
        self.in_values = (fmi2Real * self.n_in)()
        sources = [exchange.slot_of[(c.start_element, c.start_connector)] for c in connections]
        self.gather = (operator.itemgetter(*sources) if len(sources) > 1
                       else lambda slots, i=(sources or [0])[0]: (slots[i],))


class Exchange:
    """The slots of a system's outputs and the transfers between them and the FMUs."""

    def __init__(self, system):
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
        self.slots: List[float] = [0.0] * len(self.slot_of)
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

    def snapshot(self):
        """The values in the slots now."""
        return list(self.slots)

    # the transfers, each one component's
    def read_outputs(self, name, t):
        """Read a component's outputs into its slots; a non-finite one raises RunError (``t``
        only names the time in the message)."""
        x = self._bindings[name]
        if not x.n_out:
            return
        x.get(x.out_vrs, x.n_out, x.out_values)
        values = x.out_values[:]
        if not all(map(math.isfinite, values)):
            output, value = next((o, v) for o, v in zip(self.read_of[name], values) if not math.isfinite(v))
            raise RunError(f"component {name}: output {output} = {value!r} is not finite at t = {t:g} s")
        self.slots[x.first:x.last] = values
        x.current = True

    def transfer_inputs(self, name):
        """Set a component's connected inputs from the slots of the outputs that drive them."""
        x = self._bindings[name]
        if not x.n_in:
            return
        x.in_values[:] = x.gather(self.slots)
        x.current = False
        x.set(x.in_vrs, x.n_in, x.in_values)

    def do_step(self, name, t, h):
        x = self._bindings[name]
        x.current = False
        x.step(t, h)

    def changed(self, name):
        """A component's outputs may have changed (a parameter or an input was set)."""
        self._bindings[name].current = False

    # what observers and manipulators read
    def value(self, component, variable):
        """The current value of one variable: from its slot if current, else from the FMU."""
        slot = self.slot_of.get((component, variable))
        if slot is not None and self._bindings[component].current:
            return self.slots[slot]
        return self._slaves[component].get_value(variable)

    def reader(self, component, variables):
        """A function of no arguments that returns the current values of ``variables`` of
        one component as a list (observers call it every step): outputs from the slots
        while they are current, the rest read from the FMU (:meth:`_getter`). It holds no
        reference to the execution, so that an observer keeping it makes no reference
        cycle: an execution is freed (and its FMU instances with it) as soon as it is
        dropped, not at some later garbage collection."""
        x, slots = self._bindings[component], self.slots
        slotted = [(position, self.slot_of[component, v]) for position, v in enumerate(variables)
                   if (component, v) in self.slot_of]
        rest = [(position, v) for position, v in enumerate(variables) if (component, v) not in self.slot_of]
        read_all, read_rest = self._getter(component, variables), self._getter(component, [v for _, v in rest])
        rest_positions = [position for position, _ in rest]

        def read():
            if not x.current:
                return read_all()
            values = [0.0] * len(variables)
            for position, slot in slotted:
                values[position] = slots[slot]
            if rest_positions:
                for position, value in zip(rest_positions, read_rest()):
                    values[position] = value
            return values
        return read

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
        get = slave.checked("getReal")

        def read():
            if count:
                get(vrs, count, values)
            if not others:
                return values[:]
            row = [0.0] * len(variables)
            for position, value in zip(real_positions, values):
                row[position] = value
            for position, variable in others:
                row[position] = float(slave.get_value(variable))
            return row
        return read
