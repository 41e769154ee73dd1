"""What can be built and run: the blocks, their variants, the parameter sets, the FMI versions.

Block variants swap the fidelity of one block and keep the topology. Each SSD component is
one block (vehicle, fins, sensors, controller, environment, guidance); a run or a build chooses one
variant per block, by name or as a path to the user's own FMU (``--use fins=flapping``,
``--use sensors=my_imu.fmu``). The SSD itself never forks: only the chosen component's FMU
changes, and it is checked against the block's interface (:mod:`cosim.system.interface`)
before anything runs.

A variant has one name, the one users type (``6dof_full``); everything else is derived from
it by :class:`FmuRecipe`'s one rule. The default variant of a block is the block itself, so
its FMU keeps the block's bare names (the ones users' .ssp files and tools know)::

    variant             slave module                  model identifier     bundled package
    vehicle 6dof        fmus/vehicle/slave.py         UuvVehicle           uuv_cosim_vehicle
    vehicle 6dof_full   fmus/vehicle/slave_6dof_full  UuvVehicle6dofFull   uuv_cosim_vehicle_6dof_full

and likewise its model (``model.py``, ``model_6dof_full.py``) and parameter file
(``parameters.json``, ``parameters_6dof_full.json``). The slave class is the one
:class:`~fmus.common.slave.BlockSlave` subclass its module defines.
"""
import importlib
import inspect
from dataclasses import dataclass
from pathlib import Path

from fmus.common.parameters import DEFAULT_SET
from fmus.common.slave import BlockSlave

from .errors import VariantError, did_you_mean
from .fmu.archive import fmu_archive_problem

# the value sets of every parameter file under fmus/, default first (FmuRecipe.specs checks the files agree)
PARAMETER_SETS = ("gen2", "gen1")
FMI_VERSIONS = (2, 3)

# the variants of each block by their one name, the default (the block's own FMU) first
BLOCK_VARIANTS = {
    "vehicle": ("6dof", "planar", "6dof_full"),
    "fins": ("quasi_steady", "flapping"),
    "sensors": ("ideal", "realistic"),
    "controller": ("paper", "gait"),
    "environment": ("still_water", "constant", "gauss_markov"),
    "guidance": ("setpoints", "waypoints"),
}


def _camel(name):
    """``gauss_markov`` -> ``GaussMarkov``, ``6dof_full`` -> ``6dofFull``."""
    return "".join(word[:1].upper() + word[1:] for word in name.split("_"))


@dataclass(frozen=True)
class FmuRecipe:
    """One variant of one block, and the names of its FMU derived from the variant's name."""
    block: str             # folder under fmus/
    variant: str           # the variant's name (a key of VARIANTS[block])
    is_default: bool = False

    @property
    def _suffix(self):
        return "" if self.is_default else f"_{self.variant}"

    @property
    def slave_module(self):
        """The module under ``fmus/<block>/`` that holds the slave class."""
        return "slave" + self._suffix

    @property
    def model_module(self):
        """The module under ``fmus/<block>/`` that holds the variant's model."""
        return "model" + self._suffix

    @property
    def identifier(self):
        """The FMI model identifier (and FMU file name)."""
        return "Uuv" + _camel(self.block) + ("" if self.is_default else _camel(self.variant))

    def package_for(self, fmi):
        """The package an FMU of FMI version ``fmi`` bundles the block under (unique per FMU:
        every pythonfmu FMU in a process shares one ``sys.modules``)."""
        return f"uuv_cosim_{self.block}{self._suffix}" + ("_fmi3" if fmi == 3 else "")

    def slave_class(self):
        """The slave class, imported from the model package: the one BlockSlave subclass
        its slave module defines (those it imports to extend do not count)."""
        module = importlib.import_module(f"fmus.{self.block}.{self.slave_module}")
        found = [value for value in vars(module).values()
                 if inspect.isclass(value) and issubclass(value, BlockSlave) and value.__module__ == module.__name__]
        if len(found) != 1:
            raise TypeError(f"{module.__name__} must define one BlockSlave subclass, not "
                            f"{', '.join(c.__name__ for c in found) or 'none'}")
        return found[0]

    def specs(self):
        """The slave's parameter specs, ``{name: ParameterSpec}``; ValueError unless every
        parameter has a value and a source for exactly the sets of PARAMETER_SETS, and the
        model package's default set is the first of them."""
        specs = self.slave_class().specs
        problems = [] if DEFAULT_SET == PARAMETER_SETS[0] else [
            f"fmus.common.parameters.DEFAULT_SET is {DEFAULT_SET!r}, not {PARAMETER_SETS[0]!r}"]
        problems += [f"{name}: values for {', '.join(spec.values)}, sources for {', '.join(spec.sources)}"
                     for name, spec in specs.items()
                     if tuple(spec.values) != PARAMETER_SETS or set(spec.sources) != set(PARAMETER_SETS)]
        if problems:
            raise ValueError(f"{self.block} variant {self.variant}: the parameter files disagree with the "
                             f"parameter sets {', '.join(PARAMETER_SETS)}: " + "; ".join(problems))
        return specs


VARIANTS = {block: {name: FmuRecipe(block, name, is_default=(name == names[0])) for name in names}
            for block, names in BLOCK_VARIANTS.items()}
DEFAULT_VARIANTS = {block: names[0] for block, names in BLOCK_VARIANTS.items()}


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
    return dict(_block_and_name(item) for item in items)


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
        items = [_block_and_name(item) if "=" in str(item) else (None, item) for item in map(str, spec)]
    else:
        items = [(None, spec)]
    for block, value in items:
        where = f"fmi {value}" if block is None else f"fmi {block}={value}"
        if block is not None and block not in VARIANTS:
            raise VariantError(f"{where}: no block {block!r}{did_you_mean(block, VARIANTS)}; "
                               f"blocks: {', '.join(VARIANTS)}")
        try:
            version = fmi_version(value)
        except ValueError as error:
            raise VariantError(f"{where}: {error}") from None
        for name in ([block] if block is not None else VARIANTS):
            versions[name] = version
    return versions


def fmi_version(value):
    """``value`` (2, 3, "3") as the FMI version 2 or 3; ValueError naming it otherwise."""
    text = str(value).strip()
    if isinstance(value, bool) or text not in {str(v) for v in FMI_VERSIONS}:
        raise ValueError(f"FMI version {value!r} is not one of " + ", ".join(map(str, FMI_VERSIONS)))
    return int(text)


def _block_and_name(item):
    """``"block=name"`` -> (block, name), stripped."""
    if "=" not in item:
        raise VariantError(f"use {item!r}: expected block=variant")
    block, name = item.split("=", 1)
    return block.strip(), name.strip()

