"""``uuv-cosim stability``: eigenvalues of the vehicle variants in steady surge."""
import sys
import tempfile
from pathlib import Path

from .. import catalog
from ..files import written_aside
from ..reports.stability import analyse
from ..reports.stability_report import findings, perturbed_surge, report, surge_lines
from ..runner.outputs import check_output_folder
from .console import EXIT_RUN_FAILED


def add_arguments(parser):
    parser.add_argument("--out", default="out/stability", help="report folder (default: out/stability)")
    parser.add_argument("--parameter-set", default=catalog.PARAMETER_SETS[0], choices=catalog.PARAMETER_SETS)


def run(args):
    check_output_folder(args.out, "--out")  # before the runs, not after them
    results = analyse(parameter_set=args.parameter_set)
    # the perturbed open-loop surge is the default vehicle's run (surge_gen2)
    runs = perturbed_surge() if args.parameter_set == catalog.PARAMETER_SETS[0] else ()
    status = 0
    try:
        with written_aside(args.out) as staging:  # renamed into place when every file is complete
            path = Path(args.out) / report(results, staging, runs).relative_to(staging)
    except OSError as error:  # the analysis is done: keep its report
        fallback = Path(tempfile.mkdtemp(prefix="uuv_cosim_stability_"))
        failed = Path(args.out) / Path(error.filename).name if error.filename else Path(args.out)
        print(f"error: could not write {failed} ({error.strerror or error}); the report is in {fallback} "
              f"and {args.out} is as it was", file=sys.stderr)
        path, status = report(results, fallback, runs), EXIT_RUN_FAILED
    print("\n".join(findings(results)))
    if runs:
        print("\n".join(surge_lines(runs)))
    print(f"report: {path}")
    return status
