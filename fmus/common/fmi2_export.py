"""The FMI 2.0 exporter of a block slave, over pythonfmu 0.7.0.

Mixed in by ``uuv-cosim build`` (``class UuvVehicle(VehicleSlave, Fmi2Export)``):
registers the block's variables as pythonfmu variables, completes the model
description pythonfmu writes (UnitDefinitions, ranges, output dependencies and
InitialUnknowns, a DefaultExperiment from :mod:`fmus.common.experiment`, a GUID
derived from the interface, a fixed date) and routes
pythonfmu's calls to :class:`fmus.common.slave.BlockSlave`.
"""
import threading
from xml.etree.ElementTree import SubElement

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from . import experiment
from .slave import GENERATION_DATE, BlockSlave, interface_token, real_getter, real_setter, stale_marking_setter

VARIABLE_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}

# uuv-cosim's loader (cosim/fmu/loader_fast.h) calls an instance's get_real, set_real and
# do_step itself, without pythonfmu's C++ around each call: it takes the instance pythonfmu
# has just made (at fmi2Instantiate, and anew at fmi2Reset) on the same thread from here.
_made_on_thread = {}  # thread id -> the instance made last on it, until taken


def take_made_instance():
    """The instance made last on this thread, forgotten here; None if there is none."""
    return _made_on_thread.pop(threading.get_ident(), None)


class Fmi2Export(BlockSlave, Fmi2Slave):
    """A block slave as a pythonfmu FMI 2.0 co-simulation slave."""

    Status = Fmi2Status

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name, kind, causality, variability, description, _, getter, setter in self.variable_table():
            arguments = dict(causality=getattr(Fmi2Causality, causality),
                             variability=getattr(Fmi2Variability, variability),
                             description=description, getter=getter)
            if setter is not None:
                arguments["setter"] = setter
            if causality == "output":
                arguments["initial"] = Fmi2Initial.calculated
            self.register_variable(VARIABLE_TYPES[kind](name, **arguments))
        self.bind_real_access(Real)
        self.default_experiment = DefaultExperiment(start_time=experiment.START_TIME, stop_time=experiment.STOP_TIME,
                                                    step_size=experiment.STEP_SIZE)
        _made_on_thread[threading.get_ident()] = self

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        root.set("generationDateAndTime", GENERATION_DATE)
        root.insert(list(root).index(root.find("CoSimulation")) + 1, self.unit_definitions())

        index = {}
        for position, node in enumerate(root.find("ModelVariables"), start=1):
            name = node.get("name")
            index[name] = position
            self.complete_variable(name, node[0])  # FMI 2.0: the attributes sit on the typed child

        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        outputs_node = SubElement(structure, "Outputs")
        initial_node = SubElement(structure, "InitialUnknowns")
        for port in self.outputs:
            dependencies = " ".join(str(index[name]) for name in port.depends_on)
            for parent in (outputs_node, initial_node):
                SubElement(parent, "Unknown", index=str(index[port.name]), dependencies=dependencies)

        root.set("guid", interface_token(root))
        return root

    # -- pythonfmu's calls ----------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.start_time = start_time

    get_real = real_getter(Fmi2Slave.get_real)
    set_real = real_setter(Fmi2Slave.set_real)
    set_integer = stale_marking_setter(Fmi2Slave.set_integer)
    set_boolean = stale_marking_setter(Fmi2Slave.set_boolean)
    set_string = stale_marking_setter(Fmi2Slave.set_string)
