"""The block slave: one description and one life cycle per block, for either FMI version.

A block slave declares its ``specs`` (the parameter file), its ``inputs`` and
``outputs`` as :class:`Port` lists, a ``description``, and three hooks:
``make_model(values)``, ``evaluate(initializing)`` (outputs from model and
inputs) and ``advance(t, h)``. It imports no exporter: ``uuv-cosim build``
mixes in one of two,

* :class:`fmus.common.fmi2_export.Fmi2Export` over pythonfmu (FMI 2.0), or
* :class:`fmus.common.fmi3_export.Fmi3Export` over pythonfmu3 (FMI 3.0),

as ``class UuvVehicle(VehicleSlave, Fmi2Export)``. The exporter registers the
variables in its FMI version's types, writes what the exporter library leaves
out of the model description (UnitDefinitions, ranges, output dependencies,
a reproducible GUID or instantiation token) and routes its library's getters,
setters and life-cycle calls to the methods here, which

* build the model at exit from initialization mode: a bad parameter is logged
  at error naming parameter and value, and the instance is marked failed;
* refuse a non-finite input or output at a step, naming variable, value and
  time (the step returns discard after the error message), so no NaN is ever
  returned as a value.

Why not raise: pythonfmu 0.7.0 and pythonfmu3 0.3.4 turn a Python exception
into a fatal status, and release the instance's Python objects while keeping
pointers to them, so any later call (even terminate or free) can crash the
host. Instead the call returns, its error message reaches the host's logger,
and the failed instance stays failed: a step returns discard (with the message
again), and the getters return the last valid, finite values, logging the
failure at error, so a host can still terminate and free the instance safely.
"""
import hashlib
import math
import operator
import sys
import uuid
import weakref
from dataclasses import dataclass, field
from typing import Tuple
from xml.etree.ElementTree import Element, SubElement

from .units import unit_element_attributes

GUID_NAMESPACE = uuid.UUID("6f1c2d7e-3a5b-4c8d-9e0f-1a2b3c4d5e6f")
GENERATION_DATE = "1970-01-01T00:00:00Z"  # fixed: the same sources give the same bytes
MOVERS_KEPT = 64  # lists of value references whose get or set function an instance keeps


class Parameters(dict):
    """A block's parameter values, counting the writes to them (``writes``): a tunable
    parameter set between steps is found at the next without comparing every value at
    every step (:meth:`BlockSlave.changed_tunables`)."""
    writes = 0

    def __setitem__(self, name, value):
        self.writes += 1
        super().__setitem__(name, value)

    def update(self, *args, **kwargs):
        self.writes += 1
        super().update(*args, **kwargs)


@dataclass(frozen=True)
class Port:
    """An input or output of a block: name, SI unit, description, start value and,
    for outputs, the inputs it depends on directly (same communication point)."""
    name: str
    unit: str
    description: str
    start: float = 0.0
    depends_on: Tuple[str, ...] = field(default_factory=tuple)


