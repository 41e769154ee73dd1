"""``uuv-cosim stability``: eigenvalues of the vehicle variants in steady surge."""
from pathlib import Path

from .. import catalog
from ..files import written_aside
from ..reports.stability import analyse
from ..reports.stability_report import findings, perturbed_surge, report, surge_lines
from ..runner.outputs import check_output_folder

HELP = "eigenvalues of the vehicle variants in steady surge (--out DIR)"


def add_arguments(parser):
    parser.add_argument("--out", default="out/stability", help="report folder (default: out/stability)")
    parser.add_argument("--parameter-set", default=catalog.PARAMETER_SETS[0], choices=catalog.PARAMETER_SETS)


def run(args):
    check_output_folder(args.out, "--out")  # before the runs, not after them
    results = analyse(parameter_set=args.parameter_set)
    # the perturbed open-loop surge is the default vehicle's run (surge_gen2)
    runs = perturbed_surge() if args.parameter_set == catalog.PARAMETER_SETS[0] else ()
    with written_aside(args.out) as staging:  # renamed into place when every file is complete
        path = Path(args.out) / report(results, staging, runs).relative_to(staging)
    print("\n".join(findings(results)))
    if runs:
        print("\n".join(surge_lines(runs)))
    print(f"report: {path}")
    return 0
