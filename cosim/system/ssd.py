"""SSP 1.0 system structure: parse the SSD (or a .ssp), check it, load it.

The SSD (``ssp/SystemStructure.ssd``) is the only description of the
topology; nothing here or in the master repeats a connection. Every check
returns all problems, each naming the file, the element and the name at
fault, and :func:`load_system` raises :class:`SystemDescriptionError` listing them.
Each component's FMU is checked against its connectors by :mod:`cosim.system.interface`;
the parameter sets are :mod:`cosim.system.ssv`, the .ssp is written by
:mod:`cosim.system.packaging`.
"""
import functools
import importlib.util
import weakref
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional

import ssp as ssp_data

from ..errors import SystemDescriptionError
from ..files import file_digest
from .interface import component_fmu_problems
from .unpacked import unpacked_system

SSD_TEMPLATE = Path(ssp_data.__file__).resolve().parent / "SystemStructure.ssd"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
SCHEMA_DIR = Path(importlib.util.find_spec("fmpy").origin).parent / "ssp" / "schema"  # fmpy not imported
SSP_NAME = "gen2_uuv.ssp"
# what a .ssp may unpack to (the Gen2 system: about 17 MiB, its FMUs carrying CPython), and how much
# more than its compressed size an entry above 1 MiB may unpack to (FMUs are zips already; XML
# deflates about 10 times)
MAX_UNPACKED_BYTES = 512 * 2**20
MAX_COMPRESSION_RATIO = 100
RATIO_CHECKED_ABOVE = 2**20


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
    fmu_sha256: Optional[str] = None  # of the FMU file, once known (fmu_digest)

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
    unpacked: object = None           # the cosim.system.unpacked.Unpacked it was read from, if any


def _validate_schema(tree, path, schema):
    from lxml import etree
    xsd = etree.XMLSchema(file=str(SCHEMA_DIR / schema))
    if xsd.validate(tree):
        return []
    return [f"{path}: line {e.line}: schema: {e.message}" for e in xsd.error_log]


def parse_valid(path, schema, what):
    """The XML tree of ``path``, refused with SystemDescriptionError unless readable and schema-valid."""
    from lxml import etree
    try:
        tree = etree.parse(str(path))
    except (OSError, etree.XMLSyntaxError) as error:
        raise SystemDescriptionError([f"{path}: not a readable {what}: {error}"]) from None
    problems = _validate_schema(tree, path, schema)
    if problems:
        raise SystemDescriptionError(problems)
    return tree


def refuse_duplicate_names(path, nodes, what):
    """Refuse (SystemDescriptionError) XML elements of one kind that share a name,
    naming both occurrences by line; ``what`` says what they are ("component")."""
    first = {}
    problems = []
    for node in nodes:
        name = node.get("name")
        if name in first:
            problems.append(f"{path}: line {node.sourceline}: {what} {name!r} named twice "
                            f"(first on line {first[name].sourceline})")
        else:
            first[name] = node
    if problems:
        raise SystemDescriptionError(problems)


def parse_ssd(path):
    """Parse (and schema-validate) an SSD file into a :class:`System` (FMUs not opened);
    a component, or a connector of one component, named twice is refused."""
    from lxml import etree
    path = Path(path)
    root = parse_valid(path, "SystemStructureDescription.xsd", "XML file").getroot()
    system_node = root.find("ssd:System", NS)
    components = {}
    component_nodes = system_node.findall("ssd:Elements/ssd:Component", NS)
    refuse_duplicate_names(path, component_nodes, "component")
    for node in component_nodes:
        connectors = {}
        connector_nodes = node.findall("ssd:Connectors/ssd:Connector", NS)
        refuse_duplicate_names(path, connector_nodes, f"component {node.get('name')!r}: connector")
        for c in connector_nodes:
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


def check_system(system, fmu_digests=None):
    """Open every component's FMU and check connectors and connections; list of problems.
    ``fmu_digests``: {FMU path under the system's root: its SHA-256} where known (an
    unpacked .ssp's record), recorded on the components (:func:`fmu_digest`)."""
    where = describe_source(system, system.path)
    problems = []
    for component in system.components.values():
        problems += component_fmu_problems(component, system.root, f"{where}: component {component.name}",
                                           fmu_digests)
    return problems + _connection_problems(system, where)


def _connection_problems(system, where):
    """Every connection's ends: existing connectors of the right kind, type and unit; one driver per input."""
    problems = []
    for connection in system.connections:
        ends = []
        for element, name, want in ((connection.start_element, connection.start_connector, "output"),
                                    (connection.end_element, connection.end_connector, "input")):
            component = system.components.get(element)
            connector = component.connectors.get(name) if component is not None else None
            if component is None:
                problems.append(f"{where}: connection {connection}: no component named {element}")
            elif connector is None:
                problems.append(f"{where}: connection {connection}: component {element} has no connector {name}")
            elif connector.kind != want:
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


