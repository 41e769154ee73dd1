"""``uuv-cosim sweep``: a sweep or Monte Carlo study from a spec."""
import signal
import sys
from pathlib import Path

from ..errors import SweepInterrupted, SweepStopped, signal_name
from ..readers import display_name
from ..runner.figure_process import drawn_aside
from ..study import plots
from ..study.results import CSV_NAME
from ..study.spec import builtin_specs, load_spec
from ..study.sweep import sweep
from .console import EXIT_RUN_FAILED, REBUILD_HELP, exit_status_of_signal


def add_arguments(parser):
    parser.add_argument("spec", help="a sweep spec file, or a built-in: " + ", ".join(builtin_specs()))
    parser.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    parser.add_argument("--dask", metavar="ADDRESS", help="run on this dask.distributed scheduler instead")
    parser.add_argument("--out", help="output folder (default: out/<spec name>)")
    parser.add_argument("--resume", action="store_true", help="skip the runs already in OUT/sweep.csv")
    parser.add_argument("--overwrite", action="store_true", help="replace an earlier sweep's files in OUT")
    parser.add_argument("--rebuild", action="store_true", help=REBUILD_HELP)


def run(args):
    spec = load_spec(args.spec)
    out = Path(args.out) if args.out else Path("out") / (spec.path.stem if spec.path else "sweep")
    # SIGTERM and SIGHUP reach here as Ctrl-C does (cosim.cli.main raises Terminated, a run in this
    # process stops at its next step): the exception carries the signal
    try:
        with drawn_aside(plots.prepare):  # matplotlib is imported by a child while the runs go
            result = sweep(spec, workers=args.workers, client=args.dask, out_dir=out, resume=args.resume,
                           overwrite=args.overwrite, progress=True, names=("--out", "--workers", "--dask"),
                           rebuild=args.rebuild)
    except SweepInterrupted as stopped:
        print(f"{stopped}{_by(stopped.signum)}; the finished rows are in {display_name(out / CSV_NAME)}",
              file=sys.stderr)
        return exit_status_of_signal(stopped.signum)
    except KeyboardInterrupt as stop:
        signum = getattr(stop, "signum", signal.SIGINT)
        print(f"interrupted{_by(signum)} before any run finished", file=sys.stderr)
        return exit_status_of_signal(signum)
    except SweepStopped as failed:
        print(f"error: {display_name(str(failed))}", file=sys.stderr)
        return EXIT_RUN_FAILED
    name = display_name(spec.path.stem) if spec.path else ""
    print(f"sweep {name}: {len(result.rows)} runs, {len(result.failed)} failed")
    for kind, path in result.files.items():
        print(f"  {kind}: {display_name(path)}")
    return 0


def _by(signum):
    return "" if signum == signal.SIGINT else f" by {signal_name(signum)}"
