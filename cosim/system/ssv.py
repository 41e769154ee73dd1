"""SSP 1.0 parameter sets (.ssv): one file per component and parameter set, written into the
.ssp by :mod:`cosim.system.packaging`, read back by a run and a sweep.

A .ssp holds ``resources/<set>_<component>.ssv`` for every set of
:data:`cosim.catalog.PARAMETER_SETS`; the SSD binds the default set's, the others sit
beside it (:func:`ssv_file_name` is that naming rule).
"""
from pathlib import Path

from ..errors import SystemDescriptionError
from ..files import FileMemo
from .ssd import NS, parse_valid, refuse_duplicate_names


def ssv_file_name(set_name, component_name):
    """The file name of a component's parameter set in a .ssp's resources."""
    return f"{set_name}_{component_name}.ssv"


def _value_text(value, kind):
    if kind == "Boolean":
        return "true" if value else "false"
    if kind == "Integer":
        return str(int(value))
    if kind == "String":
        return str(value)
    return repr(float(value))


def write_ssv(path, name, values, specs):
    """Write one component's parameter set; names relative to the component."""
    from lxml import etree
    root = etree.Element(f"{{{NS['ssv']}}}ParameterSet", nsmap={"ssv": NS["ssv"], "ssc": NS["ssc"]},
                         version="1.0", name=name)
    parameters = etree.SubElement(root, f"{{{NS['ssv']}}}Parameters")
    for parameter, value in values.items():
        spec = specs[parameter]
        node = etree.SubElement(parameters, f"{{{NS['ssv']}}}Parameter", name=parameter)
        typed = etree.SubElement(node, f"{{{NS['ssv']}}}{spec.type}", value=_value_text(value, spec.type))
        if spec.type == "Real" and spec.unit:
            typed.set("unit", spec.unit)
    etree.ElementTree(root).write(str(path), xml_declaration=True, encoding="UTF-8", pretty_print=True)


def read_ssv(path, units=None):
    """{name: value} of a parameter set file (values typed: float, int, bool or str);
    ``units``, a dict, receives {name: unit} of the Real values that declare one.
    A parameter named twice is refused, naming both lines. An unchanged file is read
    once per process (every run reads its system's parameter sets)."""
    values, declared = _read_ssv(path)
    if units is not None:
        units.update(declared)
    return dict(values)


def _parsed_ssv(path):
    """({name: value}, {name: unit}) of a parameter set file."""
    from lxml import etree
    units = {}
    tree = parse_valid(Path(path), "SystemStructureParameterValues.xsd", "parameter set")
    nodes = tree.getroot().findall("ssv:Parameters/ssv:Parameter", NS)
    refuse_duplicate_names(path, nodes, "parameter")
    values = {}
    for node in nodes:
        typed = node[0]
        kind = etree.QName(typed).localname
        text = typed.get("value")
        values[node.get("name")] = {"Real": float, "Integer": int, "String": str,
                                    "Boolean": lambda s: s in ("true", "1")}[kind](text)
        if kind == "Real" and typed.get("unit"):
            units[node.get("name")] = typed.get("unit")
    return values, units


_read_ssv = FileMemo(_parsed_ssv, kept=64)


def bound_parameter_file(system, component_name, parameter_set):
    """Path of a component's parameter set file inside an extracted .ssp: the set
    ``parameter_set`` beside the one the SSD binds (None if the component has no binding)."""
    component = system.components[component_name]
    if not component.binding_sources:
        return None
    bound = Path(component.binding_sources[0])
    candidate = system.root / bound.parent / ssv_file_name(parameter_set, component_name)
    if not candidate.is_file():
        raise SystemDescriptionError([f"{system.path}: component {component_name}: no parameter set "
                                      f"{parameter_set!r} ({candidate.name} is missing)"])
    return candidate