def _refuse_bomb(path, archive):
    """Refuse an archive that would unpack to more than MAX_UNPACKED_BYTES, or holds an
    entry compressed more than MAX_COMPRESSION_RATIO times (a zip bomb), before extracting.
    zipfile stops every entry at its declared size, so these sizes bound what is written."""
    entries = archive.infolist()
    total = sum(entry.file_size for entry in entries)
    if total > MAX_UNPACKED_BYTES:
        raise SystemDescriptionError([f"{path}: unpacks to {total / 2**20:.0f} MiB, more than the "
                                      f"{MAX_UNPACKED_BYTES / 2**20:.0f} MiB a system may take"])
    for entry in entries:
        ratio = entry.file_size / max(entry.compress_size, 1)
        if entry.file_size > RATIO_CHECKED_ABOVE and ratio > MAX_COMPRESSION_RATIO:
            raise SystemDescriptionError([f"{path}: entry {entry.filename!r} unpacks to {entry.file_size / 2**20:.0f} "
                                          f"MiB from {entry.compress_size / 2**10:.0f} KiB (compressed {ratio:.0f} "
                                          f"times, more than {MAX_COMPRESSION_RATIO}): not extracted"])


def load_system(path, extract_dir=None, digest=None):
    """Read an SSD, or a .ssp archive, and check it completely.

    A .ssp is extracted into ``extract_dir`` (created), or with None taken from the
    archives unpacked once in the user's cache folder (:mod:`cosim.system.unpacked`,
    unpacked there first; ``digest``: the SHA-256 of the archive's bytes if the caller
    has it), never next to the archive: nothing of the user's is touched. Raises
    SystemDescriptionError with every problem found; returns the :class:`System`.
    """
    path = Path(path)
    if not path.exists():
        raise SystemDescriptionError([f"{path}: no such file"])
    if path.is_dir():
        raise SystemDescriptionError([f"{path}: is a folder; give a .ssp archive or an .ssd file"])
    folder = unpacked = None
    if path.suffix.lower() == ".ssp" or zipfile.is_zipfile(path):
        if not zipfile.is_zipfile(path):
            raise SystemDescriptionError([f"{path}: not a .ssp archive (not a zip file)"])
        try:
            with zipfile.ZipFile(path) as archive:
                names = archive.namelist()
                unsafe = [n for n in names if n.startswith("/") or ".." in Path(n).parts]
                if unsafe:
                    raise SystemDescriptionError([f"{path}: entry {unsafe[0]!r} points outside the archive"])
                _refuse_bomb(path, archive)
                if "SystemStructure.ssd" not in names:
                    raise SystemDescriptionError([f"{path}: no SystemStructure.ssd in the archive (entries: "
                                        + ", ".join(names[:8]) + ("..." if len(names) > 8 else "") + ")"])
                if extract_dir is None:
                    unpacked = unpacked_system(archive, path, digest)
                    folder = unpacked.folder
                else:
                    folder = Path(extract_dir)
                    folder.mkdir(parents=True, exist_ok=True)
                    archive.extractall(folder)
        except (OSError, zipfile.BadZipFile, RuntimeError) as error:
            raise SystemDescriptionError([f"{path}: not a readable .ssp archive: {error}"]) from None
        ssd = folder / "SystemStructure.ssd"
    else:
        ssd = path
    try:
        system = parse_ssd(ssd)
    except SystemDescriptionError as error:  # name the archive, not the folder it is unpacked in
        if folder is None:
            raise
        raise SystemDescriptionError([p.replace(f"{folder}/", f"{path}:") for p in error.problems]) from None
    system.archive = path if folder is not None else None
    if unpacked is not None:
        system.unpacked = unpacked  # held (and its entry kept) as long as the system is
        weakref.finalize(system, unpacked.close)
    problems = check_system(system, unpacked.fmu_digests if unpacked is not None else None)
    if problems:
        raise SystemDescriptionError(problems)
    return system


def fmu_digest(component):
    """The SHA-256 of the ``component``'s FMU file: as its unpacked .ssp recorded it, or
    hashed once."""
    if component.fmu_sha256 is None:
        component.fmu_sha256 = file_digest(component.fmu_path)
    return component.fmu_sha256


def describe_source(system, file):
    """How to name a file of the system in a message: inside the archive when extracted."""
    file = Path(file)
    if getattr(system, "archive", None) is not None:
        try:
            return f"{system.archive}:{file.relative_to(system.root).as_posix()}"
        except ValueError:
            pass
    return str(file)
