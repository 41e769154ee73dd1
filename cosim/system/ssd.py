"""SSP 1.0: read and check the system structure, write parameter sets, package the .ssp.

The SSD (``ssp/SystemStructure.ssd``) is the only description of the
topology; nothing here or in the master repeats a connection. Every check
returns all problems, each naming the file, the element and the name at
fault, and :func:`load_system` raises :class:`SystemDescriptionError` listing them.
"""
import functools
import shutil
import tempfile
import weakref
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional

import fmpy.ssp.ssd as fmpy_ssd
from lxml import etree

import ssp as ssp_data

from ..errors import SystemDescriptionError
from .interface import connector_mismatches, read_description

SSD_TEMPLATE = Path(ssp_data.__file__).resolve().parent / "SystemStructure.ssd"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
SCHEMA_DIR = Path(fmpy_ssd.__file__).parent / "schema"
SSP_NAME = "gen2_uuv.ssp"



@dataclass
class Connector:
    name: str
    kind: str
    type: str
    unit: Optional[str]


@dataclass
class Component:
    name: str
    source: str
    connectors: Dict[str, Connector]
    binding_sources: List[str]
    fmu_path: Optional[Path] = None
    model_description: object = None

    @functools.cached_property
    def variables(self):
        """{name: fmpy ModelVariable} of the component's FMU (once its model description is read)."""
        return {v.name: v for v in self.model_description.modelVariables}


@dataclass(frozen=True)
class Connection:
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str

    def __str__(self):
        return f"{self.start_element}.{self.start_connector} -> {self.end_element}.{self.end_connector}"


@dataclass
class System:
    """The parsed SSD: components in file order, connections in file order."""
    name: str
    path: Path
    components: Dict[str, Component]
    connections: List[Connection]
    step_size: Optional[float] = None
    stop_time: Optional[float] = None
    root: Path = field(default=None)  # folder the sources are relative to
    archive: Optional[Path] = None    # the .ssp it was extracted from, if any


def _validate_schema(tree, path, schema):
    xsd = etree.XMLSchema(file=str(SCHEMA_DIR / schema))
    if xsd.validate(tree):
        return []
    return [f"{path}: line {e.line}: schema: {e.message}" for e in xsd.error_log]


def _parse_valid(path, schema, what):
    """The XML tree of ``path``, refused with SystemDescriptionError unless readable and schema-valid."""
    try:
        tree = etree.parse(str(path))
    except (OSError, etree.XMLSyntaxError) as error:
        raise SystemDescriptionError([f"{path}: not a readable {what}: {error}"]) from None
    problems = _validate_schema(tree, path, schema)
    if problems:
        raise SystemDescriptionError(problems)
    return tree


def parse_ssd(path):
    """Parse (and schema-validate) an SSD file into a :class:`System` (FMUs not opened)."""
    path = Path(path)
    root = _parse_valid(path, "SystemStructureDescription.xsd", "XML file").getroot()
    system_node = root.find("ssd:System", NS)
    components = {}
    for node in system_node.findall("ssd:Elements/ssd:Component", NS):
        connectors = {}
        for c in node.findall("ssd:Connectors/ssd:Connector", NS):
            typed = c[0] if len(c) else None
            type_name = etree.QName(typed).localname if typed is not None else "Real"
            connectors[c.get("name")] = Connector(c.get("name"), c.get("kind"), type_name,
                                                  typed.get("unit") if typed is not None else None)
        bindings = [b.get("source") for b in node.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS)
                    if b.get("source")]
        components[node.get("name")] = Component(node.get("name"), node.get("source"), connectors, bindings)
    connections = [Connection(c.get("startElement"), c.get("startConnector"),
                              c.get("endElement"), c.get("endConnector"))
                   for c in system_node.findall("ssd:Connections/ssd:Connection", NS)]
    experiment = root.find("ssd:DefaultExperiment", NS)
    stop_time = float(experiment.get("stopTime")) if experiment is not None and experiment.get("stopTime") else None
    step = root.find(".//{http://opensimulationplatform.com/SSP/OSPAnnotations}FixedStepAlgorithm")
    step_size = float(step.get("baseStepSize")) if step is not None else None
    return System(system_node.get("name"), path, components, connections, step_size, stop_time, path.parent)


def check_system(system):
    """Open every component's FMU and check connectors and connections; list of problems."""
    problems = []
    where = describe_source(system, system.path)
    for component in system.components.values():
        fmu = (system.root / component.source).resolve()
        if not fmu.is_file():
            problems.append(f"{where}: component {component.name}: FMU {component.source} not found ({fmu})")
            continue
        component.fmu_path = fmu
        try:
            md = read_description(fmu)
        except Exception as error:  # fmpy raises bare exceptions for broken archives
            problems.append(f"{where}: component {component.name}: cannot read {component.source}: {error}")
            continue
        component.model_description = md
        problems += [f"{where}: component {component.name}: connector {name}: {what}"
                     for name, what in connector_mismatches(component.connectors, md)]
    for connection in system.connections:
        ends = []
        for element, name, want in ((connection.start_element, connection.start_connector, "output"),
                                    (connection.end_element, connection.end_connector, "input")):
            component = system.components.get(element)
            if component is None:
                problems.append(f"{where}: connection {connection}: no component named {element}")
                ends.append(None)
                continue
            connector = component.connectors.get(name)
            if connector is None:
                problems.append(f"{where}: connection {connection}: component {element} has no connector {name}")
                ends.append(None)
                continue
            if connector.kind != want:
                problems.append(f"{where}: connection {connection}: {element}.{name} is {connector.kind}, "
                                f"expected {want}")
            ends.append(connector)
        start, end = ends
        if start is not None and end is not None:
            if start.type != end.type:
                problems.append(f"{where}: connection {connection}: type mismatch {start.type} -> {end.type}")
            if (start.unit or None) != (end.unit or None):
                problems.append(f"{where}: connection {connection}: unit mismatch {start.unit} -> {end.unit}")
    targets = {}
    for connection in system.connections:
        key = (connection.end_element, connection.end_connector)
        if key in targets:
            problems.append(f"{where}: connection {connection}: input already driven by {targets[key]}")
        targets[key] = connection
    return problems


