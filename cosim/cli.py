"""The ``uuv-cosim`` command line."""
import argparse
import re
import sys
import warnings as python_warnings
from pathlib import Path

from . import api, scenario as scenarios
from .master import Interrupted, RunError
from .outputs import FORMATS, package_version
from .ssp import PARAMETER_SETS
from .scenario import ScenarioError
from .ssp import SystemDescriptionError
from . import variants
from .variants import VariantError
from .study import SweepError


EXIT_BAD_INPUT, EXIT_RUN_FAILED, EXIT_INTERRUPTED = 2, 1, 130
FMI_HELP = ("FMI version of the FMUs built: 2 (default) or 3 for all blocks, or BLOCK=VERSION "
            "for one (repeatable, e.g. --fmi 3 --fmi sensors=2)")
BAD_INPUT = (ScenarioError, SystemDescriptionError, VariantError, api.OutputError, SweepError)


def _print_files(result):
    for kind, path in result.files.items():
        print(f"  {kind}: {path}")


def _run(args):
    scenario = scenarios.apply_overrides(scenarios.load(args.scenario), args.set)
    # the time settings, checked under the names the user gave them
    names = ("--stop-time" if args.stop_time is not None else "stop_time",
             "--step" if args.step is not None else "step_size", "[record] interval")
    scenarios.check_times(args.stop_time if args.stop_time is not None else scenario.stop_time,
                          args.step if args.step is not None else scenario.step_size,
                          scenario.record_interval, names=names,
                          where="" if args.stop_time is not None or args.step is not None else str(scenario.path))
    api.check_output_folder(args.out, "--out")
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
            _print_summary(error.results)
            _print_files(error.results)
        if isinstance(error, Interrupted):
            print(f"{error} (the rows recorded up to then are written)", file=sys.stderr)
            return EXIT_INTERRUPTED
        print(f"error: {error}", file=sys.stderr)
        return EXIT_RUN_FAILED
    _print_summary(result)
    _print_files(result)
    return 0


def _sweep(args):
    from . import study
    spec = study.load_spec(args.spec)
    out = Path(args.out) if args.out else Path("out") / (spec.path.stem if spec.path else "sweep")
    try:
        result = study.sweep(spec, workers=args.workers, client=args.dask, out_dir=out, resume=args.resume,
                             overwrite=args.overwrite, progress=True, names=("--out", "--workers", "--dask"))
    except study.SweepInterrupted as stopped:
        print(f"{stopped}; the finished rows are in {out / study.CSV_NAME}", file=sys.stderr)
        return EXIT_INTERRUPTED
    failed = len(result.failed)
    print(f"sweep {spec.path.stem if spec.path else ''}: {len(result.rows)} runs, {failed} failed")
    for kind, path in result.files.items():
        print(f"  {kind}: {path}")
    return 0


def _build(args):
    api.check_output_folder(args.out, "--out")
    path = api.build(Path(args.out), use=args.use, fmi=args.fmi)
    print(f"built {path} and the FMUs in {Path(args.out) / 'fmus'}")
    return 0


def _show(args):
    from .show import describe
    print(describe(args.name))
    return 0


def _list(args):
    print("scenarios:")
    for name in scenarios.builtin_names():
        print(f"  {name:16s} {scenarios.load(name).description}")
    print("parameter sets: gen2 (default), gen1")
    print("FMI versions of the built FMUs (--fmi): 2 (default), 3, or BLOCK=VERSION for a mixed system")
    print("blocks and their variants (--use block=variant):")
    print(variants.describe())
    return 0


def _derive(args):
    from .derivation import main
    return main(args.rest)


def _modelcard(args):
    from .modelcard import main
    return main(args.rest)


_shown_warnings = []


def _show_warning(message, category, filename, lineno, file=None, line=None):
    _shown_warnings.append(str(message))
    print(f"warning: {message}", file=sys.stderr)


def _print_summary(result):
    """The summary on stdout; its warnings once, on stderr, with those shown as they came."""
    print(api.summary(result, with_error=False, with_warnings=False))
    for warning in result.warnings:
        if warning not in _shown_warnings:
            print(f"warning: {warning}", file=sys.stderr)


