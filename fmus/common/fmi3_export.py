"""The FMI 3.0 exporter of a block slave, over pythonfmu3 0.3.4.

Mixed in by ``uuv-cosim build --fmi 3`` (``class UuvVehicle(VehicleSlave,
Fmi3Export, Fmi3Slave)``): the same variables as the FMI 2.0 exporter, in the
same order and with the same value references, as FMI 3.0 types (Real ->
Float64, Integer -> Int32), plus the independent variable ``time`` that FMI 3.0
requires (FMI 2.0 leaves it implicit). The model description pythonfmu3 writes
is completed as for FMI 2.0 (UnitDefinitions, ranges, exact start values,
output dependencies, the DefaultExperiment, an instantiation token derived from the interface, a
fixed date) and corrected where pythonfmu3 0.3.4 gets it wrong: it writes
``canHandleVariableCommunicationStepSize`` from another option's value
(false), and drops the model's description, author and license.

pythonfmu3 0.3.4 does not pass the start time of fmi3EnterInitializationMode
to Python. The uuv-cosim loader (the FMU's Linux binary, put in by the
build) hands it over through fmi3SetTime, which pythonfmu3 forwards to
:meth:`Fmi3Export.set_time`; without the loader the start time is taken as 0,
and the first step warns if it starts elsewhere.
"""
from xml.etree.ElementTree import SubElement

from pythonfmu3 import (
    Boolean,
    DefaultExperiment,
    Float64,
    Fmi3Causality,
    Fmi3Initial,
    Fmi3Slave,
    Fmi3Status,
    Fmi3Variability,
    Int32,
    String,
)

from . import experiment
from .slave import GENERATION_DATE, BlockSlave, interface_token, real_getter, real_setter, stale_marking_setter

VARIABLE_TYPES = {"Real": Float64, "Integer": Int32, "Boolean": Boolean, "String": String}
TIME = "time"  # the independent variable's name, as FMI 2.0 implies it


class Fmi3Export(BlockSlave, Fmi3Slave):
    """A block slave as a pythonfmu3 FMI 3.0 co-simulation slave."""

    Status = Fmi3Status

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.current_time = self.start_time  # the independent variable: the last communication point
        self._start_time_checked = False
        for name, kind, causality, variability, description, _, getter, setter in self.variable_table():
            arguments = dict(causality=getattr(Fmi3Causality, causality),
                             variability=getattr(Fmi3Variability, variability),
                             description=description, getter=getter)
            if setter is not None:
                arguments["setter"] = setter
            if causality == "output":
                arguments["initial"] = Fmi3Initial.calculated
            self.register_variable(VARIABLE_TYPES[kind](name, **arguments))
        # last, so that every other variable has its FMI 2.0 value reference
        self.register_variable(Float64(TIME, causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous,
                                       description="simulation time", getter=lambda: self.current_time))
        self.variable_units[TIME] = "s"
        self.bind_real_access(Float64)  # every variable here is a scalar
        self.default_experiment = DefaultExperiment(start_time=experiment.START_TIME, stop_time=experiment.STOP_TIME,
                                                    step_size=experiment.STEP_SIZE)

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        root.set("generationDateAndTime", GENERATION_DATE)
        for attribute in ("description", "author", "license"):
            value = getattr(type(self), attribute, None)
            if value:
                root.set(attribute, value)
        cosimulation = root.find("CoSimulation")
        # every block takes any step: the vehicle substeps at most h_max, the sampled
        # blocks sample on their own grid, the flapping fins average over the step
        cosimulation.set("canHandleVariableCommunicationStepSize", "true")
        root.insert(list(root).index(cosimulation) + 1, self.unit_definitions())

        value_reference = {}
        for node in root.find("ModelVariables"):
            name = node.get("name")
            value_reference[name] = node.get("valueReference")
            self.complete_variable(name, node)

        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        # FMI 3.0 orders the ModelStructure: every Output, then every InitialUnknown
        for element in ("Output", "InitialUnknown"):
            for port in self.outputs:
                SubElement(structure, element, valueReference=value_reference[port.name],
                           dependencies=" ".join(value_reference[name] for name in port.depends_on))

        root.set("instantiationToken", interface_token(root))
        return root

    # -- pythonfmu3's calls ---------------------------------------------------
    def set_time(self, time):
        """The start time, from the uuv-cosim loader's fmi3EnterInitializationMode (see the
        module docstring); a co-simulation host never calls fmi3SetTime itself."""
        self.start_time = self.current_time = time

    def do_step(self, current_time, step_size):
        if not self._start_time_checked:
            self._start_time_checked = True
            if current_time != self.start_time:
                self.log(f"{self.instance_name}: the first step starts at t = {current_time:g} s, but the "
                         f"outputs at initialization were computed for t = {self.start_time:g} s (pythonfmu3 "
                         "passes no start time to Python; the uuv-cosim loader does, on Linux)",
                         Fmi3Status.warning)
        done = super().do_step(current_time, step_size)
        if done:
            self.current_time = current_time + step_size
        return done

    get_float64 = real_getter(Fmi3Slave.get_float64)
    set_float64 = real_setter(Fmi3Slave.set_float64)
    set_int32 = stale_marking_setter(Fmi3Slave.set_int32)
    set_boolean = stale_marking_setter(Fmi3Slave.set_boolean)
    set_string = stale_marking_setter(Fmi3Slave.set_string)
