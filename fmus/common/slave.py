"""The thin pythonfmu layer shared by every block's slave.

A block slave declares its ``specs`` (the parameter file), its ``inputs`` and
``outputs`` as :class:`Port` lists, and three hooks: ``make_model(values)``,
``evaluate(initializing)`` (outputs from model and inputs) and
``advance(t, h)``. This base then

* registers every variable with description, unit and (for parameters) range,
  and writes UnitDefinitions, output dependencies and InitialUnknowns into the
  model description (pythonfmu writes none of these);
* builds the model at fmi2ExitInitializationMode: a bad parameter is logged at
  fmi2Error naming parameter and value, and the call fails;
* refuses a non-finite input or output at a step, naming variable, value and
  time, so no NaN is ever returned as a value.

pythonfmu turns a Python exception into fmi2Fatal (the instance is gone); the
message logged just before it is at fmi2Error and names the fault.
"""
import hashlib
import math
import uuid
from dataclasses import dataclass, field
from typing import Tuple
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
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


class BlockError(RuntimeError):
    """A fault the FMU reports to its host (bad parameter, non-finite value)."""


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
        kind = {"Real": Real, "Integer": Integer, "Boolean": Boolean}[spec.type]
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
            if spec is not None and spec.type != "Boolean":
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
        """Log ``message`` at fmi2Error and abort the current FMI call."""
        self.log(message, Fmi2Status.error)
        raise BlockError(message)

    def _build(self):
        try:
            return self.make_model(dict(self.parameters))
        except ValueError as error:
            self.fail(f"{self.instance_name}: {error}")

    def enter_initialization_mode(self):
        self.initializing = True

    def set_real(self, vrs, values):
        super().set_real(vrs, values)
        if self.initializing:
            self._refresh_initial_outputs()

    def set_integer(self, vrs, values):
        super().set_integer(vrs, values)
        if self.initializing:
            self._refresh_initial_outputs()

    def set_boolean(self, vrs, values):
        super().set_boolean(vrs, values)
        if self.initializing:
            self._refresh_initial_outputs()

    def _refresh_initial_outputs(self):
        """In initialization mode keep the outputs consistent with what was set,
        so a master can propagate initial values; bad parameters wait for exit."""
        try:
            self.model = self.make_model(dict(self.parameters))
        except ValueError:
            return
        self.output_values.update(self.evaluate(initializing=True))

    def exit_initialization_mode(self):
        self.model = self._build()
        self._check_finite(self.input_values, "input", None)
        self.output_values.update(self.evaluate(initializing=True))
        self._check_finite(self.output_values, "output", None)
        self.initializing = False

    def do_step(self, current_time, step_size):
        self._check_finite(self.input_values, "input", current_time)
        try:
            self.advance(current_time, step_size)
        except ValueError as error:
            self.fail(f"{self.instance_name}: step from t = {current_time:g} s failed: {error}")
        self.output_values.update(self.evaluate(initializing=False))
        self._check_finite(self.output_values, "output", current_time + step_size)
        return True

    def _check_finite(self, values, kind, time):
        for name, value in values.items():
            if not math.isfinite(value):
                when = "at initialization" if time is None else f"at t = {time:g} s"
                self.fail(f"{self.instance_name}: {kind} {name} = {value!r} is not finite {when}")


def _interface_digest(root):
    text = [root.get("modelName")]
    for node in root.find("ModelVariables"):
        text.append(repr(sorted(node.attrib.items())) + repr(sorted(node[0].attrib.items())))
    return hashlib.sha256("\n".join(text).encode()).hexdigest()