def main(argv=None):
    """The console script: exit 0 on success, 2 for bad input, 1 for a run that
    failed, 130 when interrupted (Ctrl-C); every error is one line on stderr."""
    python_warnings.showwarning = _show_warning
    try:
        return _main(argv)
    except BAD_INPUT as error:
        message = str(error)
        if isinstance(error, VariantError):  # the API's argument names are the CLI's flags here
            message = re.sub(r"^(use|fmi) ", r"--\1 ", message)
        print(f"error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Interrupted as error:
        print(str(error), file=sys.stderr)
        return EXIT_INTERRUPTED
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _main(argv):
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("derive", "modelcard", "paper", "stability"):  # they parse their own options
        from . import derivation, modelcard, paper, stability
        return {"derive": derivation.main, "modelcard": modelcard.main, "paper": paper.main,
                "stability": stability.main}[argv[0]](argv[1:])
    parser = argparse.ArgumentParser(prog="uuv-cosim",
                                     description="Gen2 four-fin UUV as FMI co-simulation FMUs, run from SSP.")
    parser.add_argument("--version", action="version", version=f"uuv-cosim {package_version()}")
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="run a scenario (built-in name or .toml file)")
    run.add_argument("scenario", help="built-in scenario name (see `uuv-cosim list`) or a .toml file")
    run.add_argument("--set", action="append", metavar="COMP.VAR=VALUE",
                     help="start value of a parameter or input (repeatable)")
    run.add_argument("--stop-time", type=float, help="s (default: the scenario's)")
    run.add_argument("--step", type=float, help="communication step, s (default: the scenario's)")
    run.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), help="stepping (default: the scenario's)")
    run.add_argument("--ssp", help="a built .ssp to run (default: build afresh)")
    run.add_argument("--use", action="append", metavar="BLOCK=VARIANT",
                     help="block variant or path to your own .fmu, e.g. fins=flapping (repeatable)")
    run.add_argument("--fmi", action="append", metavar="VERSION|BLOCK=VERSION", help=FMI_HELP)
    run.add_argument("--out", default="out", help="output folder (default: out)")
    run.add_argument("--overwrite", action="store_true",
                     help="replace an earlier run's files (default: name the new ones apart, dive_2.csv, ...)")
    run.add_argument("--parameter-set", choices=PARAMETER_SETS, help="gen2 or gen1 (default: the scenario's)")
    run.add_argument("--plot", metavar="VAR,...", help="signals to plot, e.g. vehicle.depth,vehicle.theta "
                     "(default: those that change, and the metrics' signals)")
    run.add_argument("--format", choices=FORMATS, default="csv",
                     help="recorded data as csv (units in the header), mat (MATLAB) or npz (default: csv)")
    run.set_defaults(handler=_run)
    sweep = commands.add_parser("sweep", help="run a sweep or Monte Carlo study (built-in name or .toml spec)")
    sweep.add_argument("spec", help="a sweep spec file, or a built-in: dive_gains, dive_montecarlo")
    sweep.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    sweep.add_argument("--dask", metavar="ADDRESS", help="run on this dask.distributed scheduler instead")
    sweep.add_argument("--out", help="output folder (default: out/<spec name>)")
    sweep.add_argument("--resume", action="store_true", help="skip the runs already in OUT/sweep.csv")
    sweep.add_argument("--overwrite", action="store_true", help="replace an earlier sweep's files in OUT")
    sweep.set_defaults(handler=_sweep)
    build = commands.add_parser("build", help="build the FMUs and the .ssp")
    build.add_argument("--out", default="out/build", help="output folder (default: out/build)")
    build.add_argument("--use", action="append", metavar="BLOCK=VARIANT",
                       help="block variant or path to your own .fmu (repeatable); the .ssp gets that combination")
    build.add_argument("--fmi", action="append", metavar="VERSION|BLOCK=VERSION", help=FMI_HELP)
    build.set_defaults(handler=_build)
    show = commands.add_parser("show", help="a block's parameters, inputs and outputs, an FMU's, or a scenario")
    show.add_argument("name", help="vehicle, fins, sensors, controller, environment, BLOCK=VARIANT, FILE.fmu, "
                                   "or a scenario")
    show.set_defaults(handler=_show)
    listing = commands.add_parser("list", help="list built-in scenarios and parameter sets")
    listing.set_defaults(handler=_list)
    derive = commands.add_parser("derive", help="check (or --write) the derived parameter values")
    derive.add_argument("rest", nargs=argparse.REMAINDER)
    derive.set_defaults(handler=_derive)
    commands.add_parser("paper", help="run every paper run and write report.md (--out DIR, --check, --use)")
    commands.add_parser("stability", help="eigenvalues of the vehicle variants in steady surge (--out DIR)")
    card = commands.add_parser("modelcard", help="write (or --check) docs/model.md")
    card.add_argument("rest", nargs=argparse.REMAINDER)
    card.set_defaults(handler=_modelcard)
    args = parser.parse_args(argv)
    return args.handler(args)


if __name__ == "__main__":
    sys.exit(main())
