"""``uuv-cosim run``: one scenario, its files and its metrics."""
import sys

from ..catalog import PARAMETER_SETS
from ..errors import Interrupted, RunError, VariantError
from ..runner import plots, runner
from ..runner.figure_process import drawn_aside
from ..runner.outputs import FORMATS, summary
from ..scenario import definition as scenarios
from ..scenario.definition import ALGORITHMS
from .console import (
    EXIT_RUN_FAILED,
    FMI_HELP,
    REBUILD_HELP,
    USE_HELP,
    exit_status_of_signal,
    shown_warnings,
)

# run()'s arguments as this command's flags, for its messages
FLAG_NAMES = {"stop_time": "--stop-time", "step_size": "--step", "algorithm": "--algorithm",
              "parameter_set": "--parameter-set", "out_dir": "--out", "data_format": "--format",
              "ssp": "--ssp", "use": "--use", "build": "uuv-cosim build --use ...",
              "output_interval": "--output-interval", "fmi": "--fmi", "fmu": "--fmu"}


def add_arguments(parser):
    parser.add_argument("scenario", help="built-in scenario name (see `uuv-cosim list`) or a .toml file")
    parser.add_argument("--set", action="append", metavar="COMP.VAR=VALUE",
                        help="start value of a parameter or input (repeatable)")
    parser.add_argument("--stop-time", type=float, help="s (default: the scenario's)")
    parser.add_argument("--step", type=float, help="communication step, s (default: the scenario's)")
    parser.add_argument("--output-interval", type=float, metavar="S",
                        help="record a row every S seconds, a whole number of steps (default: the scenario's "
                             "[record] interval, in steps)")
    parser.add_argument("--algorithm", choices=ALGORITHMS, help="stepping (default: the scenario's)")
    parser.add_argument("--ssp", help="a built .ssp to run (default: build, or take the build cache's)")
    parser.add_argument("--rebuild", action="store_true", help=REBUILD_HELP)
    parser.add_argument("--fmu", help="one FMU that is the whole system to run instead, e.g. Gen2Uuv.fmu "
                        "(uuv-cosim build --system-fmu)")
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
    built = [f"--{flag} {value}" for flag, value in (("ssp", args.ssp), ("fmu", args.fmu)) if value]
    if args.rebuild and built:
        raise VariantError(f"--rebuild cannot apply to a built {built[0]}: it rebuilds the system a run "
                           "builds (without --ssp or --fmu)")
    scenario = scenarios.apply_overrides(scenarios.load(args.scenario), args.set)
    panels = [p.strip() for p in args.plot.split(",") if p.strip()] if args.plot else None
    try:
        with drawn_aside(plots.prepare):  # matplotlib is imported by a child while the run simulates
            result = runner.run(scenario, stop_time=args.stop_time, step_size=args.step, algorithm=args.algorithm,
                                output_interval=args.output_interval,
                                ssp=args.ssp, use=args.use, out_dir=args.out, progress=True,
                                overwrite=args.overwrite, parameter_set=args.parameter_set,
                                data_format=args.format, plot_panels=panels, fmi=args.fmi, names=FLAG_NAMES,
                                fmu=args.fmu, rebuild=args.rebuild)
    except RunError as error:
        if error.results is not None:
            print_summary(error.results)
            print_files(error.results)
        if isinstance(error, Interrupted):
            print(f"{error} ({_what_was_written(error.results)})", file=sys.stderr)
            return exit_status_of_signal(error.signum)
        print(f"error: {error}", file=sys.stderr)
        return EXIT_RUN_FAILED
    print_summary(result)
    print_files(result)
    if result.write_error:
        print(f"error: {result.write_error}; {_what_was_written(result)}", file=sys.stderr)
        return EXIT_RUN_FAILED
    return 0


def _what_was_written(result):
    if result is None or not result.files:
        return "nothing was written"
    folder = next(iter(result.files.values())).parent
    return f"the {len(result.results)} rows recorded are written in {folder}"


def print_summary(result):
    """The summary on stdout; its warnings once, on stderr, with those shown as they came."""
    print(summary(result, with_error=False, with_warnings=False))
    for warning in result.warnings:
        if warning not in shown_warnings:
            print(f"warning: {warning}", file=sys.stderr)


def print_files(result):
    for kind, path in result.files.items():
        print(f"  {kind}: {path}")
