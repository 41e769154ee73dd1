"""The thin pythonfmu layer shared by every block's slave.

A block slave declares its ``specs`` (the parameter file), its ``inputs`` and
``outputs`` as :class:`Port` lists, and three hooks: ``make_model(values)``,
``evaluate(initializing)`` (outputs from model and inputs) and
``advance(t, h)``. This base then

* registers every variable with description, unit and (for parameters) range,
  and writes UnitDefinitions, output dependencies and InitialUnknowns into the
  model description (pythonfmu writes none of these);
* builds the model at fmi2ExitInitializationMode: a bad parameter is logged at
  fmi2Error naming parameter and value, and the instance is marked failed;
* refuses a non-finite input or output at a step, naming variable, value and
  time (fmi2DoStep returns fmi2Discard after the fmi2Error message), so no NaN
  is ever returned as a value.

Why not raise: pythonfmu 0.7.0 turns a Python exception into fmi2Fatal with
the message "unknown error", and releases the instance's Python objects while
keeping pointers to them, so any later call (even fmi2Terminate or
fmi2FreeInstance) can crash the host. Instead the call returns, its fmi2Error
message reaches the host's logger, and the failed instance stays failed:
fmi2DoStep returns fmi2Discard (with the message again), and the getters
return the last valid, finite values, logging the failure at fmi2Error, so a
host can still terminate and free the instance safely.
"""
import hashlib
import math
import uuid
from dataclasses import dataclass, field
from typing import Tuple
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from .units import unit_element_attributes

GUID_NAMESPACE = uuid.UUID("6f1c2d7e-3a5b-4c8d-9e0f-1a2b3c4d5e6f")


@dataclass(frozen=True)
class Port:
    """An input or output of a block: name, SI unit, description, start value and,
    for outputs, the inputs it depends on directly (same communication point)."""
    name: str
    unit: str
    description: str
    start: float = 0.0
    depends_on: Tuple[str, ...] = field(default_factory=tuple)


