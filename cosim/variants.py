"""Block variants: swap the fidelity of one block, keep the topology.

Each SSD component is one block (vehicle, fins, sensors, controller, environment); a run
or a build chooses one variant per block, by name or as a path to the user's
own FMU (``--use fins=flapping``, ``--use sensors=my_imu.fmu``). The SSD
itself never forks: only the chosen component's FMU source changes. A
variant's FMU is checked against the block's interface (the component's
connectors in the SSD: name, type, causality, unit) before anything runs.
"""
import zipfile
from dataclasses import dataclass
from pathlib import Path

from fmpy import read_model_description

from .build import FMI_VERSIONS, FmuRecipe
from .scenario import did_you_mean
from .ssp import connector_mismatches, read_description

VARIANTS = {
    "vehicle": {
        "6dof": FmuRecipe("vehicle", "default", "slave", "VehicleSlave", "UuvVehicle"),
        "planar": FmuRecipe("vehicle", "planar", "planar_slave", "PlanarVehicleSlave", "UuvVehiclePlanar"),
        "6dof_full": FmuRecipe("vehicle", "full", "full_slave", "FullVehicleSlave", "UuvVehicleFull"),
    },
    "fins": {
        "quasi_steady": FmuRecipe("fins", "default", "slave", "FinsSlave", "UuvFins"),
        "flapping": FmuRecipe("fins", "flapping", "flapping_slave", "FlappingFinsSlave", "UuvFinsFlapping"),
    },
    "sensors": {
        "ideal": FmuRecipe("sensors", "default", "slave", "SensorsSlave", "UuvSensors"),
        "realistic": FmuRecipe("sensors", "realistic", "realistic_slave", "RealisticSensorsSlave", "UuvSensorsRealistic"),
    },
    "controller": {
        "paper": FmuRecipe("controller", "default", "slave", "ControllerSlave", "UuvController"),
        "gait": FmuRecipe("controller", "gait", "gait_slave", "GaitControllerSlave", "UuvControllerGait"),
    },
    "environment": {
        "still_water": FmuRecipe("environment", "default", "slave", "EnvironmentSlave", "UuvEnvironment"),
        "constant": FmuRecipe("environment", "constant", "constant_slave", "ConstantCurrentSlave",
                              "UuvEnvironmentConstant"),
        "gauss_markov": FmuRecipe("environment", "gauss_markov", "gauss_markov_slave", "GaussMarkovCurrentSlave",
                                  "UuvEnvironmentGaussMarkov"),
    },
}
DEFAULT_VARIANTS = {block: next(iter(variants)) for block, variants in VARIANTS.items()}


class VariantError(ValueError):
    """A variant choice is refused; the message lists every problem."""


@dataclass(frozen=True)
class Choice:
    """The variant of one block: a built-in recipe or a user's FMU file."""
    block: str
    name: str
    recipe: FmuRecipe = None
    fmu: Path = None


def use_table(items):
    """{block: name} from a dict, a list of ``"block=variant"`` strings, or None."""
    if not items:
        return {}
    if isinstance(items, dict):
        return {str(k): str(v) for k, v in items.items()}
    if isinstance(items, str):  # one choice, "fins=flapping"
        items = [items]
    return dict(_split(item) for item in items)


def parse_use(items):
    """``["fins=flapping", "sensors=/path/imu.fmu"]`` (or a dict) -> {block: Choice} for all blocks."""
    chosen = dict(DEFAULT_VARIANTS)
    for block, name in use_table(items).items():
        if block not in VARIANTS:
            raise VariantError(f"use {block}={name}: no block {block!r}{did_you_mean(block, VARIANTS)}; "
                               f"blocks: {', '.join(VARIANTS)}")
        chosen[block] = name
    choices = {}
    for block, name in chosen.items():
        name = str(name)
        if name in VARIANTS[block]:
            choices[block] = Choice(block, name, recipe=VARIANTS[block][name])
        elif name.endswith(".fmu"):
            path = Path(name).expanduser().resolve()
            if not path.is_file():
                raise VariantError(f"use {block}={name}: FMU file {path} not found")
            problem = fmu_archive_problem(path)
            if problem:
                raise VariantError(f"use {block}={name}: {problem}")
            choices[block] = Choice(block, path.stem, fmu=path)
        else:
            raise VariantError(f"use {block}={name}: no variant {name!r}{did_you_mean(name, VARIANTS[block])}; "
                               f"{block} variants: "
                               + ", ".join(VARIANTS[block]) + ", or a path to an .fmu")
    return choices


def parse_fmi(spec):
    """The FMI version of each block's built FMU, {block: 2 or 3}, from ``spec``: None
    (FMI 2.0 throughout), a version for every block (3, "3"), {block: version}, or a list
    of "VERSION" and "block=VERSION" strings (``--fmi 3``, ``--fmi fins=3``); blocks not
    named stay FMI 2.0. VariantError naming the entry at fault."""
    versions = dict.fromkeys(VARIANTS, 2)
    if spec is None:
        return versions
    if isinstance(spec, dict):
        items = [(str(block), value) for block, value in spec.items()]
    elif isinstance(spec, (list, tuple)):
        items = [_split(item) if "=" in str(item) else (None, item) for item in map(str, spec)]
    else:
        items = [(None, spec)]
    for block, value in items:
        where = f"fmi {value}" if block is None else f"fmi {block}={value}"
        if block is not None and block not in VARIANTS:
            raise VariantError(f"{where}: no block {block!r}{did_you_mean(block, VARIANTS)}; "
                               f"blocks: {', '.join(VARIANTS)}")
        version = str(value).strip()
        if version not in {str(v) for v in FMI_VERSIONS}:
            raise VariantError(f"{where}: FMI version {value!r} is not one of "
                               + ", ".join(map(str, FMI_VERSIONS)))
        for name in ([block] if block is not None else VARIANTS):
            versions[name] = int(version)
    return versions


def fmu_archive_problem(path):
    """Why ``path`` is not a readable FMU, or None."""
    if not zipfile.is_zipfile(path):
        return f"{path} is not an FMU (not a zip archive)"
    try:
        with zipfile.ZipFile(path) as archive:
            if "modelDescription.xml" not in archive.namelist():
                return f"{path} is not an FMU (no modelDescription.xml in the archive)"
        read_model_description(str(path), validate=False)
    except Exception as error:  # fmpy raises bare exceptions for a broken model description
        return f"{path}: cannot read its modelDescription.xml: {error}"
    return None


def _split(item):
    if "=" not in item:
        raise VariantError(f"use {item!r}: expected block=variant")
    block, name = item.split("=", 1)
    return block.strip(), name.strip()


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


def describe():
    """Text for ``uuv-cosim list``: the blocks and their variants, default first."""
    lines = []
    for block, variants in VARIANTS.items():
        lines.append(f"  {block:11s} " + ", ".join(
            f"{name}{' (default)' if name == DEFAULT_VARIANTS[block] else ''}" for name in variants)
            + ", or a path to your own .fmu")
    return "\n".join(lines)