def load_system(path, extract_dir=None):
    """Read an SSD, or a .ssp archive, and check it completely.

    A .ssp is extracted into ``extract_dir`` (created; None: a temporary folder
    removed when the System is garbage-collected), never next to the archive:
    nothing of the user's is touched. Raises SystemDescriptionError with every problem
    found; returns the :class:`System`.
    """
    path = Path(path)
    if not path.exists():
        raise SystemDescriptionError([f"{path}: no such file"])
    if path.is_dir():
        raise SystemDescriptionError([f"{path}: is a folder; give a .ssp archive or an .ssd file"])
    folder = None
    if path.suffix.lower() == ".ssp" or zipfile.is_zipfile(path):
        if not zipfile.is_zipfile(path):
            raise SystemDescriptionError([f"{path}: not a .ssp archive (not a zip file)"])
        if extract_dir is None:
            folder = Path(tempfile.mkdtemp(prefix="uuv_cosim_ssp_"))
        else:
            folder = Path(extract_dir)
            folder.mkdir(parents=True, exist_ok=True)
        try:
            with zipfile.ZipFile(path) as archive:
                names = archive.namelist()
                unsafe = [n for n in names if n.startswith("/") or ".." in Path(n).parts]
                if unsafe:
                    raise SystemDescriptionError([f"{path}: entry {unsafe[0]!r} points outside the archive"])
                if "SystemStructure.ssd" not in names:
                    raise SystemDescriptionError([f"{path}: no SystemStructure.ssd in the archive (entries: "
                                        + ", ".join(names[:8]) + ("..." if len(names) > 8 else "") + ")"])
                archive.extractall(folder)
        except (OSError, zipfile.BadZipFile, RuntimeError) as error:
            raise SystemDescriptionError([f"{path}: not a readable .ssp archive: {error}"]) from None
        ssd = folder / "SystemStructure.ssd"
    else:
        ssd = path
    try:
        system = parse_ssd(ssd)
    except SystemDescriptionError as error:  # name the archive, not the temporary folder
        if folder is None:
            raise
        raise SystemDescriptionError([p.replace(f"{folder}/", f"{path}:") for p in error.problems]) from None
    system.archive = path if folder is not None else None
    problems = check_system(system)
    if problems:
        raise SystemDescriptionError(problems)
    if folder is not None and extract_dir is None:
        weakref.finalize(system, shutil.rmtree, str(folder), True)
    return system


def describe_source(system, file):
    """How to name a file of the system in a message: inside the archive when extracted."""
    file = Path(file)
    if getattr(system, "archive", None) is not None:
        try:
            return f"{system.archive}:{file.relative_to(system.root).as_posix()}"
        except ValueError:
            pass
    return str(file)


# -- parameter sets ---------------------------------------------------------
def _format(value, kind):
    if kind == "Boolean":
        return "true" if value else "false"
    if kind == "Integer":
        return str(int(value))
    if kind == "String":
        return str(value)
    return repr(float(value))


def write_ssv(path, name, values, specs):
    """Write one component's parameter set; names relative to the component."""
    root = etree.Element(f"{{{NS['ssv']}}}ParameterSet", nsmap={"ssv": NS["ssv"], "ssc": NS["ssc"]},
                         version="1.0", name=name)
    parameters = etree.SubElement(root, f"{{{NS['ssv']}}}Parameters")
    for parameter, value in values.items():
        spec = specs[parameter]
        node = etree.SubElement(parameters, f"{{{NS['ssv']}}}Parameter", name=parameter)
        typed = etree.SubElement(node, f"{{{NS['ssv']}}}{spec.type}", value=_format(value, spec.type))
        if spec.type == "Real" and spec.unit:
            typed.set("unit", spec.unit)
    etree.ElementTree(root).write(str(path), xml_declaration=True, encoding="UTF-8", pretty_print=True)


def read_ssv(path, units=None):
    """{name: value} of a parameter set file (values typed: float, int, bool or str);
    ``units``, a dict, receives {name: unit} of the Real values that declare one."""
    tree = _parse_valid(Path(path), "SystemStructureParameterValues.xsd", "parameter set")
    values = {}
    for node in tree.getroot().findall("ssv:Parameters/ssv:Parameter", NS):
        typed = node[0]
        kind = etree.QName(typed).localname
        text = typed.get("value")
        values[node.get("name")] = {"Real": float, "Integer": int, "String": str,
                                    "Boolean": lambda s: s in ("true", "1")}[kind](text)
        if units is not None and kind == "Real" and typed.get("unit"):
            units[node.get("name")] = typed.get("unit")
    return values


def bound_parameter_file(system, component_name, parameter_set):
    """Path of a component's parameter set file inside an extracted .ssp.

    The SSD binds the default set (``resources/gen2_<component>.ssv``); the
    other sets sit beside it as ``resources/<set>_<component>.ssv``.
    """
    component = system.components[component_name]
    if not component.binding_sources:
        return None
    bound = Path(component.binding_sources[0])
    candidate = system.root / bound.parent / f"{parameter_set}_{component_name}.ssv"
    if not candidate.is_file():
        raise SystemDescriptionError([f"{system.path}: component {component_name}: no parameter set "
                            f"{parameter_set!r} ({candidate.name} is missing)"])
    return candidate
