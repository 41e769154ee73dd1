"""The whole vehicle as one FMU (``Gen2Uuv.fmu``), for tools that import single FMUs but not SSP.

The container is fmu-manipulation-toolbox's (Renault, BSD-2): its runtime library, shipped in
the wheel for Linux x86-64 (and Windows, macOS), loads the embedded FMUs and exchanges their
values. What goes in is read from a built ``.ssp`` only: its components' FMUs, the SSD's
connections (the one place the topology is written), and the parameter set's ``.ssv`` values
as the start values of the exposed parameters.

Interface, each variable named ``component.variable`` as in our scenarios:
every parameter of every block, every input no connection drives (the set points, the external
forces and moments), every output (states, measurements, fin commands). The container's
runtime does not copy units or ranges into its model description, so they are added
afterwards from the embedded FMUs' own declarations.

Stepping: the toolbox's sequential mode, the blocks stepped one after the other in the order
given (our master's Gauss-Seidel order, :func:`cosim.master.ordering.gauss_seidel_order`, which
the caller derives), each with the outputs just computed by the blocks before it.
"""
import logging
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Optional

from ..errors import SystemDescriptionError
from ..files import files_in_place
from .ssd import load_system
from .ssv import bound_parameter_file, read_ssv

SYSTEM_FMU_NAME = "Gen2Uuv.fmu"
CONFIGURATION = "resources/container.txt"  # the toolbox runtime's configuration inside the container
EMBEDDED_SUFFIX = "_block.fmu"
# the attributes of a variable's type element the container leaves out and we copy back
TYPE_ATTRIBUTES = ("unit", "min", "max", "nominal")
MISSING_TOOLBOX = ("uuv-cosim build --system-fmu needs fmu-manipulation-toolbox: "
                   "pip install fmu-manipulation-toolbox==2.0")


def container_fmi_version(block_versions):
    """The container's FMI version for {block: version}: 3.0 when every block is, else 2.0."""
    return 3 if set(block_versions.values()) == {3} else 2


def _toolbox():
    """The toolbox's classes, imported only when a container is built: an install without it
    (the package installed with --no-deps) still runs everything else, and says what to install."""
    try:
        from fmu_manipulation_toolbox.assembly import AssemblyNode
        from fmu_manipulation_toolbox.container import FMUContainerError
    except ImportError:
        raise SystemDescriptionError([MISSING_TOOLBOX]) from None
    return AssemblyNode, FMUContainerError


def build_system_fmu(ssp_path, out_dir, order, parameter_set="gen2", fmi_version=2):
    """Write ``out_dir/Gen2Uuv.fmu``, the closed loop of the .ssp at ``ssp_path`` in one FMU
    stepping its components in ``order`` (every component once), its parameters starting at
    ``parameter_set``'s values, FMI ``fmi_version`` (2 or 3); returns its path."""
    out_dir = Path(out_dir)
    with tempfile.TemporaryDirectory(prefix="uuv_cosim_container_") as tmp:
        staging = Path(tmp)
        system = load_system(ssp_path, staging / "ssp")
        if sorted(order) != sorted(system.components):
            raise SystemDescriptionError([f"{ssp_path}: stepping order {', '.join(order)} is not one of each "
                                          f"component ({', '.join(system.components)})"])
        node = _assembly(system, staging, order, parameter_set)
        _make(node, staging, fmi_version)
        built = staging / SYSTEM_FMU_NAME
        _add_units_and_ranges(built, system, fmi_version)
        target = out_dir / SYSTEM_FMU_NAME
        with files_in_place({"fmu": target}) as (hidden, _):
            shutil.copyfile(built, hidden["fmu"])
    return target


def _assembly(system, staging, order, parameter_set):
    """The toolbox's description of the container: blocks, links, exposed ports, start values."""
    AssemblyNode, _ = _toolbox()
    step = system.step_size
    node = AssemblyNode(SYSTEM_FMU_NAME, step_size=step, sequential=True, auto_link=False,
                        auto_input=False, auto_output=False, auto_parameter=False)
    for name in order:
        shutil.copyfile(system.components[name].fmu_path, staging / _embedded(name))
        node.add_fmu(_embedded(name))
    driven = set()
    for c in system.connections:
        node.add_link(_embedded(c.start_element), c.start_connector, _embedded(c.end_element), c.end_connector)
        driven.add((c.end_element, c.end_connector))
    for name, component in system.components.items():  # exposed in the SSD's order, as a run records them
        for variable in component.variables.values():
            exposed = f"{name}.{variable.name}"
            if variable.causality == "parameter" or (variable.causality == "input"
                                                     and (name, variable.name) not in driven):
                node.add_input(exposed, _embedded(name), variable.name)
            elif variable.causality == "output":
                node.add_output(_embedded(name), variable.name, exposed)
        for variable, value in _parameter_values(system, name, parameter_set).items():
            node.add_start_value(_embedded(name), variable, _start_text(value))
    return node


