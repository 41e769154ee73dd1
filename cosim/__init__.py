"""uuv-cosim: the Gen2 four-fin UUV as FMI co-simulation FMUs, an SSP system and an fmpy master.

The public API: :func:`run` a scenario, :func:`build` the FMUs and the .ssp,
:func:`sweep` a study, and the errors they raise.

``import cosim`` loads the errors alone; :func:`run`, :func:`build`, :func:`sweep` and the
result classes are imported from their modules when first used (PEP 562), so that a script
that imports the package, or ``uuv-cosim --help``'s import of it, does not pay for the whole
co-simulation layer. ``API_MODULES`` is that table, written once: tests/test_layout.py reads
it as this package's imports, so the layering and cycle checks see them as any import.
"""
import importlib

from .errors import (
    Interrupted,
    OutputError,
    RunError,
    ScenarioError,
    ScenarioWarning,
    SweepError,
    SystemDescriptionError,
    VariantError,
)

# public name -> the module that defines it
API_MODULES = {"run": "cosim.runner.runner", "RunResult": "cosim.runner.results", "sweep": "cosim.study.sweep",
               "SweepResult": "cosim.study.results", "build": "cosim.system.packaging"}

__all__ = ["run", "build", "sweep", "RunResult", "SweepResult", "Interrupted", "OutputError", "RunError",
           "ScenarioError", "ScenarioWarning", "SweepError", "SystemDescriptionError", "VariantError"]


def __getattr__(name):
    """A public name of ``API_MODULES``, imported on first use and kept (PEP 562)."""
    if name not in API_MODULES:
        raise AttributeError(f"module 'cosim' has no attribute {name!r}")
    value = getattr(importlib.import_module(API_MODULES[name]), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(API_MODULES))