class BlockSlave:
    """Base of the block slaves; an FMU only with an exporter mixed in (see the module docstring).

    The exporter provides ``Status`` (its library's status enum, whose members
    ``warning`` and ``error`` this class logs with), ``log(message, status)`` and
    ``instance_name``, and calls :meth:`before_get` / :meth:`after_set` around its
    library's getters and setters.
    """

    specs = {}
    inputs = ()
    outputs = ()
    description = ""
    author = "uuv-cosim"
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)  # the exporter library's slave
        _one_path_entry(kwargs.get("resources"))
        self.parameters = Parameters((name, spec.default) for name, spec in self.specs.items())
        self.input_values = {port.name: port.start for port in self.inputs}
        self.output_values = {port.name: port.start for port in self.outputs}
        self.model = None
        self.initializing = False
        self.failure = None  # the message of the first fault; the instance is then unusable
        self.start_time = 0.0  # set by the exporter from the host's start time
        self.variable_units = {}  # variable name -> unit, for the model description
        self._real_getters = {}  # Real variable name -> getter, for exact start values
        self._stores = {}  # variable name -> the dict its value is kept in

    # -- hooks for the blocks ------------------------------------------------
    def make_model(self, values):
        raise NotImplementedError

    def evaluate(self, initializing):
        """Return the output dict from ``self.model`` and ``self.input_values``."""
        raise NotImplementedError

    def advance(self, t, h):
        raise NotImplementedError

    # -- what the exporters register -------------------------------------------
    @staticmethod
    def _getter(store, name):
        return lambda: store[name]

    @staticmethod
    def _setter(store, name):
        def set_value(value):
            store[name] = value
        return set_value

    def variable_table(self):
        """Every variable in registration order (the order of the value references), as
        rows (name, kind, causality, variability, description, unit, getter, setter):
        kind one of Real, Integer, Boolean, String; parameters, then inputs, then outputs.
        Also records each variable's unit and getter for the model description."""
        table = []
        for name, spec in self.specs.items():
            table.append((name, spec.type, "parameter", spec.variability, spec.description, spec.unit,
                          self._getter(self.parameters, name), self._setter(self.parameters, name)))
        for port in self.inputs:
            table.append((port.name, "Real", "input", "continuous", port.description, port.unit,
                          self._getter(self.input_values, port.name), self._setter(self.input_values, port.name)))
        for port in self.outputs:
            table.append((port.name, "Real", "output", "continuous", port.description, port.unit,
                          self._getter(self.output_values, port.name), None))
        self._stores.update({name: self.parameters for name in self.specs})
        self._stores.update({port.name: self.input_values for port in self.inputs})
        self._stores.update({port.name: self.output_values for port in self.outputs})
        for name, kind, _, _, _, unit, getter, _ in table:
            self.variable_units[name] = unit
            if kind == "Real":
                self._real_getters[name] = getter
        return table

    def bind_real_access(self, real_type):
        """Index where the value of every scalar variable of ``real_type`` (the exporter
        library's Real or Float64) is kept, by value reference, once all are registered.
        The exchange gets and sets the same references every step, and the libraries' own
        loops call a getter and check a type per variable and call: the exporters' getter and
        setter (:func:`real_getter`, :func:`real_setter`) make, once per list of references,
        one function that moves them all (:meth:`real_reader`, :meth:`real_writer`)."""
        reals = {vr: v for vr, v in self.vars.items() if isinstance(v, real_type)}
        self._real_get = {vr: v.getter for vr, v in reals.items()}
        self._real_set = {vr: v.setter for vr, v in reals.items() if v.setter is not None}
        # where the block keeps a value (the libraries add variables of their own: FMI 3.0's time)
        self._real_at = {vr: (self._stores[v.name], v.name) for vr, v in reals.items() if v.name in self._stores}
        self._readers, self._writers = {}, {}

    @staticmethod
    def _made(functions, key, make):
        """``make(key)``, kept in ``functions`` unless there are many (a host that asks for
        ever other lists is served, only not faster)."""
        function = make(key)
        if function is not None and len(functions) < MOVERS_KEPT:
            functions[key] = function
        return function

    # A read or write of a list of Real values, whole: what the exporters' getter and setter
    # do for the list, and what uuv-cosim's loader (cosim/fmu/loader_fast.h) calls instead of
    # get_real and set_real once it has one for a list (it asks once per list, by these names).
    def real_reader(self, vrs):
        """A function of no arguments that returns the values of ``vrs`` as a list, as the
        getter does (after :meth:`before_get`'s check, stale outputs brought up to date);
        None if one of ``vrs`` is not a Real."""
        if not all(vr in self._real_get for vr in vrs):
            return None
        store, names = self._kept_together(vrs)
        if store is None:
            getters = [self._real_get[vr] for vr in vrs]
            gather = lambda _: [float(getter()) for getter in getters]  # noqa: E731
        elif len(names) == 1:
            gather = lambda store, name=names[0]: (store[name],)  # noqa: E731
        else:
            gather = operator.itemgetter(*names)

        instance = weakref.ref(self)  # kept by the instance: no reference cycle through it

        # the values as kept (floats; a parameter may be an int): the C side reads each with
        # PyFloat_AsDouble, which takes either
        def read():
            slave = instance()
            if slave._stale or slave.failure is not None:
                slave.before_get()
            return list(gather(store))
        return read

    def real_writer(self, vrs):
        """A function of the values of ``vrs`` that sets them, as the setter does (the outputs
        are then stale); None if one of ``vrs`` cannot be set as a Real."""
        if not all(vr in self._real_set for vr in vrs):
            return None
        store, names = self._kept_together(vrs)
        instance = weakref.ref(self)  # as in real_reader
        if store is not None:
            def write(values):
                store.update(zip(names, values))
                instance()._stale = True
            return write
        setters = [self._real_set[vr] for vr in vrs]

        def set_each(values):
            for setter, value in zip(setters, values):
                setter(value)
            instance()._stale = True
        return set_each

    def _kept_together(self, vrs):
        """(the dict the block keeps every value of ``vrs`` in, their names in it) if that is
        one and the same dict; else (None, None)."""
        places = [self._real_at.get(vr) for vr in vrs]
        if not places or None in places or any(store is not places[0][0] for store, _ in places):
            return None, None
        return places[0][0], [name for _, name in places]

    def unit_definitions(self):
        """The UnitDefinitions element of every unit a registered variable uses (the
        same element in FMI 2.0 and 3.0)."""
        definitions = Element("UnitDefinitions")
        for unit in sorted({u for u in self.variable_units.values() if u}):
            unit_node = SubElement(definitions, "Unit", name=unit)
            base = unit_element_attributes(unit)
            if base is not None:
                SubElement(unit_node, "BaseUnit", base)
        return definitions

    def complete_variable(self, name, element):
        """Write on a variable's element what the exporter libraries leave out or round: its
        unit, its exact start value and its declared range."""
        if self.variable_units.get(name):
            element.set("unit", self.variable_units[name])
        if element.get("start") is not None and self.exact_start(name) is not None:
            element.set("start", self.exact_start(name))
        for key, value in self.range_attributes(name).items():
            element.set(key, value)

    def range_attributes(self, name):
        """{"min": ..., "max": ...} of a parameter with a declared range (exact decimal text)."""
        spec = self.specs.get(name)
        if spec is None or spec.type in ("Boolean", "String"):
            return {}
        text = (lambda v: repr(float(v))) if spec.type == "Real" else (lambda v: str(int(v)))
        return {key: text(value) for key, value in (("min", spec.minimum), ("max", spec.maximum))
                if value is not None}

    def exact_start(self, name):
        """A Real variable's start value as ``repr`` writes it, the shortest text that reads
        back as the same double (pythonfmu and pythonfmu3 write 16 digits, which can miss
        it by one unit in the last place); None for other variables."""
        getter = self._real_getters.get(name)
        return None if getter is None else repr(float(getter()))

    # -- FMI life cycle -------------------------------------------------------
    def fail(self, message):
        """Log ``message`` at error and mark the instance failed; returns False."""
        if self.failure is None:
            self.failure = message
        self.log(message, self.Status.error)
        return False

    def before_get(self):
        """Before any getter: a failed instance says so (its values are its last valid
        ones); otherwise stale outputs are brought up to date."""
        if self.failure is not None:
            self.log(f"{self.instance_name} has failed ({self.failure}); these are its last valid values",
                     self.Status.error)
        elif self._stale:
            self._update_outputs()

    # Every setter marks the outputs stale; the next getter brings them up to date, so
    # outputs declared with direct feedthrough follow their inputs at the same time
    # instant, and a set-step-get master pays nothing for it.
    def after_set(self):
        self._stale = True

    _stale = False

    def enter_initialization_mode(self):
        self.initializing = True

    _writes_seen = -1

    def changed_tunables(self, names):
        """{name: value} of the parameters ``names`` (tunable ones) whose value the model does
        not have: set since the model was made or last retuned, to act from this step on;
        looked for only when a parameter was written since the last look."""
        if self.parameters.writes == self._writes_seen:
            return {}
        self._writes_seen = self.parameters.writes
        return {n: self.parameters[n] for n in names if self.parameters[n] != self.model.params[n]}

    def _update_outputs(self):
        """Outputs from the current inputs: in initialization mode from a model of the
        parameters set so far (bad parameters wait for the exit from initialization mode);
        in step mode from the model's state, which only a step advances."""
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
        if math.isfinite(sum(values.values())):  # a NaN or an infinity makes the sum one (fast)
            return True
        for name, value in values.items():
            if not math.isfinite(value):
                when = "at initialization" if time is None else f"at t = {time:g} s"
                return self.fail(f"{self.instance_name}: {kind} {name} = {value!r} is not finite {when}")
        return True  # the sum overflowed: every value is finite


