"""``uuv-cosim run``: one scenario, its files and its metrics."""
import sys
from pathlib import Path

from .. import readers
from ..catalog import PARAMETER_SETS
from ..errors import Interrupted, RunError, VariantError
from ..runner import api
from ..runner.outputs import FORMATS, check_output_folder
from ..scenario import definition as scenarios
from ..scenario.definition import ALGORITHMS
from .console import EXIT_INTERRUPTED, EXIT_RUN_FAILED, FMI_HELP, USE_HELP, print_files, print_summary

HELP = "run a scenario (built-in name or .toml file)"


def add_arguments(parser):
    parser.add_argument("scenario", help="built-in scenario name (see `uuv-cosim list`) or a .toml file")
    parser.add_argument("--set", action="append", metavar="COMP.VAR=VALUE",
                        help="start value of a parameter or input (repeatable)")
    parser.add_argument("--stop-time", type=float, help="s (default: the scenario's)")
    parser.add_argument("--step", type=float, help="communication step, s (default: the scenario's)")
    parser.add_argument("--algorithm", choices=ALGORITHMS, help="stepping (default: the scenario's)")
    parser.add_argument("--ssp", help="a built .ssp to run (default: build afresh)")
    parser.add_argument("--use", action="append", metavar="BLOCK=VARIANT", help=USE_HELP)
    parser.add_argument("--fmi", action="append", metavar="VERSION|BLOCK=VERSION", help=FMI_HELP)
    parser.add_argument("--out", default="out", help="output folder (default: out)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an earlier run's files (default: name the new ones apart, dive_2.csv, ...)")
    parser.add_argument("--parameter-set", choices=PARAMETER_SETS,
                        help=f"{' or '.join(PARAMETER_SETS)} (default: the scenario's)")
    parser.add_argument("--plot", metavar="VAR,...", help="signals to plot, e.g. vehicle.depth,vehicle.theta "
                        "(default: those that change, and the metrics' signals)")
    parser.add_argument("--format", choices=FORMATS, default="csv",
                        help="recorded data as csv (units in the header), mat (MATLAB) or npz (default: csv)")


def run(args):
    scenario = scenarios.apply_overrides(scenarios.load(args.scenario), args.set)
    # the time settings, checked under the names the user gave them
    names = ("--stop-time" if args.stop_time is not None else "stop_time",
             "--step" if args.step is not None else "step_size", "[record] interval")
    readers.check_times(args.stop_time if args.stop_time is not None else scenario.stop_time,
                        args.step if args.step is not None else scenario.step_size,
                        scenario.record_interval, names=names,
                        where="" if args.stop_time is not None or args.step is not None else str(scenario.path))
    check_output_folder(args.out, "--out")
    panels = [p.strip() for p in args.plot.split(",") if p.strip()] if args.plot else None
    if args.ssp and args.use:
        raise VariantError("--use cannot apply to a built --ssp: choose the variants when building "
                           "(uuv-cosim build --use ...)")
    try:
        result = api.run(scenario, stop_time=args.stop_time, step_size=args.step, algorithm=args.algorithm,
                         ssp=args.ssp, use=args.use, out_dir=Path(args.out), progress=True,
                         overwrite=args.overwrite, parameter_set=args.parameter_set, data_format=args.format,
                         plot_panels=panels, fmi=args.fmi)
    except RunError as error:
        if error.results is not None:
            print_summary(error.results)
            print_files(error.results)
        if isinstance(error, Interrupted):
            print(f"{error} (the rows recorded up to then are written)", file=sys.stderr)
            return EXIT_INTERRUPTED
        print(f"error: {error}", file=sys.stderr)
        return EXIT_RUN_FAILED
    print_summary(result)
    print_files(result)
    return 0
