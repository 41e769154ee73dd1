"""uuv-cosim: the co-simulation layer (build, SSP system, master algorithm, scenarios)."""

from .api import (Interrupted, OutputError, RunError, RunResult, ScenarioError, ScenarioWarning,  # noqa: F401
                  SystemDescriptionError, VariantError, build, run)
from .study import SweepError, SweepResult, sweep  # noqa: F401
