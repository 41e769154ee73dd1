"""uuv-cosim: the co-simulation layer (build, SSP system, master algorithm, scenarios)."""

from .api import RunResult, build, run  # noqa: E402,F401
