"""The code an FMU runs needs only the standard library (and its FMI exporter, pythonfmu or
pythonfmu3): no numpy, so the FMU can carry its own minimal Python runtime."""
import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from cosim.catalog import FMI_VERSIONS, VARIANTS
from cosim.fmu.sources import SOURCE_ROOT, bundled_files

EXPORTERS = {"pythonfmu", "pythonfmu3"}
RECIPES = [recipe for variants in VARIANTS.values() for recipe in variants.values()]


def absolute_imports(path):
    """The top-level module names a source file imports absolutely."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name.partition(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level:
            names.add(node.module.partition(".")[0])
    return names


@pytest.mark.parametrize("fmi", FMI_VERSIONS)
@pytest.mark.parametrize("recipe", RECIPES, ids=lambda r: f"{r.block}-{r.variant}")
def test_bundled_sources_import_only_the_standard_library(recipe, fmi):
    for file in bundled_files(recipe, fmi):
        if file.endswith(".py"):
            foreign = absolute_imports(SOURCE_ROOT / file) - set(sys.stdlib_module_names) - EXPORTERS
            assert not foreign, f"fmus/{file} imports {sorted(foreign)}, outside the standard library"


def test_every_model_runs_with_numpy_unimportable():
    """Each block model, in a fresh interpreter where ``import numpy`` fails, computes a step."""
    script = textwrap.dedent("""
        import sys
        sys.modules["numpy"] = None  # any import of numpy now raises ImportError
        from fmus.vehicle.model import Vehicle
        from fmus.vehicle.model_6dof_full import FullVehicle
        from fmus.vehicle.model_planar import PlanarVehicle
        from fmus.fins.model_flapping import FlappingFins
        from fmus.sensors.model_realistic import RealisticSensors
        from fmus.controller.model_gait import GaitController
        from fmus.environment.model_gauss_markov import GaussMarkovCurrent
        tau = FlappingFins().outputs_over([10.0] * 4, [0.5] * 4, 0.1, 0.3, 0.01)
        current = GaussMarkovCurrent(seed=3)
        current.advance_to(1.0)
        for vehicle in (Vehicle(), FullVehicle(), PlanarVehicle()):
            vehicle.step(0.01, [tau[n] for n in "XYZKMN"], current.velocity())
            truth = vehicle.outputs([tau[n] for n in "XYZKMN"], current.velocity())
        readings = RealisticSensors(seed=2).sample(0.0, {"p": truth["p"], "q": truth["q"], "r": truth["r"],
                                                          "fx": truth["fx"], "fy": truth["fy"], "fz": truth["fz"],
                                                          "psi": truth["psi"], "depth": truth["depth"]})
        GaitController(gait="0: all.Phi=10").sample(0.0, readings)
        print(sorted(name for name in sys.modules if name.startswith("numpy")))
    """)
    root = Path(__file__).resolve().parents[1]
    done = subprocess.run([sys.executable, "-c", script], cwd=root, capture_output=True, text=True,
                          env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"}, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "['numpy']"  # only the blocking entry itself
