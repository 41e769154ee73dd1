"""A component's interface: every check of an FMU against the SSD's connectors.

A block variant, or a user's own FMU, fits a component when every connector
the SSD gives it has a variable of the same name, causality, type and unit. The
checks of a loaded system (:func:`component_fmu_problems`) and of a variant chosen
for a build (:func:`check_choice`) both come down to :func:`connector_mismatches`.
"""
from pathlib import Path

from ..errors import VariantError
from ..files import Kept

# FMI 3.0 variable types under the SSP 1.0 connector type they carry (FMI 2.0 uses these names)
SSP_TYPES = {"Float64": "Real", "Int32": "Integer"}
_descriptions = Kept(64)  # SHA-256 of an FMU -> its model description, as read_description returned it


def read_description(fmu, digest=None):
    """fmpy's model description of an FMU, FMI 2.0 or 3.0, with FMI 3.0's Float64 and
    Int32 variables typed Real and Integer: the SSP 1.0 connector types that the SSD, the
    parameter sets and the master compare with (``fmiVersion`` still tells them apart).
    Other FMI 3.0 types keep their names, so connectors of those types never match.

    ``digest``: the FMU's SHA-256, if known; the description of the same bytes is then read
    once per process (a scripted loop of runs loads its system again for each) and shared,
    so it is read-only."""
    if digest in _descriptions:
        return _descriptions[digest]
    from fmpy import read_model_description
    md = read_model_description(str(fmu), validate=False)
    if md.fmiVersion.startswith("3."):
        for variable in md.modelVariables:
            variable.type = SSP_TYPES.get(variable.type, variable.type)
    if digest is not None:
        _descriptions.keep(digest, md)
    return md


def component_fmu_problems(component, root, where, fmu_digests=None):
    """Open the FMU of an SSD ``component`` (its source relative to ``root``) and check it
    against the component's connectors; records its path, its SHA-256 if ``fmu_digests``
    ({path under ``root``: digest}) has it, and its model description on the component.
    The problems found, each prefixed by ``where``."""
    root = Path(root).resolve()
    fmu = (root / component.source).resolve()
    if not fmu.is_file():
        return [f"{where}: FMU {component.source} not found ({fmu})"]
    component.fmu_path = fmu
    if fmu.is_relative_to(root):
        component.fmu_sha256 = (fmu_digests or {}).get(fmu.relative_to(root).as_posix(), component.fmu_sha256)
    try:
        md = read_description(fmu, component.fmu_sha256)
    except Exception as error:  # fmpy raises bare exceptions for broken archives
        return [f"{where}: cannot read {component.source}: {error}"]
    component.model_description = md
    return [f"{where}: connector {name}: {what}" for name, what in connector_mismatches(component.connectors, md)]


def connector_mismatches(connectors, model_description):
    """[(connector name, what differs)] between SSD connectors and an FMU's variables
    (presence, causality = kind, type, unit)."""
    variables = {v.name: v for v in model_description.modelVariables}
    found = []
    for connector in connectors.values():
        variable = variables.get(connector.name)
        unit = f" in {connector.unit}" if connector.unit else ""
        if variable is None:
            found.append((connector.name, f"the FMU has no such variable (the SSD needs {connector.kind} "
                                          f"{connector.type}{unit})"))
            continue
        if variable.causality != connector.kind:
            found.append((connector.name,
                          f"the FMU's variable is {variable.causality}, the SSD needs {connector.kind}"))
        if variable.type != connector.type:
            found.append((connector.name, f"the FMU's variable is {variable.type}, the SSD needs {connector.type}"))
        if (variable.unit or None) != (connector.unit or None):
            found.append((connector.name, f"the FMU's variable has unit {variable.unit}, "
                                          f"the SSD needs {connector.unit}"))
    return found


def interface_mismatches(component, fmu_path):
    """Every way an FMU's variables differ from a component's SSD connectors."""
    md = read_description(fmu_path)
    return [f"{name}: {what}" for name, what in connector_mismatches(component.connectors, md)]


def check_choice(component, choice, fmu_path):
    """Raise VariantError listing every interface mismatch of ``fmu_path`` for ``component``."""
    problems = interface_mismatches(component, fmu_path)
    if problems:
        raise VariantError(f"{choice.block} variant {choice.name} ({fmu_path.name}) does not fit the "
                           f"{component.name} block's interface:\n  " + "\n  ".join(problems))
