"""``uuv-cosim list``: the built-in scenarios and sweeps, the parameter sets, the blocks and their variants."""
from .. import catalog
from ..scenario import definition as scenarios
from ..study.spec import builtin_specs, load_spec
from .show import sweep_description


def add_arguments(parser):
    pass


def variant_lines():
    """One line per block: its variants, the default first and marked."""
    return [f"  {block:11s} " + ", ".join(
        f"{name}{' (default)' if name == catalog.DEFAULT_VARIANTS[block] else ''}" for name in variants)
        + ", or a path to your own .fmu" for block, variants in catalog.VARIANTS.items()]


def run(args):
    print("scenarios:")
    for name in scenarios.builtin_names():
        print(f"  {name:16s} {scenarios.nominal(scenarios.load(name)).description}")
    print("sweeps (uuv-cosim show NAME, uuv-cosim sweep NAME --out DIR):")
    for name in builtin_specs():
        print(f"  {name:16s} {sweep_description(load_spec(name))}")
    default, *others = catalog.PARAMETER_SETS
    print(f"parameter sets: {default} (default), {', '.join(others)}")
    print("FMI versions of the built FMUs (--fmi): 2 (default), 3, or BLOCK=VERSION for a mixed system")
    print("blocks and their variants (--use block=variant):")
    print("\n".join(variant_lines()))
    return 0
