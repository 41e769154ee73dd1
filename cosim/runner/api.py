"""TEMPORARY, for cosim/study/ and cosim/reports/ only, until they are pointed at the
new homes of these names when the regrouping branches merge (issue 18): delete then.
Nothing else may import it."""
from ..runner.outputs import check_output_folder
from ..scenario.metrics import evaluate_metrics
from ..system.packaging import build
from .checks import record_list as _record_list
from .results import variants_of
from .runner import execute, new_execution, run
from .start_values import start_values as _parameter_values

__all__ = ["_parameter_values", "_record_list", "build", "check_output_folder", "evaluate_metrics",
           "execute", "new_execution", "run", "variants_of"]