def _one_path_entry(folder):
    """Leave one entry of the FMU's resources folder on sys.path: pythonfmu and pythonfmu3 put
    it first at every instantiation, so a process that instantiates FMUs run after run (a
    scripted loop) would search an ever longer path at each import."""
    while folder and sys.path.count(folder) > 1:
        sys.path.remove(folder)  # the first, just put there: the import it was for is done


# The exporters' getters and setters, made from their library's own (unbound) ones: the
# library calls them by its names (get_real, get_float64, set_int32, ...).
def real_getter(library_get):
    """A getter of the Real values of ``vrs`` by the function :meth:`BlockSlave.real_reader`
    makes for them; by ``library_get(self, vrs)`` (the library's own getter) for a list with
    a reference that is not a Real, so that its error names it."""
    def get(self, vrs):
        key = tuple(vrs)
        reader = self._readers.get(key) or self._made(self._readers, key, self.real_reader)
        if reader is not None:
            return reader()
        if self._stale or self.failure is not None:
            self.before_get()
        return library_get(self, vrs)
    return get


def real_setter(library_set):
    """A setter of Real values, as :func:`real_getter` gets them (:meth:`BlockSlave.real_writer`)."""
    def set_values(self, vrs, values):
        key = tuple(vrs)
        writer = self._writers.get(key) or self._made(self._writers, key, self.real_writer)
        if writer is not None:
            return writer(values)
        library_set(self, vrs, values)
        self._stale = True
    return set_values


def stale_marking_setter(library_set):
    """The library's setter, then :meth:`BlockSlave.after_set`."""
    def set_values(self, vrs, values):
        library_set(self, vrs, values)
        self.after_set()
    return set_values


def interface_token(root):
    """A GUID (FMI 2.0 guid, FMI 3.0 instantiationToken) that changes exactly when the
    interface does: the model name and every variable's attributes, its own and its
    children's (reproducible builds)."""
    text = [root.get("modelName")]
    for node in root.find("ModelVariables"):
        text.append("".join(repr(sorted(element.attrib.items())) for element in node.iter()))
    digest = hashlib.sha256("\n".join(text).encode()).hexdigest()
    return "{%s}" % uuid.uuid5(GUID_NAMESPACE, digest)