def _embedded(component):
    """The file name of a block inside the container: the toolbox names its internal link
    variables after it (``vehicle_block.u``), apart from the exposed ``vehicle.u``."""
    return f"{component}{EMBEDDED_SUFFIX}"


@dataclass
class ContainerLayout:
    """What a container's runtime configuration says of its stepping: sequential (each block
    with the outputs just computed before it: Gauss-Seidel) or not (every block with the
    previous step's outputs: Jacobi), the internal step (s), and its blocks in stepping
    order, {component: model identifier}."""
    sequential: bool
    step_size: float
    blocks: Dict[str, str]

    @property
    def algorithm(self):
        """The stepping as our master names it (cosim.scenario.definition.ALGORITHMS)."""
        return "gauss-seidel" if self.sequential else "jacobi"


def read_layout(fmu) -> Optional[ContainerLayout]:
    """The layout of an fmu-manipulation-toolbox container (the configuration's version 7
    layout: flags ``<MT> <Profiling> <Sequential>``, the step, the number of blocks, then
    each block's file, identifier and GUID lines), or None for an FMU that is no container."""
    with zipfile.ZipFile(fmu) as archive:
        if CONFIGURATION not in archive.namelist():
            return None
        text = archive.read(CONFIGURATION).decode("utf-8", errors="replace")
    lines = [line.strip() for line in text.splitlines() if line.strip() and not line.startswith("#")]
    try:
        sequential = lines[0].split()[2] == "1"
        step_size = float(lines[1])
        count = int(lines[2].split()[0])
        entries = [(lines[3 + 3 * i].split()[0], lines[4 + 3 * i]) for i in range(count)]
    except (IndexError, ValueError):
        raise SystemDescriptionError([f"{fmu}: {CONFIGURATION} is not a configuration this version of "
                                      "fmu-manipulation-toolbox writes"]) from None
    blocks = {name.removesuffix(EMBEDDED_SUFFIX).removesuffix(".fmu"): identifier for name, identifier in entries}
    return ContainerLayout(sequential, step_size, blocks)


def _parameter_values(system, name, parameter_set):
    path = bound_parameter_file(system, name, parameter_set)
    return {} if path is None else read_ssv(path)


def _start_text(value):
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, str):  # the text itself (repr would quote it: the block would read the quotes)
        return value
    return repr(value)


def _make(node, staging, fmi_version):
    _, FMUContainerError = _toolbox()
    logging.getLogger("fmu_manipulation_toolbox").setLevel(logging.ERROR)  # its progress log is not ours
    try:
        node.make_fmu(staging, fmi_version=fmi_version)
    except FMUContainerError as error:
        raise SystemDescriptionError([f"{SYSTEM_FMU_NAME}: fmu-manipulation-toolbox refused the system: "
                                      f"{error}"]) from None


def _add_units_and_ranges(fmu, system, fmi_version):
    """Copy each exposed variable's unit, range and nominal from the block that declares it,
    and the unit definitions they need, into the container's model description."""
    from lxml import etree
    with zipfile.ZipFile(fmu) as archive:
        entries = {info.filename: archive.read(info) for info in archive.infolist()}
    root = etree.fromstring(entries["modelDescription.xml"])
    units = set()
    for variable in root.find("ModelVariables"):
        component, _, name = variable.get("name", "").partition(".")
        declared = system.components.get(component)
        if declared is None or name not in declared.variables:
            continue
        source = declared.variables[name]
        typed = variable[0] if fmi_version == 2 else variable
        for attribute in TYPE_ATTRIBUTES:
            value = getattr(source, attribute, None)
            if value is not None:
                typed.set(attribute, str(value))
        if source.unit:
            units.add(source.unit)
        if source.description and not variable.get("description"):
            variable.set("description", source.description)
    _declare_units(root, sorted(units), fmi_version)
    entries["modelDescription.xml"] = etree.tostring(root, xml_declaration=True, encoding="UTF-8",
                                                     pretty_print=True)
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in entries.items():
            archive.writestr(name, data)


def _declare_units(root, units, fmi_version):
    from lxml import etree
    if not units or root.find("UnitDefinitions") is not None:
        return
    definitions = etree.Element("UnitDefinitions")
    for unit in units:
        etree.SubElement(definitions, "Unit", name=unit)
    # FMI: UnitDefinitions comes before TypeDefinitions, LogCategories, DefaultExperiment, ModelVariables
    first = next(child for child in root if child.tag in ("TypeDefinitions", "LogCategories",
                                                           "DefaultExperiment", "ModelVariables"))
    first.addprevious(definitions)