class BlockSlave(Fmi2Slave):
    """Base of the four block slaves; not an FMU by itself."""

    specs = {}
    inputs = ()
    outputs = ()
    author = "uuv-cosim"
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameters = {name: spec.default for name, spec in self.specs.items()}
        self.input_values = {port.name: port.start for port in self.inputs}
        self.output_values = {port.name: port.start for port in self.outputs}
        self.model = None
        self.initializing = False
        self.failure = None  # the message of the first fault; the instance is then unusable
        self.units = {}
        for name, spec in self.specs.items():
            self._register_parameter(name, spec)
        for port in self.inputs:
            self._register(Real(port.name, causality=Fmi2Causality.input,
                                variability=Fmi2Variability.continuous, description=port.description,
                                getter=self._getter(self.input_values, port.name),
                                setter=self._setter(self.input_values, port.name)), port.unit)
        for port in self.outputs:
            self._register(Real(port.name, causality=Fmi2Causality.output,
                                variability=Fmi2Variability.continuous, description=port.description,
                                initial=Fmi2Initial.calculated,
                                getter=self._getter(self.output_values, port.name)), port.unit)

    # -- hooks for the blocks ------------------------------------------------
    def make_model(self, values):
        raise NotImplementedError

    def evaluate(self, initializing):
        """Return the output dict from ``self.model`` and ``self.input_values``."""
        raise NotImplementedError

    def advance(self, t, h):
        raise NotImplementedError

    # -- registration ---------------------------------------------------------
    @staticmethod
    def _getter(store, name):
        return lambda: store[name]

    @staticmethod
    def _setter(store, name):
        def set_value(value):
            store[name] = value
        return set_value

    def _register(self, variable, unit):
        self.register_variable(variable)
        self.units[variable.name] = unit

    def _register_parameter(self, name, spec):
        kind = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}[spec.type]
        variability = Fmi2Variability.tunable if spec.variability == "tunable" else Fmi2Variability.fixed
        getter = self._getter(self.parameters, name)
        setter = self._setter(self.parameters, name)
        self._register(kind(name, causality=Fmi2Causality.parameter, variability=variability,
                            description=spec.description, getter=getter, setter=setter), spec.unit)

    # -- model description ----------------------------------------------------
    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        root.set("generationDateAndTime", "1970-01-01T00:00:00Z")
        units = sorted({u for u in self.units.values() if u})
        definitions = Element("UnitDefinitions")
        for unit in units:
            unit_node = SubElement(definitions, "Unit", name=unit)
            base = unit_element_attributes(unit)
            if base is not None:
                SubElement(unit_node, "BaseUnit", base)
        root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)

        index = {}
        for position, node in enumerate(root.find("ModelVariables"), start=1):
            name = node.get("name")
            index[name] = position
            typed = node[0]
            if self.units.get(name):
                typed.set("unit", self.units[name])
            spec = self.specs.get(name)
            if spec is not None and spec.type not in ("Boolean", "String"):
                if spec.minimum is not None:
                    typed.set("min", repr(float(spec.minimum)) if spec.type == "Real" else str(int(spec.minimum)))
                if spec.maximum is not None:
                    typed.set("max", repr(float(spec.maximum)) if spec.type == "Real" else str(int(spec.maximum)))

        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        outputs_node = SubElement(structure, "Outputs")
        initial_node = SubElement(structure, "InitialUnknowns")
        for port in self.outputs:
            dependencies = " ".join(str(index[name]) for name in port.depends_on)
            for parent in (outputs_node, initial_node):
                SubElement(parent, "Unknown", index=str(index[port.name]), dependencies=dependencies)

        # a GUID that changes exactly when the interface does (reproducible builds)
        root.set("guid", "{%s}" % uuid.uuid5(GUID_NAMESPACE, _interface_digest(root)))
        return root

    # -- FMI life cycle -------------------------------------------------------
    def fail(self, message):
        """Log ``message`` at fmi2Error and mark the instance failed; returns False."""
        if self.failure is None:
            self.failure = message
        self.log(message, Fmi2Status.error)
        return False

    def get_real(self, vrs):
        if self.failure is not None:
            self.log(f"{self.instance_name} has failed ({self.failure}); these are its last valid values",
                     Fmi2Status.error)
        elif self._stale:
            self._update_outputs()
        return super().get_real(vrs)

    def enter_initialization_mode(self):
        self.initializing = True

    # Every setter marks the outputs stale; the next getter brings them up to date, so
    # outputs declared with direct feedthrough follow their inputs at the same time
    # instant (FMI 2.0 co-simulation), and a set-step-get master pays nothing for it.
    def set_real(self, vrs, values):
        super().set_real(vrs, values)
        self._stale = True

    def set_integer(self, vrs, values):
        super().set_integer(vrs, values)
        self._stale = True

    def set_boolean(self, vrs, values):
        super().set_boolean(vrs, values)
        self._stale = True

    def set_string(self, vrs, values):
        super().set_string(vrs, values)
        self._stale = True

    _stale = False

    def _update_outputs(self):
        """Outputs from the current inputs: in initialization mode from a model of the
        parameters set so far (bad parameters wait for fmi2ExitInitializationMode);
        in step mode from the model's state, which only fmi2DoStep advances."""
        self._stale = False
        if self.initializing:
            try:
                self.model = self.make_model(dict(self.parameters))
            except ValueError:
                return
            self.output_values.update(self.evaluate(initializing=True))
            return
        if self.model is None:
            return
        outputs = self.evaluate(initializing=False)
        if self._finite(outputs, "output", None):
            self.output_values.update(outputs)

    def exit_initialization_mode(self):
        self.initializing = False
        try:
            self.model = self.make_model(dict(self.parameters))
        except ValueError as error:
            return self.fail(f"{self.instance_name}: {error}")
        if self._finite(self.input_values, "input", None):
            self.output_values.update(self.evaluate(initializing=True))
            self._finite(self.output_values, "output", None)
        self._stale = False

    def do_step(self, current_time, step_size):
        if self.failure is not None:
            return self.fail(f"{self.instance_name} cannot step: {self.failure}")
        if not self._finite(self.input_values, "input", current_time):
            return False
        try:
            self.advance(current_time, step_size)
        except ValueError as error:
            return self.fail(f"{self.instance_name}: step from t = {current_time:g} s failed: {error}")
        outputs = self.evaluate(initializing=False)
        if not self._finite(outputs, "output", current_time + step_size):
            return False
        self.output_values.update(outputs)
        self._stale = False
        return True

    def _finite(self, values, kind, time):
        """True if every value is finite; else fail naming the first that is not."""
        for name, value in values.items():
            if not math.isfinite(value):
                when = "at initialization" if time is None else f"at t = {time:g} s"
                return self.fail(f"{self.instance_name}: {kind} {name} = {value!r} is not finite {when}")
        return True


def _interface_digest(root):
    text = [root.get("modelName")]
    for node in root.find("ModelVariables"):
        text.append(repr(sorted(node.attrib.items())) + repr(sorted(node[0].attrib.items())))
    return hashlib.sha256("\n".join(text).encode()).hexdigest()
