"""What can be built and run: the blocks, their variants, the parameter sets, the FMI versions.

Block variants: swap the fidelity of one block, keep the topology.

Each SSD component is one block (vehicle, fins, sensors, controller, environment); a run
or a build chooses one variant per block, by name or as a path to the user's
own FMU (``--use fins=flapping``, ``--use sensors=my_imu.fmu``). The SSD
itself never forks: only the chosen component's FMU source changes. A
variant's FMU is checked against the block's interface (the component's
connectors in the SSD: name, type, causality, unit) before anything runs.
"""
from dataclasses import dataclass
from pathlib import Path

from .errors import VariantError, did_you_mean
from .fmu.archive import fmu_archive_problem

PARAMETER_SETS = ("gen2", "gen1")  # the value sets of every block's parameters.json, default first
FMI_VERSIONS = (2, 3)


@dataclass(frozen=True)
class FmuRecipe:
    """How one FMU is made: block folder, slave class and model identifier."""
    block: str            # folder under fmus/
    variant: str          # variant name within the block ("default", "flapping", ...)
    slave_module: str     # module in the block folder holding the slave class
    slave_class_name: str  # its class name
    identifier: str       # FMI model identifier (and FMU file name)

    def slave_class(self):
        """The slave class (imported from the source tree)."""
        module = __import__(f"fmus.{self.block}.{self.slave_module}", fromlist=[self.slave_class_name])
        return getattr(module, self.slave_class_name)

    @property
    def package(self):
        """The package the FMI 2.0 FMU bundles the block under."""
        return self.package_for(2)

    def package_for(self, fmi):
        """The package an FMU of FMI version ``fmi`` bundles the block under."""
        suffix = "" if self.variant == "default" else f"_{self.variant}"
        return f"uuv_cosim_{self.block}{suffix}" + ("_fmi3" if fmi == 3 else "")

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


def _split(item):
    if "=" not in item:
        raise VariantError(f"use {item!r}: expected block=variant")
    block, name = item.split("=", 1)
    return block.strip(), name.strip()


def describe():
    """Text for ``uuv-cosim list``: the blocks and their variants, default first."""
    lines = []
    for block, variants in VARIANTS.items():
        lines.append(f"  {block:11s} " + ", ".join(
            f"{name}{' (default)' if name == DEFAULT_VARIANTS[block] else ''}" for name in variants)
            + ", or a path to your own .fmu")
    return "\n".join(lines)
