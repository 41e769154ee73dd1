"""uuv-cosim: the Gen2 four-fin UUV as FMI co-simulation FMUs, an SSP system and an fmpy master.

The public API: :func:`run` a scenario, :func:`build` the FMUs and the .ssp,
:func:`sweep` a study, and the errors they raise.
"""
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
from .runner.results import RunResult
from .runner.runner import run
from .study.results import SweepResult
from .study.sweep import sweep
from .system.packaging import build

__all__ = ["run", "build", "sweep", "RunResult", "SweepResult", "Interrupted", "OutputError", "RunError",
           "ScenarioError", "ScenarioWarning", "SweepError", "SystemDescriptionError", "VariantError"]
